"""ldips import rosbag: bags written with rosbags' own writers (ROS 1, ROS 2 sqlite3 and MCAP)
import to exactly the demonstrations recorded, synthesize the same program, and bad maps
or bags get located messages and the documented exit statuses."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")

from conftest import SKETCHES, run_cli  # noqa: E402
from ldips import api  # noqa: E402
from ldips.data.bags import map_text, write_bag  # noqa: E402
from ldips.envs.base import Trajectories  # noqa: E402
from ldips.lang.diagnostics import Diagnostics  # noqa: E402
from ldips.lang.source import SourceFile  # noqa: E402

BAG_NAMES = {"ros1": "demo.bag", "sqlite3": "demo_sqlite3", "mcap": "demo_mcap"}


@pytest.fixture(scope="module")
def recording():  # noqa: ANN201
    """Four attacker episodes of the reference program, as `ldips demos` records them."""
    task = api.get_task("soccer-attacker")
    policy = api.policy_for_task(SKETCHES / "attacker_ref.asp", task)
    return task, api.record_demos(task, policy, 4)


def _bag(tmp: Path, rec, task, storage: str, **kw) -> tuple[Path, Path]:  # noqa: ANN001, ANN003
    bag = tmp / BAG_NAMES[storage]
    header = api.task_header(task)
    write_bag(bag, rec.trajectories, header, rate_hz=60, storage=storage, **kw)
    mp = tmp / f"{storage}.toml"
    mp.write_text(map_text(header, rate_hz=60, initial="Goto", docs={s.name: s.doc for s in task.inputs}))
    return bag, mp


def _import(bags, mp: Path):  # noqa: ANN001, ANN202
    """The bags read with the map by the importer itself (its columns, not only the CSV)."""
    from ldips.data.importers.rosbag import import_bags, read_map

    diags = Diagnostics()
    bag_map = read_map(SourceFile.read(mp), diags)
    got = None if bag_map is None else import_bags([str(b) for b in bags], bag_map, diags)
    return got, diags


@pytest.mark.parametrize("storage", ["ros1", "sqlite3", "mcap"])
def test_a_recording_round_trips_through_a_bag(storage: str, recording, tmp_path: Path) -> None:  # noqa: ANN001
    task, rec = recording
    bag, mp = _bag(tmp_path, rec, task, storage)
    got, diags = _import([bag], mp)
    assert got is not None, [d.message for d in diags.items]
    assert not diags.items
    traj = rec.trajectories
    assert got.rows == rec.rows and got.episodes == 4
    assert np.array_equal(got.start, traj.start) and np.array_equal(got.next, traj.next)
    assert np.array_equal(got.episode, traj.episode)
    np.testing.assert_allclose(got.t, traj.t, atol=1e-9)
    for name, col in traj.inputs.items():
        # Positions and velocities are float64 fields, exact; the heading passes through a quaternion.
        tol = 1e-12 if name == "h_r" else 0.0
        np.testing.assert_allclose(got.inputs[name], col, rtol=0, atol=tol, err_msg=name)
    assert got.header.actions == tuple(task.actions)
    assert "input h_r : vec 1" in got.header_text and "/robot/odom pose.pose.orientation (heading)" in got.header_text


def test_import_synth_eval_gives_the_program_of_the_recording(recording, tmp_path: Path) -> None:  # noqa: ANN001
    """The CLI path: import -> synth -> eval; the program equals the one synthesized from `ldips demos`' CSV."""
    task, rec = recording
    bag, mp = _bag(tmp_path, rec, task, "sqlite3")
    csv, head = tmp_path / "bag.csv", tmp_path / "bag.asp"
    r = run_cli("import", "rosbag", str(bag), "--map", str(mp), "-o", str(csv), "--header", str(head))
    assert r.exit_code == 0, r.output
    assert f"{rec.rows} decisions in 4 episodes" in r.output
    assert run_cli("check", str(head), str(csv)).exit_code == 0
    direct = tmp_path / "direct.csv"
    direct.write_text(rec.csv)
    programs = []
    for demos in (csv, direct):
        out = tmp_path / f"{demos.stem}_program.asp"
        s = run_cli("synth", str(SKETCHES / "attacker_sketch.asp"), str(demos), "-o", str(out), "--quiet",
                    "--workers", "1")
        assert s.exit_code == 0, s.output
        programs.append(out.read_text())
    assert programs[0] == programs[1]
    ev = run_cli("eval", str(tmp_path / "bag_program.asp"), str(csv), "--format", "json")
    assert ev.exit_code == 0 and json.loads(ev.stdout)["accuracy"] == 1.0


def test_one_bag_per_episode(recording, tmp_path: Path) -> None:  # noqa: ANN001
    task, rec = recording
    traj = rec.trajectories
    header = api.task_header(task)
    bags = []
    for e in range(2):
        rows = traj.episode == e
        part = Trajectories(traj.episode[rows], traj.t[rows], traj.start[rows], traj.next[rows],
                            {k: v[rows] for k, v in traj.inputs.items()})
        bags.append(tmp_path / f"ep{e}.bag")
        write_bag(bags[-1], part, header, rate_hz=60, storage="ros1")
    mp = tmp_path / "m.toml"
    text = map_text(header, rate_hz=60, initial="Goto").replace('[episodes]                   # a message here starts an episode\ntopic = "/episode"\n', "")
    mp.write_text(text)
    got, diags = _import(bags, mp)
    assert got is not None, [d.message for d in diags.items]
    want = np.isin(traj.episode, [0, 1])
    assert got.episodes == 2 and got.rows == int(want.sum())
    assert np.array_equal(got.episode, traj.episode[want]) and np.array_equal(got.next, traj.next[want])


def _generic(tmp_path: Path, storage: str) -> tuple[Path, Path, Trajectories, object]:
    """A num/bool/vec header in the generic layout (one topic per input)."""
    from ldips.lang.parser import parse_text
    from ldips.lang.checker import check

    header = check(parse_text("actions Slow, Fast\ninput v : num m/s\ninput ok : bool\ninput p : vec m\n"), "h",
                   Diagnostics()).header
    rng = np.random.default_rng(3)
    n = 50
    episode = np.repeat([0, 1], n // 2)
    t = np.tile(np.arange(n // 2) / 10, 2)
    nxt = (rng.random(n) < 0.5).astype(np.int64)
    start = np.concatenate([[0], nxt[:-1]])
    start[n // 2] = 0
    inputs = {"v": rng.normal(size=n), "ok": rng.random(n) < 0.5, "p": rng.normal(size=(n, 2))}
    traj = Trajectories(episode, t, start, nxt, inputs)
    bag = tmp_path / BAG_NAMES[storage]
    write_bag(bag, traj, header, rate_hz=10, layout="generic", storage=storage)
    mp = tmp_path / "g.toml"
    mp.write_text(map_text(header, rate_hz=10, layout="generic", initial="Slow"))
    return bag, mp, traj, header


@pytest.mark.parametrize("storage", ["ros1", "sqlite3"])
def test_scalars_booleans_and_vectors_on_their_own_topics(storage: str, tmp_path: Path) -> None:
    bag, mp, traj, _ = _generic(tmp_path, storage)
    got, diags = _import([bag], mp)
    assert got is not None, [d.message for d in diags.items]
    assert np.array_equal(got.next, traj.next) and np.array_equal(got.start, traj.start)
    for k in ("v", "ok", "p"):
        assert np.array_equal(got.inputs[k], traj.inputs[k]), k


# -- bad maps and bags: located messages ----------------------------------------------------------
def _errors(diags: Diagnostics) -> list[tuple[str, int, int, str]]:
    return [(d.code, d.span.line, d.span.column, d.message) for d in diags.items]


def test_a_missing_topic_names_the_topics_of_the_bag(recording, tmp_path: Path) -> None:  # noqa: ANN001
    task, rec = recording
    bag, mp = _bag(tmp_path, rec, task, "ros1")
    text = mp.read_text().replace('topic = "/ball/odom"', 'topic = "/ball/pose"', 1)
    mp.write_text(text)
    got, diags = _import([bag], mp)
    assert got is None
    (code, line, col, msg), = _errors(diags)
    assert code == "E624" and text.split("\n")[line - 1].startswith('topic = "/ball/pose"') and col == 9
    assert "'/ball/pose' is not in" in msg and "/ball/odom (nav_msgs/msg/Odometry)" in msg and "/behavior" in msg


def test_a_missing_field_names_the_fields_there(recording, tmp_path: Path) -> None:  # noqa: ANN001
    task, rec = recording
    bag, mp = _bag(tmp_path, rec, task, "sqlite3")
    text = mp.read_text().replace('field = "twist.twist.linear"', 'field = "twist.twist.lin"', 1)
    mp.write_text(text)
    got, diags = _import([bag], mp)
    assert got is None
    (code, line, col, msg), = _errors(diags)
    assert code == "E625" and 'field = "twist.twist.lin"' in text.split("\n")[line - 1]
    assert "twist.twist has no field 'lin'; its fields are linear, angular" in msg


def test_a_unit_that_does_not_parse_is_located_on_the_unit(recording, tmp_path: Path) -> None:  # noqa: ANN001
    task, rec = recording
    bag, mp = _bag(tmp_path, rec, task, "ros1")
    text = mp.read_text().replace('unit = "m/s"', 'unit = "m/sec"', 1)
    mp.write_text(text)
    got, diags = _import([bag], mp)
    assert got is None
    (code, line, col, msg), = _errors(diags)
    assert code == "E623" and text.split("\n")[line - 1] == 'unit = "m/sec"' and col == 11  # at "sec"
    assert "unknown unit 'sec'" in msg


def test_a_message_type_without_a_definition(recording, tmp_path: Path) -> None:  # noqa: ANN001
    task, rec = recording
    bag, mp = _bag(tmp_path, rec, task, "sqlite3")
    (db,) = bag.glob("*.db3")
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM message_definitions WHERE topic_type = 'std_msgs/msg/String'")
    got, diags = _import([bag], mp)
    assert got is None
    (code, line, col, msg), = _errors(diags)
    assert code == "E626" and "'/behavior'" in msg and "std_msgs/msg/String" in msg and "no definition" in msg


def test_no_action_messages(tmp_path: Path) -> None:
    mp = tmp_path / "m.toml"
    # The action's topic is in the bag (its connection declared) but holds no message.
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    empty = tmp_path / "empty.bag"
    store = get_typestore(Stores.ROS1_NOETIC)
    with Writer(empty) as w:
        w.add_connection("/behavior", "std_msgs/msg/String", typestore=store)
        c = w.add_connection("/ldips/v", "std_msgs/msg/Float64", typestore=store)
        w.write(c, 5, store.serialize_ros1(store.types["std_msgs/msg/Float64"](data=1.0), "std_msgs/msg/Float64"))
    mp.write_text('rate_hz = 10\n[action]\ntopic = "/behavior"\n[inputs.v]\ntopic = "/ldips/v"\nfield = "data"\nunit = "m/s"\n')
    got, diags = _import([empty], mp)
    assert got is None
    (code, line, col, msg), = _errors(diags)
    assert code == "E627" and line == 3 and "'/behavior' has none" in msg


def test_decisions_before_an_inputs_first_message_are_dropped_and_said(recording, tmp_path: Path) -> None:  # noqa: ANN001
    """The goal is published 0.5 s after each episode's first action: those decisions are dropped,
    counted and reported once, located at the input's table; the rest import."""
    task, rec = recording
    header = api.task_header(task)
    traj = rec.trajectories
    bag = tmp_path / "late.bag"
    write_bag(bag, traj, header, rate_hz=60, storage="ros1")
    mp = tmp_path / "m.toml"
    text = map_text(header, rate_hz=60, initial="Goto")
    # Read the goal from a topic published late: /late_goal, written below after 30 decisions.
    text = text.replace('topic = "/goal"', 'topic = "/late_goal"')
    mp.write_text(text)
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    from rosbags.highlevel import AnyReader

    store = get_typestore(Stores.ROS1_NOETIC)
    combined = tmp_path / "combined.bag"
    with AnyReader([bag]) as src, Writer(combined) as w:
        conns = {c.topic: w.add_connection(c.topic, c.msgtype, typestore=store) for c in src.connections}
        late = w.add_connection("/late_goal", "geometry_msgs/msg/PointStamped", typestore=store)
        for c, ts, raw in src.messages():
            w.write(conns[c.topic], ts, raw)
            if c.topic == "/goal":  # once per episode, at its first decision
                w.write(late, ts + 30 * 16666667, raw)
    got, diags = _import([combined], mp)
    assert got is not None, [d.message for d in diags.items]
    (code, line, col, msg), = _errors(diags)
    assert code == "W628" and text.split("\n")[line - 1] == "[inputs.p_g]"
    assert msg.startswith(f"{30 * 4} decisions dropped") and "/late_goal (input p_g)" in msg
    assert got.rows == rec.rows - 30 * 4
    # The rows kept start 30 decisions into each episode, with the action history intact.
    kept = np.concatenate([np.flatnonzero(traj.episode == e)[30:] for e in range(4)])
    assert np.array_equal(got.start, traj.start[kept]) and np.array_equal(got.next, traj.next[kept])


def test_an_undeclared_action_label(recording, tmp_path: Path) -> None:  # noqa: ANN001
    task, rec = recording
    bag, mp = _bag(tmp_path, rec, task, "ros1")
    text = mp.read_text().replace('actions = ["Goto", "Inter", "Kick"]', 'actions = ["Goto", "Kick"]')
    mp.write_text(text)
    got, diags = _import([bag], mp)
    assert got is None
    (code, line, col, msg), = _errors(diags)
    assert code == "E629" and "'Inter'" in msg and "the actions are Goto, Kick" in msg


@pytest.mark.parametrize("text, code, line", [
    ("rate_hz = \n", "E620", 1),
    ('[action]\ntopic = "/a"\n[inputs.v]\ntopic = "/v"\nfield = "data"\nunit = "m"\n', "E621", 1),
    ('rate_hz = -3\n[action]\ntopic = "/a"\n[inputs.v]\ntopic = "/v"\nfield = "data"\nunit = "m"\n', "E621", 1),
    ('rate_hz = 5\n[action]\ntopic = "/a"\n[inputs.v]\ntopic = "/v"\nfield = "da-ta"\nunit = "m"\n', "E621", 6),
    ('rate_hz = 5\n[action]\ntopic = "/a"\n[inputs.start]\ntopic = "/v"\nfield = "data"\nunit = "m"\n', "E621", 4),
    ('rate_hz = 5\n[action]\ntopic = "/a"\n[inputs.v]\ntopic = "/v"\nfield = "data"\n', "E621", 4),
])
def test_bad_maps_are_located(text: str, code: str, line: int) -> None:
    from ldips.data.importers.rosbag import read_map

    diags = Diagnostics()
    assert read_map(SourceFile("m.toml", text), diags) is None
    assert [(d.code, d.span.line) for d in diags.errors][0] == (code, line)


def test_cli_exit_statuses_and_outputs(recording, tmp_path: Path) -> None:  # noqa: ANN001
    task, rec = recording
    bag, mp = _bag(tmp_path, rec, task, "ros1")
    csv, head = tmp_path / "o.csv", tmp_path / "o.asp"
    missing = run_cli("import", "rosbag", str(tmp_path / "nope.bag"), "--map", str(mp), "-o", str(csv),
                      "--header", str(head))
    assert missing.exit_code == 2 and "nope.bag: no such file" in missing.output
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag at all\n" * 10)
    bad = run_cli("import", "rosbag", str(junk), "--map", str(mp), "-o", str(csv), "--header", str(head))
    assert bad.exit_code == 2 and "cannot read it as a ROS bag" in bad.output
    mp_bad = tmp_path / "bad.toml"
    mp_bad.write_text(mp.read_text().replace('unit = "m/s"', 'unit = "m/sec"', 1))
    located = run_cli("import", "rosbag", str(bag), "--map", str(mp_bad), "-o", str(csv), "--header", str(head))
    assert located.exit_code == 1 and f"{mp_bad}:" in located.output and "error[E623]" in located.output
    assert not csv.exists() and not head.exists()  # both or neither
    ok = run_cli("import", "rosbag", str(bag), "--map", str(mp), "-o", str(csv), "--header", str(head),
                 "--format", "json")
    assert ok.exit_code == 0 and json.loads(ok.stdout)["rows"] == rec.rows
    again = run_cli("import", "rosbag", str(bag), "--map", str(mp), "-o", str(csv), "--header", str(head))
    assert again.exit_code == 2 and "--force" in again.output

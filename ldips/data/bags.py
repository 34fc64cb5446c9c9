"""Recorded demonstrations written as a ROS bag, with the map that imports them back.

Takes: :class:`~ldips.envs.base.Trajectories` (``ldips demos``' columns), the
task's header, a layout and a storage format (ROS 1 ``.bag``, ROS 2 sqlite3 or
MCAP), written with rosbags' own writers.
Returns: nothing (the bag is written) and, from :func:`map_text`, the TOML map
for ``ldips import rosbag``.

Layouts: ``soccer`` writes what a soccer robot's stack would: ``/robot/odom`` and
``/ball/odom`` (``nav_msgs/Odometry``: position, heading quaternion, linear
velocity), ``/goal`` (``geometry_msgs/PointStamped``, once per episode),
``/behavior`` (``std_msgs/String``, the action chosen at each decision) and
``/episode`` (``std_msgs/UInt32``, at each episode's start); ``generic`` puts
each input on ``/ldips/NAME`` (``geometry_msgs/Vector3Stamped``,
``std_msgs/Float64`` or ``std_msgs/Bool``). Decision ``k`` of episode ``e`` is
stamped ``e * gap + k * period`` (nanoseconds), the period being the
importer's (:attr:`ldips.data.importers.rosbag.BagMap.period_ns`), so the
import samples every decision exactly once.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ldips.lang.header import Header
from ldips.lang.types import Bool, Num, Vec

STORAGES = ("ros1", "sqlite3", "mcap")
LAYOUTS = ("soccer", "generic")
_SOCCER = ("p_r", "v_r", "h_r", "p_b", "v_b", "p_g")

if TYPE_CHECKING:  # the columns of a recording; this stage does not depend on the simulators
    from ldips.envs.base import Trajectories


def period_ns(rate_hz: float) -> int:
    """The decision period, as the importer computes it."""
    return max(1, int(round(1e9 / rate_hz)))


def write_bag(path: str | Path, traj: Trajectories, header: Header, *, rate_hz: float, layout: str = "soccer",
              storage: str = "ros1", gap_s: float = 1.0, extra: Iterator[tuple[str, str, int, Any]] | None = None) -> int:
    """Write ``traj`` to a new bag at ``path`` (a ``.bag`` file for ros1, a directory
    otherwise); the number of messages written. ``extra``: more messages, as
    (topic, message type, time [ns], message) in time order (a benchmark's images)."""
    from rosbags.typesys import Stores, get_typestore

    if layout == "soccer" and {n for n, _ in header.inputs} != set(_SOCCER):
        raise ValueError(f"the soccer layout needs the inputs {', '.join(_SOCCER)}")
    ros1 = storage == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    period = period_ns(rate_hz)
    episodes = np.unique(traj.episode)
    steps = np.rint(np.asarray(traj.t, dtype=np.float64) * rate_hz).astype(np.int64)
    longest = int(steps.max()) + 1 if steps.size else 0
    gap = longest * period + int(gap_s * 1e9)
    base = {int(e): i * gap for i, e in enumerate(episodes)}
    stamps = np.array([base[int(e)] for e in traj.episode], dtype=np.int64) + steps * period
    with _writer(Path(path), storage) as w:
        conns: dict[str, Any] = {}

        def conn(topic: str, msgtype: str) -> Any:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=store)
            return conns[topic]

        def put(topic: str, msgtype: str, ts: int, msg: Any) -> None:
            data = store.serialize_ros1(msg, msgtype) if ros1 else store.serialize_cdr(msg, msgtype)
            w.write(conn(topic, msgtype), int(ts), data)

        written = 0
        messages = _messages(store, traj, header, layout, stamps, ros1)
        for item in _merge(messages, extra):
            put(*item)
            written += 1
    return written


def _merge(a: Iterator[tuple[str, str, int, Any]], b: Iterator[tuple[str, str, int, Any]] | None
           ) -> Iterator[tuple[str, str, int, Any]]:
    import heapq

    if b is None:
        yield from a
        return
    yield from heapq.merge(a, b, key=lambda m: m[2])


class _writer:
    """A rosbags writer for the storage, opened and closed as a context."""

    def __init__(self, path: Path, storage: str) -> None:
        if storage == "ros1":
            from rosbags.rosbag1 import Writer as Writer1

            self.w: Any = Writer1(path)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer as Writer2

            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            self.w = Writer2(path, version=9, storage_plugin=plugin)

    def __enter__(self) -> Any:
        self.w.open()
        return self.w

    def __exit__(self, *exc: object) -> None:
        self.w.close()


def _header(store: Any, ts: int, ros1: bool, frame: str = "map") -> Any:
    T = store.types["builtin_interfaces/msg/Time"]
    H = store.types["std_msgs/msg/Header"]
    stamp = T(sec=int(ts // 1_000_000_000), nanosec=int(ts % 1_000_000_000))
    return H(seq=0, stamp=stamp, frame_id=frame) if ros1 else H(stamp=stamp, frame_id=frame)


def _odometry(store: Any, ts: int, ros1: bool, p: np.ndarray, v: np.ndarray, heading: np.ndarray | None) -> Any:
    t = store.types
    yaw = math.atan2(float(heading[1]), float(heading[0])) if heading is not None else 0.0
    pose = t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=0.0),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))
    twist = t["geometry_msgs/msg/Twist"](linear=t["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=0.0),
                                         angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0))
    return t["nav_msgs/msg/Odometry"](
        header=_header(store, ts, ros1), child_frame_id="base_link",
        pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))


def _messages(store: Any, traj: Trajectories, header: Header, layout: str, stamps: np.ndarray,
              ros1: bool) -> Iterator[tuple[str, str, int, Any]]:
    t = store.types
    inputs = traj.inputs
    first = np.ones(len(stamps), dtype=bool)
    first[1:] = traj.episode[1:] != traj.episode[:-1]
    for i, ts in enumerate(stamps.tolist()):
        if first[i]:
            yield "/episode" if layout == "soccer" else "/ldips/episode", "std_msgs/msg/UInt32", ts, \
                t["std_msgs/msg/UInt32"](data=int(traj.episode[i]))
        if layout == "soccer":
            if first[i]:
                g = inputs["p_g"][i]
                yield "/goal", "geometry_msgs/msg/PointStamped", ts, t["geometry_msgs/msg/PointStamped"](
                    header=_header(store, ts, ros1), point=t["geometry_msgs/msg/Point"](x=float(g[0]), y=float(g[1]), z=0.0))
            yield "/robot/odom", "nav_msgs/msg/Odometry", ts, _odometry(store, ts, ros1, inputs["p_r"][i],
                                                                        inputs["v_r"][i], inputs["h_r"][i])
            yield "/ball/odom", "nav_msgs/msg/Odometry", ts, _odometry(store, ts, ros1, inputs["p_b"][i],
                                                                       inputs["v_b"][i], None)
            action_topic = "/behavior"
        else:
            for name, typ in header.inputs:
                v = inputs[name][i]
                if isinstance(typ, Vec):
                    yield f"/ldips/{name}", "geometry_msgs/msg/Vector3Stamped", ts, t["geometry_msgs/msg/Vector3Stamped"](
                        header=_header(store, ts, ros1), vector=t["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=0.0))
                elif isinstance(typ, Num):
                    yield f"/ldips/{name}", "std_msgs/msg/Float64", ts, t["std_msgs/msg/Float64"](data=float(v))
                else:
                    assert isinstance(typ, Bool)
                    yield f"/ldips/{name}", "std_msgs/msg/Bool", ts, t["std_msgs/msg/Bool"](data=bool(v))
            action_topic = "/ldips/action"
        yield action_topic, "std_msgs/msg/String", ts, t["std_msgs/msg/String"](data=header.actions[int(traj.next[i])])


def map_text(header: Header, *, rate_hz: float, layout: str = "soccer", initial: str | None = None,
             docs: dict[str, str] | None = None) -> str:
    """The TOML map that imports a bag :func:`write_bag` wrote with ``layout``."""
    docs = docs or {}
    episode_topic = "/episode" if layout == "soccer" else "/ldips/episode"
    action_topic = "/behavior" if layout == "soccer" else "/ldips/action"
    lines = ["# ldips import rosbag: what each input is in the bag (docs/rosbag.md)",
             f"rate_hz = {rate_hz:g}                 # decisions per second; every input held from its last message",
             "actions = [" + ", ".join(f'"{a}"' for a in header.actions) + "]", "",
             "[action]                     # the demonstrated action: its name, a std_msgs/String",
             f'topic = "{action_topic}"', 'field = "data"']
    if initial is not None:
        lines.append(f'initial = "{initial}"          # the action executed before an episode\'s first decision')
    lines += ["", "[episodes]                   # a message here starts an episode", f'topic = "{episode_topic}"']
    soccer = {"p_r": ("/robot/odom", "pose.pose.position", None), "h_r": ("/robot/odom", "pose.pose.orientation", "heading"),
              "v_r": ("/robot/odom", "twist.twist.linear", None), "p_b": ("/ball/odom", "pose.pose.position", None),
              "v_b": ("/ball/odom", "twist.twist.linear", None), "p_g": ("/goal", "point", None)}
    for name, typ in header.inputs:
        if layout == "soccer":
            topic, path, convert = soccer[name]
        else:
            topic, convert = f"/ldips/{name}", None
            path = "vector" if isinstance(typ, Vec) else "data"
        lines += ["", f"[inputs.{name}]", f'topic = "{topic}"', f'field = "{path}"']
        if convert is not None:
            lines.append(f'convert = "{convert}"       # the quaternion\'s heading as a unit vector')
        if isinstance(typ, (Num, Vec)):
            assert typ.dim is not None
            lines.append(f'unit = "{typ.dim.unit()}"')
        else:
            lines.append('kind = "bool"')
        if docs.get(name):
            lines.append(f'doc = "{docs[name]}"')
    return "\n".join(lines) + "\n"

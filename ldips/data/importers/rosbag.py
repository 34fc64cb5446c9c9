"""Import: ROS bags (ROS 1 ``.bag``, ROS 2 sqlite3 or MCAP) -> an ldips header and demonstration columns.

Takes: the bag paths (one episode each, or split by a topic), a map file
(TOML, :func:`read_map`) naming, per input, a topic, a field path and a unit,
the topic carrying the demonstrated action, and the decision rate; and a
:class:`Diagnostics` collector.
Returns: :class:`BagImport` — the `.asp` header text and its :class:`Header`,
the columns in the :class:`ldips.data.demos.Demos` conventions, and what was
read (messages, decisions dropped per input); or ``None`` with every error
in the collector, located in the map file (a missing topic names the bag's
topics, a missing field the message's fields).

Sampling: an episode's decisions fall at ``t0 + k / rate_hz`` from ``t0``, the
time of its first action message, to its last message. At each one, every
input and the action take the value of the last message at or before it
(zero-order hold, bag receive times, in nanoseconds); ``start`` is the action
of the decision before (the map's ``initial``, or the decision's own action,
for the first). A decision before an input's first message in its episode is
dropped, counted per input, and said (W628). Messages are streamed, topic by
topic only those the map names; a bag is never held in memory.

rosbags (``pip install 'ldips[ros]'``) reads the bags: pure Python, no ROS
installation; message types come from the definitions the bag embeds.
"""

from __future__ import annotations

import math
import re
import tomllib
from array import array
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ldips.data.importers import Imported
from ldips.errors import InputError
from ldips.infra.extras import missing_extra
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.dims import Dim, UnitError, parse_unit
from ldips.lang.header import KEYWORDS, Header
from ldips.lang.source import NO_SPAN, SourceFile, Span

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")
_RESERVED = frozenset({"episode", "t", "start", "next", "predicted", "branch", "correct"})
_CONVERTS = ("yaw", "heading")
_NUMERIC = {"float32", "float64", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64",
            "byte", "char", "octet"}


class BagError(InputError):
    """A bag that cannot be opened or read (not a bag, truncated, unreadable): exit status 2."""


# -- the map ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class InputMap:
    name: str
    topic: str
    path: str  # the field path as written: "pose.pose.position", "data", "ranges[0]"
    unit: str | None  # None for bool
    dim: Dim | None
    kind: str | None  # "num" | "vec" | "bool"; None: from the field
    convert: str | None  # "yaw" | "heading" (a quaternion)
    scale: float
    doc: str
    span: Span  # the [inputs.NAME] table in the map


@dataclass(frozen=True)
class ActionMap:
    topic: str
    path: str
    names: tuple[str, ...] | None  # integer labels: index -> action
    initial: str | None
    span: Span


@dataclass(frozen=True)
class BagMap:
    """A parsed map file (see :func:`read_map` and docs/rosbag.md)."""

    source: SourceFile
    rate_hz: float
    inputs: tuple[InputMap, ...]
    action: ActionMap
    actions: tuple[str, ...] | None  # the `actions` line, declared; None: in order of appearance
    episode_topic: str | None

    @property
    def period_ns(self) -> int:
        return max(1, int(round(1e9 / self.rate_hz)))

    def locate(self, table: str | None, key: str | None = None) -> Span:
        return _locate(self.source.text, table, key)


def _locate(text: str, table: str | None, key: str | None = None) -> Span:
    """Where ``key`` (or the table header ``[table]``) is in the map's text; line 1 if not found."""
    lines = text.split("\n")
    in_table = table is None
    header_at = None
    for i, line in enumerate(lines, start=1):
        stripped = line.strip()
        m = re.match(r"\[\s*([^\]]+?)\s*\]", stripped)
        if m:
            in_table = table is not None and m.group(1).replace('"', "").replace(" ", "") == table
            if in_table:
                header_at = Span(i, line.index("[") + 1, i, len(line.rstrip()) + 1)
                if key is None:
                    return header_at
            continue
        if in_table and key is not None:
            km = re.match(rf"\s*{re.escape(key)}\s*=\s*", line)
            if km:
                return Span(i, km.end() + 1, i, max(len(line.split("#")[0].rstrip()) + 1, km.end() + 2))
    return header_at or Span(1, 1, 1, 2)


def read_map(source: SourceFile, diags: Diagnostics) -> BagMap | None:
    """The map file (TOML); None with located diagnostics (E620-E623) when it has errors."""
    name = source.name
    try:
        doc = tomllib.loads(source.text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+), column (\d+)", str(e))
        line, col = (int(m.group(1)), int(m.group(2))) if m else (1, 1)
        diags.add("E620", name, Span(line, col, line, col + 1), message=f"not valid TOML: {str(e).split(' (at')[0]}")
        return None
    failed = False

    def err(span: Span, message: str) -> None:
        nonlocal failed
        failed = True
        diags.add("E621", name, span, message=message)

    for key in sorted(set(doc) - {"rate_hz", "actions", "action", "inputs", "episodes"}):
        diags.add("W622", name, _locate(source.text, None, key), key=key,
                  known="rate_hz, actions, [action], [inputs.NAME], [episodes]")
    rate = doc.get("rate_hz")
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (math.isfinite(rate) and rate > 0):
        err(_locate(source.text, None, "rate_hz"), "rate_hz: the decision rate, a positive number of decisions per "
                                                   f"second, e.g. rate_hz = 10{'' if rate is None else f'; found {rate!r}'}")
        rate = 1.0
    actions = doc.get("actions")
    if actions is not None and not (isinstance(actions, list) and len(actions) >= 2 and all(
            isinstance(a, str) and _IDENT.match(a) and a not in KEYWORDS for a in actions)
            and len(set(actions)) == len(actions)):
        err(_locate(source.text, None, "actions"), "actions: a list of two or more distinct action names, "
                                                   'e.g. actions = ["Goto", "Kick"]')
        actions = None
    act = doc.get("action")
    action = None
    if not isinstance(act, dict):
        err(Span(1, 1, 1, 2), 'missing [action]: the topic carrying the demonstrated action, e.g. '
                              '[action] topic = "/behavior", field = "data"')
    else:
        span = _locate(source.text, "action")
        topic, path = act.get("topic"), act.get("field", "data")
        if not isinstance(topic, str) or not topic:
            err(_locate(source.text, "action", "topic") if "topic" in act else span, "[action] topic: a topic name")
        if not isinstance(path, str) or not _path_ok(path):
            err(_locate(source.text, "action", "field"), f"[action] field: a field path like data or status.code, found {path!r}")
        names = act.get("names")
        if names is not None and not (isinstance(names, list) and all(isinstance(x, str) and _IDENT.match(x) for x in names)):
            err(_locate(source.text, "action", "names"), "[action] names: the action of each integer label, "
                                                         'in order, e.g. names = ["Goto", "Kick"]')
            names = None
        initial = act.get("initial")
        if initial is not None and not (isinstance(initial, str) and _IDENT.match(initial)):
            err(_locate(source.text, "action", "initial"), "[action] initial: an action name")
            initial = None
        for key in sorted(set(act) - {"topic", "field", "names", "initial"}):
            diags.add("W622", name, _locate(source.text, "action", key), key=f"action.{key}",
                      known="topic, field, names, initial")
        action = ActionMap(str(topic), str(path), tuple(names) if names else None, initial, span)
    episodes = doc.get("episodes", {})
    episode_topic = None
    if not isinstance(episodes, dict) or set(episodes) - {"topic"} or \
            ("topic" in episodes and not isinstance(episodes["topic"], str)):
        err(_locate(source.text, "episodes"), '[episodes] takes one key, topic = "/episode": a message there starts '
                                              "an episode (default: one episode per bag)")
    else:
        episode_topic = episodes.get("topic")
    inputs = []
    table = doc.get("inputs")
    if not isinstance(table, dict) or not table:
        err(Span(1, 1, 1, 2), "missing [inputs.NAME] tables: one per input, with topic, field and unit")
        table = {}
    for iname, spec in table.items():
        where = f"inputs.{iname}"
        span = _locate(source.text, where)
        if not isinstance(spec, dict):
            err(span, f"[inputs.{iname}] must be a table with topic, field and unit")
            continue
        if not _IDENT.match(iname) or iname in KEYWORDS or iname in _RESERVED or iname == "next":
            err(span, f"{iname!r} cannot name an input (an identifier, not a keyword or a CSV column name)")
            continue
        topic, path = spec.get("topic"), spec.get("field")
        if not isinstance(topic, str) or not topic:
            err(_locate(source.text, where, "topic") if "topic" in spec else span, f"[inputs.{iname}] topic: a topic name")
        if not isinstance(path, str) or not _path_ok(path):
            err(_locate(source.text, where, "field") if "field" in spec else span,
                f"[inputs.{iname}] field: a field path like pose.position or data, found {path!r}")
        kind = spec.get("kind")
        if kind is not None and kind not in ("num", "vec", "bool"):
            err(_locate(source.text, where, "kind"), f"[inputs.{iname}] kind: num, vec or bool, found {kind!r}")
            kind = None
        convert = spec.get("convert")
        if convert is not None and convert not in _CONVERTS:
            err(_locate(source.text, where, "convert"), f"[inputs.{iname}] convert: yaw (a quaternion's heading angle, "
                                                        f"num) or heading (its unit vector, vec), found {convert!r}")
            convert = None
        scale = spec.get("scale", 1.0)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not math.isfinite(scale):
            err(_locate(source.text, where, "scale"), f"[inputs.{iname}] scale: a finite number, found {scale!r}")
            scale = 1.0
        unit, dim = spec.get("unit"), None
        is_bool = kind == "bool"
        if convert is not None:
            unit = "1" if unit is None else unit
        if not is_bool:
            if not isinstance(unit, str):
                err(_locate(source.text, where, "unit") if "unit" in spec else span,
                    f"[inputs.{iname}] unit: the input's unit, e.g. unit = \"m/s\" (1 for dimensionless)")
            else:
                try:
                    dim = parse_unit(unit)
                except UnitError as e:
                    at = _locate(source.text, where, "unit")
                    col = at.column + 1 + e.offset
                    failed = True
                    diags.add("E623", name, Span(at.line, col, at.line, col + e.length), input=iname, message=e.message)
                if convert is not None and dim is not None and not dim.is_dimensionless:
                    err(_locate(source.text, where, "unit"), f"[inputs.{iname}] convert = {convert!r} gives a "
                                                             f"dimensionless value; its unit is 1 (or rad), not {unit}")
        doc_text = spec.get("doc", "")
        for key in sorted(set(spec) - {"topic", "field", "unit", "kind", "convert", "scale", "doc"}):
            diags.add("W622", name, _locate(source.text, where, key), key=f"{where}.{key}",
                      known="topic, field, unit, kind, convert, scale, doc")
        inputs.append(InputMap(iname, str(topic), str(path), None if is_bool else (unit if isinstance(unit, str) else None),
                               dim, kind, convert, float(scale), str(doc_text).replace("\n", " "), span))
    if failed or action is None:
        return None
    return BagMap(source, float(rate), tuple(inputs), action, tuple(actions) if actions else None, episode_topic)


def _path_ok(path: str) -> bool:
    return bool(path) and all(_STEP.fullmatch(p) for p in path.split("."))


def _steps(path: str) -> list[str | int]:
    out: list[str | int] = []
    for part in path.split("."):
        m = _STEP.fullmatch(part)
        assert m is not None
        out.append(m.group(1))
        out += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    return out


# -- field paths against message definitions ---------------------------------------------------------
@dataclass(frozen=True)
class _Field:
    """What a field path reaches: a primitive (``float64``, ``string``, ...) or a message type."""

    base: str | None  # primitive type name
    msgtype: str | None  # message type name


def _resolve(fielddefs: Any, msgtype: str, path: str) -> tuple[_Field | None, str]:
    """Follow ``path`` through the definitions; (what it reaches, "") or (None, why not)."""
    from rosbags.interfaces import Nodetype

    current: _Field = _Field(None, msgtype)
    walked: list[str] = []
    for step in _steps(path):
        where = ".".join(walked) or "the message"
        if isinstance(step, int):
            return None, f"{where} is not an array: [{step}] cannot index it"
        if current.msgtype is None:
            return None, f"{where} is a {current.base}, which has no field {step!r}"
        fields = fielddefs[current.msgtype][1]
        names = [f for f, _ in fields]
        if step not in names:
            return None, f"{where if walked else current.msgtype} has no field {step!r}; its fields are {', '.join(names)}"
        node = dict(fields)[step]
        walked.append(step)
        current = _node(node, Nodetype)
        if current.base == "sequence" or current.base == "array":
            current = _Field("array", None)
    return current, ""


def _node(node: Any, nodetype: Any) -> _Field:
    kind, desc = node
    if kind == nodetype.BASE:
        return _Field(str(desc[0]), None)
    if kind == nodetype.NAME:
        return _Field(None, str(desc))
    return _Field("array", None)


def _getter(path: str) -> Callable[[Any], Any]:
    """A fast accessor for a field path (attribute chains, then indices)."""
    steps = _steps(path)

    def get(msg: Any) -> Any:
        for s in steps:
            msg = msg[s] if isinstance(s, int) else getattr(msg, s)
        return msg

    if all(isinstance(s, str) for s in steps):
        import operator

        return operator.attrgetter(".".join(str(s) for s in steps))
    return get


# -- reading -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BagImport:
    """What an import produces: a header and the demonstrations, column-wise."""

    header_text: str
    header: Header
    start: np.ndarray
    next: np.ndarray
    inputs: dict[str, np.ndarray] = field(repr=False)
    episode: np.ndarray = field(repr=False)
    t: np.ndarray = field(repr=False)  # [s] since the episode's first decision
    episodes: int = 0
    messages: int = 0  # messages decoded
    dropped: dict[str, int] = field(default_factory=dict)  # decisions dropped, by the input that had no value yet

    @property
    def rows(self) -> int:
        return int(self.start.shape[0])

    def csv_text(self) -> str:
        return "".join(self.csv_chunks())

    def csv_chunks(self) -> Iterator[str]:
        """The demonstrations as CSV text in pieces (a long recording is never one string)."""
        from ldips.data.demos import csv_chunks

        return csv_chunks(self.header, self.start, self.next, self.inputs, self.episode, self.t)


@dataclass
class _Reader:
    """One input's (or the action's) decoder: field path -> value."""

    name: str
    get: Callable[[Any], Any]
    kind: str  # "num" | "vec" | "bool" | "action"
    convert: str | None = None
    scale: float = 1.0
    labels: dict[Any, str] | None = None  # integer label -> action (action only)

    def value(self, msg: Any) -> Any:
        v = self.get(msg)
        if self.convert is not None:
            yaw = math.atan2(2.0 * (v.w * v.z + v.x * v.y), 1.0 - 2.0 * (v.y * v.y + v.z * v.z))
            return (math.cos(yaw), math.sin(yaw)) if self.convert == "heading" else yaw * self.scale
        if self.kind == "vec":
            return (float(v.x) * self.scale, float(v.y) * self.scale)
        if self.kind == "num":
            return float(v) * self.scale
        if self.kind == "bool":
            return bool(v)
        if self.labels is not None:
            return self.labels.get(int(v), f"#{int(v)}")
        return str(v)


@dataclass
class _Columns:
    """Growing output columns (arrays of doubles: 8 bytes a value, not a Python float each)."""

    names: Sequence[InputMap]
    kinds: dict[str, str]
    episode: array = field(default_factory=lambda: array("q"))
    t: array = field(default_factory=lambda: array("d"))
    start: list[str] = field(default_factory=list)
    next: list[str] = field(default_factory=list)
    values: dict[str, array] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for m in self.names:
            self.values[m.name] = array("b" if self.kinds[m.name] == "bool" else "d")

    def add(self, episode: int, t_s: float, start: str, nxt: str, held: dict[str, Any]) -> None:
        self.episode.append(episode)
        self.t.append(t_s)
        self.start.append(start)
        self.next.append(nxt)
        for m in self.names:
            v = held[m.name]
            col = self.values[m.name]
            if self.kinds[m.name] == "vec":
                col.append(v[0])
                col.append(v[1])
            elif self.kinds[m.name] == "bool":
                col.append(1 if v else 0)
            else:
                col.append(v)


def run(bags: Sequence[SourceFile] | Sequence[str], extras: Mapping[str, SourceFile | None], diags: Diagnostics,
        progress: Callable[[int], None] | None = None) -> Imported | None:
    """``ldips import rosbag`` (:data:`ldips.data.importers.FORMATS`): the bags (paths)
    read with the map (``--map``), as an :class:`~ldips.data.importers.Imported`.
    :class:`BagError` for a bag that cannot be read, :class:`ldips.errors.MissingExtra`
    without rosbags."""
    paths = [b for b in bags if isinstance(b, str)]  # a binary format: the bags are read here
    for bag in paths:
        if not Path(bag).exists():
            raise InputError(f"{bag}: no such file or directory")
    map_source = extras.get("map")
    assert map_source is not None, "--map is required"
    bag_map = read_map(map_source, diags)
    if bag_map is None:
        return None
    try:
        got = import_bags(paths, bag_map, diags, progress)
    except ImportError as e:
        raise missing_extra(e, "ldips import rosbag", "ros") from None
    if got is None:
        return None
    dropped = sum(got.dropped.values())
    counts = (f"{got.rows} decisions in {got.episodes} episode{'s' if got.episodes != 1 else ''} "
              f"from {got.messages} messages"
              + (f" ({dropped} decisions dropped before an input's first message)" if dropped else ""))
    return Imported(got.header, got.header_text, got.csv_chunks(), got.rows, got.episodes, counts=counts,
                    more_counts={"messages": got.messages, "dropped": got.dropped})


def import_bags(paths: Sequence[str | Path], bag_map: BagMap, diags: Diagnostics,
                progress: Callable[[int], None] | None = None) -> BagImport | None:
    """Read the bags (one episode each, or split at ``[episodes] topic`` messages);
    None with diagnostics on errors. :class:`BagError` for a bag that cannot be read.
    ``progress(n)``: called with the number of messages read since its last call."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    # Bags recorded without embedded definitions (ROS 2 before Iron) still read the standard messages.
    standard = get_typestore(Stores.ROS2_HUMBLE)
    mname = bag_map.source.name
    columns: _Columns | None = None
    kinds: dict[str, str] = {}
    dropped = {m.name: 0 for m in bag_map.inputs}
    seen_actions: list[str] = list(bag_map.actions or bag_map.action.names or ())
    messages = 0
    episode = 0
    labels_seen = 0
    for path in paths:
        bag = Path(path)
        try:
            reader = AnyReader([bag], default_typestore=standard)
            reader.open()
        except (AnyReaderError, FileNotFoundError, OSError, ValueError, KeyError) as e:
            raise BagError(f"{bag}: cannot read it as a ROS bag: {_first_line(e)}") from None
        try:
            got = _plan(reader, bag, bag_map, diags)
            if got is None:
                return None
            readers, by_topic, bag_kinds = got
            for k, v in bag_kinds.items():
                if kinds.setdefault(k, v) != v:
                    diags.add("E632", mname, next(m.span for m in bag_map.inputs if m.name == k), input=k,
                              message=f"is a {v} in {bag} but a {kinds[k]} in an earlier bag")
                    return None
            if columns is None:
                columns = _Columns(bag_map.inputs, kinds)
            try:
                read, labels, episode = _stream(reader, bag, bag_map, readers, by_topic, columns, dropped, episode,
                                                seen_actions, diags, progress)
            except (AnyReaderError, ValueError, KeyError, IndexError, AttributeError, TypeError) as e:
                raise BagError(f"{bag}: a message cannot be decoded: {_first_line(e)}") from None
            if read is None:
                return None
            messages += read
            labels_seen += labels
        finally:
            reader.close()
    assert columns is not None
    if labels_seen == 0:
        diags.add("E627", mname, bag_map.locate("action", "topic"), topic=bag_map.action.topic,
                  where="the bag" if len(paths) == 1 else "any bag")
        return None
    for m in bag_map.inputs:
        if dropped[m.name]:
            diags.add("W628", mname, m.span, count=dropped[m.name], input=m.name, topic=m.topic,
                      s="" if dropped[m.name] == 1 else "s")
    if not columns.start:
        diags.add("E633", mname, bag_map.action.span, message="no decisions left: every decision time came before "
                                                              "some input's first message")
        return None
    return _result(bag_map, columns, kinds, seen_actions, episode, messages, dropped, diags, paths)


def _first_line(e: BaseException) -> str:
    text = str(e).strip() or type(e).__name__
    return text.splitlines()[0]


def _plan(reader: Any, bag: Path, bag_map: BagMap, diags: Diagnostics
          ) -> tuple[list[tuple[str, _Reader]], dict[str, list[_Reader]], dict[str, str]] | None:
    """Every map entry checked against the bag's topics and message definitions: the decoders."""
    mname = bag_map.source.name
    topics = reader.topics
    fielddefs = reader.typestore.fielddefs
    ok = True
    readers: list[tuple[str, _Reader]] = []
    kinds: dict[str, str] = {}

    def topic_type(topic: str, span: Span) -> str | None:
        nonlocal ok
        info = topics.get(topic)
        if info is None:
            ok = False
            known = ", ".join(f"{t} ({i.msgtype})" for t, i in sorted(topics.items())) or "none"
            diags.add("E624", mname, span, topic=topic, bag=str(bag), known=known)
            return None
        if info.msgtype is None or info.msgtype not in fielddefs:
            ok = False
            diags.add("E626", mname, span, topic=topic, bag=str(bag), msgtype=info.msgtype or "several types",
                      why="the bag carries no definition of it" if info.msgtype else "its connections disagree")
            return None
        return str(info.msgtype)

    a = bag_map.action
    atype = topic_type(a.topic, bag_map.locate("action", "topic"))
    if atype is not None:
        reached, why = _resolve(fielddefs, atype, a.path)
        if reached is None:
            ok = False
            diags.add("E625", mname, bag_map.locate("action", "field"), path=a.path, topic=a.topic, msgtype=atype, why=why)
        elif reached.base == "string":
            readers.append((a.topic, _Reader("next", _getter(a.path), "action")))
        elif reached.base in _NUMERIC - {"float32", "float64"}:
            labels = _integer_labels(fielddefs, atype, a, bag_map)
            if labels is None:
                ok = False
                diags.add("E625", mname, bag_map.locate("action", "field"), path=a.path, topic=a.topic, msgtype=atype,
                          why=f"is an integer ({reached.base}); give [action] names = [...] (the action of each value) "
                              "or use a message type whose constants name them")
            else:
                readers.append((a.topic, _Reader("next", _getter(a.path), "action", labels=labels)))
        else:
            ok = False
            what = reached.base or reached.msgtype
            diags.add("E625", mname, bag_map.locate("action", "field"), path=a.path, topic=a.topic, msgtype=atype,
                      why=f"is a {what}: the action must be a string (the action's name) or an integer label")
    for m in bag_map.inputs:
        where = f"inputs.{m.name}"
        mtype = topic_type(m.topic, bag_map.locate(where, "topic"))
        if mtype is None:
            continue
        reached, why = _resolve(fielddefs, mtype, m.path)
        if reached is None:
            ok = False
            diags.add("E625", mname, bag_map.locate(where, "field"), path=m.path, topic=m.topic, msgtype=mtype, why=why)
            continue
        kind, why = _kind_of(fielddefs, reached, m)
        if kind is None:
            ok = False
            diags.add("E625", mname, bag_map.locate(where, "field"), path=m.path, topic=m.topic, msgtype=mtype, why=why)
            continue
        if m.kind is not None and m.kind != kind:
            ok = False
            diags.add("E632", mname, bag_map.locate(where, "kind"), input=m.name,
                      message=f"is declared {m.kind} but {m.topic} {m.path} holds a {kind}")
            continue
        kinds[m.name] = kind
        readers.append((m.topic, _Reader(m.name, _getter(m.path), kind, m.convert, m.scale)))
    if not ok:
        return None
    by_topic: dict[str, list[_Reader]] = {}
    for topic, r in readers:
        by_topic.setdefault(topic, []).append(r)
    return readers, by_topic, kinds


def _kind_of(fielddefs: Any, reached: _Field, m: InputMap) -> tuple[str | None, str]:
    """The input kind a field gives (with its conversion), or why it gives none."""
    if m.convert is not None:
        names = [f for f, _ in fielddefs[reached.msgtype][1]] if reached.msgtype else []
        if set(names) >= {"x", "y", "z", "w"}:
            return ("vec" if m.convert == "heading" else "num"), ""
        return None, f"is not a quaternion (x, y, z, w), so convert = {m.convert!r} does not apply"
    if reached.msgtype is not None:
        names = [f for f, _ in fielddefs[reached.msgtype][1]]
        if "x" in names and "y" in names:
            return "vec", ""
        return None, (f"is a {reached.msgtype} with fields {', '.join(names)}: name a number, a bool, "
                      "or a message with x and y")
    if reached.base == "bool":
        return "bool", ""
    if reached.base in _NUMERIC:
        return "num", ""
    return None, f"is a {reached.base}: an input is a number, a bool, or a message with x and y"


def _integer_labels(fielddefs: Any, msgtype: str, a: ActionMap, bag_map: BagMap) -> dict[Any, str] | None:
    """Integer label -> action: the map's names, else the type's constants (matched to
    the declared actions without regard to case)."""
    if a.names is not None:
        return dict(enumerate(a.names))
    consts = fielddefs[msgtype][0]
    if not consts:
        return None
    declared = {x.lower(): x for x in bag_map.actions or ()}
    return {value: declared.get(name.lower(), name) for name, _typ, value in consts}


def _stream(reader: Any, bag: Path, bag_map: BagMap, readers: list[tuple[str, _Reader]],
            by_topic: dict[str, list[_Reader]], columns: _Columns, dropped: dict[str, int], episode: int,
            seen_actions: list[str], diags: Diagnostics,
            progress: Callable[[int], None] | None) -> tuple[int | None, int, int]:
    """Stream one bag's messages into ``columns``: (messages read or None on errors, action messages, next episode)."""
    mname = bag_map.source.name
    wanted = set(by_topic) | ({bag_map.episode_topic} if bag_map.episode_topic else set())
    connections = [c for c in reader.connections if c.topic in wanted]
    if bag_map.episode_topic is not None and bag_map.episode_topic not in reader.topics:
        known = ", ".join(sorted(reader.topics))
        diags.add("E624", mname, bag_map.locate("episodes", "topic"), topic=bag_map.episode_topic, bag=str(bag),
                  known=known)
        return None, 0, episode
    period = bag_map.period_ns
    held: dict[str, tuple[Any, int]] = {}  # name -> (value, time of its message)
    state = _EpisodeClock()
    names = [m.name for m in bag_map.inputs]
    read = labels = 0
    in_episode = bag_map.episode_topic is None  # without an episode topic the bag is one episode
    tick = 0

    def emit_until(limit: int) -> None:
        """Every decision at or before ``limit`` (all messages up to it have been read)."""
        if state.t0 is None or not in_episode:
            return
        while state.t0 + state.k * period <= limit:
            t = state.t0 + state.k * period
            label = held.get("next")
            assert label is not None and label[1] <= t
            nxt = label[0]
            start = state.previous if state.previous is not None else (bag_map.action.initial or nxt)
            state.previous = nxt
            state.k += 1
            missing = next((nm for nm in names if nm not in held), None)
            if missing is not None:
                dropped[missing] += 1
                continue
            columns.add(state.episode, (t - state.t0) / 1e9, start, nxt, {nm: held[nm][0] for nm in names})

    deserialize = reader.deserialize
    last = None  # the time of the episode's latest message: its decisions end there
    for conn, ts, raw in reader.messages(connections=connections):
        topic = conn.topic
        if topic == bag_map.episode_topic:
            if last is not None:
                emit_until(min(last, ts - 1))
        else:
            emit_until(ts - 1)
        read += 1
        tick += 1
        if progress is not None and tick >= 10_000:
            progress(tick)
            tick = 0
        if topic == bag_map.episode_topic:
            if in_episode and state.t0 is not None:
                episode += 1
            in_episode = True
            last = None
            held = {k: v for k, v in held.items() if v[1] >= ts}  # what came before belongs to the last episode
            state = _EpisodeClock(episode=episode)
            if "next" in held:  # an action message of the same instant, read before the marker
                state.t0 = held["next"][1]
            if topic not in by_topic:
                continue
        last = ts
        msg = deserialize(raw, conn.msgtype)
        for r in by_topic.get(topic, ()):
            value = r.value(msg)
            if r.kind == "action":
                labels += 1
                if bag_map.actions is not None and value not in bag_map.actions or value.startswith("#"):
                    known = ", ".join(bag_map.actions or bag_map.action.names or ())
                    diags.add("E629", mname, bag_map.locate("action", "topic"), label=value, time=ts / 1e9,
                              bag=str(bag), known=known or "(any name)")
                    return None, labels, episode
                if value not in seen_actions:
                    seen_actions.append(value)
                if state.t0 is None and in_episode:
                    state.t0 = ts
                    state.episode = episode
                held["next"] = (value, ts)
            else:
                held[r.name] = (value, ts)
    if progress is not None and tick:
        progress(tick)
    if last is not None:
        emit_until(last)
    if state.t0 is not None and in_episode:
        episode += 1
    return read, labels, episode


@dataclass
class _EpisodeClock:
    episode: int = 0
    t0: int | None = None  # [ns] the first action message of the episode
    k: int = 0  # the next decision's index
    previous: str | None = None  # the action decided at the decision before


def _result(bag_map: BagMap, columns: _Columns, kinds: dict[str, str], actions: list[str], episodes: int,
            messages: int, dropped: dict[str, int], diags: Diagnostics, paths: Sequence[str | Path]) -> BagImport | None:
    text = header_text(bag_map, kinds, actions, paths)
    from ldips.data.importers.pips import _check_header

    header = _check_header(text, diags)
    if header is None:
        return None
    codes = {a: i for i, a in enumerate(header.actions)}
    n = len(columns.start)
    inputs: dict[str, np.ndarray] = {}
    for m in bag_map.inputs:
        col = columns.values[m.name]
        if kinds[m.name] == "bool":
            inputs[m.name] = np.frombuffer(col, dtype=np.int8).astype(bool)
        else:
            arr = np.frombuffer(col, dtype=np.float64)
            inputs[m.name] = arr.reshape(n, 2).copy() if kinds[m.name] == "vec" else arr.copy()
    return BagImport(text, header, np.array([codes[a] for a in columns.start], dtype=np.int64),
                     np.array([codes[a] for a in columns.next], dtype=np.int64), inputs,
                     np.frombuffer(columns.episode, dtype=np.int64).copy(), np.frombuffer(columns.t, dtype=np.float64).copy(),
                     episodes, messages, {k: v for k, v in dropped.items() if v})


def header_text(bag_map: BagMap, kinds: dict[str, str], actions: Sequence[str], paths: Sequence[str | Path]) -> str:
    """The `.asp` header of an import: the actions, each input with its kind, unit and where it came from."""
    def clean(s: str) -> str:
        return s.replace("\n", " ").replace("\r", " ")

    files = ", ".join(clean(str(p)) for p in paths)
    lines = [f"# imported by `ldips import rosbag` from {files} with {clean(bag_map.source.name)}, "
             f"sampled at {bag_map.rate_hz:g} Hz"]
    lines.append("actions " + ", ".join(actions))
    decls = []
    for m in bag_map.inputs:
        kind = kinds[m.name]
        unit = "" if kind == "bool" else f" {m.unit}"
        where = f"{m.topic} {m.path}" + (f" ({m.convert})" if m.convert else "")
        doc = f"{m.doc}: {where}" if m.doc else where
        decls.append((f"input {m.name} : {kind}{unit}", clean(doc)))
    width = max(len(d) for d, _ in decls) if decls else 0
    lines += [f"{d:<{width}}  # {doc}" for d, doc in decls]
    return "\n".join(lines) + "\n"


__all__ = ["BagError", "BagImport", "BagMap", "import_bags", "read_map", "NO_SPAN"]

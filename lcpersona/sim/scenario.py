"""Scenario files (YAML, TOML or JSON) and the default three-vehicle scenario.

Layout (units in brackets)::

    name: str
    road: {lanes: int, lane_width: [m], length: [m]}
    speed_limit_kmh: [km/h]
    duration: [s]
    ttc: [s]                      # spacing unit d = (v_ego - v_vehicle) * ttc
    ego: {lane: int, s: [m], speed_kmh: [km/h], cruise_kmh: [km/h]}
    traffic: [{name: str, lane: int, speed_kmh: [km/h], s: [m] | spacing: [d],
               change_lane: int, change_at: [s], change_duration: [s],   # optional
               driver: scripted | reactive}]                            # optional (scripted)
    decider: {trigger_ttc: [s], freeze_after_change: [s], freeze_after_abort: [s],
              finish_tolerance: [m], keep_right_ttc: [s]}   # optional
    forced_aborts: int            # optional (0): aborts the traffic forces (a car moving into the
                                  # target gap); only aborts beyond them make a run invalid

A traffic vehicle is placed at ``s`` (its centre, relative to the ego's start) or at
``spacing`` x d ahead of the ego. With ``change_lane`` it moves to that lane at ``change_at``
seconds over ``change_duration`` (default 3 s): a cut-in when it lands in front of the ego.
``driver: scripted`` (the default) keeps its speed whatever happens; ``driver: reactive`` follows
whatever is ahead of it, the ego included, with the ACC car-following model and makes its lane
change only once ``change_at`` has passed and it is safe (:class:`~lcpersona.sim.traffic.ReactiveVehicle`).
Speeds may be 0 (a stopped car; a standing start of the ego).
"""

from __future__ import annotations

import functools
import math
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from lcpersona.errors import ScenarioError
from lcpersona.files import parse_json, read_text
from lcpersona.sim.road import Road
from lcpersona.validation import shown, to_float
from lcpersona.vehicle_params import DEFAULT_VEHICLE

__all__ = [
    "DEFAULT_SCENARIO",
    "DeciderConfig",
    "EgoSpec",
    "Scenario",
    "TrafficSpec",
    "load_scenario",
    "shipped_scenarios",
]

KMH = 1 / 3.6


@dataclass(frozen=True, kw_only=True)
class DeciderConfig:
    """Lane-change decider settings.

    Attributes:
        trigger_ttc: change lanes when the car ahead is slower and the time to reach it is below this [s].
        freeze_after_change: no new change for this long after a finished one [s] (Apollo: 3).
        freeze_after_abort: no new change for this long after a failed one [s] (Apollo: 1).
        finish_tolerance: a change is finished when the car is this close to the target-lane centre [m].
        keep_right_ttc: return to the right lane only if no slower car there would be reached within
            this [s] (None: ``trigger_ttc``; a longer one keeps left through a column, like drivers
            who return only for a longer free stretch).
        follow_time_gap: a slower vehicle the car follows within this time gap also blocks its lane
            [s] (0: off, as in the scenarios and the dataset; ``evaluate`` uses 2 s: matched to a
            slower car's speed in traffic, the time to reach it is endless).
        keep_right_lookahead: a return to the right starts only if the admission also holds this
            long from now at the speeds now, as the monitoring will judge it then [s] (0: off, as in
            the scenarios and the dataset; ``evaluate`` uses
            :data:`~lcpersona.sim.decider.KEEP_RIGHT_LOOKAHEAD`).
    """

    trigger_ttc: float = 8.0
    freeze_after_change: float = 3.0
    freeze_after_abort: float = 1.0
    finish_tolerance: float = 0.3
    keep_right_ttc: float | None = None
    follow_time_gap: float = 0.0
    keep_right_lookahead: float = 0.0


@dataclass(frozen=True, kw_only=True)
class EgoSpec:
    lane: int
    s: float
    speed: float  # [m/s]
    cruise: float  # [m/s]
    #: start pose other than the lane centre along the road (a recorded initial state): rear-axle
    #: world position (x, y) [m] and heading [rad]
    pose: tuple[float, float, float] | None = None


@dataclass(frozen=True, kw_only=True)
class TrafficSpec:
    name: str
    lane: int
    s: float  # [m] centre, relative to the ego's start
    speed: float  # [m/s]
    length: float = 4.8
    width: float = 1.9
    change_lane: int | None = None
    change_at: float = 0.0  # [s]
    change_duration: float = 3.0  # [s]
    driver: str = "scripted"  # "scripted" (constant speed / scripted change) or "reactive" (ACC model)


#: The traffic drivers a scenario may name.
DRIVERS = ("scripted", "reactive")


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated scenario (SI units)."""

    name: str
    road: Road
    speed_limit: float  # [m/s]
    duration: float  # [s]
    ego: EgoSpec
    traffic: tuple[TrafficSpec, ...]
    decider: DeciderConfig = field(default_factory=DeciderConfig)
    source: str = "<memory>"
    #: aborted lane changes the situation forces (``abort``: a car moves into the target gap while
    #: the ego changes); :func:`lcpersona.sim.kpi.measure_kpis` calls only more "repeated corrections"
    forced_aborts: int = 0

    @classmethod
    def from_mapping(cls, data: Any, *, source: str = "<memory>") -> Scenario:
        return _parse(data, source)

    def with_reference_speed(self, kmh: float) -> Scenario:
        """This scenario with the ego cruising at ``kmh`` [km/h] (a speed the passenger stated,
        :meth:`lcpersona.interpret.rules.constraints.SpeedConstraints.reference`, already capped at the legal
        limit): the cruise speed becomes ``kmh`` and the start speed is no higher, so that a stated
        maximum holds from the first step; a faster reference is reached by the planner."""
        from dataclasses import replace

        if not (10.0 <= kmh <= self.speed_limit / KMH + 1e-6):
            raise ScenarioError(
                f"{self.source}: a reference speed must be in [10, {self.speed_limit / KMH:g}] km/h "
                f"(the legal limit). Got {kmh:g} instead."
            )
        v = kmh * KMH
        return replace(self, ego=replace(self.ego, cruise=v, speed=min(self.ego.speed, v)))


def _err(source: str, field_name: str, what: str, got: Any) -> ScenarioError:
    return ScenarioError(f"{source}: '{field_name}' must be {what}. Got {shown(got)} instead.")


def _value(
    data: dict[str, Any],
    key: str,
    where: str,
    source: str,
    *,
    lo: float,
    hi: float,
    default: float | None,
    integer: bool,
) -> float:
    """The field ``key`` of ``data`` (``default`` when absent), checked to be a number in [lo, hi]."""
    name = f"{where}.{key}" if where else key
    if key not in data:
        if default is None:
            raise ScenarioError(f"{source}: missing field '{name}'.")
        return default
    v = data[key]
    kinds = (int,) if integer else (int, float)
    ok = not isinstance(v, bool) and isinstance(v, kinds)
    try:
        ok = ok and math.isfinite(to_float(v)) and lo <= v <= hi
    except ValueError:  # an integer too large for a float
        ok = False
    if not ok:
        what = f"an integer in [{lo:g}, {hi:g}]" if integer else f"a number in [{lo:g}, {hi:g}]"
        raise _err(source, name, what, v)
    return float(v) if not integer else int(v)


def _num(
    data: dict[str, Any], key: str, where: str, source: str, *, lo: float, hi: float, default: float | None = None
) -> float:
    return float(_value(data, key, where, source, lo=lo, hi=hi, default=default, integer=False))


def _int(
    data: dict[str, Any], key: str, where: str, source: str, *, lo: int, hi: int, default: int | None = None
) -> int:
    return int(_value(data, key, where, source, lo=lo, hi=hi, default=default, integer=True))


def _keys(data: Any, allowed: set[str], where: str, source: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise ScenarioError(
            f"{source}: '{where or 'the scenario'}' must be a mapping. Got {type(data).__name__} instead."
        )
    unknown = sorted(set(data) - allowed)
    if unknown:
        pre = f"{where}." if where else ""
        raise ScenarioError(f"{source}: unknown field '{pre}{unknown[0]}'; allowed: {', '.join(sorted(allowed))}.")
    return data


def _parse(raw: Any, source: str) -> Scenario:
    fields = {"name", "road", "speed_limit_kmh", "duration", "ttc", "ego", "traffic", "decider", "forced_aborts"}
    top = _keys(raw, fields, "", source)
    road_d = _keys(top.get("road", {}), {"lanes", "lane_width", "length"}, "road", source)
    road = Road(
        n_lanes=_int(road_d, "lanes", "road", source, lo=1, hi=8, default=2),
        lane_width=_num(road_d, "lane_width", "road", source, lo=2.5, hi=6.0, default=3.75),
        length=_num(road_d, "length", "road", source, lo=100.0, hi=1e6, default=2500.0),
    )
    if "ego" not in top:
        raise ScenarioError(f"{source}: missing field 'ego'.")
    ego_d = _keys(top["ego"], {"lane", "s", "speed_kmh", "cruise_kmh"}, "ego", source)
    ego_speed = _num(ego_d, "speed_kmh", "ego", source, lo=0.0, hi=250.0) * KMH
    ego = EgoSpec(
        lane=_int(ego_d, "lane", "ego", source, lo=0, hi=road.n_lanes - 1, default=0),
        s=_num(ego_d, "s", "ego", source, lo=0.0, hi=road.length, default=0.0),
        speed=ego_speed,
        cruise=_num(ego_d, "cruise_kmh", "ego", source, lo=10.0, hi=250.0, default=max(ego_speed / KMH, 10.0)) * KMH,
    )
    ttc = _num(top, "ttc", "", source, lo=0.5, hi=60.0, default=5.5)
    traffic_raw = top.get("traffic", [])
    if not isinstance(traffic_raw, list):
        raise _err(source, "traffic", "a list of vehicles", traffic_raw)
    traffic: list[TrafficSpec] = []
    for i, item in enumerate(traffic_raw):
        where = f"traffic[{i}]"
        t = _keys(
            item,
            {"name", "lane", "s", "spacing", "speed_kmh", "length", "width", "change_lane", "change_at",
             "change_duration", "driver"},
            where,
            source,
        )  # fmt: skip
        speed = _num(t, "speed_kmh", where, source, lo=0.0, hi=250.0) * KMH
        if ("s" in t) == ("spacing" in t):
            raise ScenarioError(f"{source}: '{where}' needs exactly one of 's' [m] or 'spacing' [d].")
        if "s" in t:
            s = _num(t, "s", where, source, lo=-1e5, hi=1e5)
        else:
            k = _num(t, "spacing", where, source, lo=-100.0, hi=100.0)
            s = ego.s + k * (ego.speed - speed) * ttc
        raw_name = t.get("name", f"V{i + 1}")
        if isinstance(raw_name, bool) or not isinstance(raw_name, (str, int)) or not 0 < len(str(raw_name)) <= 64:
            raise _err(source, f"{where}.name", "a string of 1 to 64 characters", raw_name)
        name = str(raw_name)
        driver = t.get("driver", "scripted")
        if driver not in DRIVERS:
            raise _err(source, f"{where}.driver", f"one of {', '.join(DRIVERS)}", driver)
        if any(v.name == name for v in traffic):
            raise ScenarioError(f"{source}: '{where}.name' {name!r} is used twice.")
        traffic.append(
            TrafficSpec(
                name=name,
                lane=_int(t, "lane", where, source, lo=0, hi=road.n_lanes - 1),
                s=s,
                speed=speed,
                length=_num(t, "length", where, source, lo=1.0, hi=30.0, default=4.8),
                width=_num(t, "width", where, source, lo=0.5, hi=3.5, default=1.9),
                change_lane=(
                    _int(t, "change_lane", where, source, lo=0, hi=road.n_lanes - 1) if "change_lane" in t else None
                ),
                change_at=_num(t, "change_at", where, source, lo=0.0, hi=3600.0, default=0.0),
                change_duration=_num(t, "change_duration", where, source, lo=0.5, hi=30.0, default=3.0),
                driver=driver,
            )
        )
    _check_overlaps(ego, traffic, road, source)
    dec_d = _keys(
        top.get("decider", {}),
        {"trigger_ttc", "freeze_after_change", "freeze_after_abort", "finish_tolerance", "keep_right_ttc"},
        "decider",
        source,
    )
    decider = DeciderConfig(
        trigger_ttc=_num(dec_d, "trigger_ttc", "decider", source, lo=0.5, hi=60.0, default=8.0),
        freeze_after_change=_num(dec_d, "freeze_after_change", "decider", source, lo=0.0, hi=60.0, default=3.0),
        freeze_after_abort=_num(dec_d, "freeze_after_abort", "decider", source, lo=0.0, hi=60.0, default=1.0),
        finish_tolerance=_num(dec_d, "finish_tolerance", "decider", source, lo=0.01, hi=2.0, default=0.3),
        keep_right_ttc=(
            _num(dec_d, "keep_right_ttc", "decider", source, lo=0.5, hi=120.0, default=8.0)
            if "keep_right_ttc" in dec_d
            else None
        ),
    )
    name = top.get("name", Path(source).stem)
    if not isinstance(name, str) or not 0 < len(name) <= 200:
        raise _err(source, "name", "a string of 1 to 200 characters", name)
    return Scenario(
        name=name,
        road=road,
        speed_limit=_num(top, "speed_limit_kmh", "", source, lo=10.0, hi=300.0, default=130.0) * KMH,
        duration=_num(top, "duration", "", source, lo=1.0, hi=3600.0, default=30.0),
        ego=ego,
        traffic=tuple(traffic),
        decider=decider,
        source=source,
        forced_aborts=_int(top, "forced_aborts", "", source, lo=0, hi=100, default=0),
    )


#: Ego body size used for the start-overlap check [m] (the default vehicle's; a bigger one only
#: makes the check stricter by centimetres).
_EGO_SIZE = (DEFAULT_VEHICLE.length, DEFAULT_VEHICLE.width)


def _check_overlaps(ego: EgoSpec, traffic: list[TrafficSpec], road: Road, source: str) -> None:
    """No two vehicles (ego included) may start with overlapping footprints."""
    boxes = [("the ego", ego.s, road.lane_center(ego.lane), *_EGO_SIZE)]
    boxes += [(repr(t.name), t.s, road.lane_center(t.lane), t.length, t.width) for t in traffic]
    for i, (na, sa, la, lena, wa) in enumerate(boxes):
        for nb, sb, lb, lenb, wb in boxes[i + 1 :]:
            if abs(sa - sb) < (lena + lenb) / 2 and abs(la - lb) < (wa + wb) / 2:
                raise ScenarioError(
                    f"{source}: vehicles {na} and {nb} overlap at the start (s = {sa:.1f} m and {sb:.1f} m in "
                    "the same lane); give them centres at least half their lengths apart."
                )


class _Loader(yaml.SafeLoader):
    """YAML with YAML 1.2's core schema for scalars, and no silent overwrites.

    - numbers: decimal integers and floats (``1e3`` is a float, as in YAML 1.2); YAML 1.1's hex,
      octal, sexagesimal (``1:20`` = 80) and ``1_000`` forms stay strings, so ``duration: 0x14`` is
      refused as "not a number" instead of read as 20;
    - booleans: ``true`` / ``false`` only (YAML 1.1 reads ``no``, ``on`` and ``y`` as booleans);
    - a key given twice in one mapping is an error naming the key and its line (PyYAML keeps the
      last one silently).
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {shown(key)} (first on line {seen[key]})", key_node.start_mark
                    )
                seen[key] = line
            except TypeError:  # an unhashable key: the base class says so
                break
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        """Decimal, as in YAML 1.2 (PyYAML reads ``012`` as octal 10)."""
        text = str(self.construct_scalar(node))
        try:
            return int(text)
        except ValueError:  # more than Python's 4,300 digits
            raise yaml.constructor.ConstructorError(
                None, None, f"an integer of {len(text.lstrip('+-')):,} digits is too long", node.start_mark
            ) from None


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)
_SCALAR_TAGS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float", "tag:yaml.org,2002:bool")
_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in _SCALAR_TAGS]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
_Loader.add_implicit_resolver("tag:yaml.org,2002:int", re.compile(r"^[-+]?[0-9]+$"), list("-+0123456789"))
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9]+)\.[0-9]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9]+)(?:[eE][-+]?[0-9]+)
        |[-+]?\.[0-9]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def load_yaml(text: str) -> Any:
    """Parse YAML with :class:`_Loader` (safe; YAML 1.2 numbers and booleans; no duplicate keys)."""
    return yaml.load(text, Loader=_Loader)


@functools.cache
def shipped_scenarios() -> dict[str, str]:
    """Names of the scenarios shipped in ``lcpersona/data/scenarios`` -> their first comment line
    (read once per process: the package's data do not change under it)."""
    folder = resources.files("lcpersona") / "data" / "scenarios"
    out = {}
    for ref in sorted(folder.iterdir(), key=lambda r: r.name):
        if ref.name.endswith(".yaml"):
            first = ref.read_text(encoding="utf-8").splitlines()[0]
            out[ref.name[:-5]] = first.lstrip("# ").strip()
    return out


@functools.cache
def _shipped(name: str) -> Scenario:
    """A shipped scenario, parsed once per process (a Scenario is immutable)."""
    ref = resources.files("lcpersona") / "data" / "scenarios" / f"{name}.yaml"
    return _parse(load_yaml(ref.read_text(encoding="utf-8")), f"{name}.yaml")


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario from a .yaml/.yml, .toml or .json file, or a shipped scenario by name
    (:func:`shipped_scenarios`, e.g. ``"blocked_stopped_car"``)."""
    name = str(path)
    if not Path(name).exists() and name in shipped_scenarios():
        return _shipped(name)
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".yaml", ".yml", ".toml", ".json"):
        raise ScenarioError(
            f"{p}: unsupported scenario format {suffix or '(none)'!r}; allowed: .yaml, .yml, .toml, .json."
        )
    text = read_text(p, what="the scenario file", error=ScenarioError)
    try:
        if suffix in (".yaml", ".yml"):
            data = load_yaml(text)
        elif suffix == ".toml":
            data = tomllib.loads(text)
        else:
            data = parse_json(text, source=str(p), error=ScenarioError)
    except (yaml.YAMLError, tomllib.TOMLDecodeError, RecursionError, ValueError) as exc:  # ValueError: 4,300 digits
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0].split(": value has")[0]
        raise ScenarioError(f"{p}: not a valid {suffix[1:].upper()} file ({first}).") from None
    return _parse(data, str(p))


DEFAULT_SCENARIO = _shipped("three_vehicle")

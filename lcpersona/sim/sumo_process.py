"""SUMO's process for the co-simulation (:mod:`lcpersona.sim.sumo_bridge`): libsumo, the
configuration it starts on (the demand's vehicle types and routes, the command line) and its log
(warnings kept off the console, the counts read back from it).

**Demand** (:class:`TrafficDemand`). ``density`` is vehicles per km and lane (like the relative
density of CarMaker's traffic-flow function the paper uses), and it is the density driven: every
through lane of the route is filled at it before the ego starts (written from the route's end
backwards, so SUMO inserts every vehicle behind its leader at a safe speed), the realised density
is measured when the ego starts (refused below 85 % of the request) and every second after, and
inflows keep it (``q = density x speed`` per lane, the speed no higher than the cars' IDM
equilibrium at that spacing). Cars draw a speed factor (normal, mean 1.0, sd 0.1, clipped to
0.75-1.25) of the speed limit; trucks (``truck_share``) drive 80, 85 or 90 km/h in the right lane
and keep right. Each on-ramp feeds ``ramp_share`` of the main inflow; ``exit_share`` of it leaves at
each off-ramp. Everything random comes from ``seed`` (lcpersona's own draws and SUMO's ``--seed``):
a seed gives one drive exactly. A ``warmup`` lets the filled road settle before the ego starts.
What SUMO dropped, teleported and warned of is counted (:class:`TrafficCounts`); its log goes to a
file, not to the console.
"""

from __future__ import annotations

import bisect
import contextlib
import dataclasses
import math
import os
import re
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Self

import numpy as np

from lcpersona.errors import TrafficError
from lcpersona.sim.car_following import AccParams
from lcpersona.sim.sumo_net import Route
from lcpersona.validation import check_closed_ranges
from lcpersona.vehicle_params import VehicleParams

__all__ = [
    "SUMO_CAR",
    "SUMO_STEP",
    "SumoProcess",
    "TrafficCounts",
    "TrafficDemand",
    "emergency_brakings",
    "first_line",
    "idm_equilibrium_speed",
    "load_libsumo",
    "routes_xml",
    "stderr_to_log",
    "sumo_command",
]

SUMO_STEP = 0.1  # [s] SUMO's step: the planning period
TRUCK_SPEEDS_KMH = (80.0, 85.0, 90.0)
CAR_LENGTH, TRUCK_LENGTH = 4.6, 16.5  # [m]
CAR_MIN_GAP, TRUCK_MIN_GAP = 2.5, 3.0  # [m] SUMO's standstill gap
#: SUMO's cars' IDM (the vType "car"), for what lcpersona predicts of them
SUMO_CAR = AccParams(accel=2.6, decel=4.5, headway=1.2, min_gap=CAR_MIN_GAP, delta=4.0, coolness=0.0, max_brake=9.0)
DENSE = 0.85  # traffic is dense where the cars' equilibrium speed is below this share of the mean desired one
DENSITY_EVERY = 10  # SUMO steps between two density samples (1 s)
DENSITY_TOLERANCE = 0.15  # the realised density may fall this far below the request at the ego's start
FILL_MARGIN = 8.0  # [m] no fill vehicle this close to an edge's end (SUMO's lane lengths differ a little)


def load_libsumo() -> ModuleType:
    """Import libsumo (quietly: its import-time version note would go to stdout)."""
    os.environ.setdefault("LIBSUMO_AS_TRACI", "quiet")
    try:
        import libsumo
    except ImportError as exc:  # pragma: no cover - installed with lcpersona
        raise TrafficError(f"libsumo is not installed ({exc}); install lcpersona with its dependencies.") from None
    module: ModuleType = libsumo
    return module


_DEMAND_RANGES = (
    ("density", 0.0, 60.0),
    ("truck_share", 0.0, 1.0),
    ("ramp_share", 0.0, 1.0),
    ("exit_share", 0.0, 0.5),
    ("warmup", 0.0, 3600.0),
    ("car_speed_sd", 0.0, 0.3),
)


@dataclass(frozen=True, kw_only=True)
class TrafficDemand:
    """Background traffic (see the module docstring). Densities in vehicles per km and lane."""

    density: float = 12.0
    truck_share: float = 0.15
    ramp_share: float = 0.10
    exit_share: float = 0.10
    warmup: float = 30.0  # [s]
    car_speed_sd: float = 0.10

    def __post_init__(self) -> None:
        check_closed_ranges("TrafficDemand", self, _DEMAND_RANGES, TrafficError)


def idm_equilibrium_speed(
    gap: float, v0: float, *, s0: float = SUMO_CAR.min_gap, headway: float = SUMO_CAR.headway
) -> float:
    """The speed [m/s] at which SUMO's IDM car (delta 4) keeps a bumper gap ``gap`` [m] in a column:
    gap = (s0 + v T) / sqrt(1 - (v / v0)^4), solved by bisection."""
    if gap <= s0:
        return 0.0
    lo, hi = 0.0, v0
    for _ in range(60):
        v = 0.5 * (lo + hi)
        need = (s0 + v * headway) / math.sqrt(max(1.0 - (v / v0) ** 4, 1e-12))
        lo, hi = (v, hi) if need < gap else (lo, v)
    return lo


def _vtypes(ego: VehicleParams, sd: float) -> str:
    c = SUMO_CAR
    car = (
        f'  <vType id="car" vClass="passenger" carFollowModel="IDM" length="{CAR_LENGTH:g}" width="1.8" '
        f'minGap="{c.min_gap:g}" '
        f'accel="{c.accel:g}" decel="{c.decel:g}" emergencyDecel="{c.max_brake:g}" tau="{c.headway:g}" '
        f'delta="{c.delta:g}" speedFactor="normc(1.0,{sd:g},0.75,1.25)" '
        'lcKeepRight="1.0" lcSpeedGain="1.0"/>'
    )
    trucks = "\n".join(
        f'  <vType id="truck{int(v)}" vClass="truck" carFollowModel="IDM" length="{TRUCK_LENGTH:g}" width="2.55" '
        f'minGap="{TRUCK_MIN_GAP:g}" '
        f'accel="1.1" decel="4.0" emergencyDecel="7.0" tau="1.5" maxSpeed="{v / 3.6:.3f}" speedFactor="1.0" '
        'speedDev="0" lcKeepRight="20" lcSpeedGain="0.2"/>'
        for v in TRUCK_SPEEDS_KMH
    )
    dist = " ".join(f"truck{int(v)}" for v in TRUCK_SPEEDS_KMH)
    # the ego keeps SUMO's speed factor 1 (no random draw) and a top speed above any motorway's, so
    # SUMO's idea of its speed is the speed lcpersona drives (the followers react to the true one)
    ego_type = (
        f'  <vType id="ego" vClass="passenger" length="{ego.length:g}" width="{ego.width:g}" minGap="0" '
        'speedFactor="1" speedDev="0" maxSpeed="70" accel="4" decel="6" emergencyDecel="9" color="1,0,0"/>'
    )
    # SUMO's reference car: a SUMO driver (the cars' IDM and LC2013) in the ego's body at the limit
    reference = (
        f'  <vType id="reference" vClass="passenger" carFollowModel="IDM" length="{ego.length:g}" '
        f'width="{ego.width:g}" minGap="{c.min_gap:g}" accel="{c.accel:g}" decel="{c.decel:g}" '
        f'emergencyDecel="{c.max_brake:g}" tau="{c.headway:g}" '
        'delta="4" speedFactor="1" speedDev="0" lcKeepRight="1.0" lcSpeedGain="1.0" color="0,0,1"/>'
    )
    return f'{car}\n{trucks}\n  <vTypeDistribution id="truck" vTypes="{dist}"/>\n{ego_type}\n{reference}'


def routes_xml(route: Route, demand: TrafficDemand, seed: int, ego: VehicleParams) -> str:
    """The demand of a drive as a SUMO routes file (explicit fill vehicles, then flows)."""
    rng = np.random.default_rng(seed)
    edges = list(route.edges)
    n_through = route.road.n_lanes
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<routes>", _vtypes(ego, demand.car_speed_sd)]
    # an entering route: its carriageway traffic comes from the edges before the road's start
    up = [e for e, _ in route.upstream_edges]
    for m in range(len(up)):
        lines.append(f'  <route id="u{m}" edges="{" ".join(up[m:] + edges)}"/>')
    for i in range(len(edges)):
        lines.append(f'  <route id="r{i}" edges="{" ".join(edges[i:])}"/>')
    for k, (on_edge, joins) in enumerate(route.on_ramps):
        j = edges.index(joins)
        lines.append(f'  <route id="on{k}" edges="{on_edge} {" ".join(edges[j:])}"/>')
    for k, (leaves, off_edge) in enumerate(route.off_ramps):
        j = edges.index(leaves)
        lines.append(f'  <route id="off{k}" edges="{" ".join(up + edges[: j + 1])} {off_edge}"/>')
    # fill: every through lane at `density` over the whole route (one station line per lane, evenly
    # spaced with a jitter, trucks in the right lane), written from the route's end backwards: SUMO
    # inserts in file order and checks a new vehicle against the one ahead of it, so every vehicle
    # finds its leader already there and is inserted at the speed that is safe behind it
    vehicles: list[str] = []
    if demand.density > 0:
        spacing = 1000.0 / demand.density  # [m] front to front
        # the stations of the edges filled, those before the road's start (an entering route) first
        starts = [st for _, st in route.upstream_edges] + list(route.edge_starts)
        ends = [*starts[1:], route.length]
        ids = [f"u{m}" for m in range(len(up))] + [f"r{i}" for i in range(len(edges))]
        up_lanes = {  # (upstream edge, road lane) -> its SUMO lane index
            (lane_id.rsplit("_", 1)[0], k): int(lane_id.rsplit("_", 1)[1]) for lane_id, (k, _) in route.upstream.items()
        }
        places: list[tuple[float, int, int, bool]] = []
        for k in range(n_through):
            p_truck = min(demand.truck_share * n_through, 1.0) if k == 0 else 0.0
            gap = spacing - (CAR_LENGTH * (1.0 - p_truck) + TRUCK_LENGTH * p_truck)  # mean bumper gap
            if gap < TRUCK_MIN_GAP + 1.0:
                most = 1000.0 / (CAR_LENGTH * (1.0 - p_truck) + TRUCK_LENGTH * p_truck + TRUCK_MIN_GAP + 1.0)
                raise TrafficError(
                    f"a density of {demand.density:g} vehicles per km and lane does not fit: with "
                    f"{demand.truck_share:g} trucks the right lane holds at most {most:.0f} (lower --density or the "
                    "truck share)."
                )
            pos, truck = starts[0] + rng.uniform(0.0, spacing), bool(rng.random() < p_truck)
            while pos < route.length - FILL_MARGIN:
                i = max(bisect.bisect_right(starts, pos) - 1, 0)
                local = pos - starts[i]
                if FILL_MARGIN <= local <= ends[i] - starts[i] - FILL_MARGIN:
                    lane = up_lanes.get((up[i], k)) if i < len(up) else route.n_lanes[i - len(up)] - n_through + k
                    if lane is not None:
                        places.append((pos, i, lane, truck))
                # the next vehicle's front: this one's gap (jittered) and the next one's length
                truck = bool(rng.random() < p_truck)
                pos += gap * rng.uniform(0.7, 1.3) + (TRUCK_LENGTH if truck else CAR_LENGTH)
        for n, (pos, i, lane, truck) in enumerate(sorted(places, key=lambda p: -p[0])):
            vehicles.append(
                f'  <vehicle id="fill.{n}" type="{"truck" if truck else "car"}" route="{ids[i]}" depart="0" '
                f'departLane="{lane}" departPos="{pos - starts[i]:.2f}" departSpeed="max"/>'
            )
    lines += vehicles
    # inflows that keep the density: q = k v per lane
    mean_speed = route.speed_limit * (1.0 - demand.truck_share) + (85.0 / 3.6) * demand.truck_share
    depart_speed = '"desired"'
    if demand.density > 0:  # no faster than the cars' equilibrium speed at that spacing (dense traffic)
        v_eq = idm_equilibrium_speed(1000.0 / demand.density - CAR_LENGTH, route.speed_limit)
        if v_eq < DENSE * mean_speed:
            # dense: the cars enter at that speed (at their desired speed they would need free-flow gaps)
            depart_speed = f'"{v_eq:.2f}"'
        mean_speed = min(mean_speed, v_eq)

    q = demand.density * mean_speed / 1000.0 * n_through  # [veh/s] on the main line
    end = 1e6
    shares = {"car": 1.0 - demand.truck_share, "truck": demand.truck_share}
    q_exit = q * demand.exit_share
    q_through = max(q - q_exit * len(route.off_ramps), 0.0)
    flows: list[tuple[str, str, float]] = []
    for kind, share in shares.items():
        flows.append((f"in.{kind}", "u0" if up else "r0", q_through * share))
        for k in range(len(route.on_ramps)):
            flows.append((f"on{k}.{kind}", f"on{k}", q * demand.ramp_share * share))
        for k in range(len(route.off_ramps)):
            flows.append((f"off{k}.{kind}", f"off{k}", q_exit * share))
    # the route's first edge may have a lane of its own on the right (an acceleration lane the route
    # enters by): the flows that start on it depart on the through lanes only
    first_through = route.n_lanes[0] - n_through
    for fid, rid, rate in flows:
        truck = fid.endswith("truck")
        depart_lane, speed = ('"0"', '"desired"') if truck else ('"free"', depart_speed)  # trucks: their own speed
        if not rid.startswith("on") and not up and route.entry_from and first_through > 0:  # r0, off<k>
            depart_lane = f'"{first_through}"' if truck else '"best"'
        # a flow emits at most one vehicle a second: split the rate
        parts = max(math.ceil(rate / 0.9), 1)
        for p in range(parts):
            if rate / parts > 1e-6:
                lines.append(
                    f'  <flow id="{fid}.{p}" type="{fid.split(".")[1]}" route="{rid}" begin="0" end="{end:g}" '
                    f'probability="{rate / parts:.6f}" departLane={depart_lane} departSpeed={speed}/>'
                )
    lines.append("</routes>")
    return "\n".join(lines) + "\n"


@dataclass
class TrafficCounts:
    """What the traffic of one drive was: densities in vehicles per km and lane on the route's
    through lanes (requested; when the ego started; the mean over the drive, sampled every second),
    vehicles SUMO loaded but could not insert in time (dropped), teleports, the emergency
    brakings of background vehicles SUMO warned of after the ego started, and how many drivers the
    ego asked to let it in (``yielded``, :meth:`SumoTraffic.yield_to`)."""

    density_requested: float = 0.0
    density_at_start: float = 0.0
    density_mean: float = 0.0
    vehicles_dropped: int = 0
    teleports: int = 0
    emergency_brakings: int = 0
    yielded: int = 0

    def as_dict(self) -> dict[str, float | int]:
        return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in dataclasses.asdict(self).items()}


_EMERGENCY = re.compile(r"Vehicle '([^']*)' performs emergency braking .*?time=([0-9]+(?:\.[0-9]+)?)")


def sumo_command(net: Path, routes: Path, seed: int, log: Path) -> list[str]:
    """SUMO's command line for a drive: the network, the demand's routes, the step, the seed and the
    log; IDM drivers, LC2013 lane changes of 3 s, collisions only warned of, no teleports."""
    return [
        "sumo", "-n", str(net), "-r", str(routes), "--step-length", f"{SUMO_STEP:g}",
        "--seed", str(seed), "--no-step-log", "true", "--log", str(log),
        "--lanechange.duration", "3.0", "--collision.action", "warn", "--collision.check-junctions", "true",
        "--time-to-teleport", "-1", "--default.carfollowmodel", "IDM", "--duration-log.disable", "true",
        # a vehicle SUMO cannot insert within a second is dropped: a late fill vehicle would
        # otherwise appear out of nowhere next to the ego minutes later
        "--max-depart-delay", "1",
    ]  # fmt: skip


def emergency_brakings(log_text: str, since: float, ignore: tuple[str, ...]) -> int:
    """The emergency brakings SUMO's log warns of at or after its time ``since`` [s], of vehicles not
    in ``ignore``."""
    return sum(1 for m in _EMERGENCY.finditer(log_text) if float(m.group(2)) >= since and m.group(1) not in ignore)


@contextlib.contextmanager
def stderr_to_log() -> Iterator[None]:
    """SUMO prints its warnings to the process's stderr as well as to ``--log``: while it runs,
    file descriptor 2 points at /dev/null (the log keeps them)."""
    saved: int | None
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable stderr: nothing to hide
        saved = None
    if saved is None:
        yield
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


class SumoProcess:
    """One SUMO simulation in this process: started on a route's network with a demand
    (:meth:`_launch`: the routes file, the command line, the warm-up, the density check), stepped
    (:meth:`_sumo_step`, counting what SUMO dropped and teleported and the density every second) and
    closed (:meth:`close`: the counts finished from its log, the temporary folder removed). The
    traffic adapter (:class:`~lcpersona.sim.sumo_bridge.SumoTraffic`) drives it.

    ``own_ids``: lcpersona's vehicles in SUMO (not counted as background traffic).
    """

    own_ids: tuple[str, ...] = ()

    def __init__(
        self, route: Route, ego: VehicleParams, *, demand: TrafficDemand | None = None, seed: int = 1,
        log_path: str | Path | None = None,
    ) -> None:  # fmt: skip
        self.route = route
        self.road = route.road
        self.ego = ego
        self.demand = demand or TrafficDemand()
        self.seed = seed
        self.log_path = Path(log_path) if log_path is not None else None
        self.counts = TrafficCounts(density_requested=self.demand.density)
        self._tc: Any = None
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self._log: Path | None = None  # SUMO's log file (log_path, or one in the temporary folder)
        self._pending: set[str] = set()
        self._density_samples: list[float] = []
        self._steps = 0
        self._t0 = math.inf  # [s] SUMO's time when the ego started
        self._through_lanes = [ln for ln, k in route.lane_index.items() if k >= 0 and not ln.startswith(":")]
        self._through_set = frozenset(self._through_lanes)

    def _own(self) -> tuple[str, ...]:
        """lcpersona's vehicles in SUMO now."""
        return ()

    @contextlib.contextmanager
    def _closed_on_failure(self) -> Iterator[None]:
        """SUMO closed when starting fails; its error as one TrafficError line."""
        try:
            yield
        except TrafficError:
            self.close()
            raise
        except Exception as exc:
            self.close()
            raise TrafficError(f"SUMO failed while starting the drive: {first_line(exc)}") from None

    def _launch(self) -> None:
        """Start SUMO on the demand, warm up, and check the density (the part of a start shared by
        the ego's drive and SUMO's reference car)."""
        tc = load_libsumo()
        if tc.simulation.isLoaded():
            raise TrafficError("a SUMO simulation is already running in this process (one per process).")
        self._tmp = tempfile.TemporaryDirectory(prefix="lcpersona-sumo-")
        routes = Path(self._tmp.name) / "demand.rou.xml"
        log = self._log = self.log_path or Path(self._tmp.name) / "sumo.log"
        try:
            log.parent.mkdir(parents=True, exist_ok=True)
            routes.write_text(routes_xml(self.route, self.demand, self.seed, self.ego), encoding="utf-8")
        except BaseException:
            self._cleanup()
            raise
        cmd = sumo_command(self.route.net_path, routes, self.seed, log)
        try:
            with stderr_to_log():
                tc.start(cmd)
        except Exception as exc:  # libsumo raises TraCIException / FatalTraCIError
            self._cleanup()
            raise TrafficError(f"SUMO could not start on {self.route.net_path}: {first_line(exc)}") from None
        self._tc = tc
        with self._closed_on_failure():
            steps = round(self.demand.warmup / SUMO_STEP)
            for _ in range(max(steps, 1)):  # one step at least: the fill is inserted in SUMO's first step
                self._sumo_step()
            self._check_density()

    def close(self) -> None:
        if self._tc is not None:
            with contextlib.suppress(Exception), stderr_to_log():  # closing a simulation that already failed
                self._tc.close()
            self._tc = None
            self._finish_counts()
        self._cleanup()

    # ---------------------------------------------------------------- counting
    def _sumo_step(self) -> None:
        """One SUMO step, counting what it inserted, teleported and (every second) the density."""
        tc = self._tc
        with stderr_to_log():
            tc.simulationStep()
        sim = tc.simulation
        # a vehicle that waited for insertion and is gone without departing was dropped (--max-depart-delay)
        pending = set(sim.getPendingVehicles())
        self.counts.vehicles_dropped += len(self._pending - pending - set(sim.getDepartedIDList()))
        self._pending = pending
        self.counts.teleports += sim.getStartingTeleportNumber()
        self._steps += 1
        if self._steps % DENSITY_EVERY == 0 and math.isfinite(self._t0):
            self._density_samples.append(self.route_density())

    def route_density(self) -> float:
        """Vehicles on the route's through lanes per km and lane, now (the ego not counted)."""
        lane = self._tc.lane
        n = sum(lane.getLastStepVehicleNumber(ln) for ln in self._through_lanes)
        vehicle = self._tc.vehicle
        if math.isfinite(self._t0):
            n -= sum(1 for v in self._own() if vehicle.getLaneID(v) in self._through_set)
        return float(n) / (self.route.length / 1000.0 * self.road.n_lanes)

    def _check_density(self) -> None:
        """The density when the ego starts, refused when SUMO could not put the requested one on the road."""
        got = self.route_density()
        self.counts.density_at_start = got
        want = self.demand.density
        if want > 0 and got < (1.0 - DENSITY_TOLERANCE) * want:
            raise TrafficError(
                f"SUMO could place only {got:.1f} of the requested {want:g} vehicles per km and lane on this route "
                f"({self.route.net_path.name}); it holds about {got:.0f}: lower --density."
            )

    def _finish_counts(self) -> None:
        c = self.counts
        c.density_mean = float(np.mean(self._density_samples)) if self._density_samples else c.density_at_start
        if self._log is None or not self._log.exists():
            return
        text = self._log.read_text(encoding="utf-8", errors="replace")
        c.emergency_brakings = emergency_brakings(text, self._t0, self.own_ids)

    def _cleanup(self) -> None:
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def first_line(exc: BaseException) -> str:
    """The first line of an error's message (its type's name when it has none)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__

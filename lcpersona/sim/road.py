"""Road geometry: reference lines mapping (s, l) <-> (x, y), and a multi-lane motorway.

Lanes are numbered from the right: lane 0 is the rightmost, lane k's centre is at
l = k * lane_width in the road's Frenet frame (whose reference line is lane 0's centre).
A reference line is straight (:class:`StraightLine`) or any smooth curve given as a polyline
(:class:`PolylineLine`: arcs, clothoids, a lane centre read from a SUMO network).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from lcpersona.errors import ScenarioError

__all__ = ["PolylineLine", "ReferenceLine", "Road", "StraightLine"]

FloatArray = npt.NDArray[np.float64]


class ReferenceLine(Protocol):
    """A reference line: station s [m] along it, offset l [m] to its left."""

    def to_xy(self, s: float, l: float) -> tuple[float, float]:
        """World position [m] of the Frenet point (s, l)."""
        ...

    def to_sl(self, x: float, y: float) -> tuple[float, float]:
        """Frenet coordinates of the world point (x, y)."""
        ...

    def heading(self, s: float) -> float:
        """Heading of the line at s [rad]."""
        ...

    def curvature(self, s: float) -> float:
        """Curvature of the line at s [1/m]."""
        ...

    def headings(self, s: FloatArray) -> FloatArray:
        """Heading at many stations at once [rad]."""
        ...

    def curvatures(self, s: FloatArray) -> FloatArray:
        """Curvature at many stations at once [1/m]."""
        ...


@dataclass(frozen=True)
class StraightLine:
    """A straight reference line from (x0, y0) with heading ``theta`` [rad]."""

    x0: float = 0.0
    y0: float = 0.0
    theta: float = 0.0

    def to_xy(self, s: float, l: float) -> tuple[float, float]:
        c, sn = math.cos(self.theta), math.sin(self.theta)
        return self.x0 + s * c - l * sn, self.y0 + s * sn + l * c

    def to_sl(self, x: float, y: float) -> tuple[float, float]:
        c, sn = math.cos(self.theta), math.sin(self.theta)
        dx, dy = x - self.x0, y - self.y0
        return dx * c + dy * sn, -dx * sn + dy * c

    def heading(self, s: float) -> float:
        return self.theta

    def curvature(self, s: float) -> float:
        return 0.0

    def curvatures(self, s: FloatArray) -> FloatArray:
        return np.zeros(len(s))

    def headings(self, s: FloatArray) -> FloatArray:
        return np.full(len(s), self.theta)


#: Resampling step of a polyline reference line [m].
POLYLINE_DS = 1.0
#: Length of the moving average that smooths a polyline's curvature [m]: removes the kinks of a coarse
#: source polyline and its coordinate rounding (0.01 m in SUMO networks: 1e-4 1/m of noise on 10 m
#: chords) and spreads a curve's entry like a short transition curve.
CURVATURE_SMOOTHING = 50.0
WALK_SLACK = 0.05  # [m] how far past a segment's end a projection may fall and still belong to it


class PolylineLine:
    """A curved reference line through the points ``(x, y)`` (at least two, in driving order).

    The points are resampled every :data:`POLYLINE_DS` metres along their arc length. The heading
    is the tangent of that polyline, interpolated between knots, and the curvature the derivative
    of the unwrapped heading, smoothed over :data:`CURVATURE_SMOOTHING` metres. Beyond either end
    the line continues straight. :meth:`to_sl` projects onto the nearest segment; it starts its
    search where the previous call ended, so following one car is O(1) per call.
    """

    def __init__(self, x: Sequence[float] | FloatArray, y: Sequence[float] | FloatArray) -> None:
        px, py = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        if px.shape != py.shape or px.ndim != 1 or len(px) < 2:
            raise ScenarioError("A polyline reference line needs two equal-length 1-D coordinate lists of >= 2 points.")
        if not (np.all(np.isfinite(px)) and np.all(np.isfinite(py))):
            raise ScenarioError("A polyline reference line's coordinates must be finite numbers.")
        seg = np.hypot(np.diff(px), np.diff(py))
        keep = np.concatenate([[True], seg > 1e-6])  # drop repeated points (where two lane shapes meet)
        px, py = px[keep], py[keep]
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(px), np.diff(py)))])
        if arc[-1] < 2 * POLYLINE_DS:
            raise ScenarioError(f"A polyline reference line must be at least {2 * POLYLINE_DS:g} m long.")
        n = int(arc[-1] // POLYLINE_DS) + 1
        s = np.arange(n) * POLYLINE_DS
        self.x = np.interp(s, arc, px)
        self.y = np.interp(s, arc, py)
        self.s = s
        self.length = float(s[-1])
        dx, dy = np.diff(self.x), np.diff(self.y)
        seg_heading = np.unwrap(np.arctan2(dy, dx))
        self._tx, self._ty = np.cos(seg_heading), np.sin(seg_heading)
        # knot headings: the mean of the two segments meeting there
        th = np.concatenate([[seg_heading[0]], 0.5 * (seg_heading[1:] + seg_heading[:-1]), [seg_heading[-1]]])
        self._theta = th
        kappa = np.gradient(th, s)
        w = max(round(CURVATURE_SMOOTHING / POLYLINE_DS), 1)
        if w > 1 and n > w:
            pad = np.pad(kappa, (w // 2, w - 1 - w // 2), mode="edge")
            kappa = np.convolve(pad, np.ones(w) / w, mode="valid")
        self._kappa = kappa
        self._hint = 0
        self._segments = len(dx)
        # the same knots as Python floats, for the per-step scalar calls (to_sl, heading, to_xy):
        # indexing a list is several times faster than indexing an array, with the same doubles
        self._xl, self._yl = self.x.tolist(), self.y.tolist()
        self._txl, self._tyl = self._tx.tolist(), self._ty.tolist()
        self._thl = th.tolist()

    @classmethod
    def from_arcs(
        cls, pieces: Sequence[tuple[float, float]], *, x0: float = 0.0, y0: float = 0.0, theta0: float = 0.0,
        step: float = 2.0,
    ) -> PolylineLine:  # fmt: skip
        """A line of straight pieces and circular arcs: ``(length [m], curvature [1/m])`` each
        (curvature 0 = straight, > 0 turns left), sampled every ``step`` metres."""
        xs, ys = [x0], [y0]
        x, y, th = x0, y0, theta0
        for length, kappa in pieces:
            if length <= 0 or not math.isfinite(length) or not math.isfinite(kappa):
                raise ScenarioError(f"An arc piece needs a length > 0 and a finite curvature. Got {length}, {kappa}.")
            k = max(math.ceil(length / step), 1)
            h = length / k
            for _ in range(k):
                if abs(kappa) < 1e-12:
                    x, y = x + h * math.cos(th), y + h * math.sin(th)
                else:
                    th1 = th + kappa * h
                    x += (math.sin(th1) - math.sin(th)) / kappa
                    y -= (math.cos(th1) - math.cos(th)) / kappa
                    th = th1
                xs.append(x)
                ys.append(y)
        return cls(xs, ys)

    def seek(self, s: float) -> None:
        """Start the next :meth:`to_sl` search at station ``s`` (a new car on a shared line)."""
        self._hint = min(max(int(s / POLYLINE_DS), 0), self._segments - 1)

    def _locate(self, s: float) -> tuple[int, float]:
        """Segment index and the station inside it (negative / beyond its end off the line's ends)."""
        i = min(max(int(s / POLYLINE_DS), 0), self._segments - 1)
        return i, s - i * POLYLINE_DS

    def to_xy(self, s: float, l: float) -> tuple[float, float]:
        i, u = self._locate(s)
        th = self.heading(s)
        px = self._xl[i] + u * self._txl[i]
        py = self._yl[i] + u * self._tyl[i]
        return float(px - l * math.sin(th)), float(py + l * math.cos(th))

    def to_sl(self, x: float, y: float) -> tuple[float, float]:
        i = self._hint
        last = self._segments - 1
        xs, ys, tx, ty = self._xl, self._yl, self._txl, self._tyl
        # walk from the last answer to the segment whose span contains the point's projection
        for _ in range(self._segments + 1):
            u = (x - xs[i]) * tx[i] + (y - ys[i]) * ty[i]
            # (a point off the line's convex side can project just past both segments of a knot)
            if u < -WALK_SLACK and i > 0:
                i -= max(min(int(-u / POLYLINE_DS), i), 1)
            elif u > POLYLINE_DS + WALK_SLACK and i < last:
                i += max(min(int(u / POLYLINE_DS), last - i), 1)
            else:
                break
        if abs(u) > 50.0 * POLYLINE_DS or (x - xs[i]) ** 2 + (y - ys[i]) ** 2 > 2500.0:
            i = self._nearest(x, y)
            u = (x - xs[i]) * tx[i] + (y - ys[i]) * ty[i]
        self._hint = i
        s = i * POLYLINE_DS + u
        # one correction along the interpolated heading: the inverse of to_xy to within 3 mm (R >= 150 m)
        th = self.heading(s)
        c, sn = math.cos(th), math.sin(th)
        s += ((x - xs[i] - u * tx[i]) * c + (y - ys[i] - u * ty[i]) * sn) / max(tx[i] * c + ty[i] * sn, 0.5)
        j, w = self._locate(s)
        th = self.heading(s)
        px, py = xs[j] + w * tx[j], ys[j] + w * ty[j]
        return float(s), float(-(x - px) * math.sin(th) + (y - py) * math.cos(th))

    def _nearest(self, x: float, y: float) -> int:
        """The segment whose start is nearest to (x, y) (a global search, when the walk is lost)."""
        d = (self.x[:-1] - x) ** 2 + (self.y[:-1] - y) ** 2
        i = int(np.argmin(d))
        # prefer the segment on whose span the point projects
        if i > 0 and (x - self.x[i]) * self._tx[i] + (y - self.y[i]) * self._ty[i] < 0:
            i -= 1
        return i

    def to_sl_near(
        self, x: FloatArray, y: FloatArray, s_hint: float, window: float = 400.0
    ) -> tuple[FloatArray, FloatArray]:
        """Frenet coordinates of many points near station ``s_hint`` (within ``window`` metres
        along the line), all at once: the nearest knot, the segment before or after it, and the
        same heading correction as :meth:`to_sl` (so the same answer, vectorised)."""
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        if len(x) == 0:
            return np.empty(0), np.empty(0)
        segs = self._segments
        lo = max(int((s_hint - window) / POLYLINE_DS), 0)
        hi = min(int((s_hint + window) / POLYLINE_DS) + 1, segs + 1)
        kx, ky = self.x[lo:hi], self.y[lo:hi]
        j = lo + np.argmin((x[:, None] - kx[None, :]) ** 2 + (y[:, None] - ky[None, :]) ** 2, axis=1)
        i = np.minimum(j, segs - 1)
        u = (x - self.x[i]) * self._tx[i] + (y - self.y[i]) * self._ty[i]
        back = (u < 0.0) & (i > 0)  # the point projects onto the segment before the nearest knot
        i = np.where(back, i - 1, i)
        u = (x - self.x[i]) * self._tx[i] + (y - self.y[i]) * self._ty[i]
        s = i * POLYLINE_DS + u
        th = self._headings(s)
        c, sn = np.cos(th), np.sin(th)
        tx, ty = self._tx[i], self._ty[i]
        s = s + ((x - self.x[i] - u * tx) * c + (y - self.y[i] - u * ty) * sn) / np.maximum(tx * c + ty * sn, 0.5)
        k = np.clip((s / POLYLINE_DS).astype(np.int64), 0, segs - 1)
        w = s - k * POLYLINE_DS
        th = self._headings(s)
        px, py = self.x[k] + w * self._tx[k], self.y[k] + w * self._ty[k]
        return s, -(x - px) * np.sin(th) + (y - py) * np.cos(th)

    def _headings(self, s: FloatArray) -> FloatArray:
        return np.asarray(np.interp(s, self.s, self._theta), dtype=np.float64)

    def headings(self, s: FloatArray) -> FloatArray:
        return self._headings(np.asarray(s, dtype=np.float64))

    def heading(self, s: float) -> float:
        th = self._thl
        q = min(max(s / POLYLINE_DS, 0.0), float(len(th) - 1))
        i = min(int(q), len(th) - 2)
        w = q - i
        return float(th[i] + w * (th[i + 1] - th[i]))

    def curvature(self, s: float) -> float:
        if s < 0.0 or s > self.length:
            return 0.0
        return float(np.interp(s, self.s, self._kappa))

    def curvatures(self, s: FloatArray) -> FloatArray:
        out = np.interp(s, self.s, self._kappa)
        return np.asarray(np.where((s < 0.0) | (s > self.length), 0.0, out), dtype=np.float64)


@dataclass(frozen=True)
class Road:
    """A motorway of ``n_lanes`` lanes of ``lane_width`` [m], ``length`` [m] long.

    The road edges are the outer lane boundaries: l = -lane_width/2 (right) and
    l = (n_lanes - 0.5) * lane_width (left). With ``entry_end``, an acceleration lane (lane -1, to
    the right of lane 0) runs from the road's start to station ``entry_end`` [m]: the lane a route
    that enters from an on-ramp starts in. It is never a lane to change into (:meth:`has_lane`);
    the right road edge is its outer boundary before ``entry_end`` and lane 0's after it.
    """

    n_lanes: int = 2
    lane_width: float = 3.75
    length: float = 3000.0
    reference: ReferenceLine = field(default_factory=StraightLine)
    #: Speed limits along the road: ``limit_s[i]`` is where ``limit_v[i]`` [m/s] starts (empty: the
    #: scenario's one limit everywhere).
    limit_s: tuple[float, ...] = ()
    limit_v: tuple[float, ...] = ()
    entry_end: float | None = None

    def __post_init__(self) -> None:
        if self.n_lanes < 1:
            raise ScenarioError(f"road.lanes must be an int >= 1. Got {self.n_lanes} instead.")
        if not (2.5 <= self.lane_width <= 6.0):
            raise ScenarioError(f"road.lane_width must be in [2.5, 6.0] m. Got {self.lane_width} instead.")
        if self.length <= 0:
            raise ScenarioError(f"road.length must be > 0 m. Got {self.length} instead.")
        if len(self.limit_s) != len(self.limit_v) or any(v <= 0 for v in self.limit_v):
            raise ScenarioError("road speed limits need one station per limit and limits > 0 m/s.")
        if self.entry_end is not None and not 0.0 < self.entry_end <= self.length:
            raise ScenarioError(
                f"road.entry_end must be in (0, {self.length:g}] m (the acceleration lane's end). "
                f"Got {self.entry_end} instead."
            )

    def speed_limits(self, s: FloatArray, default: float) -> FloatArray:
        """The speed limit [m/s] at each station ``s`` (``default`` without per-road limits)."""
        if not self.limit_s:
            return np.full(len(s), default)
        idx = np.searchsorted(np.asarray(self.limit_s), s, side="right") - 1
        return np.asarray(np.asarray(self.limit_v)[np.clip(idx, 0, len(self.limit_v) - 1)], dtype=np.float64)

    def lane_center(self, lane: int) -> float:
        """Offset of lane ``lane``'s centre [m]."""
        return lane * self.lane_width

    def lane_bounds(self, lane: int) -> tuple[float, float]:
        """(right, left) boundary offsets of a lane [m]."""
        c = self.lane_center(lane)
        return c - self.lane_width / 2, c + self.lane_width / 2

    @property
    def lowest_lane(self) -> int:
        """-1 with an acceleration lane, else 0."""
        return -1 if self.entry_end is not None else 0

    def lane_of(self, l: float) -> int:
        """The lane containing offset ``l`` (clamped to the road's lanes, the acceleration lane included)."""
        return min(max(math.floor(l / self.lane_width + 0.5), self.lowest_lane), self.n_lanes - 1)

    @property
    def edges(self) -> tuple[float, float]:
        """(right, left) road edge offsets [m], the acceleration lane included where there is one
        (the widest the road gets; :meth:`edges_at` per station)."""
        return (self.lowest_lane - 0.5) * self.lane_width, (self.n_lanes - 0.5) * self.lane_width

    def edges_at(self, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(right, left) road edge offsets [m] at each station ``s``: the acceleration lane's outer
        boundary up to ``entry_end``, lane 0's beyond it."""
        s = np.asarray(s, dtype=np.float64)
        lo, hi = self.edges
        if self.entry_end is None:
            return np.full(s.shape, lo), np.full(s.shape, hi)
        return np.where(s < self.entry_end, lo, -self.lane_width / 2), np.full(s.shape, hi)

    def lane_end(self, lane: int) -> float:
        """Where ``lane`` ends [m]: ``entry_end`` for the acceleration lane, inf for a through lane."""
        if lane < 0 and self.entry_end is not None:
            return self.entry_end
        return math.inf

    def has_lane(self, lane: int) -> bool:
        """A lane the car may change into (a through lane; the acceleration lane only ends)."""
        return 0 <= lane < self.n_lanes

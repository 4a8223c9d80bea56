"""Road geometry: reference lines mapping (s, l) <-> (x, y), and a multi-lane motorway.

Lanes are numbered from the right: lane 0 is the rightmost, lane k's centre is at
l = k * lane_width in the road's Frenet frame (whose reference line is lane 0's centre).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from lcpersona.errors import ScenarioError

__all__ = ["ReferenceLine", "Road", "StraightLine"]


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


@dataclass(frozen=True)
class Road:
    """A motorway of ``n_lanes`` lanes of ``lane_width`` [m], ``length`` [m] long.

    The road edges are the outer lane boundaries: l = -lane_width/2 (right) and
    l = (n_lanes - 0.5) * lane_width (left).
    """

    n_lanes: int = 2
    lane_width: float = 3.75
    length: float = 3000.0
    reference: StraightLine = StraightLine()

    def __post_init__(self) -> None:
        if self.n_lanes < 1:
            raise ScenarioError(f"road.lanes must be an int >= 1. Got {self.n_lanes} instead.")
        if not (2.5 <= self.lane_width <= 6.0):
            raise ScenarioError(f"road.lane_width must be in [2.5, 6.0] m. Got {self.lane_width} instead.")
        if self.length <= 0:
            raise ScenarioError(f"road.length must be > 0 m. Got {self.length} instead.")

    def lane_center(self, lane: int) -> float:
        """Offset of lane ``lane``'s centre [m]."""
        return lane * self.lane_width

    def lane_bounds(self, lane: int) -> tuple[float, float]:
        """(right, left) boundary offsets of a lane [m]."""
        c = self.lane_center(lane)
        return c - self.lane_width / 2, c + self.lane_width / 2

    def lane_of(self, l: float) -> int:
        """The lane containing offset ``l`` (clamped to the road's lanes)."""
        return min(max(math.floor(l / self.lane_width + 0.5), 0), self.n_lanes - 1)

    @property
    def edges(self) -> tuple[float, float]:
        """(right, left) road edge offsets [m]."""
        return -self.lane_width / 2, (self.n_lanes - 0.5) * self.lane_width

    def has_lane(self, lane: int) -> bool:
        return 0 <= lane < self.n_lanes

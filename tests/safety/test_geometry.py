"""Footprints and the one overlap test every simulator uses."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from lcpersona.safety.geometry import body_center, box_corners, boxes_overlap, corner_offsets, polygons_overlap
from lcpersona.vehicle_params import DEFAULT_VEHICLE


def box(cx: float, cy: float, yaw: float) -> np.ndarray:
    return box_corners(cx, cy, yaw, 4.0, 2.0)


def test_boxes_overlap_is_a_separating_axis_test() -> None:
    assert boxes_overlap(box(0, 0, 0), box(3.9, 0, 0))
    assert not boxes_overlap(box(0, 0, 0), box(4.1, 0, 0))
    assert not boxes_overlap(box(0, 0, 0), box(3.0, 2.3, 0.0))
    # rotated 45 degrees, corner first: the axis-aligned bounding boxes overlap, the boxes do not
    assert not boxes_overlap(box(0, 0, 0), box(4.3, 1.9, math.pi / 4))
    assert boxes_overlap(box(0, 0, 0), box(3.0, 0.5, math.pi / 4))


def test_the_overlap_test_is_vectorised_and_sees_headings() -> None:
    # a car 4.1 m ahead, turned by psi: its rear corner (-2, 1) reaches back by 2 cos(psi) + sin(psi),
    # at y = cos(psi) - 2 sin(psi), inside the ego's [-1, 1] for psi <= 0.8
    psis = np.linspace(0.0, 0.8, 81)
    hits = boxes_overlap(box(0, 0, 0)[None], box_corners(4.1, 0.0, psis, 4.0, 2.0))
    reach = 2.0 * np.cos(psis) + 1.0 * np.sin(psis)  # how far back its body reaches from its centre
    assert np.array_equal(hits, 4.1 - reach <= 2.0)  # the ego's front is at x = 2
    assert hits.shape == (81,) and hits.any() and not hits.all()


def test_corners_and_offsets_follow_one_convention() -> None:
    c = box_corners(10.0, 5.0, math.pi / 2, 4.0, 2.0)  # heading north: front-left is west
    assert c[0] == pytest.approx([9.0, 7.0]) and c[2] == pytest.approx([11.0, 3.0])
    assert corner_offsets(0.0, 4.0, 2.0) == pytest.approx([1.0, -1.0, -1.0, 1.0])
    # turned by 0.1 rad against the road, the front-left corner reaches 2 sin(0.1) + cos(0.1) left
    assert corner_offsets(0.1, 4.0, 2.0)[0] == pytest.approx(2 * math.sin(0.1) + math.cos(0.1))
    x, y = body_center(0.0, 0.0, math.pi / 2, DEFAULT_VEHICLE.center_offset)
    assert (float(x), float(y)) == pytest.approx((0.0, 2.8448 / 2))
    assert DEFAULT_VEHICLE.front_offset == pytest.approx(2.8448 / 2 + 4.933 / 2)


def test_convex_polygons() -> None:
    tri = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]])
    assert polygons_overlap(tri, box(1.0, 1.0, 0.0))
    assert not polygons_overlap(tri, box(4.0, 4.0, math.pi / 4))  # beyond the hypotenuse
    assert polygons_overlap(tri[::-1], box(3.0, 0.5, 0.0))  # winding does not matter


def test_no_module_keeps_its_own_reference_point_offsets() -> None:
    """The rear-axle-to-centre offset lives in VehicleParams; nothing else recomputes it."""
    root = Path(__file__).resolve().parents[2] / "lcpersona"
    offenders = [
        str(p.relative_to(root))
        for p in root.rglob("*.py")
        if p.name != "vehicle_params.py" and re.search(r"wheel_base\s*/\s*2", p.read_text(encoding="utf-8"))
    ]
    assert offenders == []

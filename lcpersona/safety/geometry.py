"""Footprints and collisions: one reference-point convention and one overlap test for every simulator.

**Reference points.** The ego's state is at its rear axle (the kinematic and single-track models,
Apollo's planning origin). Its body is a ``length x width`` rectangle centred ``center_offset`` (half
the wheel base) ahead of the rear axle (equal overhangs; :attr:`VehicleParams.center_offset`),
so the front bumper is ``front_offset = center_offset + length / 2`` ahead of it and the rear
bumper ``rear_offset = center_offset - length / 2``. Every other
vehicle is described by its body centre. Nothing else in lcpersona computes these offsets.

**Overlap.** Two footprints overlap when no separating axis exists (the separating-axis theorem
for convex polygons; a rectangle's axes are its two edge normals). :func:`boxes_overlap` tests
many pairs of rectangles at once (the closed loop checks every control step of a run in one
call); :func:`polygons_overlap` tests two convex polygons of any vertex count (CommonRoad's
occupancy sets).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = [
    "body_center",
    "box_corners",
    "boxes_overlap",
    "corner_offsets",
    "polygons_overlap",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def body_center(
    x: float | FloatArray, y: float | FloatArray, yaw: float | FloatArray, center_offset: float
) -> tuple[FloatArray, FloatArray]:
    """Body centre (x, y) [m] of a car whose rear axle is at (x, y) with heading ``yaw`` [rad]."""
    return (
        np.asarray(x + center_offset * np.cos(yaw), dtype=np.float64),
        np.asarray(y + center_offset * np.sin(yaw), dtype=np.float64),
    )


def box_corners(
    cx: float | FloatArray,
    cy: float | FloatArray,
    yaw: float | FloatArray,
    length: float | FloatArray,
    width: float | FloatArray,
) -> FloatArray:
    """Corners of rectangles centred at (cx, cy) with heading ``yaw``: shape (..., 4, 2), in the order
    front-left, front-right, rear-right, rear-left (broadcast over the arguments)."""
    cx, cy, yaw, length, width = np.broadcast_arrays(
        *(np.asarray(a, dtype=np.float64) for a in (cx, cy, yaw, length, width))
    )
    c, s = np.cos(yaw), np.sin(yaw)
    hl, hw = length / 2.0, width / 2.0
    out = np.empty((*cx.shape, 4, 2))
    for k, (sx, sy) in enumerate(((1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0))):
        out[..., k, 0] = cx + c * sx * hl - s * sy * hw
        out[..., k, 1] = cy + s * sx * hl + c * sy * hw
    return out


def corner_offsets(psi: float | FloatArray, length: float, width: float) -> FloatArray:
    """Lateral offsets [m] of a rectangle's four corners from its centre when it is turned by ``psi``
    [rad] against the road (shape (..., 4)): what a footprint adds to its centre's offset l."""
    psi = np.asarray(psi, dtype=np.float64)
    s, c = np.sin(psi), np.cos(psi)
    hl, hw = length / 2.0, width / 2.0
    return np.stack([s * sx * hl + c * sy * hw for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))], axis=-1)


def boxes_overlap(a: FloatArray, b: FloatArray) -> BoolArray:
    """Whether rectangles ``a`` and ``b`` (corner arrays of shape (..., 4, 2), broadcast against each
    other) overlap: the separating-axis test on the four edge normals. Touching counts as overlap."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a, b = np.broadcast_arrays(a, b)
    separated = np.zeros(a.shape[:-2], dtype=bool)
    for poly in (a, b):
        for i in (0, 1):  # a rectangle has two distinct edge directions
            edge = poly[..., i + 1, :] - poly[..., i, :]
            axis = np.stack([-edge[..., 1], edge[..., 0]], axis=-1)
            pa = np.einsum("...kd,...d->...k", a, axis)
            pb = np.einsum("...kd,...d->...k", b, axis)
            separated |= (pa.max(axis=-1) < pb.min(axis=-1)) | (pb.max(axis=-1) < pa.min(axis=-1))
    return ~separated


def polygons_overlap(a: FloatArray, b: FloatArray) -> bool:
    """Whether two convex polygons (vertex arrays (n, 2) and (m, 2), in either winding) overlap:
    the separating-axis test on every edge normal of both."""
    pa_all = np.asarray(a, dtype=np.float64)
    pb_all = np.asarray(b, dtype=np.float64)
    for poly in (pa_all, pb_all):
        n = len(poly)
        if n < 2:
            continue
        for i in range(n):
            edge = poly[(i + 1) % n] - poly[i]
            if math.hypot(edge[0], edge[1]) < 1e-12:
                continue
            axis = np.array([-edge[1], edge[0]])
            pa, pb = pa_all @ axis, pb_all @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True

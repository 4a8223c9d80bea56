"""Car following for reactive scenario traffic: the ACC model (the "enhanced IDM").

The Intelligent Driver Model (Treiber, Hennecke, Helbing 2000)::

    a_IDM = a [1 - (v / v0)^delta - (s* / s)^2],   s* = s0 + max(0, v T + v dv / (2 sqrt(a b)))

with dv = v - v_lead, over-reacts when a vehicle cuts in at a small but opening gap. The ACC model of
Kesting, Treiber and Helbing (2010, "Enhanced intelligent driver model to access the impact of driving
strategies on traffic capacity", Phil. Trans. R. Soc. A 368) blends it with the constant-acceleration
heuristic (CAH: the leader keeps its acceleration, the follower just avoids a collision)::

    a_CAH = v^2 a~ / (v_lead^2 - 2 s a~)                 if v_lead (v - v_lead) <= -2 s a~
          = a~ - (v - v_lead)^2 Theta(v - v_lead) / (2 s)  otherwise,      a~ = min(a_lead, a)
    a_ACC = a_IDM                                                          if a_IDM >= a_CAH
          = (1 - c) a_IDM + c [a_CAH + b tanh((a_IDM - a_CAH) / b)]        otherwise

with the coolness factor c. Why this model and not SUMO's for the stress situations: the situations
are scenario files that ``drive --scenario`` replays exactly (no network to build, no process per
run), and the ACC model is the published car-following model that copes with cut-ins without the
IDM's emergency braking, which is what the R157 follower-braking figure measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ACC_MOTORWAY", "AccParams", "acc_acceleration", "desired_gap"]


@dataclass(frozen=True, kw_only=True)
class AccParams:
    """ACC model parameters (motorway values of Kesting et al. 2010 where they give them).

    Attributes:
        accel: maximum acceleration a [m/s^2].
        decel: comfortable deceleration b [m/s^2].
        headway: desired time gap T [s].
        min_gap: jam distance s0 [m].
        delta: free-road exponent [-].
        coolness: c [-] (0: the IDM).
        max_brake: the physical braking limit the result is clipped to [m/s^2].
    """

    accel: float = 1.4
    decel: float = 2.0
    headway: float = 1.5
    min_gap: float = 2.0
    delta: float = 4.0
    coolness: float = 0.99
    max_brake: float = 9.0


ACC_MOTORWAY = AccParams()


def desired_gap(v: float, dv: float, params: AccParams) -> float:
    """The IDM's desired gap s* = s0 + max(0, v T + v dv / (2 sqrt(a b))) [m] at speed ``v`` closing
    at ``dv`` [m/s] on the vehicle ahead."""
    p = params
    return p.min_gap + max(0.0, v * p.headway + v * dv / (2.0 * math.sqrt(p.accel * p.decel)))


def acc_acceleration(
    v: float,
    v0: float,
    gap: float,
    v_lead: float,
    a_lead: float,
    params: AccParams = ACC_MOTORWAY,
) -> float:
    """The ACC model's acceleration [m/s^2] at speed ``v`` with desired speed ``v0`` [m/s], a
    bumper-to-bumper ``gap`` [m] to a leader at ``v_lead`` accelerating at ``a_lead`` (``gap`` = inf:
    free road), clipped to [-max_brake, accel]."""
    p = params
    free = 1.0 - (max(v, 0.0) / v0) ** p.delta if v0 > 0.0 else -1.0
    if not math.isfinite(gap):
        return max(min(p.accel * free, p.accel), -p.max_brake)
    s = max(gap, 0.1)
    dv = v - v_lead
    s_star = desired_gap(v, dv, p)
    a_idm = p.accel * (free - (s_star / s) ** 2)
    a_t = min(a_lead, p.accel)
    if v_lead * dv <= -2.0 * s * a_t:
        denom = v_lead * v_lead - 2.0 * s * a_t
        a_cah = v * v * a_t / denom if denom > 1e-9 else a_t
    else:
        a_cah = a_t - (dv * dv / (2.0 * s) if dv > 0.0 else 0.0)
    if a_idm >= a_cah:
        a = a_idm
    else:
        a = (1.0 - p.coolness) * a_idm + p.coolness * (a_cah + p.decel * math.tanh((a_idm - a_cah) / p.decel))
    return max(min(a, p.accel), -p.max_brake)

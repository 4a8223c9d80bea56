"""Tracking controller at the control rate: feedforward from the plan plus feedback.

Longitudinal: a = a_plan + k_v (v_plan - v) + k_s (s_plan - s).
Lateral (rear-axle kinematics): kappa = kappa_plan + k_y e_y + k_psi e_psi with
k_y = w^2 / v^2 and k_psi = 2 zeta w / v, which gives the lateral error the dynamics
e'' + 2 zeta w e' + w^2 e = 0 in time at any speed; delta = atan(L kappa).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ControllerGains", "TrackingController"]


@dataclass(frozen=True, kw_only=True)
class ControllerGains:
    """k_v [1/s], k_s [1/s^2], lateral natural frequency omega [rad/s] and damping zeta [-]."""

    k_v: float = 1.5
    k_s: float = 0.6
    omega: float = 4.0
    zeta: float = 1.0


class TrackingController:
    def __init__(self, wheel_base: float, gains: ControllerGains = ControllerGains()) -> None:
        self.wheel_base = wheel_base
        self.gains = gains

    def longitudinal(self, s: float, v: float, s_ref: float, v_ref: float, a_ref: float) -> float:
        g = self.gains
        return a_ref + g.k_v * (v_ref - v) + g.k_s * (s_ref - s)

    def lateral(self, v: float, e_y: float, e_psi: float, kappa_ref: float) -> float:
        """Road-wheel angle [rad] for lateral error e_y = l_ref - l [m] and heading error
        e_psi = psi_ref - psi [rad]."""
        g = self.gains
        vv = max(v, 1.0)
        kappa = kappa_ref + (g.omega**2 / vv**2) * e_y + (2 * g.zeta * g.omega / vv) * e_psi
        return math.atan(self.wheel_base * kappa)

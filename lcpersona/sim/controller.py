"""Tracking controllers at the control rate: feedforward from the plan plus feedback.

:class:`TrackingController` (the kinematic model's) is below; :class:`LQRTracker` (the dynamic
model's, Apollo's lateral LQR + longitudinal PID) at the end.

Both take the errors in one sign convention (docs/simulation.md, "Sign conventions"): the vehicle's
against the plan, e_y = l - l_ref [m] (positive: the car is left of the planned path) and
e_psi = psi - psi_ref [rad] (positive: it points further left), in the road's Frenet frame at
the rear axle.

Longitudinal: a = a_plan + k_v (v_plan - v) + k_s (s_plan - s).
Lateral (rear-axle kinematics): kappa = kappa_plan - k_y e_y - k_psi e_psi with
k_y = w^2 / v^2 and k_psi = 2 zeta w / v, which gives the lateral error the dynamics
e'' + 2 zeta w e' + w^2 e = 0 in time at any speed; delta = atan(L kappa).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.linalg import solve_discrete_are

from lcpersona.sim.dynamic import ChassisParams

__all__ = ["ControllerGains", "LQRGains", "LQRTracker", "TrackingController"]


@dataclass(frozen=True, kw_only=True)
class ControllerGains:
    """k_v [1/s], k_s [1/s^2], lateral natural frequency omega [rad/s] and damping zeta [-]."""

    k_v: float = 1.5
    k_s: float = 0.6
    omega: float = 4.0
    zeta: float = 1.0


class TrackingController:
    """The kinematic model's tracker (module docstring): feedforward plus the error dynamics'
    feedback on e_y and e_psi."""

    def __init__(self, wheel_base: float, gains: ControllerGains = ControllerGains()) -> None:
        self.wheel_base = wheel_base
        self.gains = gains

    def longitudinal(self, s: float, v: float, s_ref: float, v_ref: float, a_ref: float) -> float:
        g = self.gains
        return a_ref + g.k_v * (v_ref - v) + g.k_s * (s_ref - s)

    def lateral(self, v: float, e_y: float, e_psi: float, r: float, kappa_ref: float) -> float:
        """Road-wheel angle [rad] for lateral error e_y = l - l_ref [m] and heading error
        e_psi = psi - psi_ref [rad] (the yaw rate ``r`` is not fed back: the interface's)."""
        g = self.gains
        vv = max(v, 1.0)
        kappa = kappa_ref - (g.omega**2 / vv**2) * e_y - (2 * g.zeta * g.omega / vv) * e_psi
        return math.atan(self.wheel_base * kappa)


@dataclass(frozen=True, kw_only=True)
class LQRGains:
    """Weights of the lateral LQR (Apollo's lateral controller layout) and the speed PID.

    Attributes:
        q: state weights on (e_y [m], e_y' [m/s], e_psi [rad], e_psi' [rad/s]).
        r: weight on the steering angle [1/rad^2].
        k_p, k_i: speed PID gains [1/s], [1/s^2] on v_ref + k_s (s_ref - s) - v.
        k_s: station gain [1/s].
        speed_bin: the LQR gain is solved once per speed bin [m/s].
    """

    q: tuple[float, float, float, float] = (0.3, 0.0, 1.0, 0.0)
    r: float = 1.0
    k_p: float = 1.5
    k_i: float = 0.3
    k_s: float = 0.4
    speed_bin: float = 0.5


#: Share of the friction limit mu g the LQR tracker's steering may ask for (steady state).
FRICTION_SHARE = 0.9


class LQRTracker:
    """Apollo-style tracking for the dynamic model: lateral LQR on the linear single-track error
    model (discretised at the control step, gain cached per speed bin) plus curvature feedforward
    with the understeer term; longitudinal PID on speed with a station loop and the plan's
    acceleration as feedforward.

    Error state: e_y = l - l_ref, e_y' = v sin(e_psi), e_psi = psi - psi_ref,
    e_psi' = r - v kappa_ref (all in the road's Frenet frame, at the rear axle, where the plan is).
    """

    def __init__(self, chassis: ChassisParams, dt: float, gains: LQRGains = LQRGains()) -> None:
        self.chassis = chassis
        self.dt = dt
        self.gains = gains
        self.cf, self.cr = chassis.axle_stiffness()
        # Apollo's feedforward: L kappa + K_v v^2 kappa - k3 (lr kappa - lf m v^2 kappa / (cr L))
        self._kv = chassis.mass * (chassis.lr / self.cf - chassis.lf / self.cr) / chassis.wheel_base
        self._lf_m_over_cr_l = chassis.lf * chassis.mass / (self.cr * chassis.wheel_base)
        self._cache: dict[int, npt.NDArray[np.float64]] = {}
        self._integral = 0.0

    def _gain(self, v: float) -> npt.NDArray[np.float64]:
        key = max(round(v / self.gains.speed_bin), 2)
        k = self._cache.get(key)
        if k is None:
            vv = key * self.gains.speed_bin
            c, cf, cr = self.chassis, self.cf, self.cr
            m, iz, lf, lr = c.mass, c.inertia_z, c.lf, c.lr
            a = np.array(
                [
                    [0.0, 1.0, 0.0, 0.0],
                    [0.0, -(cf + cr) / (m * vv), (cf + cr) / m, (lr * cr - lf * cf) / (m * vv)],
                    [0.0, 0.0, 0.0, 1.0],
                    [
                        0.0,
                        (lr * cr - lf * cf) / (iz * vv),
                        (lf * cf - lr * cr) / iz,
                        -(lf**2 * cf + lr**2 * cr) / (iz * vv),
                    ],
                ]
            )
            b = np.array([[0.0], [cf / m], [0.0], [lf * cf / iz]])
            # bilinear (Tustin) discretisation, as Apollo's lateral controller
            eye = np.eye(4)
            inv = np.linalg.inv(eye - 0.5 * self.dt * a)
            ad = inv @ (eye + 0.5 * self.dt * a)
            bd = inv @ b * self.dt
            q = np.diag(self.gains.q)
            rr = np.array([[self.gains.r]])
            p = solve_discrete_are(ad, bd, q, rr)
            k = np.linalg.solve(rr + bd.T @ p @ bd, bd.T @ p @ ad)[0]
            self._cache[key] = k
        return k

    def lateral(self, v: float, e_y: float, e_psi: float, r: float, kappa_ref: float) -> float:
        """Road-wheel angle [rad]; e_y = l - l_ref [m], e_psi = psi - psi_ref [rad], yaw rate r."""
        c = self.chassis
        vv = max(v, 1.0)
        k = self._gain(vv)
        state = np.array([e_y, vv * math.sin(e_psi), e_psi, r - vv * kappa_ref])
        feedback = -float(k @ state)
        v2k = vv * vv * kappa_ref
        ff = c.wheel_base * kappa_ref + self._kv * v2k - k[2] * (c.lr * kappa_ref - self._lf_m_over_cr_l * v2k)
        # friction-aware limit (what an ESC does): never ask for more steady-state lateral acceleration
        # than FRICTION_SHARE of mu g; past it the tyres saturate and the car spins instead of turning
        limit = (c.wheel_base + self._kv * vv * vv) * FRICTION_SHARE * c.max_lateral_acceleration / (vv * vv)
        return float(min(max(feedback + ff, -limit), limit))

    def longitudinal(self, s: float, v: float, s_ref: float, v_ref: float, a_ref: float) -> float:
        g = self.gains
        e_v = v_ref + g.k_s * (s_ref - s) - v
        self._integral = min(max(self._integral + e_v * self.dt, -2.0), 2.0)  # anti-windup
        return a_ref + g.k_p * e_v + g.k_i * self._integral

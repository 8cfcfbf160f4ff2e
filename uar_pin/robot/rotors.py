"""The rotors of a robot: where they are, which way they push and spin, what they can do.

Read once from the robot's URDF frames (positions and thrust axes in the hub's
body axes at the neutral pose) and its parameters (spin, drag-to-thrust ratio,
thrust limits, motor lag), and carried by :class:`uar_pin.robot.model.Robot`
as ``robot.rotors``. Each rotor ``i`` at ``r_i`` with unit thrust axis
``a_i``, spin sign ``s_i`` and drag-to-thrust ratio ``c = k_m/k_f`` (m)
contributes, per newton of thrust, the body wrench at the hub's CoM

    force  a_i,    torque  r_i x a_i + s_i c a_i

-- the columns of :attr:`RotorSet.wrench` (6 x n). The controller commands
the rows ``[F, tau_phi, tau_theta, tau_psi]`` (body z force, body torques
about x, y, z): :attr:`RotorSet.mixer` (4 x n), which for the paper's robot
equals Eq. 20 exactly (:func:`eq20_mixer`; tested).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["RotorGeometry", "RotorSet", "wrench_matrix", "mixer_matrix", "eq20_mixer", "MIXER_ROWS"]

MIXER_ROWS = (2, 3, 4, 5)   # rows of the body wrench the controller commands: F (z force), tau_x, tau_y, tau_z


@dataclass(frozen=True)
class RotorGeometry:
    """Rotor placement in body axes at the neutral pose.

    Attributes
    ----------
    positions : ndarray (n, 3)
        Rotor centres relative to the hub's CoM (the hub link's origin), m.
    axes : ndarray (n, 3)
        Unit thrust directions (each rotor frame's z axis).
    spin : ndarray (n,)
        Sign of each rotor's drag moment about its thrust axis.
    """

    positions: np.ndarray
    axes: np.ndarray
    spin: np.ndarray

    @property
    def arm_lengths(self) -> np.ndarray:
        """Distance of each rotor centre from the body z axis, m (l of Eq. 20)."""
        return np.hypot(self.positions[:, 0], self.positions[:, 1])

    @property
    def azimuths_deg(self) -> np.ndarray:
        """Azimuth of each rotor from body x towards body y, deg."""
        return np.degrees(np.arctan2(self.positions[:, 1], self.positions[:, 0])) % 360.0


def wrench_matrix(geometry: RotorGeometry, drag_to_thrust) -> np.ndarray:
    """6 x n map from rotor thrusts (N) to the body wrench ``[force (N); torque (N m)]`` at the hub's CoM.

    ``drag_to_thrust``: ``k_m / k_f`` (m), one value or one per rotor.
    """
    n = len(geometry.spin)
    c = np.broadcast_to(np.asarray(drag_to_thrust, dtype=float), (n,))
    W = np.zeros((6, n))
    for i, (r, a, s) in enumerate(zip(geometry.positions, geometry.axes, geometry.spin)):
        W[0:3, i] = a
        W[3:6, i] = np.cross(r, a) + s * c[i] * a
    return W


def mixer_matrix(geometry: RotorGeometry, drag_to_thrust: float) -> np.ndarray:
    """4 x n mixer ``B``: ``[F, tau_phi, tau_theta, tau_psi] = B f`` (the rows z, x, y, z of the wrench)."""
    return wrench_matrix(geometry, drag_to_thrust)[list(MIXER_ROWS)]


def eq20_mixer(arm_length: float, drag_to_thrust: float) -> np.ndarray:
    """Eq. 20 of the paper, literally, with ``tau_mi = c f_i``: 4 x 6."""
    l, c = arm_length, drag_to_thrust
    s30, s60 = np.sin(np.pi / 6), np.sin(np.pi / 3)
    return np.array([
        [1, 1, 1, 1, 1, 1],
        [s30 * l, l, s30 * l, -s30 * l, -l, -s30 * l],   # (f1 + f3 - f4 - f6) sin(pi/6) l + (f2 - f5) l
        [-s60 * l, 0, s60 * l, s60 * l, 0, -s60 * l],    # (f3 + f4 - f1 - f6) sin(pi/3) l
        [c, -c, c, -c, c, -c],                           # tau_m1 + tau_m3 + tau_m5 - tau_m2 - tau_m4 - tau_m6
    ], dtype=float)


@dataclass(frozen=True)
class RotorSet:
    """Every rotor fact the plant, the allocation and the controller need.

    Attributes
    ----------
    names : tuple of str
        The rotors, in thrust-vector order: their URDF frames, or ``pose1``... for rotors given as poses.
    geometry : RotorGeometry
    drag_to_thrust : ndarray (n,)
        ``k_m / k_f``, m: drag moment per newton of thrust.
    thrust_min, thrust_max : ndarray (n,)
        Per-rotor thrust limits, N.
    motor_time_constant : ndarray (n,)
        First-order lag between thrust command and thrust, s (all zero: no lag).
    thrust_coefficient : ndarray (n,)
        ``k_f`` in ``f = k_f w^2``, N/(rad/s)^2 (NaN where not given; informative).
    wrench : ndarray (6, n)
        Thrusts (N) -> body wrench ``[force; torque]`` at the hub's CoM (module docstring).
    mixer : ndarray (4, n)
        Thrusts -> ``[F, tau_phi, tau_theta, tau_psi]`` (Eq. 20 for the paper's robot).
    """

    names: tuple
    geometry: RotorGeometry
    drag_to_thrust: np.ndarray
    thrust_min: np.ndarray
    thrust_max: np.ndarray
    motor_time_constant: np.ndarray
    thrust_coefficient: np.ndarray = field(repr=False)
    wrench: np.ndarray = field(repr=False)
    mixer: np.ndarray = field(repr=False)

    @staticmethod
    def build(names, geometry: RotorGeometry, drag_to_thrust, thrust_min, thrust_max, motor_time_constant,
              thrust_coefficient=float("nan")) -> "RotorSet":
        n = len(names)
        per = lambda v: np.array(np.broadcast_to(np.asarray(v, dtype=float), (n,)))  # noqa: E731
        W = wrench_matrix(geometry, per(drag_to_thrust))
        return RotorSet(names=tuple(names), geometry=geometry, drag_to_thrust=per(drag_to_thrust),
                        thrust_min=per(thrust_min), thrust_max=per(thrust_max),
                        motor_time_constant=per(motor_time_constant), thrust_coefficient=per(thrust_coefficient),
                        wrench=W, mixer=W[list(MIXER_ROWS)])

    @property
    def count(self) -> int:
        """Number of rotors."""
        return len(self.names)

    @property
    def spin(self) -> np.ndarray:
        return self.geometry.spin

    @property
    def total_thrust_max(self) -> float:
        """Greatest collective thrust along body z, N (every rotor at its limit, through the mixer's F row)."""
        return float(self.mixer[0] @ self.thrust_max)

    def limits(self):
        """``(f_min, f_max)``: floats when every rotor has the same limits (the generated code is then
        scalar), else arrays (n,) N."""
        lo, hi = self.thrust_min, self.thrust_max
        if np.all(lo == lo[0]) and np.all(hi == hi[0]):
            return float(lo[0]), float(hi[0])
        return lo, hi

    def lag(self):
        """The motor time constant: a float when every rotor has the same (s), else an array (n,)."""
        tau = self.motor_time_constant
        return float(tau[0]) if np.all(tau == tau[0]) else tau

"""The plant written again the way a user would with Pinocchio: readable, slow, independent.

A second transcription of :mod:`uar_pin.sim.plant` on Pinocchio's numeric API
(``pin.aba``, ``pin.computeFrameJacobian``) with a Python loop over time
steps. It exists for two reasons: the tests hold the generated-C rollouts
equal to it, and ``uar bench`` times it as "the loop a user would write".
Never use it for real work.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robot.model import Robot, payload_inertia
from .plant import PlantLayout, PlantOptions

__all__ = ["ReferencePlant"]


class ReferencePlant:
    """NumPy/Pinocchio plant with the same state, inputs and options as :class:`uar_pin.sim.plant.Plant`."""

    def __init__(self, robot: Robot, options: PlantOptions | None = None):
        self.robot = robot
        self.options = options or PlantOptions()
        self.layout = PlantLayout.of(robot)              # sized from the robot, as Plant's
        self.model = robot.model.copy()
        if not self.options.gravity:
            self.model.gravity = pin.Motion(np.zeros(3), np.zeros(3))
        self.data = self.model.createData()
        self.joint, unit = payload_inertia(self.model, robot.payload_frame, 1.0)
        self.lever = unit.lever.copy()
        # the payload-free inertia of the joint that carries ee
        self.base_inertias = [Y.copy() for Y in self.model.inertias]
        self.base_inertias[self.joint] = self.base_inertias[self.joint] + pin.Inertia(
            -robot.payload_mass, self.lever, np.zeros((3, 3)))
        r = robot.rotors
        self.W = r.wrench
        self.f_min, self.f_max, self.tau_m = r.thrust_min, r.thrust_max, r.motor_time_constant
        self.lag = self.options.motor_lag and bool(np.all(self.tau_m > 0.0))
        self.body = robot.body_frame_id
        self._inertia_key = None

    def ode(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """dx/dt (nx) at state x (nx) and input u (nu) (``self.layout``)."""
        model, data = self.model, self.data
        STATE_INDEX, INPUT_INDEX, Q_INDEX = self.layout.state, self.layout.input, self.layout.q
        q, v, f = x[STATE_INDEX["q"]], x[STATE_INDEX["v"]], x[STATE_INDEX["thrust"]]
        mp = u[INPUT_INDEX["payload_mass"]][0]
        a, b = u[INPUT_INDEX["mass_scale"]][0], u[INPUT_INDEX["inertia_scale"]][0]
        if (mp, a, b) != self._inertia_key:  # rebuild the inertias only when the vehicle changes
            for i in range(1, model.njoints):
                Y = self.base_inertias[i]
                model.inertias[i] = pin.Inertia(a * Y.mass, Y.lever, b * Y.inertia)
            model.inertias[self.joint] = model.inertias[self.joint] + pin.Inertia(mp, self.lever, np.zeros((3, 3)))
            self._inertia_key = (mp, a, b)
        f_cmd = np.clip(u[INPUT_INDEX["thrust_cmd"]], self.f_min, self.f_max)
        thrust = f if self.lag else f_cmd
        J_B = pin.computeFrameJacobian(model, data, q, self.body, pin.LOCAL)
        J_W = pin.computeFrameJacobian(model, data, q, self.body, pin.LOCAL_WORLD_ALIGNED)
        tau = J_B.T @ (self.W @ thrust) + J_W[0:3].T @ u[INPUT_INDEX["wind"]] + u[INPUT_INDEX["tau_D"]]
        arm = Q_INDEX["joints"]
        tau[arm] += u[INPUT_INDEX["arm_torque"]]
        if self.options.joint_limits:
            j = self.robot.joints
            for k, i in enumerate(range(arm.start, arm.stop)):
                if q[i] > j.upper[k]:
                    tau[i] += -j.limit_stiffness * (q[i] - j.upper[k]) - j.limit_damping * v[i]
                elif q[i] < j.lower[k]:
                    tau[i] += -j.limit_stiffness * (q[i] - j.lower[k]) - j.limit_damping * v[i]
        ddq = pin.aba(model, data, q, v, tau)
        df = (f_cmd - f) / self.tau_m if self.lag else np.zeros(self.W.shape[1])
        return np.concatenate([v, ddq, df])

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """One step of ``options.integrator`` over ``options.dt``."""
        h = self.options.dt
        STATE_INDEX, INPUT_INDEX = self.layout.state, self.layout.input
        if self.options.integrator == "rk4":
            k1 = self.ode(x, u)
            k2 = self.ode(x + h / 2 * k1, u)
            k3 = self.ode(x + h / 2 * k2, u)
            k4 = self.ode(x + h * k3, u)
            x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        else:
            a = self.ode(x, u)
            iq, iv, it = STATE_INDEX["q"], STATE_INDEX["v"], STATE_INDEX["thrust"]
            v_next = x[iv] + h * a[iv]
            x_next = np.concatenate([x[iq] + h * v_next, v_next, x[it] + h * a[it]])
        if not self.lag:
            x_next[STATE_INDEX["thrust"]] = np.clip(u[INPUT_INDEX["thrust_cmd"]], self.f_min, self.f_max)
        return x_next

    def rollout(self, x0: np.ndarray, U: np.ndarray) -> np.ndarray:
        """States (n + 1, nx) from x0 under U (n, nu): the Python loop over time steps."""
        X = np.empty((U.shape[0] + 1, self.layout.nx))
        X[0] = x0
        for k in range(U.shape[0]):
            X[k + 1] = self.step(X[k], U[k])
        return X

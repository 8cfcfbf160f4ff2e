"""Loop margins of every channel's sampled loop: gain, phase and delay margins, the sensitivity peak, bandwidth.

The loop of one channel, as the compiled closed loop (:mod:`uar_pin.sim.closedloop`) runs it, is a discrete
system at the channel's own period ``h`` (:class:`~uar_pin.control.cascade.CascadeOptions`: the position
loop every ``position_divider`` plant steps, attitude and arm every ``attitude_divider``):

* **the controller** -- any registered kind (:mod:`uar_pin.control.kinds`), built from the kind's own update
  law: ``KIND.update`` is written in CasADi expressions, so it is linearised symbolically (its Jacobians at
  rest, :func:`controller_system`) into a discrete state space with the kind's states plus the input held over
  the last period (what the kinds are told was applied), inputs ``[r, y]`` and output ``u``. A new kind needs
  no analysis code of its own. LADRC is linear, so this is exact; PID's anti-windup switch is off at rest.
* **the plant channel** -- Eq. 24 without ``f``: ``y'' = b u`` with ``b = 1 / M_jj`` of the nominal model at
  hover (``robot.nominal.M``): the acceleration per unit channel input the cascade's decoupling makes
  (the attitude loop's ``D``, the arm's ``D_arm``, the position channels' force per unit mass), which each
  channel's ``b0`` approximates (equal to the default ``b0`` on the hub's channels);
* **the motor lag** on the channels the rotors drive (z and the attitude angles): ``1 / (tau s + 1)`` with
  the rotors' ``motor_time_constant`` (the largest, if they differ; none when the plant has none, as the
  plant switches the lag off unless every rotor has one). The arm's torques act at once (the plant has no
  joint actuator lag), and x, y take the attitude loop as ideal: their force is the tilted thrust, which
  the attitude loop sets ten times faster -- the margins of x and y are those of the outer loop alone;
* **ZOH** of the command over ``h`` (the cascade holds every command between its loop's updates);
* **the delay** -- :data:`COMPUTATION_DELAY` samples: the compiled loop measures ``q`` at a plant step,
  runs the due loops and applies their commands over that same step (``closedloop.py``: ``x_next =
  plant.step(x, u(x))``), so there is none to add; ``delay`` adds whole samples (a flight controller that
  applies its command at the next tick has one).

From the loop gain ``L = -K_y P`` (the loop broken at the plant's input, negative feedback) python-control
(``control``) gives the margins (:func:`channel_margins`): gain margins up and down (dB; the loops with the
observer's integral action are conditionally stable, so a gain *reduction* can destabilise them too),
phase margin (deg), delay margin ``min PM_i / w_i`` over the gain crossovers (s), the sensitivity peak
``Ms = max |S| = 1 / min |1 + L|`` and the closed-loop bandwidth, the first frequency at which the
complementary sensitivity ``T = L / (1 + L)`` falls 3 dB below its DC gain (rad/s and Hz).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .cascade import CascadeOptions
from .gains import CascadeGains, GainsError
from .kinds import N_GAIN, N_OBS, controller_kind
from .stability import lag_model

__all__ = ["COMPUTATION_DELAY", "ChannelLoop", "controller_system", "plant_system", "channel_loop",
           "channel_margins", "loop_margins", "frequency_grid", "response", "plant_gain", "motor_lag"]

COMPUTATION_DELAY = 0   # samples between a measurement and the command it gives (module docstring)
MARGIN_RANGE = 1e4      # |L| below which the margins are sought (channel_margins)


def controller_system(kind: str, gains_row, h: float, b0_nominal: float, observer_lag: float = 0.0):
    """The channel controller of ``kind`` as a discrete state space at period ``h``, from its update law.

    Parameters
    ----------
    kind : str
        A registered controller kind.
    gains_row : sequence of float
        The channel's gain row (``N_GAIN``: ``gains.channels[c].vector()``).
    h : float
        The channel's loop period, s.
    b0_nominal : float
        The nominal ``b0`` the kind's feed-forward divides by (``1 / M_jj``; it multiplies ``r''``, zero here).
    observer_lag : float
        With ``CascadeOptions.observer_lag`` on a rotor-driven channel, the rotors' time constant (s): the kind is
        then told, as the input held over the last period, the period average of the cascade's lag model
        (an extra state ``w_hat``; :func:`uar_pin.control.stability.lag_model`). 0: told the command.

    Returns
    -------
    control.StateSpace
        ``dt = h``; states: the kind's ``N_OBS`` states and the input held over the last period; inputs
        ``r`` (reference) and ``y`` (measurement); output ``u`` (the command, in the channel's input units).
        The Jacobians of ``KIND.update`` at rest (every state, input and reference zero; its rates held at 0).
    """
    import control

    law = controller_kind(kind)
    s, y, u_prev, r = ca.SX.sym("s", N_OBS), ca.SX.sym("y"), ca.SX.sym("u_prev"), ca.SX.sym("r")
    g = ca.DM(np.asarray(gains_row, dtype=float).reshape(N_GAIN, 1))
    d = ca.vertcat(*law.derived(g, h))
    s_next, u = law.update(s, y, u_prev, r, 0.0, 0.0, g, d, h, u_prev, b0_nominal)
    state, inputs = ca.vertcat(s, u_prev), ca.vertcat(r, y)
    step = ca.vertcat(ca.vertcat(s_next), u)
    names = [f"s{k}" for k in range(N_OBS)] + ["u_held"]
    if observer_lag > 0.0:         # u_held: the lag model's average over the period; w_hat: its thrust at the end
        a, c = lag_model(observer_lag, h)
        w_hat = ca.SX.sym("w_hat")
        state = ca.vertcat(state, w_hat)
        step = ca.vertcat(ca.vertcat(s_next), u + (w_hat - u) * c, a * w_hat + (1.0 - a) * u)
        names.append("w_hat")
    jac = ca.Function("lin", [state, inputs], [ca.jacobian(step, state), ca.jacobian(step, inputs),
                                              ca.jacobian(u, state), ca.jacobian(u, inputs)])
    A, B, C, D = (np.asarray(m, dtype=float) for m in jac(np.zeros(len(names)), np.zeros(2)))
    return control.ss(A, B, C, D, h, inputs=["r", "y"], outputs=["u"], states=names, name=f"{kind} controller")


def plant_system(b: float, h: float, lag: float = 0.0, delay: int = 0):
    """The channel's plant ``b / (s^2 (lag s + 1))`` sampled with ZOH at ``h``, after ``delay`` samples.

    Parameters
    ----------
    b : float
        Acceleration per unit input (1/kg or 1/(kg m^2)).
    h : float
        Sample period, s.
    lag : float
        First-order actuator time constant, s (0: none).
    delay : int
        Whole samples between the command and the plant's input (>= 0).

    Returns
    -------
    control.StateSpace
        ``dt = h``, input ``u``, output ``y``; states ``[y, y']`` (+ the lagged input, + the delay line).
    """
    import control

    if lag > 0.0:
        A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, b], [0.0, 0.0, -1.0 / lag]])
        B = np.array([[0.0], [0.0], [1.0 / lag]])
    else:
        A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [b]])
    C = np.eye(1, len(A))
    P = control.sample_system(control.ss(A, B, C, 0.0), h, method="zoh")
    if delay:
        line = control.ss(np.eye(delay, k=-1), np.eye(delay, 1), np.eye(1, delay, k=delay - 1), 0.0, h)
        P = control.series(line, P)
    return control.ss(P.A, P.B, P.C, P.D, h, inputs=["u"], outputs=["y"], name="plant")


def plant_gain(robot, channel: str) -> float:
    """``b`` of ``channel``'s plant: ``1 / M_jj`` of the nominal model at hover (module docstring)."""
    i = robot.channels.index(channel)
    return float(1.0 / robot.nominal.M[i, i])


def motor_lag(robot, channel: str) -> float:
    """The actuator lag (s) of ``channel``'s plant: the rotors' on z and the attitude angles, else none."""
    tau = np.asarray(robot.rotors.motor_time_constant, dtype=float)
    rotor_driven = channel in robot.loops["attitude"] or channel == robot.loops["position"][2]
    return float(tau.max()) if rotor_driven and bool(np.all(tau > 0.0)) else 0.0


@dataclass(frozen=True)
class ChannelLoop:
    """The sampled loop of one channel (module docstring).

    Attributes
    ----------
    channel, kind : str
    period : float
        The loop's period ``h``, s.
    b : float
        The plant's acceleration per unit input (:func:`plant_gain`).
    lag : float
        Actuator time constant in the plant, s.
    delay : int
        Samples of delay in the plant.
    controller : control.StateSpace
        :func:`controller_system` (inputs ``r``, ``y``; output ``u``).
    plant : control.StateSpace
        :func:`plant_system` (input ``u``, output ``y``).
    """

    channel: str
    kind: str
    period: float
    b: float
    lag: float
    delay: int
    controller: object
    plant: object

    @property
    def feedback(self):
        """``K_y``: the controller from the measurement to the command (u = K_y y with r = 0)."""
        return self.controller[0, 1]

    def loop_gain(self):
        """``L = -K_y P`` (SISO, the loop broken at the plant's input; stable closed loop when ``1 + L`` has
        no zeros outside the unit circle)."""
        import control

        return control.series(self.plant, -self.feedback)

    def sensitivity(self):
        """``S = 1 / (1 + L)``."""
        import control

        return control.feedback(1, self.loop_gain())

    def complementary(self):
        """``T = L / (1 + L)``."""
        import control

        return control.feedback(self.loop_gain(), 1)

    def closed_loop(self):
        """The closed loop from the reference ``r`` to ``[y, u]`` (python-control's interconnection of the
        plant and the two-input controller, each state once)."""
        import control

        return control.interconnect([self.plant, self.controller], inplist=["r"], outlist=["y", "u"],
                                    inputs=["r"], outputs=["y", "u"], name=f"{self.kind} {self.channel} loop")

    def poles(self) -> np.ndarray:
        """Closed-loop poles (python-control's ``feedback`` of plant and ``K_y``), sorted by modulus."""
        import control

        p = control.feedback(self.plant, self.feedback, sign=1).poles()
        return p[np.argsort(np.abs(p))]


def channel_loop(robot, gains: CascadeGains, channel: str, options: CascadeOptions | None = None,
                 lag: bool = True, delay: int = COMPUTATION_DELAY) -> ChannelLoop:
    """The sampled loop of ``channel`` of ``robot`` under ``gains`` (module docstring).

    Parameters
    ----------
    robot : Robot
    gains : CascadeGains
        Any kind's; ``gains.kind`` is the controller analysed.
    channel : str
        One of ``robot.channels``.
    options : CascadeOptions, optional
        The loop rates (default: the cascade's defaults for ``gains.kind``).
    lag : bool
        Include the actuator lag (:func:`motor_lag`).
    delay : int
        Samples of delay (default :data:`COMPUTATION_DELAY`, what the compiled loop has).
    """
    if channel not in robot.channels:
        raise GainsError(f"channel = {channel!r}: expected one of {list(robot.channels)}")
    if isinstance(delay, bool) or int(delay) != delay or delay < 0:
        raise GainsError(f"delay = {delay!r}: expected a whole number of samples >= 0")
    options = options or CascadeOptions(kind=gains.kind)
    h = options.period(channel)
    b = plant_gain(robot, channel)
    tau = motor_lag(robot, channel) if lag else 0.0
    row = gains.matrix(robot.channels)[robot.channels.index(channel)]
    told = tau if options.observer_lag and controller_kind(gains.kind).disturbance_state is not None else 0.0
    return ChannelLoop(channel=channel, kind=gains.kind, period=h, b=b, lag=tau, delay=int(delay),
                       controller=controller_system(gains.kind, row, h, b, told),
                       plant=plant_system(b, h, tau, int(delay)))


def frequency_grid(loop: ChannelLoop, n: int = 1000) -> np.ndarray:
    """Frequencies (rad/s), log-spaced from 1e-3 rad/s to just below the loop's Nyquist frequency ``pi / h``."""
    return np.logspace(-3, np.log10(np.pi / loop.period * (1 - 1e-9)), n)


def response(sys, omega) -> np.ndarray:
    """``sys(e^{j w h})`` (complex, one per frequency of ``omega``, rad/s) of a SISO discrete state space: a
    batched solve of ``(zI - A) x = B``, exact, and much faster than evaluating the system point by point."""
    A, B, C, D = (np.asarray(m, dtype=complex) for m in (sys.A, sys.B, sys.C, sys.D))
    z = np.exp(1j * np.asarray(omega, dtype=float) * sys.dt)
    if A.size == 0:
        return np.full(z.shape, D[0, 0])
    x = np.linalg.solve(z[:, None, None] * np.eye(len(A)) - A, np.broadcast_to(B, (len(z), *B.shape)))
    return (C @ x)[:, 0, 0] + D[0, 0]


def _bandwidth(T, h: float, grid: np.ndarray) -> float:
    """First frequency (rad/s) at which ``|T(e^{j w h})|`` is 3 dB below its low-frequency gain (at ``grid[0]``,
    1e-3 rad/s: a kind may keep a state it never moves, a pole at exactly ``z = 1``); inf if it never is.

    (python-control 0.10's ``bandwidth`` evaluates a discrete system at ``z = j w`` rather than on the unit
    circle, so it is bracketed on the grid and bisected here.)
    """
    from scipy.optimize import brentq

    level = abs(complex(response(T, grid[:1])[0])) * 10 ** (-3 / 20)
    gap = lambda w: abs(complex(response(T, [w])[0])) - level   # noqa: E731
    mag = np.abs(response(T, grid))
    below = np.flatnonzero(mag < level)
    if below.size == 0:
        return float("inf")
    k = int(below[0])
    if k == 0:
        return float(grid[0])
    return float(brentq(gap, grid[k - 1], grid[k], xtol=1e-12, rtol=1e-12))


def channel_margins(loop: ChannelLoop) -> dict:
    """Margins of one channel's loop (module docstring), as plain numbers for JSON.

    Returns
    -------
    dict
        ``channel``, ``kind``, ``rate_hz``, ``period_s``, ``b``, ``lag_s``, ``delay_samples``;
        ``stable`` (every closed-loop pole inside the unit circle), ``max_pole_modulus``;
        ``gain_margin_db`` (the smallest gain increase that destabilises, dB > 0; inf if none) and
        ``gain_reduction_margin_db`` (the smallest decrease, dB < 0; -inf if none), at ``phase_crossover_rad_s``;
        ``phase_margin_deg`` (the smallest over the gain crossovers) at ``gain_crossover_rad_s``;
        ``delay_margin_s``; ``sensitivity_peak`` (Ms) at ``sensitivity_peak_rad_s``;
        ``bandwidth_rad_s``, ``bandwidth_hz`` (of T).
    """
    import control

    L = loop.loop_gain()
    h = loop.period
    grid = frequency_grid(loop)
    # on the loop's exact frequency response (python-control's FRD of L on the unit circle): its "poly" method
    # goes through a transfer function whose triple pole at z = 1 loses crossings (no gain crossover found on
    # the paper's yaw loop). The FRD starts where |L| < MARGIN_RANGE: every margin lies above (a phase crossing
    # there is a gain margin of at most -80 dB), and the spline through the integrators' huge |L| below it only
    # adds spurious minima of |1 + L| for python-control to polish.
    Lw = response(L, grid)
    start = int(np.argmax(np.abs(Lw) < MARGIN_RANGE)) if np.any(np.abs(Lw) < MARGIN_RANGE) else 0
    band = np.logspace(np.log10(grid[max(0, start - 1)]), np.log10(grid[-1]), len(grid))
    fr = control.frd(response(L, band), band, smooth=True)
    gm, pm, sm, w_180, w_c, w_s = control.stability_margins(fr, returnall=True, method="frd")
    gm, pm, sm = np.atleast_1d(gm), np.atleast_1d(pm), np.atleast_1d(sm)
    w_180, w_c, w_s = np.atleast_1d(w_180), np.atleast_1d(w_c), np.atleast_1d(w_s)
    up, down = gm[gm > 1.0], gm[gm < 1.0]
    poles = loop.poles()
    out = {"channel": loop.channel, "kind": loop.kind, "rate_hz": 1.0 / h, "period_s": h, "b": loop.b,
           "lag_s": loop.lag, "delay_samples": loop.delay,
           "stable": bool(np.all(np.abs(poles) < 1.0)), "max_pole_modulus": float(np.abs(poles).max())}
    out["gain_margin_db"] = float(20 * np.log10(up.min())) if up.size else float("inf")
    out["gain_reduction_margin_db"] = float(20 * np.log10(down.max())) if down.size else float("-inf")
    out["phase_crossover_rad_s"] = [float(w) for w in w_180]
    if pm.size:
        k = int(np.argmin(pm))
        out["phase_margin_deg"], out["gain_crossover_rad_s"] = float(pm[k]), float(w_c[k])
        out["delay_margin_s"] = float(np.min(np.radians(pm) / w_c)) if np.all(pm > 0) else 0.0
    else:
        out["phase_margin_deg"], out["gain_crossover_rad_s"], out["delay_margin_s"] = (float("inf"), float("nan"),
                                                                                        float("inf"))
    # python-control's polished minima of |1 + L|, and the grid's own (a peak at the end of the band has none)
    dist = np.concatenate([sm, np.abs(1.0 + Lw)])
    at = np.concatenate([w_s, grid])
    k = int(np.argmin(dist))
    out["sensitivity_peak"], out["sensitivity_peak_rad_s"] = float(1.0 / dist[k]), float(at[k])
    bw = _bandwidth(loop.complementary(), h, grid)
    out["bandwidth_rad_s"], out["bandwidth_hz"] = bw, bw / (2 * np.pi)
    return out


def loop_margins(robot, gains: CascadeGains, options: CascadeOptions | None = None,
                 delay: int = COMPUTATION_DELAY) -> list[dict]:
    """:func:`channel_margins` of every channel of ``robot`` (in ``robot.channels`` order) under ``gains``."""
    return [channel_margins(channel_loop(robot, gains, c, options, delay=delay)) for c in robot.channels]

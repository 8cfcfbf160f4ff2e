"""The controller kinds: one registry, one file per kind.

A kind is everything the rest of the toolkit needs to know about a channel
controller of the cascade: its gain set (a frozen dataclass with units), its
default gains for a channel of bandwidth ``wc``, the three states it keeps
per channel, the constants derived from its gains for the loop's period, its
update law, and how a tuner moves its gains. :mod:`uar_pin.control.ladrc`,
:mod:`uar_pin.control.pid` and :mod:`uar_pin.control.geometric` are the kinds shipped; **adding a controller is
one file defining** ``KIND = ControllerKind(...)`` **and one line in**
:data:`_MODULES` (or, from outside the package, :func:`register_kind`). Nothing else branches on a
kind's name.

**The hub law.** By default (``hub = None``) every channel runs the kind's own ``update`` and the cascade joins
them as the paper does (the position loop's forces through Eq. 22 into thrust and tilt references, the
attitude channels' torques decoupled through the nominal inertia: :mod:`uar_pin.control.cascade`). A kind
whose law is not per channel -- the geometric SE(3) controller, which works on the rotation matrix and the
body rates -- gives a ``hub`` object instead, which replaces the hub's channels (position and attitude) in
the same slot of the cascade (:class:`HubModel` is what it is told of the robot; the protocol is written at
:attr:`ControllerKind.hub`). The arm's channels always run the kind's ``update``, and ``update`` stays the
per-channel law the hub law linearises to at hover, which is what the margins and the tuner work on.

This module imports nothing heavy, so the ``uar`` command can list the kinds
(:data:`KIND_NAMES`) before it loads CasADi.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, fields
from typing import Callable

from ..core.config import Checker
from ..core.errors import UarError

__all__ = ["GainsError", "ControllerKind", "HubModel", "KIND_NAMES", "kind_names", "register_kind", "controller_kind", "positive_gain", "POSITIVE_GAIN",
           "N_OBS", "N_GAIN", "N_DER"]

# the registry: kind name -> module that defines ``KIND`` (imported when the kind is first used)
_MODULES = {
    "ladrc": ".ladrc",
    "pid": ".pid",
    "geometric": ".geometric",
}
KIND_NAMES = tuple(_MODULES)   # the kinds shipped (the CLI's choices); kind_names() adds any registered later

N_OBS = 3    # states a kind keeps per channel (LADRC: the observer's z; PID: integral, derivative, last y)
N_GAIN = 4   # gain entries per channel (the gain set's fields, padded with zeros)
N_DER = 3    # constants derived from a channel's gains for its loop's period


class GainsError(UarError):
    """An invalid gain value or gains file; the message names file, key, value and expectation."""


POSITIVE_GAIN = "a finite number > 0"    # what every gain must be


def positive_gain(where: str, name: str, value) -> float:
    """``value`` as a float, or a :class:`GainsError` naming ``where`` + ``name`` unless finite and > 0."""
    return Checker(GainsError, "").number(f"{where}{name}", value, lo=0.0, lo_open=True, expected=POSITIVE_GAIN)


@dataclass(frozen=True)
class ControllerKind:
    """One kind of channel controller (see the module docstring).

    Attributes
    ----------
    name : str
        Registry key, as written in files (``kind = "ladrc"``).
    title : str
        For plots and reports.
    gains : type
        Frozen dataclass of one channel's gains, with ``validated(where)`` and ``vector()`` (:data:`N_GAIN`
        floats).
    units : dict
        ``{field: comment}``: the unit (and meaning) written beside each gain in gains files; ``{c}`` is
        replaced by the channel, ``{u}`` by its input's unit.
    default : callable
        ``default(wc, wo_ratio, b0) -> gains``: the built-in gains of a channel of bandwidth ``wc`` (rad/s).
    derived : callable
        ``derived(g, h) -> [N_DER expressions]``: constants of the gain row ``g`` (N_GAIN) for period ``h`` (s).
    initial : callable
        ``initial(y0, u0, g) -> [N_OBS expressions]``: states at rest at measurement ``y0`` holding input ``u0``.
    update : callable
        ``update(s, y, applied, ref, ref_dot, ref_ddot, g, d, h, u_cmd, b0_nominal) -> (s_next (N_OBS), u)``:
        one sample of the channel: states ``s``, measurement ``y``, the input applied over the last period,
        the reference and its rate and acceleration, gains ``g``, derived ``d``, the period ``h``, the last
        commanded input and the nominal ``b0`` (for feed-forward).
    tuning_keys : tuple of str
        The three factors a tuner moves per channel (``tuning.cost``).
    tuned_gains : tuple of str
        The gains those factors move (the others keep their defaults).
    factors_to_gains : callable
        ``factors_to_gains(default_gains, factors) -> gains``.
    default_factor : callable
        ``default_factor(default_gains, key) -> float``: the factor that gives the default back.
    factor_bounds : callable
        ``factor_bounds(default_gains, lo, hi) -> {gain: [lo, hi]}`` in the gains' own units.
    disturbance_state : int or None
        Which of the channel's states estimates the lumped disturbance (LADRC's ``z3``), if any.
    state_doc, gain_doc, gain_names_doc, derived_doc : str
        What the states, gain entries and derived constants are (generated C comments).
    hub : object or None
        None: the hub's channels run ``update`` and the cascade joins them (module docstring). Otherwise the
        hub law, an object with

        * ``n_state`` (int): states of its own in the controller state (``index["hub"]``);
        * ``rest(model, hover_u) -> (held, hub0)``: the inputs each channel's ``initial`` must hold at rest
          (a list, NC) given the cascade's hover inputs, and its own states at rest (``n_state``);
        * ``position(model, s, y, r, r_dot, r_ddot, g, d, u_cmd, u_in, hub) -> (states, commands, applied,
          hub_next)``: the position update (the first three dicts by channel index over ``model.pos``);
        * ``attitude(model, s, y, r, r_dot, r_ddot, g, d, u_cmd, u_in, hub, horizontal, to_channels) ->
          (states, commands, thrust, tau_B, ref_att)``: the attitude update -- states and commands by channel
          index over ``model.att``, the total thrust (N) and body torque ``tau_B`` (3, N m, body x, y, z) the
          allocation gets, the pitch and roll the desired attitude holds (rad, ``index["ref_att"]``);
          ``to_channels(tau_B)`` maps a body torque to the attitude channels' inputs as the cascade does.

        ``s``, ``g``, ``d``: every channel's states (N_OBS x NC), gain rows (N_GAIN x NC) and derived constants
        (N_DER x NC); ``u_cmd``, ``u_in``: the last commanded and applied inputs (NC); CasADi expressions.
    """

    name: str
    title: str
    gains: type
    units: dict
    default: Callable
    derived: Callable
    initial: Callable
    update: Callable
    tuning_keys: tuple
    tuned_gains: tuple
    factors_to_gains: Callable
    default_factor: Callable
    factor_bounds: Callable
    disturbance_state: int | None
    state_doc: str
    gain_doc: str
    gain_names_doc: str
    derived_doc: str
    hub: object | None = None

    def gain_fields(self) -> tuple[str, ...]:
        """The gain set's field names, in file order."""
        return tuple(f.name for f in fields(self.gains))


@dataclass(frozen=True)
class HubModel:
    """What a hub law (:attr:`ControllerKind.hub`) is told of the robot and the loops by the cascade.

    Attributes
    ----------
    pos, att : tuple of int
        Channel indices of ``x, y, z`` and of ``yaw, pitch, roll``.
    weight : float
        Nominal weight, N (``robot.nominal.weight``).
    f_total_max : float
        Largest total thrust, N.
    max_tilt : float
        Limit on the pitch and roll the position loop may ask for, rad.
    inertia : ndarray (3, 3)
        Nominal rotational inertia in body axes at hover, kg m^2 (``I_B`` of the cascade).
    b0_attitude : ndarray (3,)
        The attitude channels' nominal ``b0`` (yaw, pitch, roll), 1/(kg m^2): ``D`` of the cascade's decoupling.
    b0_nominal : ndarray (NC,)
        ``1 / M_jj`` per channel (the acceleration feed-forward's), 1/kg or 1/(kg m^2).
    h_position, h_attitude : float
        The loops' periods, s.
    """

    pos: tuple
    att: tuple
    weight: float
    f_total_max: float
    max_tilt: float
    inertia: object
    b0_attitude: object
    b0_nominal: object
    h_position: float
    h_attitude: float


def kind_names() -> tuple[str, ...]:
    """Every registered kind's name, the shipped ones first."""
    return tuple(_MODULES)


def register_kind(name: str, module: str) -> None:
    """Register the kind ``name``, defined as ``KIND`` in the importable ``module`` (absolute name)."""
    _MODULES[name] = module


def controller_kind(name, where: str = "") -> ControllerKind:
    """The registered kind ``name``; a :class:`GainsError` naming ``where`` and the known kinds otherwise."""
    if name not in _MODULES:
        known = " or ".join(repr(k) for k in _MODULES)
        raise GainsError(f"{where}kind = {name!r}: expected {known}")
    return importlib.import_module(_MODULES[name], __package__).KIND

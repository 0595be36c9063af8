"""The SymPy symbols of the robot model, named after :mod:`omni_toolbox.conventions`."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from omni_toolbox.conventions import POSE, VELOCITY, wheel_names

__all__ = ["PARAMETER_FIELDS", "RobotSymbols", "robot_symbols"]

PARAMETER_FIELDS: tuple[tuple[str, str, str], ...] = (
    # (RobotParams field, symbol name, LaTeX)
    ("mass", "M_t", "M_t"),
    ("inertia", "I_z", "I_z"),
    ("body_radius", "L", "L"),
    ("wheel_radius", "R_w", "R_w"),
    ("torque_constant", "K_t", "K_t"),
    ("back_emf_constant", "K_b", "K_b"),
    ("armature_resistance", "R_a", "R_a"),
    ("gear_ratio", "n", "n"),
)
"""Every physical parameter: its :class:`~omni_toolbox.params.RobotParams` field and its symbol.

The order is the argument order of every lambdified function in
:mod:`derivation.consistency`.
"""

_LATEX = {
    "x_dot": r"\dot{x}",
    "y_dot": r"\dot{y}",
    "theta_dot": r"\dot{\theta}",
    "x_ddot": r"\ddot{x}",
    "y_ddot": r"\ddot{y}",
    "theta_ddot": r"\ddot{\theta}",
    "F_x": "F_x",
    "F_y": "F_y",
    "f_x": "f_x",
    "f_y": "f_y",
    "tau_m": r"\tau_m",
    "omega_m": r"\omega_m",
}


@dataclass(frozen=True, slots=True)
class RobotSymbols:
    """The symbols of eqs. (1)-(9) for ``n_wheels`` wheels.

    Attributes
    ----------
    M_t, I_z, L, R_w, K_t, K_b, R_a, n : sympy.Symbol
        Mass [kg], yaw inertia [kg m^2], centre-to-wheel distance [m], wheel
        radius [m], torque constant [N m/A], back-EMF constant [V s/rad],
        armature resistance [ohm] and gear ratio [-]; all positive.
    pose, velocity, acceleration : tuple of sympy.Symbol
        ``P_w``, ``P_w'``, ``P_w''`` in the order of ``conventions.POSE``.
    voltages : tuple of sympy.Symbol
        ``U_C = [u_1, ..., u_n]``, V (eq. (9)).
    forces : tuple of sympy.Symbol
        Wheel traction forces ``f_1 ... f_n``, N (eq. (2)).
    wheel_speeds : tuple of sympy.Symbol
        Wheel angular speeds ``omega_1 ... omega_n``, rad/s (eq. (5)).
    world_force, body_force : tuple of sympy.Symbol
        ``[F_x, F_y, M]`` (world frame, eq. (1)) and ``[f_x, f_y, M]`` (body frame, eq. (2)).
    """

    M_t: sp.Symbol
    I_z: sp.Symbol
    L: sp.Symbol
    R_w: sp.Symbol
    K_t: sp.Symbol
    K_b: sp.Symbol
    R_a: sp.Symbol
    n: sp.Symbol
    pose: tuple[sp.Symbol, ...]
    velocity: tuple[sp.Symbol, ...]
    acceleration: tuple[sp.Symbol, ...]
    voltages: tuple[sp.Symbol, ...]
    forces: tuple[sp.Symbol, ...]
    wheel_speeds: tuple[sp.Symbol, ...]
    world_force: tuple[sp.Symbol, ...]
    body_force: tuple[sp.Symbol, ...]
    motor_torque: sp.Symbol
    motor_speed: sp.Symbol
    voltage: sp.Symbol
    wheel_speed: sp.Symbol
    force: sp.Symbol

    @property
    def theta(self) -> sp.Symbol:
        """The heading ``theta``, rad."""
        return self.pose[2]

    @property
    def parameters(self) -> tuple[sp.Symbol, ...]:
        """The physical parameters in the order of :data:`PARAMETER_FIELDS`."""
        return (self.M_t, self.I_z, self.L, self.R_w, self.K_t, self.K_b, self.R_a, self.n)

    @property
    def latex_names(self) -> dict[sp.Symbol, str]:
        """LaTeX for the symbols whose default rendering is poor (``x_dot`` -> ``\\dot{x}``)."""
        names: dict[sp.Symbol, str] = {}
        for symbol in (*self.velocity, *self.acceleration, *self.world_force, *self.body_force):
            if symbol.name in _LATEX:
                names[symbol] = _LATEX[symbol.name]
        names[self.motor_torque] = _LATEX["tau_m"]
        names[self.motor_speed] = _LATEX["omega_m"]
        for symbol in self.wheel_speeds:
            names[symbol] = r"\omega_{" + symbol.name.split("_")[1] + "}"
        names[self.wheel_speed] = r"\omega"
        return names


def robot_symbols(n_wheels: int) -> RobotSymbols:
    """The symbols for a robot with ``n_wheels`` wheels (positive parameters, real states)."""
    positive = {"positive": True}
    params = {name: sp.Symbol(name, **positive) for _, name, _ in PARAMETER_FIELDS}
    indices = range(1, n_wheels + 1)
    return RobotSymbols(
        **params,
        pose=tuple(sp.Symbol(name, real=True) for name in POSE),
        velocity=tuple(sp.Symbol(name, real=True) for name in VELOCITY),
        acceleration=tuple(sp.Symbol(f"{name}_ddot", real=True) for name in POSE),
        voltages=tuple(sp.Symbol(name, real=True) for name in wheel_names(n_wheels)),
        forces=tuple(sp.Symbol(f"f_{i}", real=True) for i in indices),
        wheel_speeds=tuple(sp.Symbol(f"omega_{i}", real=True) for i in indices),
        world_force=tuple(sp.Symbol(name, real=True) for name in ("F_x", "F_y", "M")),
        body_force=tuple(sp.Symbol(name, real=True) for name in ("f_x", "f_y", "M")),
        motor_torque=sp.Symbol("tau_m", real=True),
        motor_speed=sp.Symbol("omega_m", real=True),
        voltage=sp.Symbol("u", real=True),
        wheel_speed=sp.Symbol("omega", real=True),
        force=sp.Symbol("f", real=True),
    )

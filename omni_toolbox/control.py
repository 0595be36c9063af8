"""Controllers for step-by-step use: ISMC, PID, classical SMC and super-twisting, one interface.

Each controller evaluates the CasADi law of :mod:`omni_toolbox.laws` (the one
definition also compiled into the simulator and exported to C), compiled to C
by :mod:`omni_toolbox.compiled`, on a batch of ``B`` robots in one call; all
arrays have a leading batch axis (a single robot is ``B = 1``, and 1-D inputs
are accepted). The controller state (integrals and
stored initial error terms) is an explicit array, :attr:`Controller.state`,
shape ``(B, laws.state_size(kind))``.

Two ways to use them:

* stateful: ``reset(pose, velocity, reference)`` then
  ``step(t, pose, velocity, p_des, p_des_dot, p_des_ddot)`` every ``T_s``;
* pure: :meth:`Controller.initial_state` and :meth:`Controller.advance`, which
  take and return the state.

The default sample period is 1 ms (1 kHz, as on the paper's DSP), from
:meth:`omni_toolbox.gains.Gains.default`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, ClassVar

import numpy as np
import numpy.typing as npt

from omni_toolbox import controllers, laws
from omni_toolbox.compiled import Stepper, compile_stepper
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.signals import CONTROLLER_INPUT_LAYOUT, controller_output_layout

if TYPE_CHECKING:
    import casadi

__all__ = [
    "ISMC",
    "PID",
    "ControlOutput",
    "Controller",
    "SlidingMode",
    "SuperTwisting",
    "make_controller",
]

Array = npt.NDArray[np.float64]

_MAPPED_SIZES = 8  # batch sizes whose mapped reset function a controller keeps


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """What one controller step returns, each with a leading batch axis ``B``.

    Attributes
    ----------
    voltage : (B, n)  wheel voltages ``U_C``, V, saturated at the robot's limit.
    e : (B, 3)        ``P_des - P_w`` (eq. (30)).
    e_dot : (B, 3)    ``P_des' - P_w'``.
    s : (B, 3)        sliding variable (ISMC and STA eq. (49), SMC) or ``int e`` (PID).
    u : (B, 3)        outer-loop acceleration ``U`` (eq. (33)) as commanded.
    """

    voltage: Array
    e: Array
    e_dot: Array
    s: Array
    u: Array


def _rows(value: npt.ArrayLike, width: int, name: str) -> Array:
    array = np.asarray(value, dtype=float)
    if array.ndim == 1:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != width:
        raise ParameterError(
            f"{name} must have shape ({width},) or (B, {width}), got {array.shape}"
        )
    return array


class Controller:
    """A batch of controllers of one kind (:data:`kind`) with explicit state.

    Parameters
    ----------
    robot : RobotParams
        The **nominal** robot of eq. (35).
    gains : Gains, optional
        Default :meth:`Gains.default` (1 kHz).
    smc_lambda : 3 floats, optional
        Classical-SMC slope, 1/s (default ``sqrt(K_p)``).
    anti_windup : bool
        Back-calculation anti-windup on the integral states (see :mod:`omni_toolbox.laws`).
    """

    kind: ClassVar[laws.LawKind]

    def __init__(
        self,
        robot: RobotParams,
        gains: Gains | None = None,
        *,
        smc_lambda: Sequence[float] | None = None,
        anti_windup: bool = True,
    ) -> None:
        self.robot = robot
        self.gains = Gains.default() if gains is None else gains
        self.parameters = laws.law_parameters(robot, self.gains, smc_lambda=smc_lambda)
        self._stepper = _compiled_law(self.kind, tuple(robot.wheel_angles), anti_windup)
        self._init = laws.parametric_initial_state_function(self.kind)
        self._maps: dict[int, casadi.Function] = {}
        self.state: Array | None = None

    @property
    def sample_time(self) -> float:
        """The controller period ``T_s``, s."""
        return self.gains.sample_time

    def _mapped_init(self, batch: int) -> casadi.Function:
        if batch not in self._maps:
            if len(self._maps) >= _MAPPED_SIZES:  # keep the memory of a controller bounded
                self._maps.pop(next(iter(self._maps)))
            self._maps[batch] = self._init.map(batch)
        return self._maps[batch]

    def initial_state(
        self, pose: npt.ArrayLike, velocity: npt.ArrayLike, reference: npt.ArrayLike
    ) -> Array:
        """The state at reset from the initial measurement and reference ``(B, 9)``.

        For ISMC it stores ``K_d e(0) + e'(0)`` so that ``s(0) = 0`` (eq. (22)).
        """
        pose, velocity = _rows(pose, 3, "pose"), _rows(velocity, 3, "velocity")
        reference = _rows(reference, 9, "reference")
        batch = max(len(pose), len(velocity), len(reference))
        pose, velocity, reference = (
            np.broadcast_to(a, (batch, a.shape[1])) for a in (pose, velocity, reference)
        )
        p = np.broadcast_to(self.parameters[:, None], (len(self.parameters), batch))
        (x0,) = self._mapped_init(batch).call([pose.T, velocity.T, reference.T, p])
        return np.asarray(x0, dtype=float).reshape(-1, batch).T.copy()

    def advance(
        self,
        state: npt.ArrayLike,
        pose: npt.ArrayLike,
        velocity: npt.ArrayLike,
        reference: npt.ArrayLike,
    ) -> tuple[ControlOutput, Array]:
        """One sample: ``(output, next state)`` from state, measurement and reference ``(B, 9)``."""
        n_state = laws.state_size(self.kind)
        state = _rows(state, n_state, "state")
        pose, velocity = _rows(pose, 3, "pose"), _rows(velocity, 3, "velocity")
        reference = _rows(reference, 9, "reference")
        batch = max(len(state), len(pose), len(velocity), len(reference))
        arrays = [
            np.broadcast_to(a, (batch, a.shape[1])) for a in (state, pose, velocity, reference)
        ]
        signals = CONTROLLER_INPUT_LAYOUT.pack(
            {"pose": arrays[1], "velocity": arrays[2], "ref": arrays[3]}
        )[:, None, :]  # one sample per run
        p = np.broadcast_to(self.parameters, (batch, len(self.parameters)))
        x_next, y = self._stepper.run(arrays[0], signals, p)
        out = controller_output_layout(self.robot.n_wheels).split(y[:, 0, :])
        result = ControlOutput(
            voltage=out["voltage"].copy(),
            e=out["e"].copy(),
            e_dot=out["e_dot"].copy(),
            s=out["s"].copy(),
            u=out["U"].copy(),
        )
        return result, x_next

    def reset(self, pose: npt.ArrayLike, velocity: npt.ArrayLike, reference: npt.ArrayLike) -> None:
        """Start from the initial measurement and the reference ``[P_des, P_des', P_des'']``."""
        self.state = self.initial_state(pose, velocity, reference)

    def step(
        self,
        t: float,
        pose: npt.ArrayLike,
        velocity: npt.ArrayLike,
        p_des: npt.ArrayLike,
        p_des_dot: npt.ArrayLike,
        p_des_ddot: npt.ArrayLike,
    ) -> ControlOutput:
        """One sample at time ``t`` (s): the voltages and the internal signals; advances the state.

        The laws are time-invariant; ``t`` is part of the interface for
        controllers that are not.

        Raises
        ------
        ParameterError
            If :meth:`reset` has not been called.
        """
        if self.state is None:
            raise ParameterError(f"{type(self).__name__}.step called before reset()")
        reference = np.concatenate(
            [
                _rows(p_des, 3, "p_des"),
                _rows(p_des_dot, 3, "p_des_dot"),
                _rows(p_des_ddot, 3, "p_des_ddot"),
            ],
            axis=1,
        )
        output, self.state = self.advance(self.state, pose, velocity, reference)
        return output


class ISMC(Controller):
    """Integral sliding mode control, eqs. (47)-(52)."""

    kind = controllers.ISMC.name


class PID(Controller):
    """PID with exact linearisation, eqs. (36)-(37)."""

    kind = controllers.PID.name


class SlidingMode(Controller):
    """Classical sliding mode, ``s = e' + lambda e``: has a reaching phase."""

    kind = controllers.SMC.name


class SuperTwisting(Controller):
    """Levant's super-twisting algorithm on the ISMC's sliding variable (eq. (49)).

    ``U = -K_p e - K_d e' - k_1 |s|^(1/2) sgn(s) + v``, ``v' = -k_2 sgn(s)``, with
    ``k_1, k_2`` from ``rho`` and ``K_p`` by Levant's rule (:func:`omni_toolbox.laws.levant_gains`;
    :data:`omni_toolbox.controllers.STA`).
    """

    kind = controllers.STA.name


@lru_cache(maxsize=16)
def _compiled_law(
    kind: laws.LawKind, wheel_angles: tuple[float, ...], anti_windup: bool
) -> Stepper:
    """The law as a compiled one-sample stepper: ``(x, [pose, velocity, ref], p) -> (x_next, y)``.

    ``y = [voltage (n), s, e, e_dot, U]``. Compiled once per law structure and cached
    (:mod:`omni_toolbox.compiled`); a batch of ``B`` controllers is one C call.
    """
    import casadi as ca

    law = laws.parametric_law_function(kind, wheel_angles, anti_windup=anti_windup)
    x = ca.SX.sym("x", laws.state_size(kind))
    signals = ca.SX.sym("signals", CONTROLLER_INPUT_LAYOUT.size)
    p = ca.SX.sym("p", len(laws.LAW_PARAMETERS))
    given = CONTROLLER_INPUT_LAYOUT.split(signals)
    values = law(x, given["pose"], given["velocity"], given["ref"], p)
    outputs = dict(zip(laws.LAW_OUTPUTS, values, strict=True))
    layout = controller_output_layout(len(wheel_angles))
    step = ca.Function(
        f"law_{kind}_{len(wheel_angles)}",
        [x, signals, p],
        [outputs["x_next"], ca.vertcat(*(outputs[name] for name in layout.names))],
    )
    return compile_stepper(step)


_CLASSES: dict[str, type[Controller]] = {
    cls.kind: cls for cls in (ISMC, PID, SlidingMode, SuperTwisting)
}


def make_controller(
    kind: laws.LawKind,
    robot: RobotParams,
    gains: Gains | None = None,
    *,
    smc_lambda: Sequence[float] | None = None,
    anti_windup: bool = True,
) -> Controller:
    """The controller of ``kind``, a name of :data:`omni_toolbox.controllers.CONTROLLERS`."""
    controllers.controller(kind)  # one error naming the controllers there are
    return _CLASSES[kind](robot, gains, smc_lambda=smc_lambda, anti_windup=anti_windup)

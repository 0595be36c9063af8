"""The gains record :class:`Gains`: what ``tune`` writes and ``simulate``, ``export`` read.

Per axis (order ``conventions.AXES``): the PD gains ``K_p, K_d`` of eq. (47),
the switching gain ``rho`` and boundary layer ``Phi`` of eq. (52), and the PID
gains ``K_p, K_i, K_d`` of eq. (36); plus the sample time, and as provenance
the spec, the uncertainty and the robot they were designed for.

Default gains (:meth:`Gains.default`), used until ``omni-toolbox tune`` is run:

* PD at ``omega_n = 10 rad/s``, ``zeta = 1``: ``K_p = omega_n^2 = 100``,
  ``K_d = 2 zeta omega_n = 20`` on every axis.
* PID of the same bandwidth: closed-loop characteristic polynomial
  ``(p + omega_n)(p^2 + 2 zeta omega_n p + omega_n^2) = (p + 10)^3``, hence
  ``K_d = 30``, ``K_p = 300``, ``K_i = 1000``.
* ``rho`` bounds the matched perturbation (eq. (51)); the default is 2 m/s^2
  on x and y and 20 rad/s^2 on theta, a generous bound for the default robot
  with about 20 % parameter error on the paper's references.
* ``Phi`` from the sampled-data rule of :data:`DEFAULT_KAPPA`:
  ``T_s rho / Phi = kappa = 0.1``, so ``Phi = 10 T_s rho``.

Certification (written by ``tune``): ``certified`` is True when the design's
certificate holds (``|s| <= Phi`` and the error bound for every plant of the
uncertainty box and every load within its bounds, on the design scenarios from
their initial poses, because no wheel needs more than the voltage limit),
False when ``tune`` was told to write gains whose certificate does not hold
(``--allow-saturation``), and None when nothing is claimed (the defaults, and a
file of them the tool wrote and sealed). ``certificate`` is the one-line statement
or reason, e.g. ``"not certified: the drives saturate (wheel 2 needs 31 V of 24 V ...)"``.

Every file :meth:`Gains.to_toml` writes also carries a ``seal`` beside them: the
digest of the gains, robot, uncertainty box and loads, scenarios, sample time,
the claim itself and the tool's version (:mod:`omni_toolbox.certificate_seal`).
:meth:`Gains.from_dict` reads a file whose seal is missing or does not match as
``certified = False`` with the reason
``"the certificate does not match the gains/robot it was issued for (...)"``
(or, for a file with neither seal nor claim, ``"the file carries no sealed
certificate ..."``): an edited claim (``certified = true`` over other gains),
edited gains or deleted certificate lines claim nothing the tool did not compute.

Sanity, on construction: every gain finite and positive (``rho``, ``Phi`` may
be 0); ``rho >= delta`` where the ``[spec]`` table records the
``delta`` it was sized from (eq. (51)), and ``rho > 0`` on every axis the
recorded ``[uncertainty]`` perturbs; the ``[robot]`` and ``[uncertainty]``
tables valid robot and uncertainty specs. On reading a file, also against its own
``sample_time``: the continuous PD and PID closed loops slower than the Nyquist
frequency ``pi / T_s`` (:data:`NYQUIST`) and the boundary layer
``T_s rho / Phi < 2`` (unstable at any timing otherwise, see
:data:`DEFAULT_KAPPA`). Errors name the table and the key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from omni_toolbox.certificate_seal import SEAL_KEY, check_seal, seal
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import InputFileError, ParameterError, ParameterTypeError
from omni_toolbox.params import RobotParams
from omni_toolbox.tomlio import read_toml
from omni_toolbox.uncertainty import RELATIVE_PARAMETERS, UncertaintySpec

__all__ = ["DEFAULT_KAPPA", "NYQUIST", "AxisGains", "Gains"]

DEFAULT_KAPPA = 0.1
"""Default ``kappa = T_s rho / Phi`` of the boundary layer of eq. (52).

Which ``kappa`` is stable depends on the timing. Inside the layer
``s' = -(rho/Phi) s + d``; sampled at ``T_s`` *without* computation delay it is
``s_{k+1} = (1 - kappa) s_k``, stable for ``kappa < 2``. *With one sample of
delay* (the state measured at sample ``k`` acts at ``k + 1``) it is
``s_{k+1} = s_k - kappa s_{k-1}``, stable for ``kappa < 1`` and free of ringing
for ``kappa <= 1/4``. The design (``design.plant``, ``design.bounds``) analyses
the loop as a controller runs it on a DSP, with the delay, so ``kappa < 1`` is
the rule it enforces; the simulator applies each voltage in the sample it was
computed in (no delay), for which the rule is conservative. 0.1 leaves room for
the input-gain ratio of an uncertain plant, which multiplies ``kappa``. Proofs:
``derivation.ismc.prove_sampled_boundary_layer`` (no delay) and
``prove_delayed_boundary_layer`` (delay); enforced by ``design.bounds``.
"""

_DEFAULT_RHO = (2.0, 2.0, 20.0)

NYQUIST = math.pi
"""Closed-loop poles of the PD and the PID must lie within ``NYQUIST / T_s`` rad/s."""

_UNITS = ("m/s^2", "m/s^2", "rad/s^2")
_SCALARS = (bool, int, float, str)


def _check_gain(name: str, value: object, *, allow_zero: bool = False) -> float:
    unit = " s" if name == "sample_time" else ""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterTypeError(
            f"{name} must be a real number{unit}, got {value!r} of type {type(value).__name__}"
        )
    number = float(value)
    bad = not math.isfinite(number) or number < 0.0 or (number == 0.0 and not allow_zero)
    if bad:
        expected = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} must be a finite number {expected}{unit}, got {value!r}")
    return number


def _fastest_pole(coefficients: list[float]) -> float:
    """Largest ``|p|`` of the polynomial's roots, rad/s."""
    return float(np.max(np.abs(np.roots(coefficients))))


def _check_rate(axis_name: str, axis: AxisGains, sample_time: float) -> None:
    """The rate rules of the module docstring for one axis (a file's own ``sample_time``)."""
    limit = NYQUIST / sample_time
    where = f"[{axis_name}]"
    loops = (
        ("kp, kd", "PD", [1.0, axis.kd, axis.kp]),
        ("kp_pid, ki_pid, kd_pid", "PID", [1.0, axis.kd_pid, axis.kp_pid, axis.ki_pid]),
    )
    for keys, name, polynomial in loops:
        with np.errstate(all="ignore"):
            fastest = _fastest_pole(polynomial)
        if not fastest <= limit:
            raise ParameterError(
                f"{where} {keys}: the {name} closed loop has a pole at {fastest:.4g} rad/s, above "
                f"the Nyquist frequency {limit:.4g} rad/s of sample_time {sample_time:g} s; "
                "lower the gains or raise the sample rate"
            )
    if axis.phi > 0.0 and not sample_time * axis.rho / axis.phi < 2.0:
        raise ParameterError(
            f"{where} rho, phi: T_s rho / Phi = {sample_time * axis.rho / axis.phi:.4g} must be "
            "< 2 (the sampled boundary layer is unstable at any timing); widen phi"
        )


def _check_delta(axis_name: str, axis: AxisGains, spec: Mapping[str, Any]) -> None:
    """``rho >= delta`` where ``[spec]`` records the ``delta`` it was sized from (eq. (51))."""
    where = f"[{axis_name}]"
    delta = spec.get("delta")
    if isinstance(delta, list) and len(delta) == len(AXES):
        index = AXES.index(axis_name)
        recorded = delta[index]
        if isinstance(recorded, int | float) and axis.rho < float(recorded) * (1.0 - 1e-12):
            raise ParameterError(
                f"{where} rho {axis.rho:.6g} {_UNITS[index]} is below the delta "
                f"{float(recorded):.6g} {_UNITS[index]} recorded in [spec]: eq. (51) needs "
                "rho > delta"
            )


_ACTS_ON = {
    "mass": ("x", "y"),
    "inertia": ("theta",),
    "torque_constant": ("x", "y", "theta"),
    "armature_resistance": ("x", "y", "theta"),
    "wheel_radius": ("x", "y", "theta"),
}
"""The axes whose ``alpha``, ``beta`` or ``h`` (eq. (9)) each relative error changes.

Eq. (9): the mass scales ``H``, ``A_w`` and ``B_w`` of x and y only, the inertia those
of theta only; the motor constants and the wheel radius scale every axis. The design's
``delta`` is zero on an axis exactly when none of its errors or loads is nonzero
(``tests/design`` checks this map against the box corners of the design).
"""


def _uncertain(box: UncertaintySpec, axis_name: str) -> bool:
    """Whether the box perturbs ``axis_name``: a model error acting on it, or its load."""
    model_error = any(
        getattr(box, name) > 0.0 for name in RELATIVE_PARAMETERS if axis_name in _ACTS_ON[name]
    )
    load = box.torque if axis_name == "theta" else box.force
    return model_error or load > 0.0


def _check_spec_values(spec: Mapping[str, Any]) -> None:
    """``[spec]`` holds flat TOML values: numbers, strings, booleans and lists of them."""
    for key, value in spec.items():
        items = value if isinstance(value, list) else [value]
        if not isinstance(key, str) or not all(isinstance(v, _SCALARS) for v in items):
            raise InputFileError(
                f"[spec] {key}: must be a number, a string, a boolean or a list of them, "
                f"got {value!r}"
            )
        numbers = [v for v in items if isinstance(v, float)]
        if not all(math.isfinite(v) for v in numbers):
            raise InputFileError(f"[spec] {key}: must be finite, got {value!r}")


@dataclass(frozen=True, slots=True)
class AxisGains:
    """Gains of one axis of the decoupled error dynamics (eqs. (34), (46)).

    Parameters
    ----------
    kp, kd : float
        PD gains of eq. (47), ``K_p`` in 1/s^2 and ``K_d`` in 1/s; both > 0.
    rho : float
        Switching gain of eqs. (50)-(52), in m/s^2 (x, y) or rad/s^2 (theta); >= 0.
    phi : float
        Boundary-layer width ``Phi`` of eq. (52), in the units of ``s``
        (m/s or rad/s); 0 means the discontinuous ``sgn`` of eq. (50).
    kp_pid, ki_pid, kd_pid : float
        PID gains of eq. (36): 1/s^2, 1/s^3, 1/s; all > 0.
    """

    kp: float
    kd: float
    rho: float
    phi: float
    kp_pid: float
    ki_pid: float
    kd_pid: float

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "kp_pid", "ki_pid", "kd_pid"):
            object.__setattr__(self, name, _check_gain(name, getattr(self, name)))
        for name in ("rho", "phi"):
            object.__setattr__(self, name, _check_gain(name, getattr(self, name), allow_zero=True))

    @property
    def equivalent_pid(self) -> tuple[float, float, float]:
        """``(K_p, K_i, K_d)`` of the ISMC inside the boundary layer (docs/paper_equations.md).

        ``K_d + rho/Phi`` on ``e'``, ``K_p + rho K_d / Phi`` on ``e`` and
        ``rho K_p / Phi`` on ``int e``. Infinite when ``Phi = 0`` (pure sgn).
        """
        if self.phi == 0.0:
            return (math.inf, math.inf, math.inf)
        ratio = self.rho / self.phi
        return (self.kp + ratio * self.kd, ratio * self.kp, self.kd + ratio)


@dataclass(frozen=True, slots=True)
class Gains:
    """Gains for the three axes ``x, y, theta`` at one sample time.

    Parameters
    ----------
    sample_time : float
        Controller sample period ``T_s``, s.
    axes : tuple of 3 AxisGains
        In the order of ``conventions.AXES``.
    robot : RobotParams or None
        The nominal robot the gains were designed for (provenance).
    spec : dict
        The design spec (provenance; free-form, flat TOML values).
    uncertainty : dict
        The uncertainty spec the bounds cover (provenance); validated as an
        :class:`~omni_toolbox.uncertainty.UncertaintySpec` when not empty.
    certified : bool or None
        Whether the design's certificate holds (module docstring); None: unknown.
    certificate : str
        One line: what is certified, or why not (module docstring); "" when unknown.
    """

    sample_time: float
    axes: tuple[AxisGains, AxisGains, AxisGains]
    robot: RobotParams | None = None
    spec: Mapping[str, Any] = field(default_factory=dict)
    uncertainty: Mapping[str, Any] = field(default_factory=dict)
    certified: bool | None = None
    certificate: str = ""

    def __post_init__(self) -> None:
        t_s = _check_gain("sample_time", self.sample_time)
        object.__setattr__(self, "sample_time", t_s)
        if len(self.axes) != len(AXES) or not all(isinstance(a, AxisGains) for a in self.axes):
            raise ParameterTypeError(f"axes must be 3 AxisGains (x, y, theta), got {self.axes!r}")
        object.__setattr__(self, "axes", tuple(self.axes))
        if not isinstance(self.spec, Mapping) or not isinstance(self.uncertainty, Mapping):
            raise ParameterTypeError("spec and uncertainty must be mappings (TOML tables)")
        object.__setattr__(self, "spec", dict(self.spec))
        object.__setattr__(self, "uncertainty", dict(self.uncertainty))
        if self.robot is not None and not isinstance(self.robot, RobotParams):
            raise ParameterTypeError(f"robot must be a RobotParams or None, got {self.robot!r}")
        if self.certified is not None and not isinstance(self.certified, bool):
            raise ParameterTypeError(
                f"certified must be true or false, got {self.certified!r} of type "
                f"{type(self.certified).__name__}"
            )
        if not isinstance(self.certificate, str) or "\n" in self.certificate:
            raise ParameterTypeError(
                f"certificate must be one line of text, got {self.certificate!r}"
            )
        _check_spec_values(self.spec)
        box = (
            UncertaintySpec.from_mapping(self.uncertainty, source="[uncertainty]")
            if self.uncertainty
            else None
        )
        for axis_name, axis in zip(AXES, self.axes, strict=True):
            _check_delta(axis_name, axis, self.spec)
            if box is not None and axis.rho == 0.0 and _uncertain(box, axis_name):
                raise ParameterError(
                    f"[{axis_name}] rho must be > 0: the [uncertainty] table records errors "
                    "on this axis that eq. (51) must cover (rho > delta > 0)"
                )

    @classmethod
    def default(cls, sample_time: float = 1e-3, robot: RobotParams | None = None) -> Gains:
        """The documented default gains (module docstring), at ``sample_time`` s."""
        axes = tuple(
            AxisGains(
                kp=100.0,
                kd=20.0,
                rho=rho,
                phi=sample_time * rho / DEFAULT_KAPPA,
                kp_pid=300.0,
                ki_pid=1000.0,
                kd_pid=30.0,
            )
            for rho in _DEFAULT_RHO
        )
        spec = {"method": "default", "omega_n": 10.0, "zeta": 1.0, "kappa": DEFAULT_KAPPA}
        return cls(sample_time=sample_time, axes=axes, robot=robot, spec=spec)  # type: ignore[arg-type]

    def column(self, name: str) -> tuple[float, float, float]:
        """One gain over the axes, e.g. ``gains.column("kp") -> (K_px, K_py, K_ptheta)``."""
        return tuple(getattr(axis, name) for axis in self.axes)

    # -- TOML ----------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """A TOML-ready mapping: ``sample_time``, the claim and its seal, axes, provenance.

        The ``seal`` (:func:`omni_toolbox.certificate_seal.seal`) is the digest of
        everything else in the mapping; :meth:`from_dict` checks it.
        """
        data = self._unsealed()
        sealed = {"sample_time": data.pop("sample_time")}
        for key in ("certified", "certificate"):
            if key in data:
                sealed[key] = data.pop(key)
        sealed[SEAL_KEY] = seal({**sealed, **data})
        return {**sealed, **data}

    def _unsealed(self) -> dict[str, Any]:
        """:meth:`to_dict` without the seal: what the seal is the digest of."""
        data: dict[str, Any] = {"sample_time": self.sample_time}
        if self.certified is not None:
            data["certified"] = self.certified
        if self.certificate:
            data["certificate"] = self.certificate
        for axis_name, axis in zip(AXES, self.axes, strict=True):
            data[axis_name] = {
                name: getattr(axis, name)
                for name in ("kp", "kd", "rho", "phi", "kp_pid", "ki_pid", "kd_pid")
            }
        if self.spec:
            data["spec"] = dict(self.spec)
        if self.uncertainty:
            data["uncertainty"] = dict(self.uncertainty)
        if self.robot is not None:
            data["robot"] = self.robot.to_dict()
        return data

    def to_toml(self, path: str | Path) -> None:
        """Write the gains to ``path``; :meth:`from_toml` reads them back exactly."""
        import tomli_w

        header = "# omni-toolbox gains (eqs. (36), (47)-(52)); SI units, per axis x, y, theta.\n"
        Path(path).write_text(header + tomli_w.dumps(self.to_dict()))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "gains") -> Gains:
        """Inverse of :meth:`to_dict`; unknown or missing keys are errors naming the key.

        A seal that is missing or does not match the rest of ``data`` makes the
        gains not certified, with the reason (module docstring).
        """
        allowed = {"sample_time", "spec", "uncertainty", "robot", "certified", "certificate"}
        allowed |= {SEAL_KEY, *AXES}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise InputFileError(
                f"{source}: unknown key {unknown[0]!r}; expected {', '.join(sorted(allowed))}"
            )
        for key in ("sample_time", *AXES):
            if key not in data:
                raise InputFileError(f"{source}: missing key {key!r}")
        names = [f.name for f in fields(AxisGains)]
        axes = []
        for axis_name in AXES:
            table = data[axis_name]
            if not isinstance(table, Mapping):
                raise InputFileError(f"{source}: [{axis_name}] must be a table of gains")
            extra = sorted(set(table) - set(names))
            if extra:
                raise InputFileError(
                    f"{source}: unknown key {extra[0]!r} in [{axis_name}]; expected "
                    f"{', '.join(names)}"
                )
            absent = [name for name in names if name not in table]
            if absent:
                raise InputFileError(f"{source}: missing key {absent[0]!r} in [{axis_name}]")
            try:
                axes.append(AxisGains(**table))
            except (ParameterError, ParameterTypeError) as error:
                raise type(error)(f"{source}: [{axis_name}] {error}") from None
        robot = data.get("robot")
        for table in ("robot", "spec", "uncertainty"):
            if table in data and not isinstance(data[table], Mapping):
                raise InputFileError(f"{source}: [{table}] must be a table")
        # The [robot] table names itself (and the file) in its own messages.
        parsed = (
            None if robot is None else RobotParams.from_mapping(robot, source=f"{source}: [robot]")
        )
        try:
            gains = cls(
                sample_time=data["sample_time"],
                axes=tuple(axes),  # type: ignore[arg-type]
                robot=parsed,
                spec=data.get("spec", {}),
                uncertainty=data.get("uncertainty", {}),
                certified=data.get("certified"),
                certificate=data.get("certificate", ""),
            )
            # A file's gains must suit its own sample time; a simulation at another
            # rate re-times them (and says so) without this check.
            for axis_name, axis in zip(AXES, gains.axes, strict=True):
                _check_rate(axis_name, axis, gains.sample_time)
        except (ParameterError, ParameterTypeError, InputFileError) as error:
            raise type(error)(f"{source}: {error}") from None
        untied = check_seal(gains._unsealed(), data.get(SEAL_KEY))
        if untied is not None:
            # The claim is not the tool's for these contents: nothing is certified.
            return replace(gains, certified=False, certificate=f"not certified: {untied}")
        return gains

    @classmethod
    def from_toml(cls, path: str | Path) -> Gains:
        """Read a gains file written by :meth:`to_toml` or ``omni-toolbox tune``."""
        data = read_toml(path, what="gains file")
        return cls.from_dict(data, source=str(path))

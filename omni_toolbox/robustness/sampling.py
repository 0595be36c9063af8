"""The samples of a robustness campaign: plants, loads and initial poses drawn from the box.

Each sample draws, independently and uniformly:

* every uncertain robot parameter in ``nominal * [1 - err, 1 + err]`` (the box
  of :class:`~omni_toolbox.uncertainty.UncertaintySpec`; the back-EMF constant
  moves with the torque constant by the same factor, one physical constant in
  SI units, as in ``UncertaintySpec.perturb``);
* a constant world-frame load (eq. (1)): a planar force uniform over the disc
  ``|[F_x, F_y]| <= force`` and a moment uniform in ``[-torque, torque]``;
* an initial pose: the scenario's, offset uniformly by up to
  :data:`DEFAULT_POSE_SPREAD` (2 cm, 2 cm, 2 deg); the robot starts at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Final

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import ParameterError
from omni_toolbox.params import RobotArrays, RobotParams, stack_params
from omni_toolbox.robustness.budget import check_samples_fit
from omni_toolbox.scenarios import Scenario

if TYPE_CHECKING:
    from omni_toolbox.uncertainty import UncertaintySpec

__all__ = ["DEFAULT_POSE_SPREAD", "SAMPLED_PARAMETERS", "CampaignSamples", "sample_campaign"]

Array = npt.NDArray[np.float64]

DEFAULT_POSE_SPREAD: Final = (0.02, 0.02, math.radians(2.0))
"""Largest offset of the initial pose from the scenario's, per axis (m, m, rad)."""

SAMPLED_PARAMETERS: Final = (
    "mass",
    "inertia",
    "torque_constant",
    "armature_resistance",
    "wheel_radius",
)
"""The robot parameters a campaign draws (the relative errors of the box)."""


@dataclass(frozen=True)
class CampaignSamples:
    """The sampled plants, loads and initial poses; every array has a leading axis ``B``."""

    factors: dict[str, Array]
    """Per uncertain parameter, true / nominal, shape (B,)."""
    loads: Array
    """Constant world load ``[F_x, F_y, M]``, N, N, N m, shape (B, 3)."""
    initial_poses: Array
    """Shape (B, 3), m, m, rad."""

    @property
    def size(self) -> int:
        """Number of samples ``B``."""
        return int(self.initial_poses.shape[0])

    def plants(
        self, robot: RobotParams, indices: slice | npt.NDArray[np.intp] = slice(None)
    ) -> RobotArrays:
        """The true robots of the selected samples, as a :class:`RobotArrays` batch."""
        count = self.initial_poses[indices].shape[0]
        base = stack_params([robot])
        columns = {f.name: np.repeat(getattr(base, f.name), count, axis=0) for f in fields(base)}
        for name, factor in self.factors.items():
            columns[name] = columns[name] * factor[indices]
        # K_t and K_b are one physical constant in SI units: they move together.
        columns["back_emf_constant"] = (
            columns["back_emf_constant"] * self.factors["torque_constant"][indices]
        )
        return RobotArrays(**columns)


def sample_campaign(
    uncertainty: UncertaintySpec,
    scenario: Scenario,
    *,
    samples: int,
    seed: int = 0,
    pose_spread: tuple[float, float, float] = DEFAULT_POSE_SPREAD,
) -> CampaignSamples:
    """Draw ``samples`` plants, loads and initial poses (module docstring), reproducibly.

    Raises
    ------
    ParameterError
        A bad ``samples`` or ``seed``.
    WorkLimitError
        If the samples would not fit in memory (:mod:`omni_toolbox.robustness.budget`).
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ParameterError(f"samples must be a whole number >= 1, got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"seed must be a whole number >= 0, got {seed!r}")
    check_samples_fit(samples)
    rng = np.random.default_rng(seed)
    factors = {
        name: 1.0 + getattr(uncertainty, name) * rng.uniform(-1.0, 1.0, samples)
        for name in SAMPLED_PARAMETERS
    }
    radius = uncertainty.force * np.sqrt(rng.uniform(0.0, 1.0, samples))
    angle = rng.uniform(-math.pi, math.pi, samples)
    moment = uncertainty.torque * rng.uniform(-1.0, 1.0, samples)
    loads = np.stack([radius * np.cos(angle), radius * np.sin(angle), moment], axis=1)
    offsets = rng.uniform(-1.0, 1.0, (samples, 3)) * np.asarray(pose_spread)
    return CampaignSamples(
        factors=factors, loads=loads, initial_poses=np.asarray(scenario.initial_pose) + offsets
    )

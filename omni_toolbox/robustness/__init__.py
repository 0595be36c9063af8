"""Monte Carlo robustness campaign: sample the uncertainty box, simulate in batch, summarise.

One concept per module:

* :mod:`~omni_toolbox.robustness.sampling`: the plants, loads and initial
  poses drawn from the box (:func:`sample_campaign`);
* :mod:`~omni_toolbox.robustness.campaign`: the samples simulated in chunks on
  an executor (:func:`run_campaign`);
* :mod:`~omni_toolbox.robustness.results`: the per-sample outcomes, whether
  they meet the designed bound, and their summary (:class:`CampaignResult`,
  :func:`summary`, :func:`summary_table`);
* :mod:`~omni_toolbox.robustness.figures`: their histograms (:func:`plot_histograms`).

Which bound the design guarantees depends on how ``delta`` was bounded
(``design.tune``, ``--bound``): the voltage bound (what ``auto`` takes, unless
its velocity fixed point diverges) covers every voltage within the limit, so
``|s| <= Phi`` holds for saturated samples too; the boundary-layer bound
assumes the loop stays linear and starts on the reference, and a sample that
saturates (the paper's initial errors saturate the default robot's drives for
a few tens of ms) can leave the layer. Either way a saturated run's error can
exceed ``||h||_1 Phi`` while ``|s|`` stays small (the anti-windup changes the
integral that ``s`` measures), which is why a sample must meet both; the
campaign shows how often it does.
"""

from __future__ import annotations

from omni_toolbox.robustness.campaign import run_campaign
from omni_toolbox.robustness.figures import plot_histograms
from omni_toolbox.robustness.results import CampaignResult, summary, summary_table
from omni_toolbox.robustness.sampling import DEFAULT_POSE_SPREAD, CampaignSamples, sample_campaign

__all__ = [
    "DEFAULT_POSE_SPREAD",
    "CampaignResult",
    "CampaignSamples",
    "plot_histograms",
    "run_campaign",
    "sample_campaign",
    "summary",
    "summary_table",
]

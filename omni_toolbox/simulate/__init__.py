"""Sampled-data closed-loop simulation: controller at ``T_s``, plant of eq. (9) by RK4.

One sample ``k`` of the closed loop (:func:`closed_loop_function`) is:

1. sensing (:mod:`omni_toolbox.sensing`) of the true plant state at ``t_k``;
2. the control law (:mod:`omni_toolbox.laws`) on the measurement and ``P_des(t_k)``;
3. the plant of eq. (9) (:mod:`omni_toolbox.plant`) with the **true** parameters
   (which may differ from the controller's nominal ones), the voltage held over
   ``[t_k, t_k + T_s)`` (ZOH) and clipped at the true robot's limit, world loads
   and wheel friction (:mod:`omni_toolbox.disturbances`), integrated by one
   classical RK4 step of length ``T_s`` (``substeps`` RK4 steps if asked).

The step is a CasADi SX function, compiled to C with a batched time loop by
:mod:`omni_toolbox.compiled`; gains, parameters, disturbances and the initial
state are inputs, so one compiled library serves every run of a structure
(law kind, sensing kind, wheel layout). The plant state is
``[P_w, P_w', phi]``: pose, velocity (``conventions.STATE``) and the wheel
angles ``phi`` (rad, for the encoders). The robot starts at rest.

Modules: :mod:`~omni_toolbox.simulate.closed_loop` (one sample, compiled),
:mod:`~omni_toolbox.simulate.batch` (running it), :mod:`~omni_toolbox.simulate.results`
(results and CSV). Vector orders: :mod:`omni_toolbox.signals`.
"""

from __future__ import annotations

from omni_toolbox.plant import PLANT_PARAMETERS, plant_parameters
from omni_toolbox.plant import derivative_function as plant_function
from omni_toolbox.simulate.batch import (
    Disturbances,
    boundary_layer_ratio,
    simulate,
    simulate_batch,
)
from omni_toolbox.simulate.closed_loop import IDEAL, Structure, closed_loop_function
from omni_toolbox.simulate.results import CSV_COLUMNS, BatchResults, Results, write_csv

__all__ = [
    "CSV_COLUMNS",
    "IDEAL",
    "PLANT_PARAMETERS",
    "BatchResults",
    "Disturbances",
    "Results",
    "Structure",
    "boundary_layer_ratio",
    "closed_loop_function",
    "plant_function",
    "plant_parameters",
    "simulate",
    "simulate_batch",
    "write_csv",
]

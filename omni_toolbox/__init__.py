"""omni-toolbox: integral sliding mode control design for omnidirectional mobile robots.

The runtime package: robot parameters, the NumPy model of eqs. (1)-(9),
reference trajectories, controllers, the sampled-data simulator and CasADi
generation of C code. Importing it stays light: it does not import SymPy,
CasADi or python-control (those load with the modules that need them).
"""

from __future__ import annotations

# First, before NumPy loads: the command line's signal handlers (installed only when this
# process is the omni-toolbox program; a library import gets none), so that Ctrl-C or
# SIGTERM during the imports gives one line and 130/143 (omni_toolbox._startup).
import omni_toolbox._startup  # noqa: F401
from omni_toolbox.params import RobotArrays, RobotParams, stack_params

__all__ = ["RobotArrays", "RobotParams", "__version__", "stack_params"]

__version__ = "0.1.0"

"""The simulation engine: one loop for one run and for a lockstep batch of runs.

- :mod:`.checks`: the one argument check (:func:`check_run`), before any work;
- :mod:`.plant`: the simulated arm (:class:`Plant`) and its step, ``pin.aba`` for one run or
  ``pin.abaInParallel`` for a batch;
- :mod:`.sensing` and :mod:`.actuation`: what the controller measures (:class:`Sensing`) and
  what the plant receives (:class:`Actuation`), off by default; :func:`loop_lag`, the part of
  them the default gains are made for;
- :mod:`.integrators`: RK4 and semi-implicit Euler by name (:data:`INTEGRATORS`);
- :mod:`.kernels`: the controllers' side, one controller or a batch's;
- :mod:`.recording`: the records, snapshots, divergence checks and results;
- :mod:`.loop`: the loop (:func:`execute`).

:func:`rbfnn.simulate` and :func:`rbfnn.batch.simulate_batch` are its two entries.
"""

from __future__ import annotations

from .actuation import Actuation
from .checks import RunSetup, check_run
from .integrators import INTEGRATORS
from .loop import execute
from .plant import Plant, friction_torque, torque_limits
from .profiles import loop_lag
from .sensing import Sensing

__all__ = [
    "RunSetup",
    "check_run",
    "execute",
    "INTEGRATORS",
    "Plant",
    "Sensing",
    "Actuation",
    "loop_lag",
    "friction_torque",
    "torque_limits",
]

"""GSR-Bench: run any policy on the 180 frozen tasks (or a folder of BDDL tasks) and tabulate it.

The tasks are :mod:`gsr_sym.tasks`, the environment :mod:`gsr_sym.env`, the policies
:mod:`gsr_sym.policy`; this package is the runner (:mod:`gsr_sym.bench.runner`), the planners'
baselines and the LIBERO runs.  The names below are re-exported from those layers so that
``bench.make("sod-easy-00")`` keeps working.

>>> from gsr_sym import bench
>>> env = bench.make("sod-easy-00")
>>> obs, info = env.reset(seed=0)
>>> obs["instruction"]
'Pick up all cubes that have the same color as the box and put them inside the box.'
"""

from __future__ import annotations

from gsr_sym.env import make, make_all
from gsr_sym.tasks import (CELLS, LEVELS, SEEDS_PER_CELL, SUITES, Task, UnknownCell, generate, optimal_lengths,
                           select_cells, task_id, task_ids)

__all__ = ["CELLS", "LEVELS", "SEEDS_PER_CELL", "SUITES", "Task", "UnknownCell", "generate", "make", "make_all",
           "optimal_lengths", "select_cells", "task_id", "task_ids"]

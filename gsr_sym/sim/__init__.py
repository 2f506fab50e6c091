"""Physics execution: GSR-Bench scenes in pybullet, the paper's Algorithms 1 and 2.

Only this package imports pybullet and OMPL, and only inside the submodules
that need them, so ``import gsr_sym.sim`` stays cheap.  The pieces:

- :mod:`gsr_sym.sim.world`: scene graph -> pybullet world (Panda, bodies, URDFs)
- :mod:`gsr_sym.sim.extract`: world -> scene graph (Algorithm 1)
- :mod:`gsr_sym.sim.motion`: IK, collision checks, straight-line / OMPL RRT* motions
- :mod:`gsr_sym.sim.skills`: one meta-skill per domain action, as typed waypoints
- :mod:`gsr_sym.sim.engine`: the Action Execution Engine (Algorithm 2) and its log
- :mod:`gsr_sym.sim.run`: a plan file end to end (verify, execute, compare ΔSG, frames)
"""

from __future__ import annotations

from gsr_sym.sim.errors import SimError, SimUnavailable, require_sim

__all__ = ["SimError", "SimUnavailable", "require_sim"]

"""gsr-sym: scene graphs, PDDL meta-skills and a fast symbolic verifier for embodied reasoning.

The import graph is one-way (docs/architecture.md): the core (scene graph -> pddl ->
compile -> verify) -> planning -> bddl -> tasks -> sim -> env -> policy -> (bench, data,
rewards) -> train -> cli, checked by import-linter in the tests.  Nothing imported here loads
unified-planning, torch or pybullet.
"""

from gsr_sym import scene_graph
from gsr_sym.actions import Command, Parsed, ParseStatus, parse_reply
from gsr_sym.compile import Problem, compile_graph
from gsr_sym.delta import Delta, diff
from gsr_sym.errors import (CompileError, GoalError, GsrError, PDDLError, PlanFormatError, SceneGraphError,
                            TaxonomyError)
from gsr_sym.plan_file import PlanFile, load_plan
from gsr_sym.render import render
from gsr_sym.resources import resolve_domain
from gsr_sym.scene_graph import SceneGraph
from gsr_sym.verify import ErrorKind, PlanReport, StepReport, Verifier, verify_plan

__version__ = "0.1.0"

__all__ = [
    "Command", "CompileError", "Delta", "ErrorKind", "GoalError", "GsrError", "PDDLError", "Parsed", "ParseStatus",
    "PlanFile", "PlanFormatError", "PlanReport", "Problem", "SceneGraph", "SceneGraphError", "StepReport",
    "TaxonomyError", "Verifier", "compile_graph", "diff", "load_plan", "parse_reply", "render", "resolve_domain",
    "scene_graph", "verify_plan", "__version__",
]

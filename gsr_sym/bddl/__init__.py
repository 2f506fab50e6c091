"""BDDL (LIBERO's and BEHAVIOR's task language) to gsr-sym scene graphs and plan files.

``read_bddl(path)`` parses a file (:mod:`gsr_sym.bddl.reader`), ``import_task(task, domain="household")``
maps it onto a domain through the table beside it (``domains/household.bddl.json``, or
``domains/gsr.bddl.json`` for ``"gsr"``; :mod:`gsr_sym.bddl.importer`), and
``gsr-sym import FILE.bddl`` writes the scene graph, the plan file and the import report
(:mod:`gsr_sym.cli.imports`).
"""

from gsr_sym.bddl.importer import MAX_EXPANSION, Dropped, Imported, Mapped, WeakenedGoal, import_task
from gsr_sym.bddl.reader import BddlTask, Declared, Region, parse_bddl, read_bddl
from gsr_sym.bddl.sexpr import BddlError

__all__ = ["MAX_EXPANSION", "BddlError", "BddlTask", "Declared", "Dropped", "Imported", "Mapped", "Region",
           "WeakenedGoal", "import_task", "parse_bddl", "read_bddl"]

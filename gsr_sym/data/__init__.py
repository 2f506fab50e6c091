"""The Manip-Cognition data engine: verifier-labelled training data from GSR-Bench scenes.

Every label comes from the planner (Fast Downward) and the verifier, and the whole set is
regenerable from a seed.  See docs/data.md.

>>> from gsr_sym.data import SetPlan, run, check_folder   # doctest: +SKIP
"""

from gsr_sym.data.check import CheckReport, check_folder
from gsr_sym.data.generate import GENERATOR_VERSION, SAMPLES_PER_SCENE, scene_samples, split_of
from gsr_sym.data.samples import KINDS, compute, recheck
from gsr_sym.data.shards import SetPlan, finalize, make_shard, pending, run

__all__ = ["CheckReport", "GENERATOR_VERSION", "KINDS", "SAMPLES_PER_SCENE", "SetPlan", "check_folder", "compute",
           "finalize", "make_shard", "pending", "recheck", "run", "scene_samples", "split_of"]

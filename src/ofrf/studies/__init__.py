"""Studies: a model, an excitation, named designs and a list of steps, run by ``ofrf run`` into a folder
of cached steps with a manifest and an HTML report.

The step kinds are registered spec classes (:func:`step_kinds`); each checks
itself against the study's model before anything runs and computes itself
into its own folder. The thesis's chapters 2, 3 and 4 are ordinary study
files; :func:`reproduce_thesis` runs them and sets every published number
beside ours.
"""

from .base import CheckContext, RunContext, StepOutcome, StepSpec, Writer, md_table, register
from .reproduce import reproduce_thesis, thesis_studies
from .runner import RunResult, StepRecord, run_step, run_study, step_key
from .study import LoadedStep, LoadedStudy, Study, load_study, step_kinds

__all__ = [
    "CheckContext", "LoadedStep", "LoadedStudy", "RunContext", "RunResult", "StepOutcome", "StepRecord", "StepSpec",
    "Study", "Writer", "load_study", "md_table", "register", "reproduce_thesis", "run_step",
    "run_study", "step_key", "step_kinds", "thesis_studies",
]

"""Design studies: a base scenario run over a grid of parameter values (and steps and
algorithms) through the batch layer (:mod:`master.engine.batch`), one tidy table, a
summary and plots.

* :mod:`.spec`: the study file, checked before anything runs (:func:`load_study`), and
  the run request of each point;
* :mod:`.table`: the incremental ``study.csv`` (and Parquet);
* :mod:`.report`: ``study.md`` and the plots;
* :mod:`.driver`: :func:`study` with :class:`StudyOptions`.

What a system adds (metrics, verdicts, a workspace map) is a
:class:`master.engine.batch.Profile`.
"""
from master.engine.study.driver import StudyOptions, study
from master.engine.study.spec import Study, StudyError, load_study

__all__ = ["Study", "StudyError", "StudyOptions", "load_study", "study"]

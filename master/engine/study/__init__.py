"""Parameter studies: a base scenario run over a grid of parameter values (and steps and
algorithms) on dask.distributed, one tidy table, a summary and plots.

* :mod:`.spec`: the study file, checked before anything runs (:func:`load_study`);
* :mod:`.cluster`: :class:`TaskRunner`, independent tasks on a LocalCluster or an existing
  scheduler (also the sweep's executor);
* :mod:`.runs`: one run on a worker, its metrics and status (:func:`run_point`);
* :mod:`.table`: the incremental ``study.csv`` (and Parquet);
* :mod:`.report`: ``study.md`` and the plots;
* :mod:`.profile`: what a system adds (named metrics, verdicts, a workspace map);
* :mod:`.run`: :func:`study` with :class:`StudyOptions`.
"""
from master.engine.study.cluster import TaskRunner
from master.engine.study.profile import Metric, StudyProfile, Verdict
from master.engine.study.run import StudyOptions, study
from master.engine.study.spec import Study, StudyError, load_study

__all__ = ["Metric", "Study", "StudyError", "StudyOptions", "StudyProfile", "TaskRunner", "Verdict", "load_study",
           "study"]

"""The generic FMI 2.0 and 3.0 co-simulation engine: it knows FMUs and scenarios, not the Endo AM system.

Layers, each importing only those below it:

* :mod:`.fmi` (FMI 2.0 and 3.0 layer over fmpy: model descriptions, instances, typed errors) and
  :mod:`.units_of_measure` (unit conversion between connected variables);
* :mod:`.scenario` (files, composition, checks, the frozen objects);
* :mod:`.system` (instances and the exchange banks), :mod:`.algorithms` (how units advance
  over a step), :mod:`.execution` (the FMI call order and the step loop);
* :mod:`.results` (the results files: the one reader and writer), :mod:`.observers`
  (everything a run writes or shows), :mod:`.plotting` (figure helpers);
* :mod:`.request` (a run request) and :mod:`.loading` (the one loader of a request, for
  YAML, SSP and single-FMU scenarios), :mod:`.ssp` (SSP 1.0 import and export);
* :mod:`.batch` (lists of runs on dask.distributed: one runner, one worker, one row
  schema, one profile type), :mod:`.study` (design studies over parameter grids),
  :mod:`.sweep` (the step-size sweep, a preset of the batch layer).
"""

"""The Endo AM co-simulation master, in three layers that import one way:

* :mod:`master.cli`: the ``master`` command, the composition root (nothing imports it);
* :mod:`master.endo_am`: the Endo AM study (reference model, metrics, figures, paper
  cases, sweep profile); it uses the engine and the units;
* :mod:`master.engine`: the generic FMI co-simulation engine; it imports neither the study
  nor the units.

See docs/master.md.
"""

"""The step-size sweep of one scenario, a preset of the batch layer: :func:`sweep` with
:class:`SweepOptions` (:mod:`.preset`: axes step x algorithm, one task per pair),
comparison maths in :mod:`.compare`, tables and plots in :mod:`.report`; what a system
adds (presets, compared outputs, a reference) is a :class:`master.engine.batch.Profile`."""
from master.engine.sweep.preset import SweepOptions, sweep, variant_task

__all__ = ["SweepOptions", "sweep", "variant_task"]

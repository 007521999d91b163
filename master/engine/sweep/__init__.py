"""Step-size and algorithm sweeps of one scenario: :func:`sweep` with :class:`SweepOptions`,
runs in :mod:`.jobs`, comparison in :mod:`.compare`, tables and plots in :mod:`.report`,
and what a study adds in a :class:`Profile` (:mod:`.profile`)."""
from master.engine.sweep.jobs import Variant, load_variant, new_row
from master.engine.sweep.profile import Profile
from master.engine.sweep.run import SweepOptions, sweep

__all__ = ["Profile", "SweepOptions", "Variant", "load_variant", "new_row", "sweep"]

"""Physics of the Endo AM parts (plain Python, SI units) and their thin FMU adapters.

Physics modules (no FMI in them): ``coupling``, ``extruder``, ``flow_controller``,
``arm`` and ``path``. Adapters: ``*_fmu.py``, built into ``fmus/<unit>.fmu`` by
``python -m units.build`` (or ``master build``).
"""

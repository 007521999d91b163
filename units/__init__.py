"""Physics of the Endo AM parts (plain Python, SI units) and their thin FMU adapters.

Physics modules (no FMI in them): ``coupling``, ``extruder``, ``flow_controller``,
``sensor``, ``compensator``, ``path`` and the arm's ``arm_parameters``,
``arm_kinematics`` and ``arm_dynamics``; ``fmu_parameters`` maps an FMU's parameter
values onto their parameter dataclasses. Adapters: ``*_fmu.py`` (on ``adapter_base``,
which states the paper's DefaultExperiment); C twins: ``c_twins/``. Which units are
built, and how, is ``catalogue`` (with ``twin_constants``); ``master build`` builds them
with the FMU kit (``fmukit``) into ``fmus/<unit>.fmu``.
"""

"""Build FMI 2.0 co-simulation FMUs from Python adapters (pythonfmu) and FMI 2.0 and 3.0
ones from C.

Generic: the kit knows no project; a project describes its FMUs in a
:class:`fmukit.catalogue.Catalogue` and hands it to :func:`fmukit.build.build`.

* :mod:`fmukit.slave`: :class:`~fmukit.slave.UnitSlave`, the base class of an adapter,
  and :class:`~fmukit.slave.Port`, its variable declarations (the only module an FMU
  runs; packed into every Python FMU);
* :mod:`fmukit.pack`: the pythonfmu packer (the adapter's import closure under per-build
  names, the source hash);
* :mod:`fmukit.model_description`: what the packer adds to pythonfmu's
  modelDescription.xml (units, ModelStructure);
* :mod:`fmukit.python_host`: the Python-host shim that lets a Python FMU load in hosts
  that are not Python;
* :mod:`fmukit.c_slave`: the generic FMI 2.0 and 3.0 slaves of FMUs written in C
  (``c/cfmu.h``, ``c/fmi2_slave.c``, ``c/fmi3_slave.c``) and the generator of their
  variable table;
* :mod:`fmukit.twins`: C twins of Python adapters (same variables, physics in C), as
  FMI 2.0 and FMI 3.0 FMUs; :mod:`fmukit.me_description`: the model-exchange interface an
  FMI 2.0 twin offers from the same binary;
* :mod:`fmukit.catalogue`, :mod:`fmukit.build`: a project's FMUs, built into a folder.

This file imports nothing: every Python FMU packs it.
"""

"""The ``master`` command: the composition root (nothing imports it).

One module per command (``run``, ``validate``, ``info``, ``build``, ``reference``, ``sweep``,
``export-ssp``, ``paper-cases``), each with ``NAME``, ``HELP``, ``add_arguments(parser)``
and ``handle(args) -> exit code``; :mod:`.common` holds the exit codes and the shared
arguments; :mod:`.main` lists the commands.
"""

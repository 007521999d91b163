"""FMI 2.0 co-simulation master on fmpy: scenario files, algorithms, results, plots, CLI.

Modules: fmi (FMU layer), scenario (YAML -> checked frozen objects), system (instances and
exchange banks), algorithms (registry: jacobi, gauss-seidel, ...), execution (call order
and loop), observers (CSV, JSON report, progress), plots, cli. See docs/master.md.
"""

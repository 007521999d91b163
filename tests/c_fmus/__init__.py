"""C test FMUs built on the fly with units.cfmu (shared by the C-FMU tests and the master's)."""
from __future__ import annotations

from pathlib import Path

from units.cfmu import build_c_fmu

HERE = Path(__file__).resolve().parent


def build_integrator(dest_dir: Path) -> Path:
    """Build the integrator test FMU (input u [m/s], output x [m], parameters x0 [m], k [1];
    x(t+h) = x(t) + k h u for u held over the step) into dest_dir/integrator.fmu."""
    return build_c_fmu("integrator", [HERE / "integrator.c"], HERE / "integrator.xml",
                       Path(dest_dir) / "integrator.fmu")

"""The master's model-exchange units against fmpy's simulate_fmu as the independent host
(its own CVODE loop and event handling), on the ME test FMUs compiled in the test, FMI 2.0
and 3.0."""
from __future__ import annotations

import fmpy
import numpy as np
import pytest

from tests.engine.test_model_exchange import me_fmus, write  # noqa: F401 - fixture
from tests.helpers import run_recorded
from tests.helpers.me_fmus import build_me3_fmu

CASES = [  # FMU, parameters, recorded outputs, stop time [s]
    ("me2_ball", {"e": 0.8}, ["h", "v"], 2.0),
    ("me2_dahlquist", {"k": -3.0}, ["x"], 2.0),
    ("me2_step", {"t_step": 0.55}, ["x", "y"], 1.5),
    ("me2_vdp", {"mu": 1.0}, ["x0", "x1"], 5.0),   # the Reference FMUs' VanDerPol and Stair models
    ("me2_stair", {}, ["x", "counter"], 3.5),
]
RTOL = 1e-8


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name, parameters, outputs, stop", CASES, ids=[c[0] for c in CASES])
def test_the_master_agrees_with_fmpy(me_fmus, tmp_path, name, parameters, outputs, stop, version):  # noqa: F811
    h = 0.05
    fmu = me_fmus[name] if version == 2 else build_me3_fmu(name, tmp_path / "fmi3")
    path = write(tmp_path, {"u": {"fmu": str(fmu), "parameters": parameters, "tolerance": RTOL}}, stop, h,
                 [f"u.{o}" for o in outputs])
    _, _, ours = run_recorded(path)
    theirs = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", start_time=0.0, stop_time=stop,
                               output_interval=h, relative_tolerance=RTOL, start_values=parameters,
                               output=outputs, solver="CVode")
    # fmpy records an event's time twice (before and after): compare at the output grid
    grid = ours["time"]
    for o in outputs:
        keep = np.isclose(theirs["time"][:, None], grid[None, :], rtol=0, atol=1e-12).any(axis=1)
        t_theirs, y_theirs = theirs["time"][keep], theirs[o][keep]
        _, last = np.unique(t_theirs[::-1], return_index=True)  # the value after an event at a grid point
        y_at = y_theirs[::-1][last]
        assert len(y_at) == len(grid)
        # two CVODE runs to 1e-8 with different restarts: within 1e-6 of each other
        assert np.max(np.abs(ours[f"u.{o}"] - y_at)) < 1e-6, o


@pytest.mark.parametrize("version", [2, 3])
def test_the_stair_counts_whole_seconds_at_its_time_events(me_fmus, tmp_path, version):  # noqa: F811
    """counter(t) = 1 + floor(t), stepping at the time events t = 1, 2, 3 s exactly; its
    integral x(t) = t + sum over the whole seconds k <= t of (t - k)."""
    fmu = me_fmus["me2_stair"] if version == 2 else build_me3_fmu("me2_stair", tmp_path / "fmi3")
    path = write(tmp_path, {"u": {"fmu": str(fmu), "tolerance": 1e-10}}, 3.5, 0.25, ["u.x", "u.counter"])
    _, _, ours = run_recorded(path)
    t = ours["time"]
    whole = np.floor(t + 1e-9)
    assert np.array_equal(ours["u.counter"], 1.0 + whole)
    exact = t + np.array([sum(ti - k for k in range(1, int(w) + 1)) for ti, w in zip(t, whole)])
    assert np.allclose(ours["u.x"], exact, rtol=1e-8, atol=1e-10)


def test_van_der_pol_against_an_independent_integration(me_fmus, tmp_path):  # noqa: F811
    """x0' = x1, x1' = mu (1 - x0^2) x1 - x0 from (2, 0), integrated by scipy's DOP853 to
    1e-11: the model and the master's CVODE to within 1e-6."""
    from scipy.integrate import solve_ivp
    mu = 1.5
    path = write(tmp_path, {"u": {"fmu": str(me_fmus["me2_vdp"]), "parameters": {"mu": mu}, "tolerance": 1e-9}},
                 6.0, 0.1, ["u.x0", "u.x1"])
    _, _, ours = run_recorded(path)
    t = ours["time"]
    exact = solve_ivp(lambda _, x: [x[1], mu * (1 - x[0] ** 2) * x[1] - x[0]], (0.0, 6.0), [2.0, 0.0],
                      method="DOP853", t_eval=t, rtol=1e-11, atol=1e-13).y
    assert np.max(np.abs(ours["u.x0"] - exact[0])) < 1e-6 and np.max(np.abs(ours["u.x1"] - exact[1])) < 1e-6

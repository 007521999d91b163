"""The integrator options of model-exchange units (``solver``, ``atol``): the explicit
Dormand-Prince 5(4) (master/engine/fmi/rk45.py) against exp(k t) and the bouncing ball's
closed-form bounce times, the same events as CVODE; the absolute tolerance reaching both
solvers; unknown solvers and options on co-simulation units refused naming the key."""
from __future__ import annotations

import math

import numpy as np
import pytest

from master.engine.fmi.rk45 import DormandPrinceSolver
from master.engine.outcome import RunStatus
from master.engine.scenario import ScenarioError
from tests.engine.test_model_exchange import E, bounce_times, write
from tests.helpers import run_recorded
from tests.helpers.me_fmus import build_me2_fmus


@pytest.fixture(scope="module")
def me_fmus(tmp_path_factory):
    return build_me2_fmus(tmp_path_factory.mktemp("me_fmus"))


# -- the pure solver on Python callbacks ------------------------------------------------------
class Ode:
    """y' = f(t, y) and event indicators g(t, y) behind the (pointer, length) callbacks."""

    def __init__(self, f, y0, g=None, nz=0):
        self.f, self.g, self.y, self.t = f, g, np.array(y0, dtype=float), 0.0
        self.nz = nz

    def solver(self, rtol, atol=None):
        view = lambda p, n: np.ctypeslib.as_array(p, (n,))  # noqa: E731
        return DormandPrinceSolver(
            nx=len(self.y), nz=self.nz, get_x=lambda p, n: view(p, n).__setitem__(slice(None), self.y),
            set_x=lambda p, n: self.y.__setitem__(slice(None), view(p, n)),
            get_dx=lambda p, n: view(p, n).__setitem__(slice(None), self.f(self.t, self.y)),
            get_z=lambda p, n: view(p, n).__setitem__(slice(None), self.g(self.t, self.y)),
            get_nominals=lambda p, n: view(p, n).__setitem__(slice(None), 1.0),
            set_time=lambda t: setattr(self, "t", t), startTime=0.0, relativeTolerance=rtol, absoluteTolerance=atol)


@pytest.mark.parametrize("rtol", [1e-6, 1e-10])
def test_dormand_prince_follows_exp_lambda_t_to_its_tolerance(rtol):
    lam = -1.5
    ode = Ode(lambda t, y: lam * y, [1.0])
    solver = ode.solver(rtol)
    errors = []
    for t in np.linspace(0.25, 4.0, 16):
        event, _, reached = solver.step(solver.t, t)
        assert not event and reached == t
        errors.append(abs(ode.y[0] - math.exp(lam * t)))
    assert 0.0 < max(errors) < 20 * rtol
    # order 5: the work for a 1e4 times tighter tolerance grows by about 10^(4/5)
    assert solver.stats["steps"] > 0


def test_dormand_prince_converges_at_order_five_in_its_step():
    """Fixed steps (tolerance so loose that none is rejected, steps bounded by the targets):
    the error of y' = -y at t = 1 falls by 2^5 per halving of the step."""
    errors = []
    for n in (8, 16, 32):
        ode = Ode(lambda t, y: -y, [1.0])
        solver = ode.solver(1.0, atol=1e3)
        for k in range(1, n + 1):
            solver.h = 1.0 / n
            solver.step(solver.t, k / n)
        errors.append(abs(ode.y[0] - math.exp(-1.0)))
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(4.7 < p < 5.3 for p in orders), (errors, orders)


def test_dormand_prince_stops_on_the_crossed_side_of_a_state_event():
    ode = Ode(lambda t, y: np.array([y[1], -9.81]), [1.0, 0.0], g=lambda t, y: np.array([y[0]]), nz=1)
    solver = ode.solver(1e-10)
    event, roots, t = solver.step(0.0, 2.0)
    assert event and list(roots) == [1]
    assert t == pytest.approx(math.sqrt(2 / 9.81), abs=1e-12)
    assert ode.y[0] <= 0.0 and ode.y[0] > -1e-11


# -- through the master -----------------------------------------------------------------------
def test_the_bouncing_ball_bounces_at_its_closed_form_times_with_rk45(me_fmus, tmp_path):
    path = write(tmp_path, {"b": {"fmu": str(me_fmus["me2_ball"]), "tolerance": 1e-9, "solver": "rk45"}}, 2.0, 0.1,
                 ["b.h", "b.bounces", "b.t_bounce"])
    result, report, cols = run_recorded(path)
    assert result.status == RunStatus.OK
    seen = sorted(set(cols["b.t_bounce"]) - {-1.0})
    assert np.allclose(seen, bounce_times(4), rtol=0, atol=1e-7)
    assert cols["b.bounces"][-1] == 4
    assert report["units"]["b"]["interface"] == "model-exchange" and report["units"]["b"]["solver"] == "rk45"
    t4, v4 = bounce_times(4)[3], E ** 4 * 9.81 * bounce_times(1)[0]
    assert cols["b.h"][-1] == pytest.approx(v4 * (2.0 - t4) - 9.81 * (2.0 - t4) ** 2 / 2, abs=1e-7)


@pytest.mark.parametrize("solver", ["cvode", "rk45"])
def test_the_absolute_tolerance_reaches_the_solver(me_fmus, tmp_path, solver):
    """x' = -x to t = 12 (x = 6e-6): with atol 1e-2 the error control stops caring once x
    is below it, the relative error at the end is large; with atol 1e-14 it stays small."""
    relative = {}
    for atol in (1e-2, 1e-14):
        folder = tmp_path / f"{atol:g}"
        folder.mkdir()
        path = write(folder, {"d": {"fmu": str(me_fmus["me2_dahlquist"]), "tolerance": 1e-6, "atol": atol}},
                     12.0, 12.0, ["d.x"], solver=solver)
        result, _, cols = run_recorded(path)
        assert result.status == RunStatus.OK
        relative[atol] = abs(cols["d.x"][-1] / math.exp(-12.0) - 1.0)
    assert relative[1e-14] < 1e-4 < relative[1e-2]


def test_an_unknown_solver_is_refused_naming_the_key(me_fmus, tmp_path):
    path = write(tmp_path, {"d": {"fmu": str(me_fmus["me2_dahlquist"]), "solver": "euler"}}, 1.0, 0.1, ["d.x"])
    with pytest.raises(ScenarioError) as err:
        run_recorded(path)
    assert "units.d.solver" in str(err.value) and "euler" in str(err.value) and "rk45" in str(err.value)


def test_integrator_options_on_a_cosimulation_unit_are_refused(fmu_dir, tmp_path):
    """The coupling twin offers both interfaces; without interface: model-exchange it runs as
    co-simulation, and its own solver steps it."""
    path = write(tmp_path, {"u": {"fmu": str(fmu_dir / "coupling_c.fmu"), "atol": 1e-8, "solver": "rk45"}},
                 1.0, 0.1, [])
    with pytest.raises(ScenarioError) as err:
        run_recorded(path)
    text = str(err.value)
    assert "units.u.atol" in text and "units.u.solver" in text and "co-simulation" in text


def test_one_integration_takes_one_solver(me_fmus, tmp_path):
    units = {"m1": {"fmu": str(me_fmus["me2_mass"]), "solver": "rk45"}, "m2": {"fmu": str(me_fmus["me2_mass"])}}
    path = write(tmp_path, units, 1.0, 0.1, ["m1.x"], ["m1.x -> m2.x_other", "m2.x -> m1.x_other"],
                 algorithm="monolithic")
    with pytest.raises(ScenarioError) as err:
        run_recorded(path)
    assert "solver" in str(err.value) and "cvode" in str(err.value) and "rk45" in str(err.value)


def _group(folder, me_fmus, group, m1=None):
    from tests.engine.test_model_exchange import two_mass

    folder.mkdir()
    path = two_mass(folder, me_fmus, 0.5, model_exchange_groups={"g": group})
    if m1 is not None:  # a member's own solver
        import yaml
        data = yaml.safe_load(path.read_text())
        data["units"]["m1"].update(m1)
        path.write_text(yaml.safe_dump(data))
    return path


def test_a_group_takes_its_own_solver_and_absolute_tolerance(me_fmus, tmp_path):
    """Two masses in one group (no coupling error: the analytic solution): the group's own
    solver settles members that differ; its own atol (1e-1, on nominals 1) loosens the
    integration far beyond the members' tolerance."""
    from tests.engine.test_model_exchange import two_mass_exact

    with pytest.raises(ScenarioError, match="model_exchange_groups"):
        run_recorded(_group(tmp_path / "mixed", me_fmus, ["m1", "m2"], m1={"solver": "rk45"}))
    errors = {}
    for label, atol in (("tight", None), ("loose", 1e-1)):
        group = {"units": ["m1", "m2"], "solver": "rk45", **({"atol": atol} if atol else {})}
        result, _, cols = run_recorded(_group(tmp_path / label, me_fmus, group, m1={"solver": "rk45"}))
        assert result.status == RunStatus.OK
        x1, _ = two_mass_exact(cols["time"])
        errors[label] = np.max(np.abs(cols["m1.x"] - x1))
    assert errors["tight"] < 1e-7 < errors["loose"]
    with pytest.raises(ScenarioError, match="model_exchange_groups.g.solver"):
        run_recorded(_group(tmp_path / "unknown", me_fmus, {"units": ["m1", "m2"], "solver": "euler"}))

"""Coupling algorithms on two masses split across two FMUs, against the exact solution.

Each FMU integrates its own mass exactly for held inputs, so every error is coupling
error. Expected orders come from the theory of the schemes (zero-order hold: 1; linear
extrapolation or interpolated strong coupling: 2); the Jacobi stability limit comes from
the eigenvalues of the co-simulation's linear step map, built here analytically.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from master.engine.scenario import ScenarioError
from tests.helpers.two_mass_harness import run_two_mass
from tests.helpers.fmus.two_mass import TwoMassParameters, exact_solution, held_step, system_matrices

P = TwoMassParameters()
STEPS = (0.008, 0.004, 0.002, 0.001)
STOP = 0.64


@pytest.fixture(scope="module")
def fmus(study_fmus):
    return study_fmus


def max_error(t, x):
    return float(np.max(np.abs(x - exact_solution(t, P)[:, [0, 2]])))


def observed_order(fmus, tmp_path, algorithm, **options):
    errors = []
    for h in STEPS:
        t, x, result = run_two_mass(fmus["mass"], tmp_path, algorithm, h, STOP, P, **options)
        assert result.status == "ok", result.failure
        errors.append(max_error(t, x))
    slope = np.polyfit(np.log(STEPS), np.log(errors), 1)[0]
    return slope, errors


@pytest.mark.parametrize("algorithm, options, order", [
    ("jacobi", {}, 1),
    ("gauss-seidel", {}, 1),
    ("jacobi-extrapolated", {"extrapolation": 1}, 2),
    ("jacobi-extrapolated", {"extrapolation": 2}, 2),
    ("gauss-seidel-extrapolated", {"extrapolation": 1}, 2),
    ("strong", {"method": "newton", "hold": "mean"}, 2),
    ("strong", {"method": "fixed_point", "relaxation": "aitken", "hold": "mean"}, 2),
    ("strong", {"method": "newton", "hold": "end"}, 1),
])
def test_observed_order(fmus, tmp_path, algorithm, options, order):
    slope, errors = observed_order(fmus, tmp_path, algorithm, **options)
    assert abs(slope - order) < 0.15, f"{algorithm} {options}: slope {slope:.3f}, errors {errors}"
    assert errors[-1] < 0.02 * P.x1_0  # converged: error below 2 % of the 10 mm amplitude


def test_extrapolation_order_zero_is_plain_jacobi(fmus, tmp_path):
    _, a, _ = run_two_mass(fmus["mass"], tmp_path, "jacobi", 0.004, 0.2, P)
    _, b, _ = run_two_mass(fmus["mass"], tmp_path, "jacobi-extrapolated", 0.004, 0.2, P, extrapolation=0)
    assert np.array_equal(a, b)


# ---------------------------------------------------------------- stability of Jacobi
def jacobi_step_map(h):
    """z_{k+1} = M z_k for Jacobi with zero-order hold, z = [x1, v1, x2, v2].

    Each mass: z_i' = Phi_i z_i + Gamma_i u_i with u_1 = z_2(t_k), u_2 = z_1(t_k) held.
    """
    a1, b1, a2, b2 = system_matrices(P)
    phi1, gam1 = held_step(a1, b1, h)
    phi2, gam2 = held_step(a2, b2, h)
    return np.block([[phi1, gam1], [gam2, phi2]])


def strong_step_map(h):
    """Converged strong coupling with interpolated inputs (held at their step mean):
    z1' = Phi1 z1 + Gamma1 (z2 + z2')/2,  z2' = Phi2 z2 + Gamma2 (z1 + z1')/2."""
    a1, b1, a2, b2 = system_matrices(P)
    phi1, gam1 = held_step(a1, b1, h)
    phi2, gam2 = held_step(a2, b2, h)
    eye = np.eye(2)
    lhs = np.block([[eye, -0.5 * gam1], [-0.5 * gam2, eye]])
    rhs = np.block([[phi1, 0.5 * gam1], [0.5 * gam2, phi2]])
    return np.linalg.solve(lhs, rhs)


def spectral_radius(h, step_map=jacobi_step_map):
    return float(np.max(np.abs(np.linalg.eigvals(step_map(h)))))


def jacobi_limit():
    """Smallest h where the spectral radius of the Jacobi step map crosses 1 (bracketed)."""
    grid = np.geomspace(1e-4, 0.5, 200)
    rho = np.array([spectral_radius(h) for h in grid])
    above = np.flatnonzero(rho > 1.0)
    assert above.size and above[0] > 0, "no stable-to-unstable crossing on the grid"
    i = above[0]
    return brentq(lambda h: spectral_radius(h) - 1.0, grid[i - 1], grid[i], xtol=1e-12)


def test_jacobi_diverges_beyond_the_step_map_limit_and_strong_coupling_does_not(fmus, tmp_path):
    h_star = jacobi_limit()
    # the exact dynamics decay: the physical system is stable at any step
    a1, b1, a2, b2 = system_matrices(P)
    assert np.max(np.linalg.eigvals(np.block([[a1, b1], [b2, a2]])).real) < 0

    h = 0.5 * h_star
    n = 200
    _, x, result = run_two_mass(fmus["mass"], tmp_path, "jacobi", h, n * h, P)
    assert result.status == "ok"
    assert np.max(np.abs(x[-20:])) < np.max(np.abs(x[:20])), "Jacobi below the limit must decay"

    h = 3.0 * h_star
    n = 400
    _, x, result = run_two_mass(fmus["mass"], tmp_path, "jacobi", h, n * h, P)
    rho = spectral_radius(h)
    assert rho > 1.0
    block = 20  # envelope of the sampled oscillation: max |x| over blocks of steps
    envelope = np.abs(x[1:]).max(axis=1).reshape(-1, block).max(axis=1)
    assert envelope[-1] > 100 * envelope[0], "Jacobi beyond the limit must diverge"
    # and it grows at the rate the step map predicts (dominant eigenvalue, per step)
    half = envelope.size // 2
    growth = np.polyfit(block * np.arange(half, envelope.size), np.log(envelope[half:]), 1)[0]
    assert growth == pytest.approx(np.log(rho), rel=0.1)

    assert spectral_radius(h, strong_step_map) < 1.0
    z = np.array([P.x1_0, 0.0, P.x2_0, 0.0])
    predicted = [z]
    for _ in range(n):
        predicted.append(strong_step_map(h) @ predicted[-1])
    predicted = np.array(predicted)[:, [0, 2]]
    for options in ({"method": "newton"}, {"method": "fixed_point", "relaxation": "aitken"}):
        t, x, result = run_two_mass(fmus["mass"], tmp_path, "strong", h, n * h, P, **options)
        assert result.status == "ok", result.failure
        assert np.max(np.abs(x[-20:])) < 0.5 * np.max(np.abs(x[:20])), options
        # the run is the converged implicit scheme the step map describes (solver rtol 1e-8)
        assert np.max(np.abs(x - predicted)) < 1e-6 * abs(P.x1_0), options


def test_strong_coupling_refuses_fmu_without_state_handling(fmus, tmp_path):
    with pytest.raises(ScenarioError) as info:
        run_two_mass(fmus["mass_nostate"], tmp_path, "strong", 0.004, 0.04, P)
    text = str(info.value)
    assert "algorithm.name" in text and "canGetAndSetFMUstate=false" in text and "'m1'" in text
    # the same FMUs are fine for an algorithm that never rolls back
    _, _, result = run_two_mass(fmus["mass_nostate"], tmp_path, "jacobi", 0.004, 0.04, P)
    assert result.status == "ok"


def test_strong_coupling_reports_non_convergence(fmus, tmp_path):
    """The run ends with status error naming the solver's failure (no exception escapes),
    with the points before it kept."""
    import re
    t, x, result = run_two_mass(fmus["mass"], tmp_path, "strong", 0.004, 0.04, P, method="fixed_point",
                                relaxation=0.05, max_iter=2)
    assert result.status == "error" and result.failure.phase == "stepping" and result.failure.kind == "algorithm"
    assert re.search(r"NotConverged: .*did not converge at t = 0 s .* in 2 iterations", result.failure.message)
    assert result.steps_taken == 0 and len(t) == 1  # the start point is kept


def test_adaptive_step_error_follows_the_tolerance(fmus, tmp_path):
    """Step doubling on the two masses against the exact solution: the global error falls
    with the tolerance (local error ~ tol, error per unit time ~ tol / h ~ sqrt(tol) for
    a first-order coupling, so a slope near 1/2 in log-log), and tighter tolerances take
    more steps. Results are recorded on the 8 ms grid either way."""
    tols, stop = (1e-2, 1e-3, 1e-4), STOP / 2
    errors, steps = [], []
    for tol in tols:
        t, x, result = run_two_mass(fmus["mass"], tmp_path, "adaptive", 0.008, stop, P, rtol=tol)
        assert result.status == "ok", result.failure
        assert np.allclose(np.diff(t), 0.008)
        errors.append(max_error(t, x))
        steps.append(result.algorithm_stats["accepted_steps"])
        assert result.algorithm_stats["accepted_at_min_step"] == 0
    slope = np.polyfit(np.log(tols), np.log(errors), 1)[0]
    assert all(a > b for a, b in zip(errors, errors[1:])), errors
    assert 0.3 < slope < 1.0, (slope, errors)
    assert all(a < b for a, b in zip(steps, steps[1:])), steps
    assert errors[-1] < max_error(*run_two_mass(fmus["mass"], tmp_path, "jacobi", 0.001, stop, P)[:2])


def test_adaptive_step_refuses_units_without_state(fmus, tmp_path):
    with pytest.raises(ScenarioError, match="algorithm .adaptive. repeats steps from a saved state.*"
                                            "canGetAndSetFMUstate=false"):
        run_two_mass(fmus["mass_nostate"], tmp_path, "adaptive", 0.008, 0.08, P)

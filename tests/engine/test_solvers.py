"""Pure parts of the study: input extrapolation weights and the strong-coupling solvers."""
from __future__ import annotations

import numpy as np
import pytest

from master.engine.algorithms.polynomial import Extrapolator, extrapolation_weights
from master.engine.algorithms.interface_solvers import NotConverged, StrongOptions, fixed_point, newton, solve


# ---------------------------------------------------------------- extrapolation
@pytest.mark.parametrize("order", [0, 1, 2])
def test_weights_reproduce_polynomials_of_their_order(order):
    # samples of y(s) = s^p at s = 0, -1, -2 (s = (t - t_k)/h); exact mean over [0, 1] is 1/(p+1)
    for p in range(order + 1):
        samples = np.array([0.0 ** p, (-1.0) ** p, (-2.0) ** p])
        assert extrapolation_weights(order, 3, "mean") @ samples == pytest.approx(1.0 / (p + 1), abs=1e-14)
        assert extrapolation_weights(order, 3, "end") @ samples == pytest.approx(1.0, abs=1e-14)
    # one degree more is not reproduced (the order is exactly `order`)
    p = order + 1
    samples = np.array([0.0 ** p, (-1.0) ** p, (-2.0) ** p])
    assert extrapolation_weights(order, 3, "mean") @ samples != pytest.approx(1.0 / (p + 1))


def test_mean_weights_are_adams_bashforth():
    assert extrapolation_weights(1, 3) == pytest.approx([1.5, -0.5, 0.0])
    assert extrapolation_weights(2, 3) == pytest.approx([23 / 12, -16 / 12, 5 / 12])


def test_first_steps_fall_back_to_lower_order():
    assert extrapolation_weights(2, 1) == pytest.approx([1, 0, 0])
    assert extrapolation_weights(2, 2) == pytest.approx([1.5, -0.5, 0])


def test_extrapolator_per_entry_orders_and_no_new_arrays():
    ex = Extrapolator(3, [0, 1, 2])
    out = np.zeros(3)
    f = lambda k: np.array([5.0, 2.0 * k, k * k])  # constant, linear, quadratic in step index  # noqa: E731
    for k in range(5):
        ex.push(f(k))
        res = ex.predict(out)
        assert res is out
    # k = 4: means over [4, 5] of 5, 2s, s^2
    assert out == pytest.approx([5.0, 9.0, (125 - 64) / 3])


def test_extrapolator_rejects_bad_input():
    with pytest.raises(ValueError, match="order must be an integer 0..2"):
        Extrapolator(2, [0, 3])
    with pytest.raises(RuntimeError, match="before any push"):
        Extrapolator(1).predict(np.zeros(1))


# ---------------------------------------------------------------- solvers
def linear_problem(seed=1, radius=1.4):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(4, 4))
    a *= radius / np.max(np.abs(np.linalg.eigvals(a)))
    b = rng.normal(size=4)
    exact = np.linalg.solve(np.eye(4) - a, b)
    calls = []

    def residual(u, out):
        calls.append(u.copy())
        out[:] = a @ u + b - u
        return out
    return residual, exact, calls


def test_newton_solves_a_linear_interface_and_ends_at_the_solution():
    residual, exact, calls = linear_problem()
    res = newton(residual, np.zeros(4), StrongOptions(rtol=1e-10, atol=1e-12))
    assert res.u == pytest.approx(exact, rel=1e-8, abs=1e-10)
    assert res.iterations <= 2
    assert np.array_equal(calls[-1], res.u)  # the FMUs were last stepped with the answer
    # a reused Jacobian solves the next linear problem without new finite differences
    again = newton(residual, exact + 1.0, StrongOptions(rtol=1e-10, atol=1e-12), jacobian=res.jacobian)
    assert again.evaluations <= 3


def test_aitken_converges_where_plain_fixed_point_diverges():
    residual, exact, _ = linear_problem(radius=1.4)  # spectral radius 1.4: plain iteration diverges
    with pytest.raises(NotConverged, match="did not converge"):
        fixed_point(residual, np.zeros(4), StrongOptions(method="fixed_point", relaxation=1.0, max_iter=200))
    res = fixed_point(residual, np.zeros(4), StrongOptions(method="fixed_point", relaxation="aitken",
                                                           max_iter=500, rtol=1e-10))
    assert res.u == pytest.approx(exact, rel=1e-7, abs=1e-9)


def test_contracting_fixed_point_with_constant_relaxation():
    residual, exact, calls = linear_problem(radius=0.5)
    res = solve(residual, np.zeros(4), StrongOptions(method="fixed_point", relaxation=1.0, rtol=1e-10))
    assert res.u == pytest.approx(exact, rel=1e-8, abs=1e-10)
    assert np.array_equal(calls[-1], res.u)


def test_not_converged_names_the_worst_entry():
    residual, _, _ = linear_problem(radius=1.4)
    with pytest.raises(NotConverged, match=r"worst: b\.y"):
        fixed_point(residual, np.zeros(4), StrongOptions(method="fixed_point", relaxation=1.0, max_iter=30),
                    names=["b.y"] * 4)


def test_options_are_checked():
    with pytest.raises(ValueError, match="method"):
        StrongOptions(method="broyden")
    with pytest.raises(ValueError, match="relaxation"):
        StrongOptions(relaxation=1.5)

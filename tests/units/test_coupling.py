"""Coupling bracket and torque (Sec. II-C) against exact series and 50-digit arithmetic."""
from __future__ import annotations

import math
from decimal import Decimal, getcontext
from fractions import Fraction

import numpy as np
import pytest

from units.coupling import COUPLING, SERIES_THRESHOLD, bend_bracket, disturbance_torque

getcontext().prec = 50


def _dec_sin_cos(x: Decimal):
    """sin and cos of x to 50 digits (Python decimal-module recipe: Taylor series)."""
    s, c = Decimal(0), Decimal(0)
    term, k = Decimal(1), 0  # x^k / k!
    while True:
        if k % 4 == 0:
            c += term
        elif k % 4 == 1:
            s += term
        elif k % 4 == 2:
            c -= term
        else:
            s -= term
        k += 1
        term = term * x / k
        if abs(term) < Decimal(10) ** -60:
            return s, c


def exact_bracket(theta: float) -> Decimal:
    """(cos(theta) - 1)/theta + sin(theta)/2 of the float theta in 50-digit arithmetic."""
    x = Decimal(theta)
    s, c = _dec_sin_cos(x)
    return (c - 1) / x + s / 2


def taylor_bracket(theta: float, order: int = 31) -> float:
    """The bracket's Taylor series built from those of cos and sin, exact rationals.

    (cos t - 1)/t = sum_{k>=1} (-1)^k t^(2k-1)/(2k)!,  sin(t)/2 = sum_{k>=0} (-1)^k t^(2k+1)/(2 (2k+1)!)
    """
    coeff = {}
    for k in range(1, order):
        coeff[2 * k - 1] = coeff.get(2 * k - 1, 0) + Fraction((-1) ** k, math.factorial(2 * k))
    for k in range(order):
        coeff[2 * k + 1] = coeff.get(2 * k + 1, 0) + Fraction((-1) ** k, 2 * math.factorial(2 * k + 1))
    t = Fraction(theta)
    return float(sum(c * t ** p for p, c in coeff.items()))


def test_series_has_no_linear_term_and_leading_cubic():
    # the theta^1 terms (-1/2 and +1/2) cancel; the leading term is -theta^3/24
    assert taylor_bracket(1e-4) == pytest.approx(-(1e-4) ** 3 / 24, rel=1e-8)
    assert bend_bracket(1e-4) == pytest.approx(-(1e-4) ** 3 / 24, rel=1e-8)


@pytest.mark.parametrize("theta", [1e-12, 1e-6, 1e-3, 0.01, 0.05, 0.0999999, 0.1, 0.2, 0.5])
def test_bracket_matches_taylor_series(theta):
    assert bend_bracket(theta) == pytest.approx(taylor_bracket(theta), rel=1e-12)


@pytest.mark.parametrize("theta", np.concatenate([np.logspace(-9, -1, 17), np.linspace(0.1, math.pi, 23),
                                                  [2 * math.pi - 1e-3, 4.0, 6.0]]))
def test_bracket_against_50_digit_closed_form(theta):
    expected = float(exact_bracket(float(theta)))
    # series branch: near machine precision; closed form above 0.1 loses ~3 digits to cancellation
    tol = 4e-16 if theta < SERIES_THRESHOLD else 2e-13
    assert bend_bracket(float(theta)) == pytest.approx(expected, rel=tol)


def test_continuous_across_series_threshold():
    below = math.nextafter(SERIES_THRESHOLD, 0.0)
    above = SERIES_THRESHOLD
    # the true function changes by f'(0.1) * 1 ulp ~ 1e-20 here; only rounding may differ
    assert bend_bracket(below) == pytest.approx(bend_bracket(above), rel=2e-13)
    assert bend_bracket(-below) == pytest.approx(bend_bracket(-above), rel=2e-13)


@pytest.mark.parametrize("theta", [1e-8, 0.03, 0.0999999, 0.1, 0.7, 1.3, 3.0])
def test_odd(theta):
    assert bend_bracket(-theta) == -bend_bracket(theta)
    assert disturbance_torque(-theta, 3e5, 1e-3, 8e-3) == -disturbance_torque(theta, 3e5, 1e-3, 8e-3)


def test_zero_at_zero_and_no_nan():
    assert bend_bracket(0.0) == 0.0
    assert disturbance_torque(0.0, 5e5, 1e-3, 8e-3) == 0.0
    assert disturbance_torque(1.3, 0.0, 1e-3, 8e-3) == 0.0


@pytest.mark.parametrize("theta", [1e-6, 0.05, 0.2, 1.3, 2.5])
def test_torque_opposes_bend(theta):
    """For positive channel pressure the torque has the sign opposite to theta (straightens)."""
    assert disturbance_torque(theta, 3e5, COUPLING.radius8, COUPLING.length8) < 0
    assert disturbance_torque(-theta, 3e5, COUPLING.radius8, COUPLING.length8) > 0


@pytest.mark.parametrize("theta,pressure", [(1.3, 348303.35), (0.2, 348303.35), (0.01, 6e5), (-0.7, 2e5)])
def test_torque_magnitude_against_high_precision(theta, pressure):
    R, L = COUPLING.radius8, COUPLING.length8
    expected = 4 * Decimal(R) ** 2 * Decimal(L) * Decimal(pressure) * exact_bracket(theta)
    assert disturbance_torque(theta, pressure, R, L) == pytest.approx(float(expected), rel=1e-13)


def test_fmu_torque(fmu_dir):
    import fmpy
    res = fmpy.simulate_fmu(str(fmu_dir / "coupling.fmu"), stop_time=0.02, output_interval=0.01,
                            start_values={"theta8": 1.3, "theta9": -0.2, "p8": 3e5, "p9": 3e5})
    R, L = COUPLING.radius8, COUPLING.length8
    for name, theta in (("tau_dis8", 1.3), ("tau_dis9", -0.2)):
        expected = float(4 * Decimal(R) ** 2 * Decimal(L) * Decimal(3e5) * exact_bracket(theta))
        assert res[name][-1] == pytest.approx(expected, rel=1e-13)

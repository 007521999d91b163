"""Algorithm options: the per-output and per-connection patterns and the hold option, read
the same way by every algorithm."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from master.engine.algorithms.adaptive import AdaptiveStep
from master.engine.algorithms.extrapolation import ExtrapolatedJacobi
from master.engine.algorithms.strong_coupling import StrongCoupling
from master.engine.scenario import Connection

NO_UNITS = SimpleNamespace(units=(), dependency_order=(), connections=(), infos={})


def test_atol_of_a_modelica_array_element_is_that_element():
    # outputs X[1], X[2], X1 in bank entries 0, 1, 2: 'feed.X[1]' is the element X[1]
    # (read as a glob, [1] would be a class matching 'X1' only); later keys win
    system = SimpleNamespace(out_real=np.zeros(3), units=[SimpleNamespace(
        name="feed", outputs={"X[1]": ("real", 0), "X[2]": ("real", 1), "X1": ("real", 2)})])
    atol = AdaptiveStep._absolute_tolerances(system, {"feed.X[1]": 1e-3})
    assert atol.tolist() == [1e-3, 0.0, 0.0]
    atol = AdaptiveStep._absolute_tolerances(system, {"feed.*": 2.0, "feed.X[2]": 5.0})
    assert atol.tolist() == [2.0, 5.0, 2.0]


def test_strong_coupling_takes_hold_like_the_extrapolating_algorithms():
    normalized, problems = StrongCoupling.check_options({"hold": "end"}, NO_UNITS)
    assert problems == [] and normalized["hold"] == "end" and "inputs" not in normalized
    assert StrongCoupling.check_options({}, NO_UNITS)[0]["hold"] == "mean"
    wrong = "must be one of mean, end, start, got 'later'"
    assert StrongCoupling.check_options({"hold": "later"}, NO_UNITS)[1] == [("hold", wrong)]
    assert ExtrapolatedJacobi.check_options({"hold": "later"}, NO_UNITS)[1] == [("hold", wrong)]


def test_the_old_inputs_spelling_is_accepted_with_a_deprecation_warning():
    con = Connection("a", "y", "b", "u", "Real")
    ctx = SimpleNamespace(units=("a", "b"), dependency_order=("a", "b"), connections=(con,), infos={})
    with pytest.warns(DeprecationWarning, match="option 'inputs' is deprecated; use 'hold'"):
        normalized, problems = StrongCoupling.check_options(
            {"inputs": "interpolated", "connections": {"b.u": {"inputs": "end"}}}, ctx)
    assert problems == []
    assert normalized["hold"] == "mean" and normalized["connections"] == {"b.u": {"hold": "end"}}

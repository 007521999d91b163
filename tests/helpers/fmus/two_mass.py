"""Test-only physics: two masses on springs to ground, coupled by a spring and a damper.

    m1 x1'' = -k1 x1 - c1 x1' + kc (x2 - x1) + dc (x2' - x1')
    m2 x2'' = -k2 x2 - c2 x2' + kc (x1 - x2) + dc (x1' - x2')

x [m], v [m/s], m [kg], k, kc [N/m], c, dc [N s/m]. Split across two FMUs, each mass
integrates itself EXACTLY (matrix exponential) for the other mass's position and
velocity held constant over a step, so every error a co-simulation shows is coupling
error, and the co-simulation's step map is known in closed form (:func:`held_step`).
The coupled system is linear with constant coefficients, so its exact solution is
z(t) = V exp(Lambda t) V^-1 z0 (:func:`exact_solution`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg


@dataclass(frozen=True)
class TwoMassParameters:
    """Chosen so that the coupling spring is stiff against the ground springs: the fast
    mode (~ sqrt(kc (1/m1 + 1/m2)) = 17 rad/s) makes plain Jacobi unstable at a step of
    the order of 10 ms while the physics is well resolved, and the damping keeps the
    exact solution decaying (every mode stable)."""

    m1: float = 1.0
    m2: float = 2.0
    k1: float = 10.0
    k2: float = 20.0
    c1: float = 0.5
    c2: float = 0.5
    kc: float = 200.0
    dc: float = 0.2
    x1_0: float = 0.01
    x2_0: float = -0.005


def mass_matrices(m: float, k: float, c: float, kc: float, dc: float):
    """(A, B) of one mass, state [x, v], input [x_other, v_other]: z' = A z + B u."""
    if m <= 0:
        raise ValueError(f"mass m must be > 0 kg, got {m}")
    a = np.array([[0.0, 1.0], [-(k + kc) / m, -(c + dc) / m]])
    b = np.array([[0.0, 0.0], [kc / m, dc / m]])
    return a, b


def held_step(a: np.ndarray, b: np.ndarray, h: float):
    """(Phi, Gamma) with z(t+h) = Phi z(t) + Gamma u for u held over the step h [s]."""
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b
    e = scipy.linalg.expm(aug * h)
    return e[:n, :n], e[:n, n:]


def system_matrices(p: TwoMassParameters):
    """(A1, B1, A2, B2) of both masses."""
    a1, b1 = mass_matrices(p.m1, p.k1, p.c1, p.kc, p.dc)
    a2, b2 = mass_matrices(p.m2, p.k2, p.c2, p.kc, p.dc)
    return a1, b1, a2, b2


def exact_solution(t: np.ndarray, p: TwoMassParameters) -> np.ndarray:
    """Exact [x1, v1, x2, v2] at times t [s] (rows), starting at rest from x1_0, x2_0."""
    a1, b1, a2, b2 = system_matrices(p)
    full = np.block([[a1, b1], [b2, a2]])
    lam, vec = np.linalg.eig(full)
    coef = np.linalg.solve(vec, np.array([p.x1_0, 0.0, p.x2_0, 0.0]))
    t = np.atleast_1d(np.asarray(t, dtype=float))
    return ((np.exp(np.outer(t, lam)) * coef) @ vec.T).real

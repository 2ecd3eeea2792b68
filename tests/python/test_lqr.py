"""The closed loop's LQR design against an independent solver.

`morphwing stability ... --no-perturbation --lqr --json` prints the design
the vehicle flies with at a trim point: the discrete model (Ad, Bd), the
weights (Q, R), the solution X of the discrete algebraic Riccati equation

    X = Ad' X Ad - Ad' X Bd (R + Bd' X Bd)^-1 Bd' X Ad + Q

and the gain K = (R + Bd' X Bd)^-1 Bd' X Ad. Here
scipy.linalg.solve_discrete_are solves the
same equation from the same (Ad, Bd, Q, R), and numpy checks the residual,
the closed loop Ad - Bd K and the open loop Ad.

Only the solver is checked here, not the model: Ad, Bd, Q and R are taken
as the binary reports them.
"""

from __future__ import annotations

import json
import subprocess
from functools import lru_cache

import numpy as np
import pytest
import scipy
import scipy.linalg

# (alpha, beta, Gamma) in rad, extra arguments. The dihedral-constraint
# configurations of the brief; the single-wing sweep point is at beta
# -0.05: (0.1, -0.2, 0) with --morph sweep has no trim (`stability` exits
# 1, "trim did not converge"; sweep trims reach only |beta| ~ 0.05 at
# Gamma 0), so the outboard point at beta -0.2 is flown with dihedral.
POINTS = [
    ((0.0, 0.0, 0.0), ()),
    ((0.1, 0.15, 0.0), ()),
    ((0.2, 0.0, 0.0), ()),
    ((0.25, 0.15, 0.3), ("--constraint", "inboard")),
    ((-0.15, -0.3, 0.3), ()),
    ((0.1, -0.2, 0.0), ("--constraint", "outboard")),
    ((0.1, -0.05, 0.0), ("--constraint", "outboard", "--morph", "sweep")),
]
ALL = POINTS


def point_id(p):
    (a, b, g), extra = p
    return f"a{a:+g}_b{b:+g}_G{g:g}" + "".join(x.lstrip("-").replace("constraint", "")
                                                 .replace("morph", "") for x in extra)


IDS = [point_id(p) for p in ALL]

TOL_X = 1e-6         # relative Frobenius distance, X against scipy's
TOL_K = 1e-6         # idem, K
TOL_RESIDUAL = 1e-9  # the DARE residual of the binary's X, relative to |X|
TOL_RHO = 1e-6       # spectral radius against the eigenvalues of Ad - Bd K
# An open-loop mode counts as unstable at |lambda| > 1 + UNSTABLE_MARGIN
# (a margin above the integrators' and the heading's exact 1).
UNSTABLE_MARGIN = 1e-6


@lru_cache(maxsize=None)
def design(binary: str, alpha: float, beta: float, gamma: float, extra: tuple):
    cmd = [binary, "stability", "--alpha", repr(alpha), "--beta", repr(beta),
           "--gamma", repr(gamma), *extra, "--no-perturbation", "--lqr", "--json"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f"{' '.join(cmd)}: exit {r.returncode}\n{r.stderr}"
    lqr = json.loads(r.stdout).get("lqr")
    assert lqr is not None, "no 'lqr' key in the JSON"
    assert "error" not in lqr, f"LQR design failed: {lqr['error']}"
    return lqr


@lru_cache(maxsize=None)
def solved(binary: str, alpha: float, beta: float, gamma: float, extra: tuple):
    """The binary's design as arrays, with scipy's X and K beside it."""
    lqr = design(binary, alpha, beta, gamma, extra)
    m = {k: np.array(lqr[k], dtype=float) for k in ("a", "b", "ad", "bd", "q", "r", "x", "k")}
    ad, bd, q, r = m["ad"], m["bd"], m["q"], m["r"]
    xs = scipy.linalg.solve_discrete_are(ad, bd, q, r)
    ks = np.linalg.solve(r + bd.T @ xs @ bd, bd.T @ xs @ ad)
    return lqr, m, xs, ks


@pytest.fixture(params=ALL, ids=IDS)
def case(request, binary):
    (a, b, g), extra = request.param
    return (a, b, g, extra) + solved(str(binary), a, b, g, tuple(extra))


def rel(a, b) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def dare_residual(ad, bd, q, r, x):
    """X - (Ad' X Ad - Ad' X Bd (R + Bd' X Bd)^-1 Bd' X Ad + Q)."""
    g = np.linalg.solve(r + bd.T @ x @ bd, bd.T @ x @ ad)
    return x - (ad.T @ x @ ad - ad.T @ x @ bd @ g + q)


def test_shapes_and_metadata(case):
    a_, b_, g_, extra, lqr, m, _, _ = case
    n, nu = m["ad"].shape[0], m["bd"].shape[1]
    assert m["ad"].shape == (n, n) and m["bd"].shape == (n, nu)
    assert m["q"].shape == (n, n) and m["x"].shape == (n, n)
    assert m["r"].shape == (nu, nu) and m["k"].shape == (nu, n)
    assert len(lqr["inputs"]) == nu
    # The continuous model is the airframe's; the discrete one adds the
    # actuator and integrator states.
    nc = m["a"].shape[0]
    assert m["a"].shape == (nc, nc) and m["b"].shape == (nc, nu) and nc <= n
    assert lqr["dt"] == pytest.approx(0.02)  # the default --lqr-rate, 50 Hz
    assert all(np.isfinite(v).all() for v in m.values())
    # Weights: Q symmetric positive semidefinite, R symmetric positive
    # definite (what the DARE needs).
    assert np.allclose(m["q"], m["q"].T, rtol=0, atol=1e-12 * np.abs(m["q"]).max())
    assert np.linalg.eigvalsh(m["q"]).min() >= -1e-12 * np.abs(m["q"]).max()
    assert np.allclose(m["r"], m["r"].T) and np.linalg.eigvalsh(m["r"]).min() > 0


def test_x_matches_scipy(case):
    *_, m, xs, _ = case
    e = rel(m["x"], xs)
    print(f"|X - X_scipy| / |X_scipy| = {e:.2e} (scipy {scipy.__version__})")
    assert e < TOL_X
    # The stabilizing solution is symmetric positive semidefinite.
    x = m["x"]
    assert np.abs(x - x.T).max() <= 1e-9 * np.abs(x).max()
    assert np.linalg.eigvalsh(0.5 * (x + x.T)).min() >= -1e-9 * np.abs(x).max()


def test_k_matches_scipy(case):
    *_, m, xs, ks = case
    e = rel(m["k"], ks)
    # And the binary's K is the gain formula applied to its own X.
    ad, bd, r, x = m["ad"], m["bd"], m["r"], m["x"]
    e_own = rel(m["k"], np.linalg.solve(r + bd.T @ x @ bd, bd.T @ x @ ad))
    print(f"|K - K_scipy| / |K_scipy| = {e:.2e}; against K(X_rust) {e_own:.2e}")
    assert e < TOL_K
    assert e_own < TOL_K


def test_dare_residual(case):
    *_, lqr, m, xs, _ = case
    def relres(x):
        return float(np.linalg.norm(dare_residual(m["ad"], m["bd"], m["q"], m["r"], x))
                     / np.linalg.norm(x))
    res, res_scipy = relres(m["x"]), relres(xs)
    print(f"DARE residual |res| / |X|: binary's X {res:.2e} (it reports "
          f"{lqr['riccati_residual']:.2e}), scipy's X {res_scipy:.2e}")
    assert res < TOL_RESIDUAL
    # The binary's own figure agrees that it is tiny.
    assert 0 <= lqr["riccati_residual"] < TOL_RESIDUAL


def test_closed_loop_stable(case):
    *_, lqr, m, _, _ = case
    cl = np.abs(np.linalg.eigvals(m["ad"] - m["bd"] @ m["k"]))
    rho = float(cl.max())
    print(f"closed-loop spectral radius {rho:.9f} (reported {lqr['spectral_radius']:.9f})")
    assert rho < 1.0
    assert rho == pytest.approx(lqr["spectral_radius"], abs=TOL_RHO)


def test_open_loop_unstable_somewhere(binary):
    """The designs stabilize something: at several points the open-loop Ad
    has a mode outside the unit circle by more than the integrators' 1
    (and all have |lambda| >= 1), which the closed loop brings inside."""
    rows, n_unstable = [], 0
    for (a, b, g), extra in ALL:
        _, m, _, _ = solved(str(binary), a, b, g, tuple(extra))
        ol = np.abs(np.linalg.eigvals(m["ad"]))
        cl = np.abs(np.linalg.eigvals(m["ad"] - m["bd"] @ m["k"]))
        k = int((ol > 1 + UNSTABLE_MARGIN).sum())
        n_unstable += k > 0
        rows.append(f"{point_id(((a, b, g), extra)):28s} open-loop max |lambda| {ol.max():.6f}"
                    f" ({k} above 1, {int((ol >= 1 - 1e-12).sum())} >= 1), closed loop "
                    f"{cl.max():.6f}")
    print("\n".join(rows))
    assert n_unstable >= 3, "\n".join(rows)

"""Tests for sumo_rail.fractional: closed forms, SOE accuracy, convergence, API."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from sumo_rail.fractional import DEFAULT_TOL, FractionalOperator

METHODS = ("full", "soe")


def mittag_leffler(a: float, b: float, z: np.ndarray | float, terms: int = 200) -> np.ndarray:
    """Two-parameter Mittag-Leffler E_{a,b}(z) by its power series.

    Only used for |z| <= ~3, where the terms stay O(1) and double precision
    is enough; checked against mpmath below.
    """
    z = np.asarray(z, dtype=np.float64)
    out = np.zeros_like(z)
    zk = np.ones_like(z)
    # Gamma overflows past 171; the terms are far below eps long before that.
    for k in range(min(terms, int((170.0 - b) / a))):
        out += zk / math.gamma(a * k + b)
        zk = zk * z
    return out


def run(op: FractionalOperator, samples: np.ndarray) -> np.ndarray:
    """Stream samples of shape (N,) or (N, n) through op; return (N, n)."""
    samples = np.asarray(samples, dtype=np.float64)
    if samples.ndim == 1:
        samples = samples[:, None]
    return np.array([op.step(row) for row in samples])


def test_mittag_leffler_helper_matches_mpmath() -> None:
    mpmath.mp.dps = 30
    for a, b, z in [(0.5, 1.0, -1.4), (1.0, 1.5, -2.0), (2.0, 1.9, -1.0), (0.3, 1.0, -1.2)]:
        ref = mpmath.nsum(lambda k: mpmath.mpf(z) ** k / mpmath.gamma(a * k + b), [0, mpmath.inf])
        assert mittag_leffler(a, b, z) == pytest.approx(float(ref), rel=1e-13, abs=1e-15)
    # E_{1,1} is the exponential: a second, independent check.
    assert mittag_leffler(1.0, 1.0, -2.5) == pytest.approx(math.exp(-2.5), rel=1e-13)


# --------------------------------------------------------------- closed forms
DT = 1e-3
T = np.arange(1001) * DT  # [s] 0 .. 1 s
LATE = T >= 0.5  # away from the t = 0 singularities of the exact answers


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("kind", ["rl", "caputo"])
@pytest.mark.parametrize("q", [0.1, 0.5, 0.9])
@pytest.mark.parametrize("p", [0.5, 1.0, 2.0, 3.0])
def test_derivative_of_power(method: str, kind: str, q: float, p: float) -> None:
    # f(0) = 0, so RL and Caputo agree: D^q t^p = G(p+1)/G(p+1-q) t^(p-q).
    y = run(FractionalOperator(q, DT, kind=kind, method=method, horizon=1.0), T**p)[:, 0]
    exact = math.gamma(p + 1) / math.gamma(p + 1 - q) * T[1:] ** (p - q)
    rel = np.abs(y[1:] - exact) / exact
    if p == 1.0:
        # The scheme is exact on linear data; only the SOE kernel error remains.
        assert rel.max() < (1e-12 if method == "full" else DEFAULT_TOL)
    else:
        # L1 is O(dt^(2-q)) on smooth data (measured constant about 2).
        assert rel[LATE[1:]].max() < 4.0 * DT ** (2.0 - q)
    assert y[0] == 0.0


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("q", [0.1, 0.5, 0.9])
def test_derivative_of_constant(method: str, q: float) -> None:
    c = 2.5
    f = np.full(T.size, c)
    caputo = run(FractionalOperator(q, DT, kind="caputo", method=method, horizon=1.0), f)[:, 0]
    rl = run(FractionalOperator(q, DT, kind="rl", method=method, horizon=1.0), f)[:, 0]
    assert np.all(caputo == 0.0)
    exact = c * T[1:] ** -q / math.gamma(1 - q)
    np.testing.assert_allclose(rl[1:], exact, rtol=1e-13)
    # Documented t = 0 value: mean of the initial term over the first period.
    assert rl[0] == pytest.approx(c * DT**-q / math.gamma(2 - q), rel=1e-14)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("p", [0.1, 0.5, 0.9, 1.0])
def test_integral_of_constant_and_ramp(method: str, p: float) -> None:
    # Product trapezoid is exact on piecewise-linear data.
    f = np.stack([np.full(T.size, 3.0), T], axis=1)
    y = run(FractionalOperator(-p, DT, n=2, method=method, horizon=1.0), f)
    exact = np.stack([3.0 * T**p / math.gamma(p + 1), T ** (p + 1) / math.gamma(p + 2)], axis=1)
    tol = 1e-12 if method == "full" else DEFAULT_TOL
    np.testing.assert_allclose(y[1:], exact[1:], rtol=tol)
    assert np.all(y[0] == 0.0)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("q", [0.1, 0.5, 0.9])
def test_exponential_through_mittag_leffler(method: str, q: float) -> None:
    lam = -1.3
    t = np.arange(2001) * DT  # [s]
    f = np.exp(lam * t)
    late = t >= 0.5
    tt = t[late]
    cases = {
        # Caputo: lam t^(1-q) E_{1,2-q}(lam t); RL adds f(0) t^-q/G(1-q), i.e.
        # t^-q E_{1,1-q}(lam t); integral: t^p E_{1,1+p}(lam t).
        ("caputo", q): lam * tt ** (1 - q) * mittag_leffler(1.0, 2.0 - q, lam * tt),
        ("rl", q): tt**-q * mittag_leffler(1.0, 1.0 - q, lam * tt),
        ("rl", -q): tt**q * mittag_leffler(1.0, 1.0 + q, lam * tt),
    }
    for (kind, order), exact in cases.items():
        op = FractionalOperator(order, DT, kind=kind, method=method, horizon=2.0)
        y = run(op, f)[late, 0]
        err = np.abs(y - exact).max()
        bound = 4.0 * DT ** (2.0 - q) if order > 0 else 4.0 * DT**2
        assert err < bound, (kind, order, err)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("q", [0.3, 0.5, 0.8])
def test_mittag_leffler_eigenfunction(method: str, q: float) -> None:
    # f = E_q(-t^q) solves D^q_C f = -f with f(0) = 1; RL then adds
    # t^-q / G(1-q). A Caputo/RL mix-up fails by O(0.5) here, far above tol.
    t = np.arange(2001) * DT  # [s]
    f = mittag_leffler(q, 1.0, -(t**q))
    late = t >= 0.5
    yc = run(FractionalOperator(q, DT, kind="caputo", method=method, horizon=2.0), f)[:, 0]
    yr = run(FractionalOperator(q, DT, kind="rl", method=method, horizon=2.0), f)[:, 0]
    assert np.abs(yc[late] + f[late]).max() < 2e-4
    rl_exact = -f[late] + t[late] ** -q / math.gamma(1 - q)
    assert np.abs(yr[late] - rl_exact).max() < 2e-4
    assert np.abs(yr[late] - yc[late]).min() > 0.1


# ----------------------------------------------------- SOE over a full run
def _long_run_signals(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position-error-like signals (non-zero at t=0) and a +-1 switching signal."""
    eps = np.stack(
        [
            2.0 + 0.5 * np.sin(2 * np.pi * t / 300.0) + 1e-4 * t,  # [m] drift + slow wave
            -1.0 + 0.3 * np.cos(0.05 * t) + 0.05 * np.sin(1.3 * t),  # [m]
        ],
        axis=1,
    )
    sgn = np.where(np.sin(2 * np.pi * t / 37.0) + 0.3 * np.sin(0.71 * t) >= 0.0, 1.0, -1.0)
    return eps, np.stack([sgn, -sgn[::-1]], axis=1)


@pytest.mark.parametrize(("order", "kind"), [(0.1, "rl"), (0.1, "caputo"), (-0.1, "rl")])
def test_soe_matches_full_memory_over_4400_s(order: float, kind: str) -> None:
    dt = 0.1  # [s]
    t = np.arange(44001) * dt  # [s] 0 .. 4,400 s
    eps, sgn = _long_run_signals(t)
    f = eps if order > 0 else sgn
    soe = FractionalOperator(order, dt, n=2, kind=kind, method="soe", horizon=4400.0)
    full = FractionalOperator(order, dt, n=2, kind=kind, method="full")
    assert 25 <= soe.n_modes <= 45
    assert 0.0 < soe.kernel_error <= 0.5 * soe.tol
    err = np.abs(run(soe, f) - run(full, f))

    # The documented bound (module docstring), evaluated per step and column.
    tk = t[:, None]
    if order > 0:
        slope = np.abs(np.diff(f, axis=0)).max(axis=0) / dt
        bound = soe.tol * slope * tk ** (1 - order) / math.gamma(2 - order)
    else:
        p = -order
        bound = soe.tol * np.abs(f).max(axis=0) * tk**p / math.gamma(1 + p)
    scale = np.abs(f).max()
    assert np.all(err <= bound + 1e-12 * scale)
    # What is actually achieved is far below the full method's dt error.
    assert err.max() < 1e-8 * scale


def test_soe_defaults_for_controller() -> None:
    # The controller's setting: dt = 0.1 s, default 1e4 s horizon.
    for order in (0.1, -0.1):
        op = FractionalOperator(order, 0.1, n=5)
        assert op.method == "soe"
        assert op.n_modes <= 45
        assert op.kernel_error <= 0.5 * DEFAULT_TOL


# ---------------------------------------------------------- convergence in dt
@pytest.mark.parametrize(
    ("order", "kind", "func", "expected"),
    [
        (-0.5, "rl", "cos", 2.0),
        (-0.1, "rl", "cos", 2.0),
        (0.5, "caputo", "sin", 1.5),
        (0.1, "caputo", "sin", 1.9),
        (0.5, "rl", "1+sin", 1.5),
        (0.9, "caputo", "sin", 1.1),
    ],
)
def test_convergence_order(order: float, kind: str, func: str, expected: float) -> None:
    t_end = 1.0  # [s]
    z = -(t_end**2)
    if order < 0:
        p = -order
        f, exact = np.cos, t_end**p * mittag_leffler(2.0, 1.0 + p, z)
    else:
        q = order
        exact = t_end ** (1 - q) * mittag_leffler(2.0, 2.0 - q, z)
        if func == "sin":
            f = np.sin
        else:
            def f(x: np.ndarray) -> np.ndarray:
                return 1.0 + np.sin(x)

            exact += t_end**-q / math.gamma(1 - q)
    errs = []
    for steps in (40, 80, 160, 320):
        dt = t_end / steps
        y = run(FractionalOperator(order, dt, kind=kind, method="full"), f(np.arange(steps + 1) * dt))
        errs.append(abs(y[-1, 0] - float(exact)))
    observed = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(observed - expected) < 0.15), observed


# ------------------------------------------------------ API, reset, vectors
@pytest.mark.parametrize("method", METHODS)
def test_reset_reproduces_fresh_operator(method: str) -> None:
    rng = np.random.default_rng(1)
    f = rng.normal(size=(300, 3)) + 1.0
    op = FractionalOperator(0.1, 0.1, n=3, method=method)
    first = run(op, f)
    assert op.t == pytest.approx(299 * 0.1)
    op.reset()
    assert math.isnan(op.t)
    again = run(op, f)
    fresh = run(FractionalOperator(0.1, 0.1, n=3, method=method), f)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, fresh)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("order", "kind"), [(0.1, "rl"), (0.5, "caputo"), (-0.1, "rl"), (-1.0, "rl")])
def test_columns_equal_separate_scalar_operators(method: str, order: float, kind: str) -> None:
    rng = np.random.default_rng(7)
    # Long enough to cross the full method's first buffer growth (1024).
    f = np.cumsum(rng.normal(size=(1500, 4)), axis=0) * 0.01 + np.array([1.0, -2.0, 0.0, 5.0])
    together = run(FractionalOperator(order, 0.05, n=4, kind=kind, method=method), f)
    for j in range(4):
        alone = run(FractionalOperator(order, 0.05, n=1, kind=kind, method=method), f[:, j])
        np.testing.assert_allclose(together[:, j], alone[:, 0], rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("method", METHODS)
def test_plain_integral_is_cumulative_trapezoid(method: str) -> None:
    rng = np.random.default_rng(3)
    f = rng.normal(size=200)
    dt = 0.1  # [s]
    y = run(FractionalOperator(-1.0, dt, method=method), f)[:, 0]
    trap = np.concatenate(([0.0], np.cumsum(0.5 * dt * (f[1:] + f[:-1]))))
    np.testing.assert_allclose(y, trap, rtol=1e-12, atol=1e-13)


def test_scalar_input_and_fresh_output_arrays() -> None:
    op = FractionalOperator(0.1, 0.1)
    a = op.step(1.0)
    b = op.step(np.array([1.0]))
    assert a.shape == b.shape == (1,)
    assert np.all(np.isfinite(a)) and a[0] > 0.0
    a_copy = a.copy()
    op.step(2.0)
    np.testing.assert_array_equal(a, a_copy)  # caller's array is not reused


@pytest.mark.parametrize(
    "kwargs",
    [
        {"order": 0.0},
        {"order": 1.0},
        {"order": 1.5},
        {"order": -1.5},
        {"order": float("nan")},
        {"dt": 0.0},
        {"dt": -0.1},
        {"dt": float("inf")},
        {"n": 0},
        {"n": 2.5},
        {"n": True},
        {"kind": "grunwald"},
        {"method": "short"},
        {"horizon": 0.0},
        {"tol": 0.0},
        {"tol": 0.5},
    ],
)
def test_bad_construction_raises(kwargs: dict) -> None:
    args = {"order": 0.1, "dt": 0.1, "n": 2} | kwargs
    with pytest.raises(ValueError):
        FractionalOperator(args.pop("order"), args.pop("dt"), **args)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros((2, 2)), 1.0, np.array([1.0, np.nan])])
def test_bad_sample_raises(method: str, bad: object) -> None:
    op = FractionalOperator(0.1, 0.1, n=2, method=method)
    op.step(np.ones(2))
    with pytest.raises(ValueError):
        op.step(bad)
    # A rejected sample must not advance the operator.
    assert op.t == 0.0

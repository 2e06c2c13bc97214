"""Cheap refinement of the general-input estimator (issue 22 point 1): the exact output
sensitivity behind the Gauss-Newton Jacobian, convergence and the stated iteration cap.

Speed itself is measured in ``benchmarks/identification_general.py`` (beside nfoursid),
never here.
"""

from __future__ import annotations

import re
import warnings

import control
import numpy as np
import pytest

from vvtlab.identification import (
    GeneralOptions,
    MarkovOptions,
    OrderSelection,
    _general,
    _pem,
    fit_percent,
    identify,
)


def _central(f, x: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Central differences, step eps^(1/3) |x| (relative error ~ eps^(2/3))."""
    cols = []
    for k in range(x.size):
        h = 6e-6 * max(1.0, abs(float(x[k])))
        e = np.zeros_like(x)
        e[k] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.stack(cols, axis=1)


def _random_blocks(rng: np.random.Generator, N: int, p: int, m: int, n: int):
    """A random n-state model (poles near -0.8..0.9) in the refinement's block form, with its input,
    ``A``, ``B`` and initial state: ``(U, A, sizes, th, Cb, B, x0)``."""
    U = rng.standard_normal((N, m))
    A = np.diag(rng.uniform(-0.8, 0.9, n)) + 0.05 * rng.standard_normal((n, n))
    sizes, th, Cb = _pem.to_blocks(A, rng.standard_normal((p, n)))
    B, x0 = rng.standard_normal((n, m)), rng.standard_normal(n)
    return U, A, sizes, th, Cb, B, x0


@pytest.mark.parametrize(("p", "m", "n"), [(1, 1, 5), (2, 2, 4), (2, 1, 3)])
def test_output_sensitivity_equals_the_derivative_of_the_simulated_output(p, m, n):
    """d y / d theta from the sensitivity recursion against central differences of the
    simulated output (B, x0 fixed), with and without the initial state (from rest).
    Central differences with step 6e-6 have a relative error of about 1e-10 here
    (truncation h^2 ~ 1e-11, rounding eps/h ~ 1e-11 times the condition); 1e-7 leaves
    a margin and is still a thousand times below any error of a wrong formula (a sign or
    a missing delay changes whole columns)."""
    N = 300
    U, _, sizes, th, Cb, B, x0 = _random_blocks(np.random.default_rng(7 + n), N, p, m, n)
    free = p > 1

    def y(par: np.ndarray, rest: bool) -> np.ndarray:
        C = par[n:].reshape(p, n) if free else Cb
        Phi = _pem.regressors(par[:n], sizes, C, U, feedthrough_inputs=m)
        beta = np.concatenate([B.ravel(), np.zeros(p * m), 0 * x0 if rest else x0])
        return np.asarray(Phi @ beta).ravel()

    par = np.concatenate([th, Cb.ravel()]) if free else th
    dY, dR = _pem.output_sensitivity(th, sizes, Cb, U, B, x0, free_c=free)
    for got, rest in ((dY, False), (dR, True)):
        ref = _central(lambda q, r=rest: y(q, r), par)
        err = np.abs(got.reshape(-1, par.size) - ref).max() / np.abs(ref).max()
        assert err < 1e-7, (rest, err)


def _plant(seed: int, n: int) -> control.StateSpace:
    rng = np.random.default_rng(seed)
    poles = np.concatenate([0.9 * np.exp(1j * np.array([0.3, -0.3])), [0.6, 0.75]])[:n]
    den = np.real(np.poly(poles))
    num = np.concatenate([[0.0], rng.uniform(0.5, 1.5, n)])
    return control.ss(control.tf(num, den, 1.0))


def test_refinement_converges_to_the_true_poles_on_noise_free_data():
    """Noise-free output of a 4th-order plant, started from poles 3 % off: the
    refinement must recover the true poles (an exact model exists, the criterion is 0
    there) and say that it converged, within the default cap."""
    g = _plant(1, 4)
    rng = np.random.default_rng(3)
    U = rng.standard_normal((800, 1))
    Y = np.asarray(control.forced_response(g, U=U[:, 0]).outputs)[:, None]
    A0 = np.asarray(g.A) * 0.97
    fit = _pem.refine(A0, np.asarray(g.C), U, Y, None, criterion="simulation",
                      B0=np.asarray(g.B), D0=np.asarray(g.D), feedthrough=True,
                      max_nfev=GeneralOptions().max_nfev, regularization=0.0)
    assert fit.stop.startswith("converged after"), fit.stop
    got = np.sort_complex(np.linalg.eigvals(fit.A))
    want = np.sort_complex(np.asarray(g.poles()))
    # pole error of a converged noise-free fit: the 1e-8 step and gradient tests stop within
    # about sqrt(1e-8) of the cost's minimizer in the worst-conditioned direction
    assert np.max(np.abs(got - want)) < 1e-4


def test_iteration_cap_is_stated_in_the_notes():
    g = _plant(2, 4)
    rng = np.random.default_rng(4)
    u = rng.standard_normal(1000)
    y = np.asarray(control.forced_response(g, U=u).outputs) + 0.01 * rng.standard_normal(1000)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(u, y, dt=1.0, q=20, order=4, method="general",
                       options=GeneralOptions(max_nfev=2))
    assert any("stopped at the cap of 2 evaluations (GeneralOptions.max_nfev)" in n
               for n in res.notes), res.notes
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(u, y, dt=1.0, q=20, order=4, method="general")
    assert any("converged after" in n for n in res.notes), res.notes


def test_order_selection_ends_with_the_whole_record_fit_of_the_chosen_order():
    """The scoring fits (on the first part of the record, one start) must not leak into
    the result: with the same ARX stage, order=None returns exactly the fixed-order fit
    of the order it picks (Markov parameters equal to rounding)."""
    g = _plant(5, 4)
    rng = np.random.default_rng(6)
    u = rng.standard_normal(1500)
    y = np.asarray(control.forced_response(g, U=u).outputs) + 0.02 * rng.standard_normal(1500)
    kw = dict(dt=1.0, q=20, method="general",
              options=(MarkovOptions(arx_order=16), OrderSelection(max_order=6)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        auto = identify(u, y, order=None, **kw)
        fixed = identify(u, y, order=auto.order, **kw)
    a = control.impulse_response(auto.model, T=np.arange(60.0)).outputs
    b = control.impulse_response(fixed.model, T=np.arange(60.0)).outputs
    assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b))


@pytest.mark.parametrize(("p", "m", "n", "ticks"), [(1, 1, 5, False), (2, 1, 3, True)])
def test_column_gradient_equals_the_derivative_of_the_linear_system(p, m, n, ticks):
    """Golub-Pereyra's term of the exact variable-projection Jacobian needs
    ``(dG_j / d theta_k)^T r`` for every column of the least-squares system (B and x0
    columns, the from-rest block, measured rows only): against central differences of
    the system itself (same error budget as above)."""
    rng = np.random.default_rng(11 + n)
    N = 240
    U = rng.standard_normal((N, m))
    Y = rng.standard_normal((N, p))
    A = np.diag(rng.uniform(-0.8, 0.9, n)) + 0.05 * rng.standard_normal((n, n))
    sizes, th, Cb = _pem.to_blocks(A, rng.standard_normal((p, n)))
    rows = np.sort(rng.choice(N, 150, replace=False)) if ticks else None
    Ym = Y[rows] if rows is not None else Y
    free = p > 1
    lin = dict(feedthrough_inputs=m, feedthrough=True, drift=True, rest_weight=0.1)
    G, _, _, nk = _pem._linear_system(th, sizes, Cb, U, Ym, rows, **lin)
    r = rng.standard_normal(G.shape[0])

    def g_of(par: np.ndarray) -> np.ndarray:
        C = par[n:].reshape(p, n) if free else Cb
        return _pem._linear_system(par[:n], sizes, C, U, Ym, rows, **lin)[0].T @ r

    par = np.concatenate([th, Cb.ravel()]) if free else th
    ref = _central(g_of, par).T  # (n_par, n_cols)
    got = _pem._columns_gradient(th, sizes, Cb, U, rows, r, G.shape[1], nk, free_c=free,
                                 rest_w=np.sqrt(0.1))
    err = np.abs(got - ref).max() / np.abs(ref).max()
    assert err < 1e-7, err


#: Every stop reason the refinement states (``_pem.refine``): converged by one of
#: scipy's tests, stopped at the cap, or not refined; optionally the start kept.
_STOP = re.compile(r"^(converged after \d+ evaluations \((gradient|cost|step|cost and step) "
                   r"test\)|stopped at the cap of \d+ evaluations \(GeneralOptions\.max_nfev\)"
                   r"|not refined)(; the start kept \(no decrease\))?$")


def _data(seed: int, n: int, N: int = 600, noise: float = 0.02
          ) -> tuple[control.StateSpace, np.ndarray, np.ndarray]:
    g = _plant(seed, n)
    rng = np.random.default_rng(seed + 100)
    U = rng.standard_normal((N, 1))
    Y = np.asarray(control.forced_response(g, U=U[:, 0]).outputs)[:, None]
    return g, U, Y + noise * np.std(Y) * rng.standard_normal(Y.shape)


def _refine(A0: np.ndarray, g: control.StateSpace, U: np.ndarray, Y: np.ndarray,
            **kw: object) -> _pem._Fit:
    opts: dict[str, object] = dict(criterion="simulation", B0=np.asarray(g.B),
                                   D0=np.asarray(g.D), feedthrough=True, max_nfev=200,
                                   regularization=1e-8, drift=True, rest_weight=0.1)
    return _pem.refine(A0, np.asarray(g.C), U, Y, None, **{**opts, **kw})  # type: ignore[arg-type]


def test_stop_reason_is_one_of_the_stated_ones():
    """Converged, capped and unrefinable fits each say why they stopped, in one of the
    stated forms; the count in the reason is the fit's own evaluation count, and a
    continued fit (``spent``) counts the evaluations before it and states the whole cap."""
    g, U, Y = _data(1, 4)
    A = np.asarray(g.A)
    done = _refine(0.97 * A, g, U, Y)
    capped = _refine(0.97 * A, g, U, Y, max_nfev=2)
    unstable = _refine(1.2 * A, g, U, Y)  # start outside the unit circle: not refined
    going_on = _refine(capped.A, g, U, Y, max_nfev=1, spent=capped.nfev)
    for f in (done, capped, unstable, going_on):
        assert _STOP.match(f.stop), f.stop
    assert done.stop.startswith(f"converged after {done.nfev} evaluations"), done.stop
    assert capped.stop.startswith("stopped at the cap of 2 evaluations"), capped.stop
    assert unstable.stop == "not refined" and unstable.nfev == 0
    assert going_on.stop.startswith(f"stopped at the cap of {capped.nfev + 1} "), going_on.stop
    assert going_on.nfev > capped.nfev


def test_run_off_the_negative_real_axis_is_skipped_only_where_it_repeats_the_first():
    """The refinement re-runs a rejected fit off the negative real axis only when the
    first run's iterates went there: a run whose iterates never did is the same run
    (same iterates, same criterion) with the constraint on, so skipping it loses
    nothing.  A start with a negative-real pole is flagged (that run differs: it is
    not refined at all)."""
    g, U, Y = _data(1, 4)
    A = np.asarray(g.A)  # poles 0.9 e^(+-0.3j), 0.6, 0.75: off the negative real axis
    free = _refine(0.97 * A, g, U, Y)
    assert not free.visited_negative_real
    kept = _refine(0.97 * A, g, U, Y, positive_real=True)
    assert kept.nfev == free.nfev and kept.cost == free.cost
    assert np.array_equal(kept.A, free.A)
    Aneg = A.copy()
    lam, V = np.linalg.eig(A)
    lam = np.where(np.abs(lam - 0.6) < 1e-9, -0.3, lam)  # one real pole moved to -0.3
    Aneg = np.real(V @ np.diag(lam) @ np.linalg.inv(V))
    assert _refine(Aneg, g, U, Y).visited_negative_real
    assert _refine(Aneg, g, U, Y, positive_real=True).stop == "not refined"


def test_pole_distance_is_that_of_the_pole_sets():
    """A similarity transform and a reordering leave the distance at rounding; one pole
    moved by 0.1 gives 0.1 (the Hausdorff distance of the pole sets)."""
    rng = np.random.default_rng(2)
    A = np.diag([0.9, 0.5, -0.2])
    T = rng.standard_normal((3, 3)) + 3 * np.eye(3)
    assert _general.pole_distance(A, np.linalg.solve(T, A @ T)) < 1e-12
    assert _general.pole_distance(A, np.diag([0.5, -0.2, 0.9])) == 0.0
    assert abs(_general.pole_distance(A, np.diag([0.9, 0.6, -0.2])) - 0.1) < 1e-12


def test_race_of_starts_goes_on_with_the_start_in_the_better_basin():
    """Two starts: the true plant's poles 3 % off, and poles far from them (a different
    basin, a criterion many times larger).  The start in the better basin goes on after
    the race, the refined model recovers the true poles, and the note says how many
    starts went on."""
    g, U, Y = _data(3, 4, noise=0.0)
    A = np.asarray(g.A)
    B, C, D = np.asarray(g.B), np.asarray(g.C), np.asarray(g.D)
    far = np.diag([0.2, -0.1, 0.05, 0.3])
    starts = [("far", far, B, C, D), ("near", 0.97 * A, B, C, D)]
    opts = GeneralOptions()
    kw = {"feedthrough": True, "max_nfev": opts.max_nfev,
          "regularization": opts.regularization}
    fit, note = _general._refine_simulation(starts, U, Y, None, opts, kw,
                                            admit=lambda f: True)
    assert "chosen: near" in note and "2 starts, 5 evaluations each, 1 going on" in note
    got = np.sort_complex(np.linalg.eigvals(fit.A))
    # noise-free: the bound of test_refinement_converges_to_the_true_poles_on_noise_free_data
    assert np.max(np.abs(got - np.sort_complex(np.asarray(g.poles())))) < 1e-4


def _robot_arm() -> tuple[np.ndarray, np.ndarray]:
    from conftest import find_shared

    shared = find_shared()
    f = None if shared is None else shared / "data" / "daisy" / "robot-arm.csv"
    if f is None or not f.is_file():
        pytest.skip("DaISy robot-arm.csv not found in <repo>/../shared/data/daisy/")
    d = np.loadtxt(f, delimiter=",", skiprows=1)
    return d[:, 0], d[:, 1]


@pytest.mark.parametrize("order", [4, 5])
def test_race_keeps_the_balanced_truncation_start_where_it_is_needed(order):
    """DaISy robot arm (the benchmark's split, q = 40), orders 4 and 5: the COVER start's
    refined criterion is 36x (order 4) and 32x (order 5) that of the balanced-truncation
    start (measured with both refined to convergence before the race existed, validation
    fit 94.5 % at both orders, benchmarks/identification_general.py); the race must still
    end in that basin.  85 %: the bound test_identification_daisy.py holds the robot arm
    to at orders 6 and 8."""
    u, y = _robot_arm()
    ni = int(0.6 * len(u))
    u, y = u - u[:ni].mean(), y - y[:ni].mean()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(u[:ni], y[:ni], dt=1.0, q=40, order=order, method="general")
    assert any(f"chosen: balanced truncation of COVER order {2 * order}" in n
               for n in res.notes), res.notes
    yh = np.asarray(control.forced_response(res.model, U=u).outputs)
    assert float(fit_percent(y[ni:], yh[ni:])[0]) > 85.0



def test_race_heads_rank_the_starts_as_the_trust_region_iteration_does():
    """DaISy robot arm (the benchmark's split, q = 40), order 3: the COVER start, still
    going after the race at a criterion above the balanced truncation's, ends ~25x below
    it (validation fit 79.1 %, benchmarks/identification_general.py).  With the race heads
    on MINPACK (``_pem.SHORT_NFEV`` = 0) the truncation has not converged within the race,
    ranks first and is kept: fit 3.9 %.  60 % lies between the two basins' fits."""
    from vvtlab.identification import _pem
    from vvtlab.identification._general import RACE_NFEV

    assert _pem.SHORT_NFEV >= RACE_NFEV  # the race heads iterate with "trf"
    u, y = _robot_arm()
    ni = int(0.6 * len(u))
    u, y = u - u[:ni].mean(), y - y[:ni].mean()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(u[:ni], y[:ni], dt=1.0, q=40, order=3, method="general")
    assert any("chosen: COVER (criterion" in n for n in res.notes), res.notes
    yh = np.asarray(control.forced_response(res.model, U=u).outputs)
    assert float(fit_percent(y[ni:], yh[ni:])[0]) > 60.0

def _jit() -> object:
    """The compiled kernels (numba, the optional extra ``fast``), or skip without numba."""
    pytest.importorskip("numba", reason="the compiled kernels need numba (vvtlab[fast])")
    from vvtlab.identification import _pem_jit
    return _pem_jit


@pytest.mark.parametrize(("p", "m", "n", "ticks"),
                         [(1, 1, 5, False), (2, 2, 4, False), (2, 1, 3, True), (1, 2, 1, False)])
def test_compiled_kernels_equal_the_numpy_reference(p, m, n, ticks, monkeypatch):
    """The numba kernels against the numpy code they replace (``_pem.regressors``,
    ``output_sensitivity``, ``_columns_gradient``, ``simulate``: the reference), on 2x2
    and 1x1 blocks, one and two outputs (free ``C``), measured rows and the from-rest
    block.  Both
    evaluate the same expressions and differ only in rounding order (a plain recursion
    against ``lfilter``'s transposed direct form, loops against ``matmul``/``einsum``):
    a few ulps of the stable recursions' scale; ``1e-12`` of scale leaves a margin of
    ~1e3 and is far below any formula error (a sign or a delay changes whole columns)."""
    J = _jit()
    monkeypatch.setattr(_pem, "_JIT", J)
    N = 240
    rng = np.random.default_rng(31 + n + 10 * p)
    U, A, sizes, th, Cb, B, x0 = _random_blocks(rng, N, p, m, n)
    free = p > 1
    sz = np.asarray(sizes, dtype=np.int64)
    X = _pem._drive(U)

    def close(got: np.ndarray, want: np.ndarray) -> None:
        assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()

    close(J.regressors(th, sz, Cb, X, U, m),  # type: ignore[attr-defined]
          _pem.regressors(th, sizes, Cb, U, feedthrough_inputs=m))
    rows = np.sort(rng.choice(N, 150, replace=False)) if ticks else None
    K = N if rows is None else rows.size
    nk = n * m + p * m + n
    r = rng.standard_normal(K * p + (K - K // 2) * p)  # measured rows, then from-rest
    wr = np.sqrt(0.1)
    dY0, dR0 = _pem.output_sensitivity(th, sizes, Cb, U, B, x0, free_c=free)
    T0 = _pem._columns_gradient(th, sizes, Cb, U, rows, r, nk + p, nk, free_c=free, rest_w=wr)
    dY, dR, TB, TX = J.sensitivities(th, sz, Cb, X, B, x0,  # type: ignore[attr-defined]
                                     *_pem._scatter(r, rows, N, p), wr, free)
    close(dY, dY0)
    close(dR, dR0)
    close(TB, T0[:, :n * m])
    close(TX, T0[:, nk - n:nk])
    Af = A / max(1.0, _pem.spectral_radius(A) / 0.95)
    Cf, Df = rng.standard_normal((p, n)), rng.standard_normal((p, m))
    y0 = _pem.simulate(Af, B, Cf, Df, U, x0)
    monkeypatch.setattr(_pem, "_JIT", False)  # the numpy recursion
    close(y0, _pem.simulate(Af, B, Cf, Df, U, x0))


@pytest.mark.parametrize("case", ["simulation", "multirate, two outputs", "prediction"])
def test_refinement_with_compiled_kernels_equals_the_numpy_path(case, monkeypatch):
    """A whole refinement with the compiled kernels and with the numpy reference
    (``_pem._JIT = False``, what runs without numba): the same evaluations, the same stop
    reason and the same model.  The kernels' rounding differs from numpy's by ulps (the
    test above), which the iteration carries along: Markov parameters agree to 1e-8 of
    their scale (measured ~1e-12 on the DaISy sets; the tolerance leaves room for an
    ill-conditioned step amplifying the ulps, still far below any fit difference read)."""
    _jit()
    g, U, Y = _data(5, 4, N=400)
    rows = None
    kw: dict[str, object] = {}
    if case == "multirate, two outputs":
        g2 = control.ss(g.A, g.B, np.vstack([np.asarray(g.C), np.ones((1, 4))]),
                        np.zeros((2, 1)), 1.0)
        Y = np.asarray(control.forced_response(g2, U=U[:, 0]).outputs).T
        Y = Y + 0.02 * np.std(Y) * np.random.default_rng(9).standard_normal(Y.shape)
        rows = np.arange(0, 400, 2)
        Y, g = Y[rows], g2
    if case == "prediction":
        kw = dict(criterion="prediction", rest_weight=0.0, drift=False)
    A0 = np.asarray(g.A) * 0.97

    def run() -> _pem._Fit:
        opts: dict[str, object] = dict(criterion="simulation", B0=np.asarray(g.B),
                                       D0=np.asarray(g.D), feedthrough=True, max_nfev=200,
                                       regularization=1e-8, drift=True, rest_weight=0.1)
        return _pem.refine(A0, np.asarray(g.C), U, Y, rows,  # type: ignore[arg-type]
                           **{**opts, **kw})

    monkeypatch.setattr(_pem, "_JIT", None)  # resolved again: the kernels
    fast = run()
    assert _pem._kernels() is not None
    monkeypatch.setattr(_pem, "_JIT", False)
    ref = run()
    assert (fast.stop, fast.nfev) == (ref.stop, ref.nfev)
    assert fast.stop.startswith("converged"), fast.stop

    def markov(f: _pem._Fit) -> np.ndarray:
        return np.concatenate([f.D.ravel()] + [
            (f.C @ np.linalg.matrix_power(f.A, k) @ f.B).ravel() for k in range(40)])

    hm, h0 = markov(fast), markov(ref)
    assert np.abs(hm - h0).max() <= 1e-8 * np.abs(h0).max()
    assert abs(fast.cost - ref.cost) <= 1e-8 * ref.cost


def test_without_numba_the_numpy_path_runs(monkeypatch):
    """numba is an optional extra: where it does not import, the kernels resolve to None
    and the refinement runs on the numpy reference (and says that it converged)."""
    import sys
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba -> ImportError
    monkeypatch.delitem(sys.modules, "vvtlab.identification._pem_jit", raising=False)
    monkeypatch.delattr(sys.modules["vvtlab.identification"], "_pem_jit", raising=False)
    monkeypatch.setattr(_pem, "_JIT", None)
    assert _pem._kernels() is None
    g, U, Y = _data(5, 4, N=300)
    fit = _refine(np.asarray(g.A) * 0.97, g, U, Y)
    assert fit.stop.startswith("converged"), fit.stop

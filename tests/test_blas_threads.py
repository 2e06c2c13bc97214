"""One BLAS thread inside identification, the caller's setting back afterwards (vvtlab._blas).

A threaded OpenBLAS makes identification's many small tall solves several times slower
(``benchmarks/identification_general.py`` prints vvtlab at the default thread count);
``identify`` and ``markov_general`` run with one BLAS thread and restore the count.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

threadpoolctl = pytest.importorskip("threadpoolctl")

import vvtlab  # noqa: E402
from vvtlab._blas import one_blas_thread  # noqa: E402
from vvtlab.identification import _identify  # noqa: E402


def _blas_threads() -> set[int]:
    return {d["num_threads"] for d in threadpoolctl.threadpool_info()
            if d["user_api"] == "blas"}


@pytest.fixture
def two_threads():  # type: ignore[no-untyped-def]
    import scipy.linalg  # noqa: F401  (both wheels' BLAS loaded)

    with threadpoolctl.threadpool_limits(2, user_api="blas"):
        if _blas_threads() != {2}:
            pytest.skip(f"this BLAS cannot run 2 threads here ({_blas_threads()})")
        yield


def test_the_block_runs_on_one_thread_and_the_count_comes_back(two_threads) -> None:  # type: ignore[no-untyped-def]
    with one_blas_thread():
        assert _blas_threads() == {1}
        with one_blas_thread():  # nested: still one, and the outer exit restores
            assert _blas_threads() == {1}
        assert _blas_threads() == {1}
    assert _blas_threads() == {2}


def test_an_error_in_the_block_still_restores_the_count(two_threads) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ZeroDivisionError), one_blas_thread():
        1 / 0  # noqa: B018
    assert _blas_threads() == {2}


def test_a_worker_thread_leaves_the_blas_alone(two_threads) -> None:  # type: ignore[no-untyped-def]
    seen: list[set[int]] = []

    def work() -> None:
        with one_blas_thread():
            seen.append(_blas_threads())

    t = threading.Thread(target=work)
    t.start()
    t.join(30)
    assert not t.is_alive()
    assert seen == [{2}]  # not limited there (see vvtlab._blas: OpenBLAS and threads)
    assert _blas_threads() == {2}


def test_identify_works_on_one_thread_and_restores(two_threads, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    seen: list[set[int]] = []
    real = _identify.qmarkov_cover

    def spy(*a, **k):  # type: ignore[no-untyped-def]
        seen.append(_blas_threads())
        return real(*a, **k)

    monkeypatch.setattr(_identify, "qmarkov_cover", spy)
    rng = np.random.default_rng(3)
    u = rng.standard_normal(400)
    y = np.convolve(u, 0.8 ** np.arange(30))[:400] + 0.01 * rng.standard_normal(400)
    vvtlab.identify(u, y, dt=1.0, q=20, order=1, method="general")
    assert seen and all(s == {1} for s in seen)
    assert _blas_threads() == {2}
    from vvtlab.identification import markov_general

    markov_general(u, y, 10, dt=1.0)
    assert _blas_threads() == {2}


def test_the_server_process_limit_lasts_and_can_be_declined() -> None:
    import os
    import subprocess
    import sys

    code = ("import scipy.linalg, threadpoolctl\n"
            "threadpoolctl.threadpool_limits(2, user_api='blas')\n"
            "from vvtlab._blas import one_blas_thread_for_this_process as f\n"
            "f()\n"
            "print(sorted({d['num_threads'] for d in threadpoolctl.threadpool_info()"
            " if d['user_api'] == 'blas'}))\n")
    env = {k: v for k, v in os.environ.items() if k != "VVTLAB_BLAS_THREADS"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True, timeout=120).stdout.strip()
    kept = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**env, "VVTLAB_BLAS_THREADS": "keep"}, check=True,
                          timeout=120).stdout.strip()
    if kept != "[2]":
        pytest.skip(f"this BLAS cannot run 2 threads here ({kept})")
    assert out == "[1]"

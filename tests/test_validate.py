"""The one validation module (vvtlab._validate) and the rules docs/conventions.md states.

A wrong type is a TypeError, a wrong value a ValueError, the message starts with
``function: argument``; ranges come from the data they guard (the PRBS orders from the
taps table); and the packages do not carry inline copies of the checks.
"""

from __future__ import annotations

import re
from pathlib import Path

import control
import numpy as np
import pytest

from vvtlab._validate import (
    check_bool,
    check_choice,
    check_integer,
    check_positive,
    check_signal,
    is_discrete,
    renamed_argument,
)

SRC = Path(__file__).resolve().parents[1] / "src" / "vvtlab"


@pytest.mark.parametrize(("value", "error"), [
    (2.0, TypeError), ("3", TypeError), (True, TypeError), (np.bool_(True), TypeError),
    (1, ValueError), (21, ValueError),
])
def test_integer_type_is_a_type_error_and_range_a_value_error(value, error):
    with pytest.raises(error, match=r"^prbs: order must be an integer"):
        check_integer(value, "prbs: order", lo=2, hi=20)
    assert check_integer(np.int16(7), "prbs: order", lo=2, hi=20) == 7


def test_positive_choice_bool_signal_discrete():
    with pytest.raises(TypeError, match=r"^f: x must be a number, got str"):
        check_positive("1", "f: x")
    with pytest.raises(ValueError, match=r"^f: x must be a number > 0, got -1"):
        check_positive(-1, "f: x")
    with pytest.raises(ValueError, match=r"^f: x must be a finite number"):
        check_positive(float("inf"), "f: x")
    with pytest.raises(ValueError, match=r"^f: kind must be one of 'a', 'b', got 'c'"):
        check_choice("c", "f: kind", ("a", "b"))
    with pytest.raises(ValueError, match="must be one of"):
        check_choice(["a"], "f: kind", ("a", "b"))  # unhashable: just not one of them
    with pytest.raises(TypeError, match=r"^f: flag must be True or False, got int 1"):
        check_bool(1, "f: flag")
    assert check_bool(np.bool_(False), "f: flag") is False
    with pytest.raises(ValueError, match=r"^f: y must have shape \(N,\) or \(N, channels\)"):
        check_signal(np.zeros((2, 2, 2)), "f: y")
    with pytest.raises(ValueError, match=r"^f: y contains NaN or Inf \(first at sample 3\)"):
        check_signal([0, 1, 2, np.nan], "f: y")
    with pytest.raises(ValueError, match="must be real"):
        check_signal([1j], "f: y")
    assert is_discrete(control.ss([], [], [], [[1.0]], 0.01))
    assert not is_discrete(control.ss([], [], [], [[1.0]]))
    assert not is_discrete(control.ss([], [], [], [[1.0]], True))  # no period: not "discrete"


def test_renamed_argument_warns_and_refuses_both():
    assert renamed_argument(None, None, "f: q", "markov", default=60) == 60
    with pytest.warns(DeprecationWarning, match="f: markov= is deprecated, pass q="):
        assert renamed_argument(None, 5, "f: q", "markov") == 5
    with pytest.raises(TypeError, match="f: give q, not both q and its deprecated name"):
        renamed_argument(5, 5, "f: q", "markov")
    with pytest.raises(TypeError, match="f: q is required"):
        renamed_argument(None, None, "f: q", "markov", required=True)


def test_prbs_order_range_is_the_taps_tables_everywhere(monkeypatch):
    # the identification's PRBS recognition reads the orders from MSEQ_TAPS, as the
    # generators do: a larger table widens both (no second "2..20" typed anywhere)
    import vvtlab.identification._prbs_detect as det
    from vvtlab.identification import markov_prbs
    from vvtlab.signals import MSEQ_TAPS, inverse_prbs

    lo, hi = min(MSEQ_TAPS), max(MSEQ_TAPS)
    assert det.PRBS_ORDERS == range(lo, hi + 1)
    u = inverse_prbs(5, periods=2)
    for bad in (lo - 1, hi + 1):
        with pytest.raises(ValueError, match=rf"prbs_order must be an integer in {lo}\.\.{hi}"):
            markov_prbs(u, u, prbs_order=bad)
        with pytest.raises(ValueError, match=rf"inverse_prbs: order must be an integer in "
                                             rf"{lo}\.\.{hi}"):
            inverse_prbs(bad)
    src = (SRC / "identification" / "_prbs_detect.py").read_text() + \
        (SRC / "identification" / "_markov_prbs.py").read_text()
    assert "range(2, 21)" not in src and "<= 20" not in src


#: Inline ``isinstance(x, bool) or not isinstance(...)`` checks left in packages other
#: helpers of issue 12 own (they switch to vvtlab._validate; the integrator empties this).
_INLINE_CHECKS_TO_FIX_AT_MERGE: set[str] = set()


def test_no_inline_copies_of_the_checks():
    pattern = re.compile(r"isinstance\([^()]*, bool[^()]*\) or not isinstance\(")
    found = {str(p.relative_to(SRC)) for p in SRC.rglob("*.py")
             if p.name != "_validate.py" and pattern.search(p.read_text(encoding="utf-8"))}
    assert found <= _INLINE_CHECKS_TO_FIX_AT_MERGE, sorted(found - _INLINE_CHECKS_TO_FIX_AT_MERGE)
    assert found == _INLINE_CHECKS_TO_FIX_AT_MERGE, (
        f"allow-list entries no longer needed: {sorted(_INLINE_CHECKS_TO_FIX_AT_MERGE - found)}")

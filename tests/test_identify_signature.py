"""The one ``identify`` signature (issue 22, point 3): at most 12 parameters, what is
required shows as required, each option has one spelling (an option group field), the
keywords moved this release warn with their new spelling, last release's ones and
``identify_record`` raise, and old and new spellings compute the same thing."""

from __future__ import annotations

import dataclasses
import inspect
import re
import warnings

import numpy as np
import pytest
import scipy.signal as sig

import vvtlab
from vvtlab.identification import (
    CancelRule,
    GeneralOptions,
    IdentifyOptions,
    LoopOptions,
    MarkovOptions,
    OrderSelection,
    PrbsOptions,
    TrustOptions,
    identify,
    identify_record,
)
from vvtlab.io import Record

DT = 0.005
GROUPS = (PrbsOptions, MarkovOptions, LoopOptions, GeneralOptions, OrderSelection,
          TrustOptions)
#: Field names two groups share from before this release, each a different setting of a
#: different stage (not one option spelled twice).  Renaming them would be one more
#: deprecation round for users; they stay listed here, and a NEW shared name fails.
KNOWN_SHARED = {
    # GeneralOptions: the one-step-prediction tail; OrderSelection: the validation tail
    "holdout": {"GeneralOptions", "OrderSelection"},
    # GeneralOptions: refinement vs COVER; TrustOptions: rival estimator vs kept model
    "keep_margin": {"GeneralOptions", "TrustOptions"},
}
#: This release's moved keywords -> (a value, the exact spelling the warning asks for).
MOVED = {
    "prbs_order": (7, "options=PrbsOptions(prbs_order=7)"),
    "output_mode": ("held", "options=MarkovOptions(output_mode='held')"),
    "feedthrough": (False, "options=MarkovOptions(feedthrough=False)"),
    "prbs": (PrbsOptions(discard_periods=1),
             "options=" + repr(PrbsOptions(discard_periods=1))),
    "estimator": (MarkovOptions(n_markov=100), "options=" + repr(MarkovOptions(n_markov=100))),
    "general": (GeneralOptions(), "options=" + repr(GeneralOptions())),
    "order_selection": (OrderSelection(max_order=2),
                        "options=" + repr(OrderSelection(max_order=2))),
    "trust": (TrustOptions(validate=False), "options=" + repr(TrustOptions(validate=False))),
}
#: Closed-loop ones (LoopOptions), run with setup="controller".
MOVED_LOOP = {
    "loop_method": ("formula", "options=LoopOptions(loop_method='formula')"),
    "approach": ("b", "options=LoopOptions(approach='b')"),
    "cancel": (False, "options=LoopOptions(cancel=False)"),
    "controller_discretization": ("zoh", "options=LoopOptions(discretization='zoh')"),
    "command": (None, "options=LoopOptions(command=None)"),
}
RECORD = "a Record: identify(Record.from_arrays(u, y, dt=dt, output_times=times, t0=t0)"
REMOVED = {
    "discard_periods": "options=PrbsOptions(discard_periods=...)",
    "output_offset": "options=PrbsOptions(output_offset=...)",
    "arx_order": "options=MarkovOptions(arx_order=...)",
    "n_markov": "options=MarkovOptions(n_markov=...)",
    "cancel_tol": "options=LoopOptions(cancel=CancelRule(tol=...))",
    "cancel_rtol": "options=LoopOptions(cancel=CancelRule(rtol=...))",
    "markov": "q=...",
}


def _prbs_data(periods: int = 3):
    r = vvtlab.inverse_prbs(7, periods=periods)
    return r, sig.lfilter([0, 0.1], [1, -0.9], r)


def test_identify_has_at_most_12_parameters_and_q_and_order_are_required():
    params = inspect.signature(identify).parameters
    assert len(params) <= 12, list(params)
    for name in ("q", "order"):
        assert params[name].kind is inspect.Parameter.KEYWORD_ONLY
        assert params[name].default is inspect.Parameter.empty  # shown as required
    assert [p.name for p in params.values()
            if p.kind is inspect.Parameter.VAR_KEYWORD] == ["moved"]
    r, y = _prbs_data()
    with pytest.raises(TypeError, match="'q'"):
        identify(r, y, dt=DT, order=1)  # type: ignore[call-arg]
    with pytest.raises(TypeError, match="'order'"):
        identify(r, y, dt=DT, q=10)  # type: ignore[call-arg]


def test_each_option_has_one_spelling():
    params = set(inspect.signature(identify).parameters)
    owners: dict[str, set[str]] = {}
    for cls in GROUPS:
        for f in dataclasses.fields(cls):
            if f.init:
                owners.setdefault(f.name, set()).add(cls.__name__)
    # no identify parameter is also a field of an option group
    assert not {n: o for n, o in owners.items() if n in params}
    # no two groups share a field name, except the listed pre-existing ones
    shared = {n: o for n, o in owners.items() if len(o) > 1}
    assert shared == KNOWN_SHARED
    # the moved keywords are not parameters any more
    assert not (set(MOVED) | set(MOVED_LOOP) | set(REMOVED)) & params


def test_every_moved_keyword_warns_once_with_its_new_spelling():
    r, y = _prbs_data()
    ticks = np.arange(0, r.size, 3)
    for old, (value, new) in MOVED.items():
        extra = {"output_times": ticks * DT} if old == "output_mode" else {}
        yy = y[ticks] if extra else y
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            identify(r, yy, dt=DT, q=10, order=1, **{old: value}, **extra)
        msgs = [str(w.message) for w in caught if w.category is DeprecationWarning]
        want = f"identify: {old}= is deprecated; use {new}"
        assert want in msgs, (old, msgs)
        assert sum(m.startswith(f"identify: {old}=") for m in msgs) == 1
        assert all(w.filename == __file__ for w in caught
                   if w.category is DeprecationWarning)  # points at the caller
    for old, (value, new) in MOVED_LOOP.items():
        with pytest.warns(DeprecationWarning,
                          match=f"^identify: {old}= is deprecated; use {re.escape(new)}$"):
            identify(r, sig.lfilter([0, 0.05], [1, -0.85], r), dt=DT, q=10, order=1,
                     setup="controller", controller=0.5, **{old: value})
    for old, value in (("output_times", np.arange(r.size) * DT), ("t0", 0.0)):
        with pytest.warns(DeprecationWarning,
                          match=f"^identify: {old}= is deprecated; use {re.escape(RECORD)}"):
            identify(r, y, dt=DT, q=10, order=1, **{old: value})


def test_last_release_keywords_identify_record_and_unknown_keywords_raise():
    r, y = _prbs_data()
    for old, new in REMOVED.items():
        with pytest.raises(TypeError,
                           match=f"^identify: {old}= was removed; use {re.escape(new)}$"):
            identify(r, y, dt=DT, q=10, order=1, **{old: 1})
    with pytest.raises(TypeError, match=r"^identify_record was removed; use "
                                        r"identify\(data, input=\.\.\., output=\.\.\.\)"):
        identify_record(Record.from_arrays(r, y, dt=DT), input="u", output="y", q=10,
                        order=1)
    with pytest.raises(TypeError,
                       match=r"^identify: got an unexpected keyword argument 'prbs_ordr'$"):
        identify(r, y, dt=DT, q=10, order=1, prbs_ordr=7)


def test_both_spellings_at_once_and_bad_options_raise_naming_them():
    r, y = _prbs_data()
    cases = (
        (dict(prbs_order=7, options=PrbsOptions()),
         "identify: prbs_order= and options=PrbsOptions(...) both given; use only "
         "options=PrbsOptions(prbs_order=7)"),
        (dict(prbs=PrbsOptions(), options=(PrbsOptions(),)),
         "identify: prbs= and options=PrbsOptions(...) both given"),
        (dict(prbs_order=7, prbs=PrbsOptions()),
         "identify: prbs= and PrbsOptions fields given as keywords"),
        (dict(feedthrough=False, options=[MarkovOptions()]),
         "identify: feedthrough= and options=MarkovOptions(...) both given"),
        (dict(options=(PrbsOptions(), PrbsOptions(discard_periods=1))),
         "identify: options: PrbsOptions given twice"),
        (dict(options=CancelRule()), "identify: options: expected an option object "
         "(PrbsOptions, MarkovOptions, LoopOptions, OrderSelection, TrustOptions, "
         "GeneralOptions, IdentifyOptions) or a tuple of them, got CancelRule"),
        (dict(options=(IdentifyOptions(),)),
         "identify: options: an IdentifyOptions is given alone"))
    for kw, msg in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            with pytest.raises(TypeError, match=f"^{re.escape(msg)}"):
                identify(r, y, dt=DT, q=10, order=1, **kw)
    with pytest.raises(ValueError, match=r"^identify: options: LoopOptions is for a "
                                         r"closed-loop setup"):
        identify(r, y, dt=DT, q=10, order=1, options=LoopOptions())
    with pytest.raises(TypeError, match=r"^identify: LoopOptions.command: the channel "
                                        r"name 'u' needs a Record"):
        identify(r, y, dt=DT, q=10, order=1, setup="controller", controller=0.5,
                 options=LoopOptions(command="u"))
    with pytest.raises(ValueError, match=r"^LoopOptions.approach"):
        LoopOptions(approach="c")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^LoopOptions.loop_method"):
        LoopOptions(loop_method="ratio")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^MarkovOptions.output_mode"):
        MarkovOptions(output_mode="hold")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^MarkovOptions.feedthrough"):
        MarkovOptions(feedthrough=0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^PrbsOptions.prbs_order"):
        PrbsOptions(prbs_order=1)


def test_loop_options_with_an_array_command_hash_and_compare():
    a = np.arange(5.0)
    one, same, other = (LoopOptions(command=a), LoopOptions(command=a.copy()),
                        LoopOptions(command=a + 1))
    assert one == same and hash(one) == hash(same) and one != other
    assert LoopOptions(command="u") != LoopOptions(command="v")
    assert "command" not in repr(one)
    assert LoopOptions(cancel=False).rule == CancelRule(enabled=False)


# -------------------------------------------------- same computation, old and new spelling


def _same(a, b):
    # the same options reach the same code: equal to round-off of a repeated computation
    # (1e-12 relative; they are in fact bit-identical here)
    np.testing.assert_allclose(a.markov, b.markov, rtol=1e-12, atol=0)
    np.testing.assert_allclose(np.sort_complex(a.model.poles()),
                               np.sort_complex(b.model.poles()), rtol=1e-12, atol=0)


def test_old_and_new_spellings_give_the_same_model():
    r, y = _prbs_data()
    # the loop of G = 0.1 z^-1 / (1 - 0.9 z^-1) with K = 0.5: H = GK / (1 + GK)
    ycl = sig.lfilter([0, 0.05], [1, -0.85], r)
    ticks = np.arange(1, r.size, 3)
    times = ticks * DT - 0.0013  # between ticks: the ceil rule
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        old = [
            identify(r, y, dt=DT, q=10, order=1, prbs_order=7),
            identify(r, y[ticks], dt=DT, q=10, order=1, output_times=times,
                     output_mode="held", feedthrough=False),
            identify(r, ycl, dt=DT, q=10, order=1, setup="controller", controller=0.5,
                     prbs_order=7, approach="b", cancel=CancelRule(tol=0.1),
                     loop_method="formula"),
        ]
        new = [
            identify(r, y, dt=DT, q=10, order=1, options=PrbsOptions(prbs_order=7)),
            identify(Record.from_arrays(r, y[ticks], dt=DT, output_times=times),
                     input="u", output="y", q=10, order=1,
                     options=MarkovOptions(output_mode="held", feedthrough=False)),
            identify(r, ycl, dt=DT, q=10, order=1, setup="controller", controller=0.5,
                     options=(PrbsOptions(prbs_order=7),
                              LoopOptions(approach="b", cancel=CancelRule(tol=0.1),
                                          loop_method="formula"))),
        ]
    for a, b in zip(old, new, strict=True):
        _same(a, b)
        assert a.options == b.options
    # the options a run used repeat it
    again = identify(r, ycl, dt=DT, q=10, order=1, setup="controller", controller=0.5,
                     options=new[2].options)
    _same(again, new[2])


def test_an_option_group_the_run_does_not_use_is_named_in_the_notes():
    r, y = _prbs_data()
    res = identify(r, y, dt=DT, q=10, order=1,
                   options=(GeneralOptions(), OrderSelection(max_order=3)))
    assert res.method == "prbs"
    assert any(n.startswith("options: GeneralOptions not used") for n in res.notes)
    assert "options: OrderSelection not used (order was given)" in res.notes
    u = np.random.default_rng(0).standard_normal(1500)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        gen = identify(u, sig.lfilter([0, 0.1], [1, -0.9], u), dt=DT, q=10, order=1,
                       options=PrbsOptions(discard_periods=1))
    assert gen.method == "general"
    assert any(n.startswith("options: PrbsOptions not used by the 'general' estimator")
               for n in gen.notes)
    assert not any(n.startswith("options:")
                   for n in identify(r, y, dt=DT, q=10, order=1).notes)


def test_record_from_arrays_names_its_channels_and_carries_several_event_outputs():
    # one input, two outputs sampled every third tick at the same times: the record
    # (channels u, y1, y2) gives the same computation as the old output_times= call
    r, y = _prbs_data()
    Y = np.column_stack([y, sig.lfilter([0, 0.2], [1, -0.5], r)])
    ticks = np.arange(1, r.size, 3)
    times = ticks * DT
    rec = Record.from_arrays(r, Y[ticks], dt=DT, output_times=times)
    assert rec.channels == ("u", "y1", "y2") and set(rec.events) == {"y1", "y2"}
    assert Record.from_arrays(np.column_stack([r, r]), y, dt=DT).channels == (
        "u1", "u2", "y")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        new = identify(rec, input="u", output=["y1", "y2"], q=10, order=2)
        with pytest.warns(DeprecationWarning, match="^identify: output_times= is deprecated"):
            old = identify(r, Y[ticks], dt=DT, output_times=times, q=10, order=2)
    _same(old, new)
    assert new.model.output_labels == ["y1", "y2"]
    mixed = Record(dt=DT, fast={"u": r, "f": y}, events={"y1": (times, Y[ticks, 0])})
    with pytest.raises(ValueError, match=r"^identify: output: \['f', 'y1'\] must be all "
                                         r"fast channels or event channels"):
        identify(mixed, input="u", output=["f", "y1"], q=10, order=2)
    with pytest.raises(ValueError, match=r"^Record.from_arrays: u must have shape"):
        Record.from_arrays(np.zeros((4, 2, 2)), y, dt=DT)


def test_loop_options_command_names_a_record_channel():
    # the recorded command by channel name (a Record) or as the array: the same run
    r, _ = _prbs_data()
    ycl = sig.lfilter([0, 0.05], [1, -0.85], r)  # G K / (1 + G K), K = 0.5
    u = 0.5 * (r - ycl)
    rec = Record(dt=DT, fast={"r": r, "u": u, "y": ycl})
    kw = dict(input="r", output="y", q=10, order=1, setup="controller", controller=0.5)
    by_name = identify(rec, **kw, options=LoopOptions(command="u"))
    by_array = identify(rec, **kw, options=LoopOptions(command=u))
    assert by_name.loop_method == by_array.loop_method == "command"
    _same(by_name, by_array)
    with pytest.raises(ValueError, match=r"^identify: LoopOptions.command: 'v' is not a "
                                         r"fast channel of the record"):
        identify(rec, **kw, options=LoopOptions(command="v"))

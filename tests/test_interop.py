"""Interop: Record <-> pandas, identification by channel name (Record, TimeResponseData),
named models that python-control connects without relabelling."""

from __future__ import annotations

import json
import warnings

import control
import numpy as np
import pytest

import vvtlab as v
from vvtlab.design import discretize, occ, pi_controller
from vvtlab.identification import (
    MarkovOptions,
    PrbsOptions,
    identify,
    label_identification,
)
from vvtlab.io import EventChannel, Record, load_model, read_record, write_record

pd = pytest.importorskip("pandas")

DT = 0.005
# a VVT-like plant (°CA per V): 2nd order, discrete at the 5 ms tick
PLANT = control.c2d(control.ss(control.tf([60.0], [0.05, 1.0, 0.0]) * control.tf(
    [1.0], [0.02, 1.0])), DT)


def _closed_loop_record(kp: float = 0.1) -> Record:
    """Controller setup: r -> (P controller) -> u -> plant -> phase, inverse PRBS order 8."""
    r = v.inverse_prbs(8, amplitude=5.0, periods=3)
    loop = control.feedback(PLANT * kp)
    phase = control.forced_response(loop, U=r).outputs
    u = kp * (r - phase)
    t0 = 1234.5
    return Record(dt=DT, t0=t0, fast={"r": r, "u": u, "phase": phase},
                  units={"r": "degCA", "u": "V", "phase": "degCA"},
                  metadata={"bench": "synthetic"})


def test_record_pandas_round_trip_is_exact_with_events():
    rng = np.random.default_rng(3)
    times = np.sort(rng.uniform(0.0, 0.5, 37)) + 1234.5
    rec = Record(dt=DT, t0=1234.5, fast={"r": rng.normal(size=100), "rpm": np.full(100, 1500.0)},
                 events={"phase": EventChannel(times, rng.normal(size=37)),
                         "oil": EventChannel([1234.6, 1234.7], [60.0, 61.0])},
                 units={"r": "degCA", "phase": "degCA", "rpm": "rpm"},
                 metadata={"source": "test"})
    df = rec.to_pandas()
    assert list(df.columns) == ["r", "rpm"] and df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), rec.time)
    back = Record.from_pandas(df)
    assert back == rec  # exact: values, times, dt, t0, units, metadata, event channels
    for name in rec.events:
        np.testing.assert_array_equal(back.events[name].times, rec.events[name].times)
    # events given explicitly, time index without attrs: dt from the index
    plain = pd.DataFrame({"r": rec["r"]}, index=rec.time)
    phase = pd.Series(rec.events["phase"].values, index=rec.events["phase"].times)
    again = Record.from_pandas(plain, {"phase": phase})
    assert again.dt == pytest.approx(DT, rel=1e-9) and again.t0 == 1234.5
    np.testing.assert_array_equal(again.events["phase"].values, rec.events["phase"].values)


def test_record_pandas_frame_survives_parquet_with_events(tmp_path):
    """Issue 20.6: ``to_pandas().to_parquet()`` used to raise (event Series in attrs are
    not JSON); the frame read back by ``pandas.read_parquet`` gives the record exactly."""
    pytest.importorskip("pyarrow")
    rng = np.random.default_rng(11)
    # event times off the 5 ms fast grid (crank events), with values to the full precision
    times = 2.0 + np.sort(rng.uniform(0.0, 0.5, 23)) + 1e-4 / 3
    rec = Record(dt=DT, t0=2.0, fast={"r": rng.normal(size=100), "u": rng.normal(size=100)},
                 events={"phase": EventChannel(times, rng.normal(size=23))},
                 units={"r": "degCA", "u": "V", "phase": "degCA"},
                 metadata={"bench": "synthetic", "rpm": "1500"})
    assert not np.any(np.isclose((times - rec.t0) / DT % 1.0, 0.0, atol=1e-6))
    df = rec.to_pandas()
    json.dumps(df.attrs)  # JSON-safe: what pandas stores in the Parquet metadata
    path = tmp_path / "frame.parquet"
    df.to_parquet(path)
    back = Record.from_pandas(pd.read_parquet(path))
    assert back == rec  # exact: values, event times and values, dt, t0, units, metadata
    np.testing.assert_array_equal(back.events["phase"].times, times)
    # the events argument takes the same dict, an EventChannel or a Series
    assert Record.from_pandas(df, {"phase": rec.events["phase"]}) == rec
    with pytest.raises(ValueError, match=r"from_pandas: events\['phase'\] must have"):
        Record.from_pandas(df, {"phase": {"times": [2.1]}})
    with pytest.raises(TypeError, match=r"from_pandas: events\['phase'\] must be"):
        Record.from_pandas(df, {"phase": [1.0, 2.0]})


def test_record_accepts_a_dataframe_and_refuses_bad_frames():
    df = pd.DataFrame({"r": np.arange(5.0), "u": np.ones(5)})
    rec = Record(dt=0.01, fast=df)
    assert rec.channels == ("r", "u") and rec.n_samples == 5
    assert Record.from_pandas(df, dt=0.01) == rec  # RangeIndex: ticks, t0 = 0
    jittered = pd.DataFrame({"r": np.arange(3.0)}, index=[0.0, 0.01, 0.0205])
    with pytest.raises(ValueError, match="not a uniform time grid"):
        Record.from_pandas(jittered)
    with pytest.raises(ValueError, match="reserved"):
        Record(dt=0.01, fast=pd.DataFrame({"t": [0.0, 1.0]}))
    with pytest.raises(TypeError, match="DataFrame"):
        Record.from_pandas({"r": [1.0]})


def _identified(rec: Record):
    return identify(rec, input="r", output="phase", q=40, order=3, setup="controller",
                    controller=0.1, options=MarkovOptions(feedthrough=False))


def test_identify_on_a_record_names_the_models_after_the_channels():
    rec = _closed_loop_record()
    res = _identified(rec)
    G = res.model
    assert G.name == "G" and G.input_labels == ["u"] and G.output_labels == ["phase"]
    assert res.closed_loop.input_labels == ["r"] and res.closed_loop.output_labels == ["phase"]
    assert res.controller.input_labels == ["e"] and res.controller.output_labels == ["u"]
    # same numbers as identify on the arrays (labels only differ): the same computation
    ref = identify(rec["r"], rec["phase"], dt=DT, q=40, order=3, setup="controller", controller=0.1,
                   options=MarkovOptions(feedthrough=False))
    np.testing.assert_array_equal(np.asarray(G.A), np.asarray(ref.model.A))
    np.testing.assert_array_equal(res.markov, ref.markov)
    # the identified plant is the true plant (noise-free data; measured 9e-5 relative on the
    # first 30 Markov parameters: q = 40 of a plant with an integrator)
    h_true = np.asarray(control.impulse_response(PLANT, T=np.arange(30) * DT).outputs).ravel()
    h_id = np.asarray(control.impulse_response(G, T=np.arange(30) * DT).outputs).ravel()
    assert np.max(np.abs(h_id - h_true)) < 1e-3 * np.max(np.abs(h_true))


@pytest.mark.parametrize("design", ["occ", "pi"])
def test_interconnect_identified_plant_and_designed_controller_without_relabelling(design):
    G = _identified(_closed_loop_record()).model
    if design == "pi":
        K = discretize(pi_controller(0.05, 0.2), DT)
    else:
        K = occ(G, ybar=[40.0], W=1.0, V=0.01, R=1.0, integrator="series").controller
    assert K.input_labels == ["e"] and K.output_labels == ["u"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an unconnected signal would warn (UserWarning)
        for cat in (DeprecationWarning, PendingDeprecationWarning, FutureWarning):
            warnings.simplefilter("default", cat)  # a newer release's notices about itself
        T = control.interconnect([G, K, control.summing_junction(["r", "-phase"], "e")],
                                 inputs="r", outputs="phase")
    ref = control.feedback(G * K)
    z = np.exp(1j * 2 * np.pi * np.array([0.1, 1.0, 10.0]) * DT)
    np.testing.assert_allclose(T(z).ravel(), ref(z).ravel(), rtol=1e-9)
    assert np.all(np.abs(T.poles()) < 1.0)  # a working loop
    assert abs(float(control.dcgain(T)) - 1.0) < 1e-6  # integral action tracks r


def test_identify_accepts_time_response_data():
    r = v.inverse_prbs(8, amplitude=1.0, periods=2)
    g = control.ss(PLANT, inputs="u", outputs="phase", name="bench")
    resp = control.forced_response(g, T=1.0 + np.arange(r.size) * DT, U=r)
    res = label_identification(identify(resp, q=30, order=3, options=PrbsOptions(prbs_order=8)),
                               inputs="u", outputs="phase", name="Gid")
    ref = identify(r, resp.outputs, dt=DT, q=30, order=3, options=PrbsOptions(prbs_order=8))
    assert res.model.name == "Gid" and res.model.input_labels == ["u"]
    assert res.model.output_labels == ["phase"]
    np.testing.assert_allclose(control.dcgain(res.model), control.dcgain(ref.model), rtol=1e-12)
    # the response's own labels name the models; its time base is t0 and dt
    plain = identify(resp, q=30, order=3, options=PrbsOptions(prbs_order=8))
    assert plain.model.input_labels == ["u"] and plain.model.output_labels == ["phase"]
    np.testing.assert_allclose(plain.markov, ref.markov, rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match=r"^identify: input: \['x'\] not among"):
        identify(resp, input="x", q=30, order=3)
    with pytest.raises(TypeError, match=r"^identify: y comes from the TimeResponseData"):
        identify(resp, resp.outputs, q=30, order=3)
    with pytest.raises(TypeError, match=r"^identify: input and output name the channels"):
        identify(r, resp.outputs, dt=DT, input="r", q=30, order=3)
    with pytest.raises(TypeError, match=r"^identify: dt is required when data is an array"):
        identify(r, resp.outputs, q=30, order=3)
    with pytest.raises(TypeError, match=r"^identify: y is required"):
        identify(r, dt=DT, q=30, order=3)


def test_identify_hints_at_a_transposed_array():
    r = v.inverse_prbs(8, periods=2)
    y = control.forced_response(PLANT, U=r).outputs
    with pytest.raises(ValueError, match=r"looks transposed.*u\.T"):
        identify(np.vstack([r, r]), y, dt=DT, q=10, order=2, setup="general")
    with pytest.raises(ValueError, match=r"y has shape \(1, 1020\).*transposed"):
        identify(r, y.reshape(1, -1), dt=DT, q=10, order=2)


def test_identify_on_a_record_needs_the_channel_names():
    with pytest.raises(ValueError, match=r"^identify: input and output: name the channels"):
        identify(_closed_loop_record(), dt=DT, q=10, order=2)


def test_identify_takes_labels_from_pandas_series():
    r = v.inverse_prbs(8, periods=2)
    y = control.forced_response(PLANT, U=r).outputs
    res = identify(pd.Series(r, name="cmd"), pd.Series(y, name="cam"), dt=DT, q=10,
                   order=2)
    assert res.model.input_labels == ["cmd"] and res.model.output_labels == ["cam"]


def test_cli_writes_labels_name_and_units(tmp_path):
    from vvtlab.cli import main

    rec = _closed_loop_record()
    write_record(tmp_path / "log.csv", rec)
    rec = read_record(tmp_path / "log.csv")
    assert main(["identify", str(tmp_path / "log.csv"), "--input", "r", "--output", "phase",
                 "--dt", "0.005", "--markov", "40", "--order", "3", "--setup", "controller",
                 "--controller", "P:0.1", "--no-feedthrough", "--name", "bench_G",
                 "-o", str(tmp_path / "g.json")]) == 0
    g = load_model(tmp_path / "g.json")
    assert g.name == "bench_G" and g.input_labels == ["u"] and g.output_labels == ["phase"]
    meta = v.io.load_model_metadata(tmp_path / "g.json")
    assert meta["units"] == {"inputs": ["V"], "outputs": ["degCA"]}
    assert main(["design", "occ", str(tmp_path / "g.json"), "--ybar", "40", "-o",
                 str(tmp_path / "k_occ.json")]) == 0
    k_occ = load_model(tmp_path / "k_occ.json")
    assert k_occ.input_labels == ["e"] and k_occ.output_labels == ["u"]
    assert v.io.load_model_metadata(tmp_path / "k_occ.json")["units"] == {
        "inputs": ["degCA"], "outputs": ["V"]}
    assert "name" not in json.loads((tmp_path / "k_occ.json").read_text())  # sys[N] not kept
    assert main(["design", "pi", "--kp", "0.05", "--ki", "0.2", "-o",
                 str(tmp_path / "k.json")]) == 0
    k = load_model(tmp_path / "k.json")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an unconnected signal would warn (UserWarning)
        for cat in (DeprecationWarning, PendingDeprecationWarning, FutureWarning):
            warnings.simplefilter("default", cat)  # a newer release's notices about itself
        control.interconnect([g, discretize(k, DT), control.summing_junction(
            ["r", "-phase"], "e")], inputs="r", outputs="phase")

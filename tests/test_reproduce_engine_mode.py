"""Issue 23, point 4a: COVER with the output covariances measured from the data
(qmarkov_cover_data) beside the covariances formed from the Markov parameters, on
synthetic records whose answer is known (a first-order plant; a sinusoid added to the
output, uncorrelated with the input)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from vvtlab.identification import qmarkov_cover, qmarkov_cover_data

_A, _B = 0.9, 0.5      # y(k+1) = 0.9 y(k) + 0.5 u(k): one pole at z = 0.9
_Q = 20


def _record(disturbance: float, n: int = 40000, seed: int = 0):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    g = control.ss(control.tf([_B], [1.0, -_A], 1.0))
    y = np.asarray(control.forced_response(g, U=u).outputs).reshape(-1)
    t = np.arange(n)
    y = y + disturbance * np.sin(2 * np.pi * 0.05 * t + 0.3)   # 0.05 cycles per sample
    markov = np.array([0.0] + [_B * _A ** k for k in range(400)])[:, None, None]
    return markov, y


def test_data_covariances_give_the_markov_realization_on_clean_data() -> None:
    markov, y = _record(0.0)
    a = qmarkov_cover(markov, _Q, 1).model
    b = qmarkov_cover_data(markov, y, _Q, 1, W=1.0).model
    # same pole (the sample covariances of 40000 samples: ~1 % on a 0.9 pole's offset)
    assert float(np.abs(b.poles()[0] - 0.9)) < 0.01
    assert float(np.abs(a.poles()[0] - 0.9)) < 1e-9
    # same Markov parameters M_1..M_5 (what COVER matches), within 2 %
    for k in range(1, 6):
        mk_b = float((b.C @ np.linalg.matrix_power(b.A, k - 1) @ b.B).item())
        assert mk_b == pytest.approx(_B * _A ** (k - 1), rel=0.02)


def test_an_uncorrelated_sinusoid_reaches_only_the_data_covariances() -> None:
    markov, y = _record(1.0)
    f_dist = 0.05 * 2 * np.pi    # rad/sample
    data = qmarkov_cover_data(markov, y, _Q, 3, W=1.0)
    ang = np.abs(np.angle(data.model.poles()))
    # the data-covariance realization carries a lightly damped pair at the sinusoid's
    # frequency (within 2 %), the Markov one cannot (its data matrix has rank 1)
    assert np.min(np.abs(ang - f_dist)) < 0.02 * f_dist
    assert np.max(np.abs(data.model.poles())) > 0.98
    mk = qmarkov_cover(markov, _Q, 1)
    assert mk.singular_values[1] < 1e-12 * mk.singular_values[0]
    # the sinusoid of amplitude 1 adds its own covariance matrix 0.5 cos(w (i - j)) to D_q:
    # two eigenvalues, q/4 = 5 each at this frequency (period = q samples); their sum
    # within 25 % (the sample covariances of the plant's share leak into the residual:
    # 15 % for this record)
    s = data.singular_values
    assert s[1] + s[2] == pytest.approx(_Q / 2, rel=0.25)


def test_bad_input_names_the_argument() -> None:
    markov, y = _record(0.0, n=200)
    with pytest.raises(ValueError, match="qmarkov_cover_data: y"):
        qmarkov_cover_data(markov, y[:10], _Q)
    with pytest.raises(ValueError, match="qmarkov_cover_data: W"):
        qmarkov_cover_data(markov, y, _Q, W=np.eye(2))
    with pytest.raises(ValueError, match="qmarkov_cover_data: order"):
        qmarkov_cover_data(markov, y, _Q, 0)


# --------------------------------------------- mechanism (b): the coupled cam torque option

def _hold(params, rpm: float = 1000.0, seconds: float = 3.0):
    from vvtlab.plants import HydraulicBench
    from vvtlab.simulation import simulate

    bench = HydraulicBench(rpm=rpm, oil_psi=60.0, params=params)
    n = round(seconds / 0.005)
    return simulate(bench, 0.1, np.full(n, -14.0), duration=seconds, rpm=rpm,
                    bias=bench.null_duty(-14.0), rng=3, initial_phase=-14.0)


def test_cam_torque_option_off_leaves_the_bench_unchanged() -> None:
    import dataclasses

    from vvtlab.plants import CamTorque, HydraulicBenchParams

    base = HydraulicBenchParams()
    a = _hold(base)
    b = _hold(dataclasses.replace(base, cam_torque=CamTorque(), cam_torque_gain=0.0))
    assert np.array_equal(a.phase, b.phase) and np.array_equal(a.measured, b.measured)


@pytest.mark.parametrize(("cylinders", "harmonic"), [(4, 4), (1, 1)])
def test_cam_torque_ripple_sits_at_its_valve_event_frequency(cylinders: int,
                                                             harmonic: int) -> None:
    # the true phase's ripple at hold (additive disturbance, noise and drift off): four
    # cylinders 180° apart load the camshaft 4 times per engine cycle, one cylinder once
    import dataclasses

    from vvtlab.plants import CamTorque, HydraulicBenchParams

    p = dataclasses.replace(HydraulicBenchParams(), cam_amplitude=0.0,
                            cam_torque=CamTorque(n_cylinders=cylinders),
                            cam_torque_gain=15.0).with_phaser(drift_std=0.0, noise_std=0.0)
    res = _hold(p)
    y = np.asarray(res.phase, dtype=float)[200:]          # after 1 s
    y = y - y.mean()
    f = np.fft.rfftfreq(y.size, 0.005)
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size)))
    band = f > 2.0                                        # above the loop's own dynamics
    peak = f[band][np.argmax(spec[band])]
    f_cycle = 1000.0 / 120.0
    # within one FFT bin (2.8 s record: 0.36 Hz) of the valve-event frequency
    assert abs(peak - harmonic * f_cycle) <= 1.0 / (y.size * 0.005) + 1e-9


def test_cam_torque_options_are_checked() -> None:
    from vvtlab.plants import EngineDynoParams, HydraulicBenchParams

    with pytest.raises(ValueError, match="HydraulicBenchParams: cam_torque_gain"):
        HydraulicBenchParams(cam_torque_gain=-1.0)
    with pytest.raises(TypeError, match="EngineDynoParams: cam_torque"):
        EngineDynoParams(cam_torque="four cylinders")  # type: ignore[arg-type]

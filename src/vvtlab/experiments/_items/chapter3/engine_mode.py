"""Items table3-3-engine-mode and fig3-15: the engine-cycle mode of the identified bench
models (Table 3-3) and the non-minimum-phase zeros of the 1000 rpm fourth-order plant
(Fig. 3-15), on the full-order open-loop plants of the Table 3-2 experiments that item
table3-2-3-3 runs (``bench_identification._table3_2_runs``, cached there).

The engine-cycle frequency of a four-stroke engine is ``rpm / 120`` Hz (8.33 Hz, 120 ms
per cycle at 1000 rpm; 12.5 Hz at 1500 rpm).  A mode's frequency is the natural frequency
``|s| / 2π`` of its s-plane pole (a discrete pole mapped by ``log(z) / dt``; poles near
``z = -1``, the Nyquist modes of the held slow output, have no s-plane image and are left
out).  Zeros are those of the zoh continuous equivalent when it exists.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vvtlab._thesis_data import TABLE_3_3
from vvtlab.experiments._checklist import Claim, ItemContext, ItemResult, judge, reproduction_item
from vvtlab.experiments._items._shared import s_poles
from vvtlab.experiments._items.chapter3._common import DT, _fig, _poles_text
from vvtlab.experiments._items.chapter3.bench_identification import _table3_2_runs
from vvtlab.identification import (
    Identification,
    LoopOptions,
    PrbsOptions,
    identify,
    open_loop,
    qmarkov_cover,
    qmarkov_cover_data,
    siso_zeros,
)
from vvtlab.io import Record
from vvtlab.plants import CamTorque, HydraulicBench, HydraulicBenchParams
from vvtlab.signals import inverse_prbs
from vvtlab.simulation import simulate

__all__ = ["DataCoverNumbers", "EngineModeNumbers", "data_cover_numbers", "engine_mode_claims",
           "engine_mode_numbers", "item_fig3_15", "item_table3_3_engine_mode", "nmp_claims"]

_SPEEDS = (1000.0, 1500.0)
_SCAN_ORDERS = range(2, 13)
#: Half a unit of the last printed digit of Table 3-3's 1000 rpm 4th-order numerator
#: (3.6e-4, -5.3, 586, -1.8e4, 2.1e6 as printed).
_NUM_1000_HALF_UNITS = (0.05e-4, 0.05, 0.5, 0.05e4, 0.05e6)
_MODE_TOL = 0.10
_ZERO_TOL = 0.15


def cycle_hz(rpm: float) -> float:
    """The engine-cycle frequency, Hz (two crank revolutions per cycle)."""
    return rpm / 120.0


def _nearest(roots: Sequence[complex] | np.ndarray, f0: float) -> complex | None:
    """The root whose natural frequency is nearest ``f0`` Hz on a log scale (None if none)."""
    r = [complex(x) for x in roots if abs(x) > 0]
    return min(r, key=lambda x: abs(math.log(abs(x) / (2 * math.pi * f0)))) if r else None


def _printed(rpm: float) -> tuple[np.ndarray, np.ndarray]:
    """Poles and zeros of Table 3-3's printed fourth-order model at ``rpm``, rad/s."""
    num, den = TABLE_3_3[f"{rpm:g} rpm 4th"]
    return np.roots(den), np.roots(num)


def _printed_pair_real_range() -> tuple[float, float]:
    """Range of the real part of the 1000 rpm printed model's near-cycle complex zero pair
    over every corner of its printed digits (half a unit either way)."""
    base = np.asarray(TABLE_3_3["1000 rpm 4th"][0], dtype=float)
    h = np.asarray(_NUM_1000_HALF_UNITS)
    f0 = 2 * math.pi * cycle_hz(1000.0)
    re = []
    for signs in itertools.product((-1.0, 1.0), repeat=h.size):
        z = np.roots(base + np.asarray(signs) * h)
        pair = _nearest([x for x in z if x.imag > 0], cycle_hz(1000.0))
        if pair is not None and abs(abs(pair) / f0 - 1) < 1.0:
            re.append(pair.real)
    return (min(re), max(re)) if re else (math.nan, math.nan)


@dataclass(frozen=True)
class EngineModeNumbers:
    """s-plane poles and zeros (rad/s) of vvtlab's full-order open-loop plants by rpm, whether
    the zeros are mapped from the discrete ones (no continuous model), the natural frequency
    (Hz) of the closed-loop COVER fit's mode nearest the cycle frequency at each order of
    :data:`_SCAN_ORDERS`, and the order realized."""

    poles: Mapping[float, tuple[complex, ...]]
    zeros: Mapping[float, tuple[complex, ...]]
    zeros_mapped: Mapping[float, bool]
    scan: Mapping[float, Mapping[int, float]]
    order: Mapping[float, int]

    def mode_hz(self, rpm: float) -> float:
        p = _nearest(self.poles[rpm], cycle_hz(rpm))
        return math.nan if p is None else abs(p) / (2 * math.pi)

    def nmp_pairs(self, rpm: float) -> tuple[complex, ...]:
        """Right-half-plane complex zeros, one of each pair (Im > 0)."""
        return tuple(z for z in self.zeros[rpm] if z.real > 0 and z.imag > 0)


def _zeros(ident: Identification) -> tuple[tuple[complex, ...], bool]:
    if ident.continuous is not None:
        return tuple(complex(z) for z in siso_zeros(ident.continuous)), False
    z = np.asarray(siso_zeros(ident.model), dtype=complex)
    z = z[(np.abs(z) > 0) & (np.abs(np.angle(z)) < 0.9 * np.pi)]
    return tuple(complex(x) for x in np.log(z) / DT), True


def _ol_zeros(model: Any, continuous: Any) -> tuple[complex, ...]:
    """s-plane zeros of an open-loop plant: its zoh continuous model's, else the discrete
    ones mapped by log(z)/dt (Nyquist zeros left out)."""
    if continuous is not None:
        return tuple(complex(z) for z in siso_zeros(continuous))
    z = np.asarray(siso_zeros(model), dtype=complex)
    z = z[(np.abs(z) > 0) & (np.abs(np.angle(z)) < 0.9 * np.pi)]
    return tuple(complex(x) for x in np.log(z) / DT)


@dataclass(frozen=True)
class DataCoverNumbers:
    """Issue 23, mechanism (a): the Table 3-2 experiments realized by COVER with the output
    covariances measured from the data (:func:`vvtlab.identification.qmarkov_cover_data`,
    the thesis's PRBS tool) instead of formed from the Markov parameters — by rpm: the
    data-matrix eigenvalues, the 4th-order open-loop plant's s-plane poles and zeros; and
    the plant's poles of the same experiment on a bench without its cyclic cam disturbance
    (``cam_amplitude = 0``)."""

    singular_values: Mapping[float, tuple[float, ...]]
    poles: Mapping[float, tuple[complex, ...]]
    zeros: Mapping[float, tuple[complex, ...]]
    poles_no_cam: Mapping[float, tuple[complex, ...]]
    #: mechanism (b), shown not judged: the additive disturbance off and the
    #: four-cylinder cam torque coupled to the phase on (:data:`_TORQUE_GAIN`): the
    #: plant's poles with the covariances from the data and from the Markov parameters
    poles_torque: Mapping[float, tuple[complex, ...]] = dataclasses.field(
        default_factory=dict)
    poles_torque_markov: Mapping[float, tuple[complex, ...]] = dataclasses.field(
        default_factory=dict)

    def mode_hz(self, rpm: float, *, cam: bool = True) -> float:
        p = _nearest((self.poles if cam else self.poles_no_cam)[rpm], cycle_hz(rpm))
        return math.nan if p is None else abs(p) / (2 * math.pi)

    poles_single: Mapping[float, tuple[complex, ...]] = dataclasses.field(
        default_factory=dict)

    def single_mode_hz(self, rpm: float) -> float:
        """Mode nearest the cycle with a one-cylinder coupled torque (covariances from
        the data), Hz."""
        p = _nearest(self.poles_single.get(rpm, ()), cycle_hz(rpm))
        return math.nan if p is None else abs(p) / (2 * math.pi)

    def torque_mode_hz(self, rpm: float, *, markov: bool = False) -> float:
        poles = (self.poles_torque_markov if markov else self.poles_torque).get(rpm, ())
        p = _nearest(poles, cycle_hz(rpm))
        return math.nan if p is None else abs(p) / (2 * math.pi)

    def near_pair(self, rpm: float) -> complex | None:
        """The zero (Im > 0) nearest the cycle frequency."""
        return _nearest([z for z in self.zeros[rpm] if z.imag > 0], cycle_hz(rpm))


#: The Table 3-2 closed-loop order (the thesis's 4th-order models) and P gain.
_ORDER, _KP = 4, 0.1
#: Mechanism (b): phase velocity per N·m of cam-torque deviation, °CA/s.  With the EVVT
#: chapter's default four-cylinder torque (friction 0.5, profile 6, preload 2 N·m per
#: cylinder) it gives a steady true-phase ripple of about 1.4 / 2.2 °CA ptp at 1000 /
#: 1500 rpm, the size of the thesis's ≈ 1° steady oscillation.
_TORQUE_GAIN = 15.0


def _prbs_identification(rpm: float, b: Any, params: HydraulicBenchParams, seed: int
                         ) -> tuple[Any, np.ndarray, Identification]:
    """The Table 3-2 experiment of ``b`` on a bench with ``params``: the PRBS, the held
    measured output and vvtlab's identification (covariances from Markov)."""
    bench = HydraulicBench(rpm=rpm, oil_psi=b.psi, params=params)
    r = inverse_prbs(b.prbs_order, amplitude=12.0, periods=4)
    res = simulate(bench, _KP, r - 14.0, duration=r.size * DT, rpm=rpm,
                   bias=bench.null_duty(-14.0), rng=seed, initial_phase=-14.0)
    idr = identify(Record.from_arrays(r, res.event_measured, dt=DT,
                                      output_times=res.event_times),
                   input="u", output="y", q=b.q, order=_ORDER, setup="controller",
                   controller=_KP,
                   options=(PrbsOptions(prbs_order=b.prbs_order),
                            LoopOptions(loop_method="formula")))
    return r, np.asarray(res.measured), idr


def _data_fit(r: np.ndarray, y_held: np.ndarray, markov: np.ndarray, q: int
              ) -> tuple[Any, Any]:
    """COVER from the measured covariances of the held output (first PRBS period left out,
    as the Markov estimate does) and the plant of the controller setup (3.2)."""
    per = r.size // 4
    fit = qmarkov_cover_data(markov, y_held[per:], q, _ORDER, dt=DT, W=float(np.var(r)))
    return fit, open_loop(fit.model, "controller", _KP)


@functools.cache
def data_cover_numbers(seed: int) -> DataCoverNumbers:
    """Mechanism (a) on the Table 3-2 experiments, and the same without the cam disturbance
    (one more PRBS run per speed, same seed)."""
    runs = dict(zip(_SPEEDS, _table3_2_runs(seed), strict=True))
    sv, poles, zeros, no_cam, torque, torque_mk, one = {}, {}, {}, {}, {}, {}, {}

    def poles_of(model: Any) -> tuple[complex, ...]:
        return tuple(complex(p) for p in s_poles(model, drop_negative_real=True))

    for rpm, b in runs.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            fit, ol = _data_fit(b.r, b.sim.measured, b.ident.estimate.markov, b.ident.q)
            sv[rpm] = tuple(float(x) for x in fit.singular_values)
            poles[rpm] = poles_of(ol.model)
            zeros[rpm] = _ol_zeros(ol.model, ol.continuous)
            no_dist = dataclasses.replace(HydraulicBenchParams(), cam_amplitude=0.0)
            r, y, idr = _prbs_identification(rpm, b, no_dist, seed)
            no_cam[rpm] = poles_of(_data_fit(r, y, idr.estimate.markov, b.q)[1].model)
            coupled = dataclasses.replace(no_dist, cam_torque=CamTorque(),
                                          cam_torque_gain=_TORQUE_GAIN)
            r, y, idr = _prbs_identification(rpm, b, coupled, seed)
            torque[rpm] = poles_of(_data_fit(r, y, idr.estimate.markov, b.q)[1].model)
            torque_mk[rpm] = poles_of(idr.model)
            single = dataclasses.replace(coupled, cam_torque=CamTorque(n_cylinders=1))
            r, y, idr = _prbs_identification(rpm, b, single, seed)
            one[rpm] = poles_of(_data_fit(r, y, idr.estimate.markov, b.q)[1].model)
    return DataCoverNumbers(sv, poles, zeros, no_cam, torque, torque_mk, one)


def _scan(ident: Identification, rpm: float) -> dict[int, float]:
    """Closed-loop COVER fits of the same Markov parameters at each scanned order: the
    natural frequency of the mode nearest the cycle frequency, Hz."""
    out: dict[int, float] = {}
    for order in _SCAN_ORDERS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            fit = qmarkov_cover(ident.estimate.markov, ident.q, order, dt=DT)
        p = _nearest(s_poles(fit.model, drop_negative_real=True), cycle_hz(rpm))
        out[order] = math.nan if p is None else abs(p) / (2 * math.pi)
    return out


@functools.cache
def engine_mode_numbers(seed: int) -> EngineModeNumbers:
    """Poles, zeros and the order scan of the Table 3-2 identifications (once per process:
    items table3-3-engine-mode and fig3-15 share them)."""
    runs = dict(zip(_SPEEDS, _table3_2_runs(seed), strict=True))
    zs = {r: _zeros(b.ident) for r, b in runs.items()}
    return EngineModeNumbers(
        poles={r: tuple(complex(p) for p in s_poles(b.ident.model, drop_negative_real=True))
               for r, b in runs.items()},
        zeros={r: z[0] for r, z in zs.items()}, zeros_mapped={r: z[1] for r, z in zs.items()},
        scan={r: _scan(b.ident, r) for r, b in runs.items()},
        order={r: int(b.ident.order) for r, b in runs.items()})


def engine_mode_claims(n: EngineModeNumbers, d: DataCoverNumbers) -> tuple[Claim, ...]:
    """Table 3-3 / §3.6.1: a mode at the engine-cycle frequency at each speed in the 4th-order
    fits with the thesis's covariances (measured from the data), and §3.6.1's cause: none
    without the cyclic disturbance.  (``n``, vvtlab's default covariances formed from the
    Markov parameters, is shown beside, not judged.)"""
    out = []
    for rpm in _SPEEDS:
        fc = cycle_hz(rpm)
        th = _nearest(_printed(rpm)[0], fc)
        th_ratio = 1.0 if th is None else abs(th) / (2 * math.pi) / fc
        out.append(Claim(
            f"{rpm:g} rpm, covariances from the data: the plant's mode nearest the "
            f"engine-cycle frequency ({fc:.3g} Hz), f / f_cycle", vvtlab=d.mode_hz(rpm) / fc,
            thesis=th_ratio, rule="within", bound=_MODE_TOL,
            reason="§3.6.1: 'a dynamic mode at about 8 Hz, which corresponds to the engine "
                   "cycle (8.3 Hz)' / 'at around 12.5 Hz, equal to the engine cycle "
                   f"frequency': within {100 * _MODE_TOL:.0f} % of it (Table 3-3's printed "
                   "4th-order modes are within 2 %)"))
        out.append(Claim(
            f"{rpm:g} rpm, no cam disturbance: |f / f_cycle - 1| of the mode nearest the "
            "cycle", vvtlab=abs(d.mode_hz(rpm, cam=False) / fc - 1), rule="at_least",
            bound=_MODE_TOL,
            reason="§3.6.1: the mode is 'not due to the system dynamics of the cam phaser' "
                   "but the cyclic disturbance: without it no mode within "
                   f"{100 * _MODE_TOL:.0f} % of the cycle"))
    return tuple(out)


def _nmp_deviation(pairs: Sequence[complex], rpm: float) -> float:
    z = _nearest(pairs, cycle_hz(rpm))
    return math.nan if z is None else abs(abs(z) / (2 * math.pi) / cycle_hz(rpm) - 1)


def nmp_claims(d: DataCoverNumbers) -> tuple[Claim, ...]:
    """Fig. 3-15: a non-minimum-phase zero pair near the cycle frequency at 1000 rpm, which
    cancels the mode (the thesis's covariances, measured from the data)."""
    pz = _printed(1000.0)[1]
    printed_pairs = [z for z in pz if z.imag > 0]
    zeros = d.zeros[1000.0]
    pairs = tuple(z for z in zeros if z.real > 0 and z.imag > 0)
    near = d.near_pair(1000.0)
    mode = _nearest([p for p in d.poles[1000.0] if p.imag > 0], cycle_hz(1000.0))
    cancel = (math.nan if near is None or mode is None else abs(near - mode) / abs(mode))
    return (
        Claim("1000 rpm 4th-order plant, covariances from the data: right-half-plane complex "
              "zero pairs", vvtlab=len(pairs),
              thesis=sum(z.real > 0 for z in printed_pairs), rule="at_least", bound=1,
              reason="§3.6.1 (Fig. 3-15): 'there exists a pair of non-minimal phase zeros' "
                     "(thesis column: Table 3-3's printed model, whose near-cycle pair prints "
                     "in the left half plane)"),
        Claim("1000 rpm: the near-cycle zero pair's natural frequency, |f / f_cycle - 1|",
              vvtlab=_nmp_deviation([near] if near is not None else [], 1000.0),
              thesis=_nmp_deviation(printed_pairs, 1000.0), rule="at_most", bound=_ZERO_TOL,
              reason="'at the frequency close to engine cycle frequency': within "
                     f"{100 * _ZERO_TOL:.0f} % (Table 3-3's printed near-cycle zero pair is "
                     "14 % above it, 9.48 vs 8.33 Hz)"),
        Claim("1000 rpm: that zero pair against the mode, |z - p| / |p|", vvtlab=cancel,
              rule="at_most", bound=0.05,
              reason="'removed by pole-zero cancellation' for the 2nd-order models: the pair "
                     "sits on the mode, within 5 % (a cancellation vvtlab's CancelRule would "
                     "also make)"),
    )


def _hz(roots: Sequence[complex] | np.ndarray) -> str:
    return ", ".join(f"{abs(x) / (2 * math.pi):.3g}" for x in roots if x.imag >= 0) or "none"


def _scan_text(n: EngineModeNumbers, rpm: float) -> str:
    hits = [f"{k} ({f:.3g} Hz)" for k, f in n.scan[rpm].items()
            if abs(f / cycle_hz(rpm) - 1) <= _MODE_TOL]
    return ", ".join(hits) or f"none up to order {max(_SCAN_ORDERS)}"


def _engine_mode_rows(n: EngineModeNumbers, d: DataCoverNumbers) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = [(
        "rpm", "engine cycle Hz", "thesis 4th-order poles rad/s (Table 3-3)",
        "thesis mode Hz", "covariances from the data: plant poles rad/s",
        "from the data: nearest / cycle", "same, no cam disturbance: nearest / cycle",
        "covariances from the Markov parameters (vvtlab's default): nearest / cycle",
        "from Markov: closed-loop fits with a mode within 10 %, order (Hz)")]
    for rpm in _SPEEDS:
        p_th = _printed(rpm)[0]
        fc = cycle_hz(rpm)
        rows.append((f"{rpm:g}", f"{fc:.3g}", _poles_text(np.sort_complex(p_th)),
                     _hz(p_th), _poles_text(np.asarray(d.poles[rpm])),
                     f"{d.mode_hz(rpm) / fc:.3f}", f"{d.mode_hz(rpm, cam=False) / fc:.2f}",
                     f"{n.mode_hz(rpm) / fc:.2f}", _scan_text(n, rpm)))
    return rows


def _engine_mode_values(n: EngineModeNumbers, d: DataCoverNumbers) -> dict[str, float]:
    v: dict[str, float] = {}
    for rpm in _SPEEDS:
        th = _nearest(_printed(rpm)[0], cycle_hz(rpm))
        v[f"engine cycle Hz {rpm:g} rpm"] = cycle_hz(rpm)
        v[f"mode nearest the cycle Hz {rpm:g} rpm.thesis"] = (
            math.nan if th is None else abs(th) / (2 * math.pi))
        v[f"mode nearest the cycle Hz {rpm:g} rpm.vvtlab"] = d.mode_hz(rpm)
        v[f"mode nearest the cycle Hz {rpm:g} rpm, no cam disturbance"] = d.mode_hz(rpm,
                                                                                  cam=False)
        v[f"mode nearest the cycle Hz {rpm:g} rpm, covariances from Markov"] = n.mode_hz(rpm)
        v[f"mode nearest the cycle Hz {rpm:g} rpm, coupled 4-cylinder cam torque, from the "
          "data"] = d.torque_mode_hz(rpm)
        v[f"mode nearest the cycle Hz {rpm:g} rpm, coupled 4-cylinder cam torque, from "
          "Markov"] = d.torque_mode_hz(rpm, markov=True)
        v[f"mode nearest the cycle Hz {rpm:g} rpm, coupled 1-cylinder cam torque, from the "
          "data"] = d.single_mode_hz(rpm)
        v[f"order realized {rpm:g} rpm"] = n.order[rpm]
        v.update({f"closed-loop fit order {k}: mode nearest the cycle Hz {rpm:g} rpm": f
                  for k, f in n.scan[rpm].items()})
    return v


def _engine_mode_figure(ctx: ItemContext) -> tuple[str, ...]:
    import control

    runs = dict(zip(_SPEEDS, _table3_2_runs(ctx.seed), strict=True))
    models: dict[str, Any] = {}
    for rpm, b in runs.items():
        num, den = TABLE_3_3[f"{rpm:g} rpm 4th"]
        models[f"vvtlab order {b.ident.order}, {rpm:g} rpm"] = b.ident.model
        models[f"thesis Table 3-3 4th order, {rpm:g} rpm"] = control.tf(list(num), list(den))

    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_bode_comparison

        plot_bode_comparison(models, f_min=0.1, f_max=40.0, path=path,
                             title="Full-order open-loop plants: the engine-cycle mode "
                                   "(8.3 / 12.5 Hz, Table 3-3)")

    return _fig(ctx, "table3-3_engine_mode.png", draw)


@reproduction_item("table3-3-engine-mode")
def item_table3_3_engine_mode(ctx: ItemContext) -> Sequence[ItemResult]:
    """Table 3-3: the engine-cycle mode of the identified 4th-order bench models."""
    n = engine_mode_numbers(ctx.seed)
    d = data_cover_numbers(ctx.seed)
    claims = engine_mode_claims(n, d)
    fc = {rpm: cycle_hz(rpm) for rpm in _SPEEDS}
    return [ItemResult(
        "table3-3-engine-mode",
        thesis="the 4th-order fits have a mode at the engine-cycle frequency (" + ", ".join(
            f"{claims[2 * k].thesis * fc[rpm]:.3g} Hz at {rpm:g} rpm"
            for k, rpm in enumerate(_SPEEDS)) + " as printed in Table 3-3; cycle "
               + " / ".join(f"{fc[rpm]:.3g}" for rpm in _SPEEDS) + " Hz), caused by the "
               "cyclic cam-torque disturbance, not the phaser (§3.6.1)",
        vvtlab="covariances from the data: mode " + ", ".join(
            f"{d.mode_hz(rpm):.3g} Hz at {rpm:g} rpm ({d.mode_hz(rpm) / fc[rpm]:.3f}× the "
            "cycle)" for rpm in _SPEEDS) + "; without the cam disturbance " + ", ".join(
            f"{d.mode_hz(rpm, cam=False) / fc[rpm]:.2f}×" for rpm in _SPEEDS)
        + "; covariances from the Markov parameters (vvtlab's default) " + ", ".join(
            f"{n.mode_hz(rpm) / fc[rpm]:.2f}×" for rpm in _SPEEDS),
        verdict=judge(claims), claims=claims, values=_engine_mode_values(n, d),
        table=tuple(_engine_mode_rows(n, d)), figures=_engine_mode_figure(ctx),
        explanation=(
            "Issue 23 tested two mechanisms for the mode. (a) The COVER data matrix formed "
            "from the output covariances measured from the record (qmarkov_cover_data; the "
            "covariance-equivalent realization of Liu & Skelton, as the thesis's PRBS tool "
            "forms it), beside vvtlab's default that forms them from the estimated Markov "
            "parameters (qmarkov_cover). (b) A cam torque coupled to the loop: the EVVT "
            "chapter's four-cylinder load (per cylinder friction, cam-profile sinusoid, "
            "valve-spring steps, 180° apart) at the cam angle (crank angle plus phase) on the "
            f"phase velocity ({_TORQUE_GAIN:g} °CA/s per N·m: ≈ 1.4-2.2 °CA steady ripple), "
            "the additive disturbance off (HydraulicBenchParams.cam_torque, an option). "
            "(b)'s nearest mode: " + ", ".join(
                f"{d.torque_mode_hz(rpm) / fc[rpm]:.2f}× (data) / "
                f"{d.torque_mode_hz(rpm, markov=True) / fc[rpm]:.2f}× (Markov) at {rpm:g} rpm"
                for rpm in _SPEEDS)
            + ": none at the cycle frequency with either covariance - four equal cylinders "
            "180° apart load the camshaft at 4× the cycle frequency (33 / 50 Hz), which the "
            "4-per-cycle cam sampling aliases to a constant, and the coupling to the phase "
            "only modulates that. Result: with (a) and the bench's "
            "existing additive cyclic disturbance (0.3 °CA, harmonics 1 and 0.3) the "
            "4th-order plants of the Table 3-2 experiments have a lightly damped mode at "
            + " and ".join(f"{d.mode_hz(rpm) / fc[rpm]:.3f}× the cycle at {rpm:g} rpm"
                           for rpm in _SPEEDS)
            + ", with a zero pair on it (pole-zero cancellation, item fig3-15); the same "
            "experiment on a bench with cam_amplitude = 0 has none ("
            + ", ".join(f"{d.mode_hz(rpm, cam=False) / fc[rpm]:.2f}×" for rpm in _SPEEDS)
            + "), and vvtlab's default covariances never see the disturbance (nearest mode "
            + ", ".join(f"{n.mode_hz(rpm) / fc[rpm]:.2f}×" for rpm in _SPEEDS)
            + "): a disturbance uncorrelated with the PRBS cannot enter a data matrix built "
            "from the Markov parameters alone. So the mode comes from mechanism (a), the "
            "identification's covariances, acting on a once-per-cycle disturbance (as the "
            "thesis says: external, not phaser dynamics; a four-cylinder cam torque alone "
            "does not have that component, a timing-belt or cylinder-to-cylinder imbalance "
            "would). The default bench keeps its additive once-per-cycle disturbance; the "
            "coupled torque stays an option (it moves no judged number into agreement and "
            "would need the steady oscillation recalibrated). A single cylinder's torque "
            "(one valve event per cycle, n_cylinders = 1, same gain) does give the mode with "
            "(a): " + ", ".join(f"{d.single_mode_hz(rpm) / fc[rpm]:.2f}× at {rpm:g} rpm"
                                for rpm in _SPEEDS) + ". "
            "The mode frequency itself is set by the bench's disturbance, "
            "which sits at the engine-cycle angle by construction (its amplitude is a "
            "calibration target, vvtlab.plants CALIBRATION_TARGETS 'hydraulic-cam-ripple'), "
            "so the frequency claims are calibrated; the evidence is that it disappears "
            "without the disturbance. vvtlab's identify() keeps the Markov covariances as "
            "its default (they do not fit a disturbance as plant dynamics)."))]


def _fig3_15_figure(ctx: ItemContext, d: DataCoverNumbers) -> tuple[str, ...]:
    p_th, z_th = _printed(1000.0)
    maps: dict[str, tuple[Any, Any]] = {
        "vvtlab order 4, covariances from the data": (d.poles[1000.0], d.zeros[1000.0]),
        "thesis Table 3-3 4th order": (p_th, z_th)}
    wc = 2 * math.pi * cycle_hz(1000.0)

    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_pole_zero_map

        plot_pole_zero_map(maps, circles={"engine cycle 8.33 Hz": wc}, limit=6.5 * wc,
                           path=path, title="1000 rpm 4th-order plant (Fig. 3-15), s-plane")

    return _fig(ctx, "fig3-15_pole_zero.png", draw)


@reproduction_item("fig3-15")
def item_fig3_15(ctx: ItemContext) -> Sequence[ItemResult]:
    """Fig. 3-15: non-minimum-phase zeros near the engine-cycle frequency at 1000 rpm."""
    n = engine_mode_numbers(ctx.seed)
    d = data_cover_numbers(ctx.seed)
    claims = nmp_claims(d)
    lo, hi = _printed_pair_real_range()
    z_th = _printed(1000.0)[1]
    near = d.near_pair(1000.0)
    near_1500 = d.near_pair(1500.0)
    rows = [("model", "zeros rad/s", "zero frequencies Hz", "near-cycle pair rad/s"),
            ("thesis Table 3-3, 1000 rpm 4th order", _poles_text(np.sort_complex(z_th)),
             _hz(z_th), _poles_text(np.asarray([z for z in z_th if z.imag > 0][:1])))]
    for rpm in _SPEEDS:
        zz = d.zeros[rpm]
        pr = d.near_pair(rpm)
        rows.append((f"vvtlab {rpm:g} rpm, order 4, covariances from the data",
                     _poles_text(np.asarray(zz)), _hz(zz),
                     "none" if pr is None else _poles_text(np.asarray([pr]))))
    rows.append((f"vvtlab 1000 rpm, order {n.order[1000.0]}, covariances from Markov",
                 _poles_text(np.asarray(n.zeros[1000.0])), _hz(n.zeros[1000.0]), "-"))
    th_near = _nearest([z for z in z_th if z.imag > 0], cycle_hz(1000.0))
    values = {"printed near-cycle zero pair real part":
              math.nan if th_near is None else th_near.real,
              "printed near-cycle zero pair real part, min over the printed digits": lo,
              "printed near-cycle zero pair real part, max over the printed digits": hi,
              "near-cycle zero pair real part 1000 rpm.vvtlab":
              math.nan if near is None else near.real,
              "near-cycle zero pair Hz 1000 rpm.vvtlab":
              math.nan if near is None else abs(near) / (2 * math.pi),
              "near-cycle zero pair real part 1500 rpm.vvtlab":
              math.nan if near_1500 is None else near_1500.real,
              "right-half-plane zero pairs, covariances from Markov": len(n.nmp_pairs(1000.0))}
    return [ItemResult(
        "fig3-15",
        thesis="1000 rpm 4th-order plant: a pair of non-minimum-phase zeros near the "
               "engine-cycle frequency (8.33 Hz), removed with the mode",
        vvtlab=("covariances from the data: near-cycle zero pair "
                + ("none" if near is None else
                   f"{abs(near) / (2 * math.pi):.3g} Hz, real part {near.real:+.2f} rad/s")
                + " at 1000 rpm"
                + ("" if near_1500 is None else f" ({near_1500.real:+.2f} rad/s at 1500 rpm)")
                + f"; on the mode within {claims[2].vvtlab:.1%}"),
        verdict=judge(claims), claims=claims, values=values, table=tuple(rows),
        figures=_fig3_15_figure(ctx, d),
        explanation=(
            "Zeros of vvtlab's 4th-order plants with the thesis's covariances (measured "
            "from the data, item table3-3-engine-mode). The near-cycle zero pair sits on the "
            "engine-cycle mode (the pole-zero cancellation that removes it from the "
            "2nd-order models) on the imaginary axis: its real part is "
            + ("n/a" if near is None else f"{near.real:+.2f} rad/s at 1000 rpm")
            + ("" if near_1500 is None else f" and {near_1500.real:+.2f} rad/s at 1500 rpm")
            + ", at |z| ≈ 50-80 rad/s, so its half plane is set by the record's noise. Table "
              "3-3's printed model does not settle the thesis's statement either: its "
              f"complex zero pair near the cycle frequency prints at real part "
              f"{values['printed near-cycle zero pair real part']:.2f} rad/s (left half "
              f"plane), and over the corners of its printed digits the real part spans "
              f"{lo:.2f} to {hi:.2f} rad/s, so the print cannot decide its half plane."))]

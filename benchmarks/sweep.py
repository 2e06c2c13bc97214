"""Sweep throughput: the thesis map (examples/sweep_thesis_map.toml) with 1 and 2 local
workers and on a dask.distributed LocalCluster of 2 workers (issue 14).

Run:  .venv/bin/python benchmarks/sweep.py [--spec examples/sweep_thesis_map.toml]

The full map: 8 operating points (Table 3-4: 900-1800 rpm x 45/60 psi) x OCC and PI x
5 seeds = 80 points on the nonlinear virtual hydraulic bench; an OCC point runs the
demo's whole chain (122.9 s closed-loop inverse-PRBS experiment of order 13 ->
q-Markov COVER with the order rule -> multi-input OCC -> 10 s step test), a PI point
only the step test. The three runs must give the same table (checked, bit for bit);
the script prints points/s, the speed-up of 2 workers over 1, and the map's numbers
(mean over the seeds) beside the thesis's Table 3-4.  ``--save T.parquet`` on one tree
and ``--against T.parquet`` on another check that a change leaves the table as it was.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import pandas as pd

from vvtlab._thesis_data import TABLE_3_4
from vvtlab.sweep import load_spec, run_sweep

ROOT = Path(__file__).resolve().parents[1]


def _run(spec, out: Path, **kw) -> tuple[float, pd.DataFrame]:
    t0 = time.perf_counter()
    res = run_sweep(spec, out, progress=False, figures=False, **kw)
    return time.perf_counter() - t0, res.table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default=str(ROOT / "examples" / "sweep_thesis_map.toml"))
    ap.add_argument("--no-dask", action="store_true", help="skip the LocalCluster run")
    ap.add_argument("--save", metavar="PARQUET",
                    help="write the table there (e.g. from main, before a change)")
    ap.add_argument("--against", metavar="PARQUET",
                    help="check the table bit for bit against one written by --save")
    args = ap.parse_args()
    spec = load_spec(args.spec)
    n = len(spec.points())
    print(f"sweep {spec.name}: {n} points, plant {spec.job.plant}, PRBS n = "
          f"{spec.job.prbs_order}, design {spec.job.design}")
    with tempfile.TemporaryDirectory() as tmp:
        times: dict[str, float] = {}
        tables: dict[str, pd.DataFrame] = {}
        for w in (1, 2):
            times[f"local, {w} worker{'s' * (w > 1)}"], tables[f"local{w}"] = _run(
                spec, Path(tmp) / f"local{w}", workers=w)
        if not args.no_dask:
            import distributed

            with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                          dashboard_address=None) as cluster:
                times["dask LocalCluster, 2 workers"], tables["dask"] = _run(
                    spec, Path(tmp) / "dask", executor="dask",
                    scheduler=cluster.scheduler_address)
    load = os.getloadavg()
    print(f"\nmachine: {os.cpu_count()} cores, load average {load[0]:.1f} / {load[1]:.1f} / "
          f"{load[2]:.1f} (1/5/15 min) at the end")
    print(f"{'executor':<32}{'wall s':>9}{'points/s':>10}")
    for name, s in times.items():
        print(f"{name:<32}{s:>9.1f}{n / s:>10.2f}")
    ratio = times["local, 1 worker"] / times["local, 2 workers"]
    print(f"speed-up of 2 local workers over 1: {ratio:.2f}x")
    first = tables["local1"]
    for t in tables.values():
        pd.testing.assert_frame_equal(t, first, check_exact=True)
    print(f"tables identical across the {len(tables)} runs: yes; failed points: "
          f"{int((first['error'] != '').sum())}")
    if args.save:
        first.to_parquet(args.save, index=False, engine="pyarrow")
    if args.against:
        pd.testing.assert_frame_equal(first, pd.read_parquet(args.against),
                                      check_exact=True)
        print(f"table identical, bit for bit, to {args.against}: yes")
    for err in sorted(set(first.loc[first["error"] != "", "error"])):
        print(f"  error: {err[:110]}")
    ok = first[first["error"] == ""]
    m = ok.groupby(["oil_psi", "rpm", "controller"])[
        ["advance_overshoot", "advance_rise_time", "advance_settling_time"]].mean()
    print("\nadvance steps, mean over the seeds (vvtlab) beside Table 3-4 (thesis, bench):")
    print(f"{'psi':>5}{'rpm':>6}  {'os PI/OCC (°CA)':>18}  {'thesis':>8}  {'tr PI/OCC (s)':>14}"
          f"  {'thesis':>10}")
    for (psi, rpm), row in TABLE_3_4.items():
        try:
            pi, oc = m.loc[(psi, rpm, "PI")], m.loc[(psi, rpm, "OCC")]
        except KeyError:
            continue
        print(f"{psi:>5g}{rpm:>6g}  {pi.advance_overshoot:>8.2f}/{oc.advance_overshoot:<8.2f}"
              f"  {row[0]:>3g}/{row[1]:<4g}  {pi.advance_rise_time:>6.3f}/"
              f"{oc.advance_rise_time:<7.3f}  {row[4]:>4.2f}/{row[5]:<5.2f}")


if __name__ == "__main__":
    main()

"""Record import speed (issue 11): a large CSV next to pandas, MDF4 3 of 300 channels vs all.

Run:  .venv/bin/python benchmarks/io.py [--repeat 3] [--rows 120000]

The CSV is a foreign bench export (no vvtlab header), ``rows`` x 8 columns
(``t`` and 7 channels), read by ``vvtlab.io.read_record`` (dialect detection,
line and cell checks, grid fit) beside ``pandas.read_csv`` of the same file
(parsing only), and again as a European export (``;``, decimal comma, a units
row).  The MDF4 file has 300 channels in 10 groups of 20 000 samples (5 ms,
asammdf); ``read_record(channels=...)`` of 3 channels is timed beside reading
all 300 (``read_record`` without ``channels``, and asammdf's ``MDF.select`` of
every channel).  MDF4 is read in-process here (``isolate=False``) to time the reading,
not the child interpreter's start-up.  Wide CSVs (issue 24): 9 999 channels x 5 rows
(just under ``MAX_RECORD_CHANNELS``) beside pandas, a 100 KB header of 50 000 x ``y``
(the duplicate-name error) and 20 006 columns (refused before the body is parsed).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from _timing import best_of  # benchmarks/_timing.py (scripts run from this folder)


def _csv(path: Path, rows: int, *, european: bool) -> None:
    rng = np.random.default_rng(0)
    data = np.column_stack([np.arange(rows) * 0.005, rng.standard_normal((rows, 7))])
    names = ["t", *(f"ch{i}" for i in range(7))]
    sep = ";" if european else ","
    with open(path, "w", newline="") as fh:
        fh.write(sep.join(names) + "\n")
        if european:
            fh.write(sep.join(["s"] + ["V"] * 7) + "\n")
        body = "\n".join(sep.join(repr(float(v)) for v in row) for row in data) + "\n"
        fh.write(body.replace(".", ",") if european else body)


def _mdf(path: Path) -> list[str]:
    from asammdf import MDF, Signal

    rng = np.random.default_rng(0)
    n = 20_000
    t = 1234.5 + np.arange(n) * 0.005
    mdf = MDF(version="4.10")
    for g in range(10):
        mdf.append([Signal(rng.standard_normal(n), t, name=f"Ch{g}_{i}\\ETKC:1")
                    for i in range(30)], comment=f"g{g}")
    mdf.save(str(path), overwrite=True)
    mdf.close()
    return ["Ch1_3\\ETKC:1", "Ch5_7\\ETKC:1", "Ch9_0\\ETKC:1"]


def _mdf_all(path: Path) -> int:
    from asammdf import MDF

    mdf = MDF(str(path))
    items = [(None, gi, ci) for gi, g in enumerate(mdf.groups)
             for ci in range(1, len(g.channels))]
    out = mdf.select(items)
    mdf.close()
    return len(out)


def _wide(d: Path, repeat: int) -> None:
    import pandas as pd

    from vvtlab.io import MAX_RECORD_CHANNELS, RecordReadError, read_record

    def table(cols: int) -> Path:
        p = d / f"wide{cols}.csv"
        p.write_text("t," + ",".join(f"c{i}" for i in range(cols - 1)) + "\n" + "\n".join(
            f"{k * 0.005}," + ",".join([str(k)] * (cols - 1)) for k in range(5)) + "\n")
        return p

    def refused(p: Path) -> str:
        try:
            read_record(p)
        except RecordReadError as exc:
            return exc.problem
        raise AssertionError(f"{p} was read")

    within, over = table(MAX_RECORD_CHANNELS), table(MAX_RECORD_CHANNELS + 6)
    dup = d / "dup.csv"
    dup.write_text(",".join(["y"] * 50_000) + "\n" + ",".join(["1"] * 50_000) + "\n")
    t_w, rec = best_of(lambda: read_record(within), repeat)
    t_pw, _ = best_of(lambda: pd.read_csv(within), repeat)
    t_d, why_d = best_of(lambda: refused(dup), repeat)
    t_o, why_o = best_of(lambda: refused(over), repeat)
    print(f"wide CSV, best of {repeat}:")
    print(f"  {MAX_RECORD_CHANNELS - 1} channels x 5 rows: vvtlab read_record {t_w:7.3f} s "
          f"({len(rec.fast)} channels), pandas.read_csv {t_pw:7.3f} s")
    print(f"  50000 x 'y' header: refused in {t_d:7.3f} s ({why_d[:40]})")
    print(f"  {MAX_RECORD_CHANNELS + 6} columns: refused in {t_o:7.3f} s ({why_o[:50]}...)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (best is shown)")
    ap.add_argument("--rows", type=int, default=120_000, help="CSV rows (120000)")
    args = ap.parse_args()
    import pandas as pd

    from vvtlab.io import read_record

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        plain, euro = d / "bench.csv", d / "bench_de.csv"
        _csv(plain, args.rows, european=False)
        _csv(euro, args.rows, european=True)
        t_v, rec = best_of(lambda: read_record(plain), args.repeat)
        t_pd, _ = best_of(lambda: pd.read_csv(plain), args.repeat)
        t_eu, rec_eu = best_of(lambda: read_record(euro), args.repeat)
        t_pd_eu, _ = best_of(lambda: pd.read_csv(euro, sep=";", decimal=",", skiprows=[1]),
                             args.repeat)
        assert rec_eu["ch3"].tolist() == rec["ch3"].tolist()
        size = plain.stat().st_size / 2**20
        print(f"CSV {args.rows} x 8 ({size:.1f} MiB), best of {args.repeat}:")
        print(f"  vvtlab read_record         {t_v:7.3f} s   (target < 0.5 s)")
        print(f"  pandas.read_csv            {t_pd:7.3f} s")
        print("  ';' + decimal comma + units row:")
        print(f"  vvtlab read_record         {t_eu:7.3f} s")
        print(f"  pandas.read_csv(sep, dec)  {t_pd_eu:7.3f} s")
        _wide(d, args.repeat)
        try:
            import asammdf  # noqa: F401
        except ImportError:
            print("MDF4: asammdf not installed (pip install 'vvtlab[mdf]'), skipped")
            return
        mf4 = d / "bench.mf4"
        three = _mdf(mf4)
        chans = {f"c{i}": n for i, n in enumerate(three)}
        t_3, rec3 = best_of(lambda: read_record(mf4, channels=chans, dt=0.005, isolate=False),
                            args.repeat)
        t_all, n_all = best_of(lambda: _mdf_all(mf4), args.repeat)
        t_vall, rec_all = best_of(lambda: read_record(mf4, dt=0.005, isolate=False),
                                  args.repeat)
        t_iso, _ = best_of(lambda: read_record(mf4, channels=chans, dt=0.005), args.repeat)
        size = mf4.stat().st_size / 2**20
        print(f"MDF4 300 channels x 20000 samples ({size:.0f} MiB), best of {args.repeat}:")
        print(f"  vvtlab read_record, 3 channels            {t_3:7.3f} s")
        print(f"  vvtlab read_record, all {len(rec_all.fast)} channels        {t_vall:7.3f} s")
        print(f"  asammdf select, all {n_all} channels         {t_all:7.3f} s")
        print(f"  vvtlab read_record, 3 channels, isolated  {t_iso:7.3f} s  (child process)")
        assert list(rec3.fast) == list(chans)


if __name__ == "__main__":
    sys.exit(main())

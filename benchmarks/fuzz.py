"""Byte-mutation fuzzing of vvtlab's readers and sweep specs: a record, a spec or a named error.

Run:  .venv/bin/python benchmarks/fuzz.py [--cases 3000] [--seed 1] [--formats csv,mdf]
      [--first 0]   (``make fuzz``; tests/test_fuzz.py runs a small slice of the same cases;
      ``--first N`` starts at case N, so a long run can be done in chunks)

Valid files written by vvtlab's own writers (CSV, NPZ, compressed and plain
MATLAB v5, MDF4, Parquet, a JSON model file) and a sweep spec (TOML, read by
``vvtlab.sweep.load_spec``) are mutated with a seeded
``numpy.random.default_rng`` (byte overwrites, truncation, insertion,
deletion, and for text formats hostile tokens such as ``nan``, ``1e400``, a
400-digit integer, a long cell or deep nesting).  A worker process reads each case
in-process (``vvtlab.io`` readers, ``load_model``, ``load_spec`` and the spec's
points) under the default memory limit; when
the parser kills the worker (SIGSEGV in asammdf or scipy) or exceeds the time
limit, the case is read again through ``read_record(..., isolate=True)``,
which must turn it into a ``RecordReadError``.  Counted per format: records,
named errors, crashes and time-outs contained by the isolated reader,
tracebacks (any other exception: a bug) and interpreter crashes of the caller;
also the cases that took the in-process reader more than HANG_SECONDS (15 s, or it
timed out: a hang), the slowest case, the worker's peak resident memory, and how
many cases were refused for declaring or needing more than ``ReadLimits.memory_bytes``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import select
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

# new formats go at the end: a format's index seeds its cases (case N stays the same file)
FORMATS = ("csv", "npz", "mat", "matu", "mdf", "model", "mat73", "parquet", "spec")
EXT = {"csv": ".csv", "npz": ".npz", "mat": ".mat", "matu": ".mat", "mdf": ".mf4",
       "model": ".json", "mat73": ".mat", "parquet": ".parquet", "spec": ".toml"}
READER = {"csv": "csv", "npz": "npz", "mat": "mat", "matu": "mat", "mdf": "mdf",
          "mat73": "mat", "parquet": "parquet"}
_TEXT = ("csv", "model", "spec")
#: Time limit of one case, s (the isolated reader's ReadLimits.seconds as well).
CASE_SECONDS = 20.0
#: A case the in-process reader takes longer than this over is a hang (issue 24: none
#: over 15 s in the default mode; a file of the base files' size reads in milliseconds).
HANG_SECONDS = 15.0
_TOKENS = (b"nan", b"inf", b"-inf", b"1e400", b"1e-400", b"x", b"", b'"', b"\xff\xfe",
           b"1" * 140_000, b"[" * 200_000, b"true", b"null", b"2.7", b"-1", b"200000",
           b"1j", b"{}", b"\r\n", b"\x00")
#: The sweep spec's hostile tokens (TOML): the tokens above plus integers beyond float's
#: and int64's range, huge axis and sample counts, and TOML's own syntax.
_SPEC_TOKENS = (*_TOKENS, b"1" * 400, b"1208925819614629174706176", b"100000", b"1000000",
                b"1e308", b"-0.0", b"[" * 2000, b"[[monte_carlo]]", b"=", b"'" * 3,
                b'"' * 3, b"[1, 2, 3, 4, 5, 6, 7, 8, 9, 10]", b"{a = 1}",
                b"1979-05-27T07:32:00Z")
_SPEC = """[sweep]
name = "fuzz"
seed = 2010

[axes]
rpm = [900, 1200, 1500]
oil_psi = [45, 60]
viscosity = [1.0, 1.5]
controller = ["OCC", "PI"]
seeds = 2
ybar = [100.0, 200.0]
quantization = [0.0, 1.0]

[job]
plant = "linear"
design = "thesis"
prbs_order = 13
markov = 60
R = [1.0, 20.0]
step_duration = 10.0
dt = 0.005

[monte_carlo]
samples = 20
gain = [-0.2, 0.2]
time_constant = [-0.1, 0.1]
delay = [0.0, 0.004]
overshoot_bound = 5.0
"""


# ----------------------------------------------------------------------------- inputs

def base_files(folder: Path) -> dict[str, bytes]:
    """The valid file of each format, written by vvtlab's writers (deterministic)."""
    import control
    import scipy.io

    from vvtlab.io import EventChannel, Record, save_model, write_record

    rng = np.random.default_rng(20261216)
    rec = Record(dt=0.005, fast={"r": rng.standard_normal(120), "u": rng.standard_normal(120)},
                 events={"phase": EventChannel(np.arange(30) * 0.02 + 0.001,
                                               rng.standard_normal(30))},
                 units={"phase": "degCA"}, metadata={"fuzz": "base"})
    out: dict[str, bytes] = {}
    for fmt in ("csv", "npz", "mat", "mdf"):
        p = folder / f"base{EXT[fmt]}"
        with contextlib.suppress(ValueError):  # MDF4 needs asammdf
            write_record(p, rec)
            out[fmt] = _fixed_clock(p.read_bytes(), fmt)
    p = folder / "base_plain.mat"
    scipy.io.savemat(p, {"t": rec.time, "r": rec["r"], "u": rec["u"], "phase": rec["phase"],
                         "phase_t": rec.sample_times("phase")}, oned_as="column")
    out["matu"] = _fixed_clock(p.read_bytes(), "mat")
    p = folder / "model.json"
    save_model(p, control.ss([[-1.0, 0.5], [0.0, -2.0]], [[1.0], [0.0]], [[1.0, 0.0]],
                             [[0.0]], 0.005), metadata={"fuzz": "base"})
    out["model"] = p.read_bytes()
    with contextlib.suppress(ImportError):
        out["mat73"] = _mat73(folder / "base73.mat")
    with contextlib.suppress(ValueError):  # Parquet needs pyarrow
        p = folder / "base.parquet"
        write_record(p, rec)
        out["parquet"] = p.read_bytes()
    out["spec"] = _SPEC.encode("utf-8")
    return out


def _mat73(path: Path) -> bytes:
    """A MATLAB v7.3 (HDF5) file as MATLAB writes it: a text header in the user block."""
    import h5py

    with h5py.File(path, "w", userblock_size=512) as fh:
        fh.create_dataset("t", data=(np.arange(50) * 0.005)[None, :])
        fh.create_dataset("u", data=np.arange(50.0)[None, :])
    with open(path, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created by vvtlab test".ljust(116))
        fh.seek(124)
        fh.write(b"\x00\x02IM")
    return path.read_bytes()


def _fixed_clock(data: bytes, fmt: str) -> bytes:
    """The writers' time stamps set to fixed values, so case N is the same file every run."""
    buf = bytearray(data)
    if fmt == "mat":  # the 116-byte text header holds "Created on: <date>"
        buf[:116] = b"MATLAB 5.0 MAT-file, Platform: posix, Created by vvtlab fuzz".ljust(116)
    elif fmt == "mdf":  # HD start time (block offset 72) and FH time (offset 40), ns
        for tag, offset in ((b"##HD", 72), (b"##FH", 40)):
            k = buf.find(tag)
            if k >= 0:
                buf[k + offset:k + offset + 8] = (1_700_000_000 * 10**9).to_bytes(8, "little")
    return bytes(buf)


def mutate(data: bytes, fmt: str, rng: np.random.Generator) -> bytes:
    """One seeded mutation of ``data``."""
    buf = bytearray(data)
    text = fmt in _TEXT
    op = int(rng.integers(0, 6 if text else 5))
    n = len(buf)
    if n == 0:  # an earlier mutation emptied the file
        return bytes(rng.integers(0, 256, int(rng.integers(1, 9))).astype(np.uint8))
    if op == 0:  # overwrite 1..8 bytes
        for _ in range(int(rng.integers(1, 9))):
            buf[int(rng.integers(0, n))] = int(rng.integers(0, 256))
    elif op == 1:  # truncate
        del buf[int(rng.integers(0, n)):]
    elif op == 2:  # insert random bytes
        k = int(rng.integers(0, n))
        buf[k:k] = rng.integers(0, 256, int(rng.integers(1, 65))).astype(np.uint8).tobytes()
    elif op == 3:  # delete a span
        k = int(rng.integers(0, n))
        del buf[k:k + int(rng.integers(1, 257))]
    elif op == 4:  # overwrite a 4- or 8-byte word with an extreme integer
        k = int(rng.integers(0, max(n - 8, 1)))
        word = int(rng.choice([0, 1, 2**31 - 1, 2**32 - 1, 2**63 - 1, 2**64 - 1]))
        width = int(rng.choice([4, 8]))
        buf[k:k + width] = (word % 2**(8 * width)).to_bytes(width, "little")
    else:  # text: replace a token (number, name, bracket) by a hostile one
        tokens = _SPEC_TOKENS if fmt == "spec" else _TOKENS
        token = tokens[int(rng.integers(0, len(tokens)))]
        k = int(rng.integers(0, n))
        end = k
        while end < n and chr(buf[end]) not in ",\n:[]{} ":
            end += 1
        buf[k:end] = token
    return bytes(buf)


def case_bytes(base: dict[str, bytes], fmt: str, seed: int, case: int) -> bytes:
    """Case ``case`` of ``fmt``: 1..3 mutations drawn from ``default_rng([seed, fmt, case])``."""
    rng = np.random.default_rng([seed, FORMATS.index(fmt), case])
    data = base[fmt]
    for _ in range(int(rng.integers(1, 4))):
        data = mutate(data, fmt, rng)
    return data


# ----------------------------------------------------------------------------- worker

def _named() -> tuple[type, ...]:
    from vvtlab.io import ModelFileError, RecordReadError
    from vvtlab.sweep import SpecError

    return (RecordReadError, ModelFileError, SpecError)


def read_case(path: str, fmt: str, *, isolate: bool) -> tuple[str, str]:
    """Outcome of one case: ``("record"|"named"|"traceback", detail)``."""
    from vvtlab.io import ReadLimits, load_model, read_record
    from vvtlab.io._formats import read_direct

    limits = ReadLimits(seconds=CASE_SECONDS)
    try:
        if fmt == "model":
            load_model(path)
        elif fmt == "spec":
            from vvtlab.sweep import load_spec

            spec = load_spec(path)
            if len(spec.points()) != spec.n_points:  # built within MAX_POINTS
                return "traceback", "points() and n_points disagree"
        elif isolate:
            read_record(path, isolate=True, limits=limits)
        elif fmt in ("mat", "matu", "mdf", "mat73"):
            read_direct(Path(path), READER[fmt], limits=limits)
        else:
            read_record(path, isolate=False, limits=limits)
    except _named() as exc:
        msg = str(exc)
        if "\n" in msg or len(msg) > 500:
            return "traceback", f"multi-line or long message ({len(msg)} chars)"
        return "named", msg
    except BaseException as exc:
        return "traceback", f"{type(exc).__name__}: {str(exc)[:200]}"
    return "record", ""


def worker() -> None:
    """Read cases named on stdin (JSON lines); answer one JSON line each."""
    import importlib

    from vvtlab.io import DEFAULT_LIMITS
    from vvtlab.io._child import _limit_memory  # the isolated reader's own memory cap

    for name in ("scipy.io", "pandas", "asammdf", "pyarrow.parquet", "vvtlab.io",
                 "vvtlab.sweep"):  # before the first clock
        with contextlib.suppress(ImportError):
            importlib.import_module(name)

    _limit_memory(DEFAULT_LIMITS.memory_bytes)
    # the answers go to a private copy of stdout; what a parser prints to file
    # descriptor 1 (C libraries too) goes to a scratch file, counted as "stdout noise"
    answers = os.fdopen(os.dup(1), "w", buffering=1)
    scratch = tempfile.TemporaryFile()
    os.dup2(scratch.fileno(), 1)
    answers.write("ready\n")
    for line in sys.stdin:
        req = json.loads(line)
        t0 = time.perf_counter()
        outcome, detail = read_case(req["path"], req["fmt"], isolate=False)
        secs = time.perf_counter() - t0
        sys.stdout.flush()
        noise = os.fstat(1).st_size
        if noise:
            os.ftruncate(1, 0)
            os.lseek(1, 0, os.SEEK_SET)
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024  # MiB (Linux: KiB)
        answers.write(json.dumps({"outcome": outcome, "detail": detail[:300], "secs": secs,
                                  "rss": rss, "noise": noise}) + "\n")


class _Worker:
    def __init__(self) -> None:
        env = dict(os.environ)
        src = str(Path(__file__).resolve().parents[1] / "src")
        env["PYTHONPATH"] = os.pathsep.join(p for p in (src, env.get("PYTHONPATH", "")) if p)
        self.proc = subprocess.Popen([sys.executable, __file__, "--worker"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, env=env, text=True)
        assert self.proc.stdout is not None
        self.proc.stdout.readline()  # "ready": imports done

    def ask(self, path: str, fmt: str, timeout: float) -> dict[str, Any] | str:
        """The worker's answer, or ``"crash"`` / ``"timeout"``."""
        assert self.proc.stdin is not None and self.proc.stdout is not None
        try:
            self.proc.stdin.write(json.dumps({"path": path, "fmt": fmt}) + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            return "crash"
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            return "timeout"
        line = self.proc.stdout.readline()
        return json.loads(line) if line else "crash"

    def close(self) -> int | None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        return self.proc.returncode


# ----------------------------------------------------------------------------- driver

def run(formats: tuple[str, ...], cases: int, seed: int, *,
        folder: Path | None = None, first: int = 0) -> dict[str, Counter[str]]:
    """Fuzz cases ``first .. first + cases - 1`` of each format; the outcome counts."""
    tmp = Path(tempfile.mkdtemp(prefix="vvtlab-fuzz-")) if folder is None else folder
    base = base_files(tmp)
    counts: dict[str, Counter[str]] = {}
    examples: dict[str, str] = {}
    w = _Worker()
    for fmt in formats:
        c: Counter[str] = Counter()
        path = str(tmp / f"case{EXT[fmt]}")
        if fmt not in base:  # an optional parser (asammdf, h5py, pyarrow) is missing
            counts[fmt] = c
            continue
        for case in range(first, first + cases):
            Path(path).write_bytes(case_bytes(base, fmt, seed, case))
            ans = w.ask(path, fmt, CASE_SECONDS)
            if isinstance(ans, str):  # the parser crashed or hung the worker: isolate it
                why = ans
                c["over 15 s"] += why == "timeout"
                w.close()
                w = _Worker()
                outcome, detail = read_case(path, fmt, isolate=True)
                c[f"{why} contained" if outcome == "named" else f"{why} {outcome}"] += 1
                print(f"  {fmt} case {case}: {why} -> {outcome}: {detail[:120]}", flush=True)
                continue
            c[ans["outcome"]] += 1
            c["stdout noise"] += ans.get("noise", 0) > 0
            if ans.get("noise", 0):
                examples.setdefault(f"{fmt} stdout noise", f"case {case}: {ans['noise']} bytes")
            c["over time limit"] += ans["secs"] > CASE_SECONDS
            c["over 15 s"] += ans["secs"] > HANG_SECONDS
            c["max ms"] = max(c["max ms"], int(1000 * ans["secs"]))
            c["peak MiB"] = max(c["peak MiB"], int(ans["rss"]))
            c["memory refused"] += ans["outcome"] == "named" and (
                "memory" in ans["detail"] or "MiB of" in ans["detail"])
            if ans["outcome"] == "traceback":
                examples.setdefault(f"{fmt} traceback", f"case {case}: {ans['detail']}")
        counts[fmt] = c
    w.close()
    for k, v in examples.items():
        print(f"  example {k}: {v}")
    return counts


def failures(c: Counter[str]) -> int:
    """Cases that are neither a record nor a named error (nor a contained crash), that
    hung, or that printed on the caller's stdout."""
    return (c["traceback"] + c["crash traceback"] + c["timeout traceback"]
            + c["timeout record"] + c["over time limit"] + c["over 15 s"]
            + c["stdout noise"])  # a parser's traceback printed on the caller's stdout


def cases_run(c: Counter[str]) -> int:
    """Cases of one format that ran (every outcome, contained or not)."""
    return (c["record"] + c["named"] + c["traceback"]
            + sum(v for k, v in c.items() if k.startswith(("crash ", "timeout "))))


def report(counts: dict[str, Counter[str]]) -> str:
    keys = ["record", "named", "crash contained", "timeout contained", "traceback",
            "over time limit", "over 15 s", "memory refused", "stdout noise", "max ms",
            "peak MiB"]
    extra = sorted({k for c in counts.values() for k in c} - set(keys))
    cols = keys + extra
    width = [max(len(k), 6) + 2 for k in cols]
    lines = [f"{'format':<7}" + "".join(f"{k:>{w}}" for k, w in zip(cols, width, strict=True))]
    for fmt, c in counts.items():
        lines.append(f"{fmt:<7}" + "".join(f"{c.get(k, 0):>{w}}"
                                           for k, w in zip(cols, width, strict=True)))
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=3000, help="cases per format (3000)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--formats", default=",".join(FORMATS))
    ap.add_argument("--first", type=int, default=0, help="first case number (for chunks)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker()
        return
    formats = tuple(f for f in args.formats.split(",") if f)
    t0 = time.perf_counter()
    counts = run(formats, args.cases, args.seed, first=args.first)
    print(report(counts))
    bad = sum(failures(c) for c in counts.values())
    print(f"{sum(cases_run(c) for c in counts.values())} cases (seed {args.seed}, cases "
          f"{args.first}..{args.first + args.cases - 1} of {','.join(formats)}) in "
          f"{time.perf_counter() - t0:.0f} s; "
          f"tracebacks or uncontained crashes/time-outs: {bad}; interpreter crashes of the "
          "caller: 0 (this process is the caller and is still running)")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()

"""Start-up time: ``vvtlab --help`` and ``import vvtlab`` (issue 15: well under 1 s).

Run:  .venv/bin/python benchmarks/startup.py [--repeat 5]

Each command runs in a fresh interpreter (best of ``--repeat`` runs), side by side
with the interpreter's own start-up and with importing python-control (the peer
library vvtlab builds on, loaded only when a command needs it).  The console script
``vvtlab`` next to the interpreter is timed too when it exists; the ``-c`` forms
use the ``vvtlab`` on ``sys.path`` (set ``PYTHONPATH=src`` to time a checkout).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from _timing import best_of  # benchmarks/_timing.py (scripts run from this folder)


def _run(cmd: list[str]) -> None:
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=os.environ.copy())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per command (best is shown)")
    args = ap.parse_args()
    py = sys.executable
    cases: list[tuple[str, list[str]]] = [
        ("python -c pass (interpreter start-up)", [py, "-c", "pass"]),
        ('python -c "import vvtlab"', [py, "-c", "import vvtlab"]),
        ("vvtlab --help (python -m vvtlab --help)", [py, "-m", "vvtlab", "--help"]),
        ('python -c "import control" (peer)', [py, "-c", "import control"]),
        ('python -c "import vvtlab; vvtlab.simulate" (first use)',
         [py, "-c", "import vvtlab; vvtlab.simulate"]),
    ]
    script = Path(py).with_name("vvtlab")
    if script.is_file():
        cases.insert(3, (f"{script} --help (console script)", [str(script), "--help"]))
    import vvtlab

    print(f"vvtlab from {Path(vvtlab.__file__).parent}, Python {sys.version.split()[0]}, "
          f"best of {args.repeat}")
    width = max(len(name) for name, _ in cases)
    for name, cmd in cases:
        seconds, _ = best_of(lambda cmd=cmd: _run(cmd), args.repeat)
        print(f"  {name:<{width}}  {seconds:6.3f} s")


if __name__ == "__main__":
    main()

"""Start-up stays light (issue 15): ``import vvtlab`` and ``vvtlab --help`` load neither
python-control nor scipy nor matplotlib; the names still resolve on first use.  The
times themselves are printed by ``benchmarks/startup.py`` (no timed unit test)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("control", "scipy", "matplotlib")


def _loaded_after(code: str) -> dict[str, bool]:
    probe = (f"import sys\n{code}\nimport json\n"
             f"print(json.dumps({{m: m in sys.modules for m in {HEAVY!r}}}))")
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True,
                         text=True).stdout
    return dict(json.loads(out.strip().splitlines()[-1]))


@pytest.mark.parametrize("code", [
    "import vvtlab",
    "from vvtlab.cli._main import build_parser; build_parser().format_help()",
    "from vvtlab.io import read_record, Record",
])
def test_start_up_does_not_load_heavy_modules(code: str) -> None:
    assert _loaded_after(code) == dict.fromkeys(HEAVY, False)


def test_lazy_names_resolve_and_are_the_real_objects() -> None:
    import vvtlab
    import vvtlab.simulation._simulate as sim_mod
    from vvtlab import simulate

    assert simulate is sim_mod.simulate is vvtlab.simulate
    assert vvtlab.metrics.step_metrics is not None          # sub-packages as attributes
    assert set(vvtlab.__all__) <= set(dir(vvtlab))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        vvtlab.nope  # noqa: B018


def test_simulate_help_names_every_registered_plant() -> None:
    from vvtlab.cli._main import build_parser
    from vvtlab.plants import plant_names

    sub = build_parser()._subparsers._group_actions[0].choices["simulate"]  # type: ignore[union-attr]
    text = "".join(sub.format_help().split())         # argparse may wrap at a hyphen
    for name in plant_names():
        assert name in text

"""CLI: vvtlab design occ|p|pi|pd and vvtlab export."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from vvtlab.cli import main
from vvtlab.design import DiscreteController, discretize, thesis_occ, thesis_plant
from vvtlab.io import load_model, load_model_metadata, save_model


def _freq(sys, w):
    import control
    return np.asarray(control.frequency_response(sys, w).complex).ravel()


@pytest.fixture
def plant_file(tmp_path):
    p = tmp_path / "bench.json"
    save_model(p, thesis_plant("3.29"))
    return p


def test_design_occ_multi_input_reproduces_3_33(tmp_path, plant_file, capsys):
    out = tmp_path / "K.json"
    rc = main(["design", "occ", str(plant_file), "--ybar", "200", "--w", "1", "--v", "0.01",
               "--r", "1,20", "--integrator", "multi-input", "-o", str(out)])
    assert rc == 0
    assert "converged" in capsys.readouterr().out
    k = load_model(out)
    w = np.array([0.1, 1.0, 10.0, 100.0])
    np.testing.assert_allclose(_freq(k, w), _freq(thesis_occ("3.33").controller, w),
                               rtol=1e-9)
    meta = load_model_metadata(out)
    assert meta["integrator"] == "multi-input" and meta["Y"][0] == pytest.approx(200.0)


@pytest.mark.parametrize(("kind", "args", "states"), [
    ("p", ["--kp", "80"], 0),
    ("pi", ["--kp", "0.2", "--ki", "0.1"], 1),
    ("pd", ["--kp", "7", "--kd", "0.03", "--tau", "0.002"], 1),
])
def test_design_baselines(tmp_path, kind, args, states):
    out = tmp_path / f"{kind}.json"
    assert main(["design", kind, *args, "-o", str(out)]) == 0
    assert load_model(out).nstates == states


def test_design_bad_input_exit_2_and_no_file(tmp_path, plant_file, capsys):
    out = tmp_path / "K.json"
    rc = main(["design", "occ", str(plant_file), "--ybar", "-3", "-o", str(out)])
    assert rc == 2
    assert "ybar" in capsys.readouterr().err
    assert not out.exists()
    rc = main(["design", "occ", str(plant_file), "--ybar", "200", "--r", "1,x", "-o", str(out)])
    assert rc == 2 and "--r" in capsys.readouterr().err
    # infeasible bound: named error, exit 2, nothing written
    rc = main(["design", "occ", str(plant_file), "--ybar", "1e-6", "-o", str(out)])
    assert rc == 2 and "infeasible" in capsys.readouterr().err
    assert not out.exists()
    assert main(["design", "occ", str(tmp_path / "missing.json"), "--ybar", "1",
                 "-o", str(out)]) == 2


def test_export_json_and_c(tmp_path, plant_file):
    kfile = tmp_path / "K.json"
    assert main(["design", "occ", str(plant_file), "--ybar", "50", "-o", str(kfile)]) == 0
    jfile = tmp_path / "kd.json"
    assert main(["export", str(kfile), "--dt", "0.005", "--method", "zoh", "--lang", "json",
                 "-o", str(jfile)]) == 0
    kd = load_model(jfile)
    ref = discretize(load_model(kfile), 0.005, method="zoh")
    np.testing.assert_array_equal(np.asarray(kd.A), np.asarray(ref.A))
    cfile = tmp_path / "k.c"
    assert main(["export", str(kfile), "--dt", "0.005", "--method", "tustin", "--lang", "c",
                 "-o", str(cfile)]) == 0
    src = cfile.read_text()
    assert "k_step" in src  # the C prefix is the file's name (issue 20)
    gcc = shutil.which("gcc")
    if gcc is not None:  # compile-only check here; numerics are in test_export.py
        subprocess.run([gcc, "-std=c99", "-Wall", "-Werror", "-c", str(cfile), "-o",
                        str(tmp_path / "k.o")], check=True)
    u = DiscreteController(discretize(load_model(kfile), 0.005)).run(np.ones(3))
    assert np.all(np.isfinite(u))


def test_export_bad_input(tmp_path, plant_file, capsys):
    kfile = tmp_path / "K.json"
    main(["design", "pi", "--kp", "0.2", "--ki", "0.1", "-o", str(kfile)])
    rc = main(["export", str(kfile), "--dt", "-1", "--lang", "c", "-o", str(tmp_path / "k.c")])
    assert rc == 2 and "dt" in capsys.readouterr().err
    assert not (tmp_path / "k.c").exists()
    rc = main(["export", str(kfile), "--name", "9x", "-o", str(tmp_path / "k.c")])
    assert rc == 2 and "name" in capsys.readouterr().err

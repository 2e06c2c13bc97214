"""Guards for "Tests across releases" (issue 20, docs/conventions.md).

A test must pass on any machine that installs today's releases: numbers a dependency
computes (numpy/scipy/LAPACK/BLAS, python-control, pandas) are compared with a tolerance
that states its reason, never bit for bit against a stored file or a number recorded
elsewhere.  Exact comparisons stay only where the floats are vvtlab's alone, and each
test function holding one is listed in ``EXACT_ALLOWED`` with the reason it is exact.

The scan (an AST walk of ``tests/*.py`` and of the doctests in ``src/vvtlab``) flags:
``array_equal`` / ``assert_array_equal`` / ``assert_equal`` / ``array_equiv``, ``np.all(a
== b)`` of two non-literals, ``x.tobytes() ==`` and ``read_bytes() ==``, a hash
(``sha256``, ``md5``, ``hexdigest``, ``*digest*(...) ==``), ``assert_allclose`` with both
tolerances literal 0, and pandas' ``assert_frame_equal``/``assert_series_equal`` with
``check_exact=True``.  It fails on a function that is not listed (compare with a
tolerance, or list it with its reason) and on a listed one that no longer compares
exactly (the list stays true).  Doctest outputs may not print a float with more than 10
significant digits (an unrounded float from a dependency shows 15-17, the last of which
differ between builds).
"""

from __future__ import annotations

import ast
import doctest
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

# Why a listed comparison is exact (the categories of docs/conventions.md):
SAME = ("the same computation twice in one environment (one process, or two processes "
        "with the same libraries, CPU and OPENBLAS_NUM_THREADS): same code, same floats")
ROUND = ("a file format's round trip: floats stored as IEEE bytes (npz, mat, MDF4, "
         "parquet) or as repr text read back correctly rounded (JSON; CSV by pandas' C "
         "parser: 0 of 500 001 repr floats differ on pandas 3.1)")
CONST = ("values exact by construction: printed constants and limits, integers, "
         "IEEE-exact operations (negation, products by 0.5 or a constant gain, D set to 0)")
INT = "integer and index logic (ticks, PRBS bits, paired draws, selections of given samples)"
ORDER = ("vvtlab's own arithmetic: the same IEEE +, * in the same order on both sides "
         "(correctly rounded, so equal on every CPU)")
FILE = "a file's bytes left unchanged (not rewritten): no floats computed"

EXACT_ALLOWED: dict[tuple[str, str], str] = {
    ("test_api_forgiving.py", "test_simulate_takes_the_clis_reference_strings"): SAME,
    ("test_app.py", "test_cli_and_app_read_a_controller_spec_alike"): CONST,
    ("test_app.py", "test_upload_each_record_format"): ROUND,
    ("test_app.py", "test_workbench_flow_matches_cli_in_process"): SAME,
    ("test_app.py", "test_record_without_vvtlab_metadata_loads_and_identifies"): ROUND,
    ("test_app.py", "test_another_session_never_overwrites_and_unicode_is_kept"): FILE,
    ("test_app.py", "test_identification_charts_are_the_library_functions_output"): SAME,
    ("test_app_browser.py",
     "test_end_to_end_example_identify_save_matches_cli_design_export"): SAME,
    ("test_cli_design.py", "test_export_json_and_c"): SAME,
    ("test_design_lqg.py", "test_riccati_covariances_match_full_lyapunov"): CONST,
    ("test_export.py", "test_exported_c_static_gain_and_mimo"): CONST,
    ("test_export.py", "test_json_form_round_trips_bit_for_bit"): ROUND,
    ("test_export.py", "test_mat_export_holds_A_B_C_D_Ts"): ROUND,
    ("test_face_helpers.py", "test_drop_feedthrough_keeps_the_dynamics"): CONST,
    ("test_identification.py", "test_multirate_prbs_fast_markov_exact_from_slow_samples"): INT,
    ("test_identification_validation.py",
     "test_compare_remove_means_is_the_fit_of_deviations"): INT,
    ("test_interop.py", "test_record_pandas_round_trip_is_exact_with_events"): ROUND,
    ("test_interop.py", "test_record_pandas_frame_survives_parquet_with_events"): ROUND,
    ("test_fmu.py", "test_fmu_sources_are_the_c_export_and_cannot_drift"): SAME,
    ("test_fmu.py", "test_fmu_state_can_be_saved_and_restored"): SAME,
    ("test_identification_estimates.py",
     "test_record_detrend_constant_and_linear_on_fast_and_event_channels"):
        "channels and event times passed through untouched: no floats computed",
    ("test_reproduce_engine_mode.py",
     "test_cam_torque_option_off_leaves_the_bench_unchanged"): SAME,
    ("test_interop.py", "test_identify_on_a_record_names_the_models_after_the_channels"): SAME,
    ("test_identification_refine.py",
     "test_run_off_the_negative_real_axis_is_skipped_only_where_it_repeats_the_first"): SAME,
    ("test_identification_stages.py",
     "test_memo_keys_tell_shapes_and_dtypes_apart_and_drop_the_oldest"):
        "digests of bytes and integer memo values: no floats computed",
    ("test_identification_api.py",
     "test_identify_on_a_record_with_an_event_output_equals_the_array_record"): SAME,
    ("test_identification_api.py", "test_identify_on_a_time_response_equals_the_array_call"):
        SAME,
    ("test_io_import.py", "test_bench_mdf_reads_to_the_clean_record"): ROUND,  # raw * 0.5
    ("test_io_import.py", "test_csv_channels_aliases_and_jitter"): ROUND,
    ("test_io_import.py", "test_parquet_round_trip_and_foreign_frames"): ROUND,
    ("test_io_import.py", "test_cli_metrics_and_simulate_read_aliased_channels"): ROUND,
    ("test_io_records.py", "test_mdf4_written_by_asammdf_is_read"): ROUND,
    ("test_io_records.py", "test_failed_write_leaves_no_file"): FILE,
    ("test_metrics.py", "test_held_on_grid_reproduces_simulator_view"): INT,
    ("test_model_file.py", "test_round_trip_bit_for_bit"): ROUND,
    ("test_plants_dyno.py", "test_deterministic_given_seed"): SAME,
    ("test_plants_evvt.py", "test_linear_model_is_printed_4_35"): CONST,
    ("test_plants_hydraulic.py", "test_protocol_and_registry"): CONST,
    ("test_plants_hydraulic.py", "test_deterministic_given_seed_and_seed_matters"): SAME,
    ("test_prbs.py", "test_mseq_is_maximal_length"): INT,
    ("test_prbs.py", "test_inverse_prbs_eq_2_7_and_2_8_exactly"): INT,
    ("test_prbs.py", "test_plain_prbs_autocorrelation"): INT,
    ("test_prbs.py", "test_offset_periods_and_amplitude"): INT,
    ("test_readme.py", "test_example_bench_log_by_suffix"): ROUND,
    ("test_reproduce_framework.py", "test_publish_rewrites_figure_links"): FILE,
    ("test_reproduce_chapter2.py",
     "test_a_second_run_in_the_same_environment_writes_the_same_summary_bytes"): SAME,
    ("test_simulation.py", "test_event_times_constant_speed"): INT,
    ("test_simulation.py", "test_quantization_hold_and_before_first_event"): CONST,
    ("test_simulation.py", "test_open_loop_reference_is_command"): INT,
    ("test_simulation.py", "test_deterministic_given_seed"): SAME,
    ("test_simulation.py", "test_seed_is_a_deprecated_alias_of_rng"): SAME,
    ("test_simulation.py", "test_sensor_dataclass_equals_the_keywords"): SAME,
    ("test_simulation.py", "test_controller_object_and_gain_and_continuous_equivalence"): ORDER,
    ("test_simulation.py", "test_to_record_roundtrip"): INT,
    ("test_simulation_batch.py", "_compare"): ORDER,  # generated term by term, float-path order
    ("test_simulation_plants.py", "test_linear_plant_initial_phase_and_limits"): CONST,
    # the controller's own schedule() and step() on the run's errors, as the loop calls them
    ("test_simulation_scheduling.py",
     "test_a_drive_cycle_schedules_the_controller_at_each_ticks_speed"): SAME,
    ("test_simulation_scheduling.py",
     "test_a_plant_without_oil_pressure_takes_the_controllers_one_pressure"): SAME,
    # writes the recording's fingerprint (--write); no test compares it
    ("test_simulation_reference.py", "_digest"): "the fingerprint of a recording, not compared",
    ("test_simulation_reference.py", "test_matches_recorded_reference"): INT,  # event_tick
    ("test_simulation_timing.py",
     "test_next_tick_uses_the_reading_held_one_tick_earlier_multirate"): INT,
    ("test_simulation_timing.py", "test_float_interface_gives_the_array_path_bit_for_bit"):
        ORDER,  # one PhaserCore behind both interfaces
    ("test_sweep.py", "test_each_point_reruns_alone_identically"): SAME,
    ("test_sweep.py", "test_dask_local_cluster_gives_the_identical_table"): SAME,
    ("test_sweep.py", "test_killed_sweep_resumes_with_only_the_missing_points"): SAME,
    ("test_sweep.py", "test_monte_carlo_robustness_occ_3_33_against_pi_3_28"): INT,
    ("test_sweep_lpv.py",
     "test_c_tables_match_the_python_schedule_at_and_between_grid_points"): ORDER,
    # doctests (file, function/class holding the docstring)
    ("src/vvtlab/simulation/_batch.py", "simulate_batch"): ORDER,
}

_EXACT_CALLS = {"array_equal", "assert_array_equal", "assert_equal", "array_equiv"}
_FRAME_CALLS = {"assert_frame_equal", "assert_series_equal"}
_HASHES = {"sha256", "sha1", "md5", "blake2b", "hexdigest"}


def _name(func: ast.expr) -> str:
    return func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")


def _literal(node: ast.expr) -> bool:
    if isinstance(node, ast.UnaryOp):
        node = node.operand
    if isinstance(node, (ast.List, ast.Tuple)):
        return all(_literal(e) for e in node.elts)
    return isinstance(node, ast.Constant)


def _zero(node: ast.expr | None) -> bool:
    return isinstance(node, ast.Constant) and node.value == 0


def exact_sites(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, kind) of every exact float comparison in ``tree`` (see the module text)."""
    out: set[tuple[int, str]] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = _name(node.func)
            kw = {k.arg: k.value for k in node.keywords}
            if name in _EXACT_CALLS or name in _HASHES:
                out.add((node.lineno, name))
            elif name == "all" and node.args and isinstance(node.args[0], ast.Compare):
                c = node.args[0]
                if (isinstance(c.ops[0], ast.Eq) and not _literal(c.left)
                        and not _literal(c.comparators[0])):
                    out.add((node.lineno, "all(==)"))
            elif name == "assert_allclose" and _zero(kw.get("rtol")) and _zero(kw.get("atol")):
                out.add((node.lineno, "assert_allclose(rtol=0, atol=0)"))
            elif name in _FRAME_CALLS and isinstance(kw.get("check_exact"), ast.Constant) \
                    and kw["check_exact"].value is True:  # type: ignore[union-attr]
                out.add((node.lineno, f"{name}(check_exact=True)"))
        elif isinstance(node, ast.Compare) and any(isinstance(o, (ast.Eq, ast.NotEq))
                                                   for o in node.ops):
            for side in (node.left, *node.comparators):
                if isinstance(side, ast.Call) and (
                        _name(side.func) in ("tobytes", "read_bytes")
                        or "digest" in _name(side.func)):
                    out.add((node.lineno, f"{_name(side.func)}() =="))
    return sorted(out)


def _functions(tree: ast.AST) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    return [f for f in ast.walk(tree) if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))]


def _test_sites() -> dict[tuple[str, str], list[tuple[int, str]]]:
    found: dict[tuple[str, str], list[tuple[int, str]]] = {}
    for path in sorted((REPO / "tests").glob("*.py")):
        for fn in _functions(ast.parse(path.read_text(encoding="utf-8"))):
            # the innermost function owns a site: a helper's sites are the helper's
            inner = {s for f in _functions(fn) if f is not fn for s in exact_sites(f)}
            sites = [s for s in exact_sites(fn) if s not in inner]
            if sites:
                found[(path.name, fn.name)] = sites
    return found


def _doctests() -> list[tuple[str, str, doctest.Example]]:
    """(file relative to the repository, docstring owner, example) of src/vvtlab."""
    finder = doctest.DocTestParser()
    out = []
    for path in sorted((REPO / "src" / "vvtlab").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef,
                                 ast.Module)):
                doc = ast.get_docstring(node, clean=True)
                if doc and ">>>" in doc:
                    owner = getattr(node, "name", "<module>")
                    out.extend((str(path.relative_to(REPO)), owner, ex)
                               for ex in finder.get_examples(doc))
    return out


def _doctest_sites() -> dict[tuple[str, str], list[tuple[int, str]]]:
    found: dict[tuple[str, str], list[tuple[int, str]]] = {}
    for rel, owner, ex in _doctests():
        try:
            tree = ast.parse(ex.source)
        except SyntaxError:  # pragma: no cover - doctest itself reports it
            continue
        for _, kind in exact_sites(tree):
            found.setdefault((rel, owner), []).append((ex.lineno + 1, kind))
    return found


def test_every_exact_comparison_is_listed_with_why_it_is_exact() -> None:
    found = {**_test_sites(), **_doctest_sites()}
    new = {k: v for k, v in found.items() if k not in EXACT_ALLOWED}
    stale = sorted(k for k in EXACT_ALLOWED if k not in found)
    assert not new, (
        "exact float comparisons outside EXACT_ALLOWED: compare a dependency's numbers "
        "with a tolerance and its reason (docs/conventions.md, 'Tests across releases'), "
        f"or list the test with why its floats are vvtlab's alone: {new}")
    assert not stale, f"EXACT_ALLOWED entries with no exact comparison left: {stale}"


_FLOAT = re.compile(r"(?<![\w.])[-+]?(\d+\.\d*|\.\d+)(e[-+]?\d+)?", re.IGNORECASE)
MAX_DIGITS = 10


def significant_digits(text: str) -> int:
    """Most significant digits of a decimal float literal in ``text`` (0 if none)."""
    most = 0
    for m in _FLOAT.finditer(text):
        digits = m.group(1).replace(".", "").lstrip("0").rstrip("0")
        most = max(most, len(digits))
    return most


def test_doctest_outputs_print_no_unrounded_float() -> None:
    long = [(rel, owner, ex.want.strip()) for rel, owner, ex in _doctests()
            if significant_digits(ex.want) > MAX_DIGITS]
    assert not long, (f"doctest outputs printing a float with more than {MAX_DIGITS} "
                      "significant digits (round it to the digits the example means): "
                      f"{long}")


@pytest.mark.parametrize(("code", "kinds"), [
    ("np.testing.assert_array_equal(a, ref['x'])", ["assert_array_equal"]),
    ("assert np.array_equal(a, b)", ["array_equal"]),
    ("assert a.tobytes() == b.tobytes()", ["tobytes() =="]),
    ("assert p.read_bytes() == stored", ["read_bytes() =="]),
    ("assert _digest(a) == ref['h']", ["_digest() =="]),
    ("h = hashlib.sha256(a.tobytes()).hexdigest()", ["hexdigest", "sha256"]),
    ("np.testing.assert_allclose(a, b, rtol=0, atol=0)", ["assert_allclose(rtol=0, atol=0)"]),
    ("pd.testing.assert_frame_equal(a, b, check_exact=True)",
     ["assert_frame_equal(check_exact=True)"]),
    ("assert np.all(a == b)", ["all(==)"]),
    # not exact: a tolerance, a literal, the default frame check
    ("np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)", []),
    ("assert np.all(a.D == 0.0)", []),
    ("pd.testing.assert_frame_equal(a, b)", []),
    ("assert x == pytest.approx(y, rel=1e-9)", []),
])
def test_the_scan_sees_exact_comparisons_and_only_those(code: str, kinds: list[str]) -> None:
    assert sorted(k for _, k in exact_sites(ast.parse(code))) == sorted(kinds)


def test_digit_count_sees_an_unrounded_float() -> None:
    assert significant_digits("0.30000000000000004") == 17
    assert significant_digits("(0.659, 0.0, True)") == 3
    assert significant_digits("-3.333333333") == 10
    assert significant_digits("array([[0.]])") == 0
    assert significant_digits("[1, 0, 1]") == 0
    assert significant_digits("1.5e-07") == 2

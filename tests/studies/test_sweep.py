"""Parameter sweeps on Dask: spec, case identity, rows, worker loss, resume, report, CLI."""

from __future__ import annotations

import logging
import math
import os
import signal

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from conftest import ROOT

from pneumo_fmu.model.config import preset_config  # noqa: E402
from pneumo_fmu.studies.sweep import (  # noqa: E402
    TIMING_COLUMNS,
    Case,
    add_sweep_commands,
    case_config,
    expand_cases,
    load_spec,
    parse_spec,
    read_results,
    run_case,
    run_sweep,
)
from pneumo_fmu.studies.sweep_report import format_summary, plot_report, summarize  # noqa: E402
from pneumo_fmu.studies.sweep_store import results_case_ids  # noqa: E402

EXAMPLES = ROOT / "examples"
STOP = 0.5  # [s] short runs: the loop, not the physics, is under test


def small_spec(samples=2, grid=None, random=None, **sweep):
    """A short Monte Carlo over both laws (``samples`` x 2 cases)."""
    data = {
        "sweep": {"name": "small", "samples": samples, "seed": 7, **sweep},
        "fixed": {"stop_time": STOP, "fidelity": "realistic"},
        "grid": {"law": ["twisting", "prescribed"], **(grid or {})},
        "random": random or {"plant.M": {"uniform": [12.0, 22.0]},
                             "sensors.noise_scale": {"uniform": [0.0, 3.0]},
                             "sensors.seed": {"integers": [0, 1000]}},
    }
    return parse_spec(data)


@pytest.fixture(scope="module")
def client(dask_client):
    """A real LocalCluster of 2 worker processes (1 thread each), closed after the module."""
    with dask_client(2) as c:
        yield c


def direct_metrics(case, fmu_dir):
    """The same case run directly with co_simulate in this process."""
    from pneumo_fmu.engines.master import co_simulate

    config, coupling = case_config(case.inputs)
    return co_simulate(config, fmu_dir, coupling).metrics


def comparable(table):
    """Rows sorted by case hash, timing columns dropped."""
    return (table.drop(columns=list(TIMING_COLUMNS)).sort_values("case_id")
            .reset_index(drop=True))


# ----------------------------------------------------------------- spec and expansion


@pytest.mark.parametrize("data, match", [
    ({"grid": {"plant.Mass": [1.0]}}, r"\[grid\] unknown parameter 'plant.Mass'.*known: C_max"),
    ({"grid": {"speed": [1.0]}}, r"unknown parameter 'speed'; sweep parameters are preset, law"),
    ({"fixed": {"law": "pid"}}, r"\[fixed\] 'law': 'pid' is not one of twisting, prescribed"),
    ({"fixed": {"plant.M": "heavy"}}, r"\[fixed\] 'plant.M': expected a number"),
    ({"sweep": {"samples": 3}, "random": {"plant.M": {"normal": [1, 2]}}},
     r"\[random\] 'plant.M': expected one of"),
    ({"sweep": {"samples": 3}, "random": {"plant.M": {"uniform": [30.0, 10.0]}}},
     r"uniform needs low < high, got \[30, 10\]"),
    ({"random": {"plant.M": {"uniform": [10.0, 30.0]}}}, r"'samples': \[random\] needs"),
    ({"sweep": {"samples": 3}}, r"'samples' is given but there is no \[random\]"),
    ({"fixed": {"plant.M": 17.0}, "grid": {"bench.M": [10.0]}},
     r"'plant.M' is given twice \(\[fixed\] and \[grid\]\)"),
    ({"grid": {"gains.lambda_m": [1.0, 1.0]}}, r"a value is listed twice"),
    ({"grid": {"scale.law": [1.0]}}, r"scale. applies to a real-valued parameter"),
    ({"sweep": {"invalid": "ignore"}}, r"'invalid': 'ignore' is not one of error, skip, row"),
    ({"sweep": {"colour": 1}}, r"\[sweep\] has no setting 'colour'"),
    ({"grid": {"sensors.seed": [1.5]}}, r"'sensors.seed': expected an integer"),
    ({"plots": {}}, r"unknown table \[plots\]"),
])
def test_spec_errors_name_the_key(data, match):
    with pytest.raises(ValueError, match=match):
        parse_spec(data)


@pytest.mark.parametrize("data, match", [
    ({"sweep": {"samples": 4}, "random": {"plant.M": {"uniform": [-10.0, -1.0]}}},
     r"4 of 4 cases are invalid, first: key 'plant.M' = -\d.*: parameter M = .* is outside "
     r"the allowed range \[0.1, 10000\]"),
    ({"grid": {"gains.lambda_m": [80.0], "gains.lambda_M": [50.0]}},
     r"keys gains.lambda_m = 80.0, gains.lambda_M = 50.0 together: parameter lambda_M = 50.0 "
     r"must exceed lambda_m = 80.0.*invalid = \"skip\""),
    ({"fixed": {"scale.plant.leak": 60.0}},
     r"key 'scale.plant.leak' = 60.0: parameter leak = 1.2 is outside the allowed range"),
])
def test_invalid_cases_refused_with_the_key_and_range(data, match):
    with pytest.raises(ValueError, match=match):
        expand_cases(parse_spec(data))


def test_load_spec_file_errors(tmp_path):
    with pytest.raises(OSError, match=r"cannot read sweep spec .*missing.toml"):
        load_spec(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[grid\nlaw = 1\n")
    with pytest.raises(ValueError, match=r"bad.toml: invalid TOML"):
        load_spec(bad)
    wrong = tmp_path / "wrong.toml"
    wrong.write_text('[fixed]\nplant.M = -3.0\n')  # a TOML nested table is a dotted name
    with pytest.raises(ValueError, match=r"wrong.toml: 1 of 1 cases are invalid.*'plant.M'"):
        expand_cases(load_spec(wrong))


def test_case_identity_is_a_stable_hash_of_the_inputs():
    # canonical JSON: the value is fixed forever (any machine, any run, any key order)
    assert Case.from_inputs({"law": "twisting", "plant.M": 17}).case_id == \
        Case.from_inputs({"plant.M": 17.0, "law": "twisting", "Ts": 1e-3,
                          "bench.M": 17.0} | {}).case_id
    assert Case.from_inputs({"law": "twisting"}).case_id == "92a8dde751b95a0f"
    a, b = expand_cases(small_spec(3)).cases, expand_cases(small_spec(3)).cases
    assert [c.case_id for c in a] == [c.case_id for c in b]
    assert len({c.case_id for c in a}) == 6
    # the draws are paired across the grid and each parameter has its own stream
    assert a[0].inputs["plant.M"] == a[1].inputs["plant.M"]
    assert [a[0].inputs["law"], a[1].inputs["law"]] == ["twisting", "prescribed"]
    more = small_spec(3, random={"plant.M": {"uniform": [12.0, 22.0]},
                                 "sensors.noise_scale": {"uniform": [0.0, 3.0]},
                                 "sensors.seed": {"integers": [0, 1000]},
                                 "effects.F_c": {"uniform": [0.0, 60.0]}})
    assert [c.inputs["plant.M"] for c in expand_cases(more).cases] == \
        [c.inputs["plant.M"] for c in a]


def _controller(config):
    return (config.law, config.gains, config.accel, config.pressure_law, config.discretization,
            config.equivalent_control, config.differentiator)


@pytest.mark.parametrize("inputs, check", [
    ({"scale.plant.leak": 2.0}, lambda c: math.isclose(c.bench.leak, 0.04)),
    ({"scale.effects.b_factor": 1.5}, lambda c: c.plant_effects()[0].b_factor == 3.0),
    ({"sensors.noise_scale": 2.0},
     lambda c: (c.sensors.sigma_y, c.sensors.sigma_v, c.sensors.sigma_p) == (2e-5, 4e-3, 1e3)),
    ({"bench.M": 25.0}, lambda c: c.bench.M == 25.0 and c.nominal.M == 17.0),
    ({"gains.lambda": 30.0}, lambda c: c.gains.lambda_ == 30.0),
    ({"fidelity": "ideal", "effects.F_c": 5.0},
     lambda c: c.plant_effects()[0].F_c == 5.0 and c.plant_effects()[0].valve == "affine"),
    ({"plant.leak": 0.01, "scale.plant.leak": 3.0}, lambda c: math.isclose(c.bench.leak, 0.03)),
    ({"scenario": "convergence"}, lambda c: c.duration == 4.0),
    ({"preset": "low-chattering"}, lambda c: _controller(c) == _controller(
        preset_config("low-chattering"))),
    ({"preset": "low-chattering", "pressure_law": "smc", "gains.lambda_M": 80.0},
     lambda c: (c.pressure_law, c.differentiator, c.gains.lambda_m, c.gains.lambda_M) == (
         "smc", "levant", 20.0, 80.0)),
    ({"preset": "low-chattering", "scale.gains.lambda_m": 2.0},
     lambda c: c.gains.lambda_m == 40.0),  # a scale applies to the preset's value
    ({"discretization": "implicit", "equivalent_control": True},
     lambda c: (c.discretization, c.equivalent_control, c.pressure_law) == (
         "implicit", True, "smc")),
])
def test_case_config_applies_names_and_scales(inputs, check):
    config, coupling = case_config(Case.from_inputs(inputs).inputs)
    assert coupling == "gauss-seidel"
    assert check(config)


@pytest.mark.parametrize("inputs", [
    {"preset": "continuous"},
    {"preset": "low-chattering", "fidelity": "bench"},
    {"preset": "continuous", "scenario": "disturbance", "gains.L_y": 90.0},
])
def test_case_config_takes_what_a_case_leaves_out_from_its_preset(inputs):
    # before, a dict without "law" ran the twisting law whatever its preset's
    direct, _ = case_config(inputs)
    full, _ = case_config(Case.from_inputs(inputs).inputs)
    fields = ("law", "pressure_law", "observer", "equivalent_control", "differentiator",
              "accel", "gains", "plant", "scenario", "Ts")
    assert [getattr(direct, f) for f in fields] == [getattr(full, f) for f in fields]
    assert direct.law == preset_config(inputs["preset"]).law


def test_case_config_refuses_an_unknown_preset():
    with pytest.raises(ValueError, match="preset 'nope' is not one of paper, low-chattering"):
        case_config({"preset": "nope"})


def test_examples_expand_over_their_documented_ranges():
    spec = load_spec(EXAMPLES / "robustness.toml")
    cases = expand_cases(spec).cases
    assert len(cases) >= 200
    assert {c.inputs["law"] for c in cases} == {"twisting", "prescribed"}
    ranges = {"plant.M": (10, 30), "effects.F_c": (0, 60), "scale.effects.b_factor": (0.5, 3),
              "plant.p_s": (6e5, 8e5), "scale.plant.leak": (0, 3),
              "sensors.noise_scale": (0, 3)}
    for key, (lo, hi) in ranges.items():
        values = np.array([c.inputs[key] for c in cases])
        assert lo <= values.min() and values.max() <= hi, key
        assert values.max() - values.min() > 0.8 * (hi - lo), key
    assert all(c.inputs["scenario"] == "tracking" and c.inputs["fidelity"] == "realistic"
               for c in cases)
    tuning = expand_cases(load_spec(EXAMPLES / "tuning.toml"))
    assert tuning.cases and tuning.skipped
    assert all(c.inputs["gains.lambda_M"] > c.inputs["gains.lambda_m"] for c in tuning.cases)
    assert all("must exceed" in why for _, why in tuning.skipped)


# ----------------------------------------------------------------- one case


@pytest.mark.parametrize("inputs, fmus, match", [
    ({"plant.M": -1.0}, None, r"ValueError: parameter M = -1.0 is outside the allowed range"),
    ({"gains.lambda_m": 200.0}, None, r"parameter lambda_M = 150.0 must exceed lambda_m"),
    ({}, "no-such-dir", r"CoSimulationError: PneumaticPlant: FMU .* does not exist"),
])
def test_a_failing_case_is_a_row_with_its_message(fmu_dir, tmp_path, inputs, fmus, match):
    row = run_case({"stop_time": STOP, **inputs}, tmp_path / fmus if fmus else fmu_dir)
    # a missing FMU is not a result of the case: recorded apart, run again by a resume
    assert row["status"] == ("infrastructure" if fmus else "failed")
    assert row["error"] is not None and "\n" not in row["error"]
    assert __import__("re").search(match, row["error"])
    assert row["stop_time"] == STOP and row["case_id"] == Case.from_inputs(
        {"stop_time": STOP, **inputs}).case_id


# ----------------------------------------------------------------- on a real cluster


@pytest.mark.slow
def test_sweep_rows_match_direct_runs(client, fmu_dir, tmp_path):
    import pandas as pd

    # 2 laws x 2 Coulomb values (one invalid: a failed row) x 2 draws = 8 cases
    spec = small_spec(2, grid={"effects.F_c": [-5.0, 30.0]}, invalid="row")
    summary = run_sweep(spec, tmp_path / "res", client=client, fmu_dir=fmu_dir,
                        progress=False, flush_every=3)
    assert (summary.cases, summary.ran, summary.ok, summary.failed) == (8, 8, 4, 4)
    table = read_results(tmp_path / "res")
    cases = {c.case_id: c for c in expand_cases(spec).cases}
    assert sorted(table["case_id"]) == sorted(cases)
    assert len(set(table["worker"])) == 2  # both workers took cases
    for row in table.to_dict("records"):
        case = cases[row["case_id"]]
        for key, value in case.inputs.items():
            assert row[key] == value
        if case.inputs["effects.F_c"] < 0:
            assert row["status"] == "failed"
            assert "parameter F_c = -5.0 is outside the allowed range [0, 10000]" in row["error"]
            with pytest.raises(ValueError, match=r"parameter F_c = -5.0"):
                case_config(case.inputs)
            continue
        assert row["status"] == "ok" and pd.isna(row["error"])
        expected = direct_metrics(case, fmu_dir)
        for name, value in expected.items():
            assert row[name] == value, name  # bit-identical: same code, same seeded noise
        assert math.isnan(row["reaching_time_s"])  # tracking: no reaching time


@pytest.mark.slow
def test_resume_gives_the_table_of_an_uninterrupted_run(client, fmu_dir, tmp_path):
    spec = small_spec(3)
    whole = tmp_path / "whole"
    run_sweep(spec, whole, client=client, fmu_dir=fmu_dir, progress=False)
    part = tmp_path / "part"
    seen = []

    def interrupt(row):
        seen.append(row["case_id"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, part, client=client, fmu_dir=fmu_dir, progress=False, on_row=interrupt,
                  flush_every=100, flush_seconds=1e3)  # the buffer is flushed on the way out
    assert sorted(results_case_ids(part)) == sorted(seen)
    with pytest.raises(FileExistsError, match=r"already holds results of 2 cases: pass --resume"):
        run_sweep(spec, part, client=client, fmu_dir=fmu_dir, progress=False)
    resumed = run_sweep(spec, part, client=client, fmu_dir=fmu_dir, progress=False, resume=True)
    assert (resumed.previous, resumed.ran) == (2, 4)
    ids = results_case_ids(part)
    assert len(ids) == len(set(ids)) == 6  # none lost, none twice
    again = run_sweep(spec, part, client=client, fmu_dir=fmu_dir, progress=False, resume=True)
    assert (again.previous, again.ran) == (6, 0)
    a, b = comparable(read_results(whole)), comparable(read_results(part))
    assert list(a.columns) == list(b.columns)
    assert a.equals(b)
    # a resume with FMUs built from other sources would mix two builds in one table
    meta = part / "_sweep.json"
    meta.write_text(meta.read_text().replace('"PneumaticPlant": "', '"PneumaticPlant": "x'))
    with pytest.raises(ValueError, match=r"holds results computed with other FMUs"):
        run_sweep(spec, part, client=client, fmu_dir=fmu_dir, progress=False, resume=True)


@pytest.mark.slow
def test_sweep_survives_a_killed_worker(fmu_dir, tmp_path):
    from distributed import Client, LocalCluster

    spec = small_spec(5)  # 10 cases
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.CRITICAL)
    try:
        c = Client(cluster)
        try:
            killed = []

            def kill_one(row):
                if killed:
                    return
                busy = [w for w, keys in c.processing().items() if keys]
                pids = c.run(os.getpid, workers=busy[:1])
                for pid in pids.values():
                    os.kill(pid, signal.SIGKILL)  # the nanny restarts it
                    killed.append(pid)

            summary = run_sweep(spec, tmp_path / "res", client=c, fmu_dir=fmu_dir,
                                progress=False, on_row=kill_one, flush_every=1)
        finally:
            c.close()
    finally:
        cluster.close()
    assert killed
    ids = results_case_ids(tmp_path / "res")
    assert sorted(ids) == sorted(c.case_id for c in expand_cases(spec).cases)  # none lost
    assert len(ids) == len(set(ids)) == 10  # none twice
    assert summary.ok == 10
    table = read_results(tmp_path / "res")
    assert (table["status"] == "ok").all()


# ----------------------------------------------------------------- report and CLI


def fake_results():
    import pandas as pd

    rows = []
    for i, (law, err, status) in enumerate([
            ("twisting", 0.4, "ok"), ("twisting", 2.9, "ok"), ("twisting", 3.5, "ok"),
            ("twisting", math.nan, "failed"), ("prescribed", 0.3, "ok"),
            ("prescribed", 1.0, "ok")]):
        rows.append({"case_id": f"{i:016x}", "case_index": i, "law": law, "plant.M": 10.0 + i,
                     "effects.F_c": 5.0 * i, "status": status,
                     "error": None if status == "ok" else "ValueError: boom",
                     "max_pos_error_mm": err, "steady_pos_error_mm": err / 10,
                     "max_pressure_error_bar": 0.01 * (i + 1), "air_g": 20.0 + i,
                     "wall_time_s": 1.0, "worker": "w", "finished_at": "t"})
    return pd.DataFrame(rows)


@pytest.mark.parametrize("bounds, expected", [
    (None, {"twisting": (4, 1, 2), "prescribed": (2, 0, 2)}),
    ({"max_pos_error_mm": 0.5}, {"twisting": (4, 1, 1), "prescribed": (2, 0, 1)}),
    ({"max_pos_error_mm": 3.0, "max_pressure_error_bar": 0.055},
     {"twisting": (4, 1, 2), "prescribed": (2, 0, 1)}),
])
def test_summary_fraction_within_bounds_per_law(bounds, expected):
    groups = summarize(fake_results(), bounds)
    got = {g["group"]["law"]: (g["cases"], g["failed"], g["within"]) for g in groups}
    assert got == expected
    for g in groups:
        assert g["fraction_within"] == g["within"] / g["cases"]
    assert "within bounds: max_pos_error_mm <=" in format_summary(groups)


@pytest.mark.slow
def test_report_plots(tmp_path):
    files = plot_report(fake_results(), tmp_path / "plots")
    assert [f.name for f in files] == ["robustness_map.png", "histograms.png", "grid_map.png"] \
        or [f.name for f in files] == ["robustness_map.png", "histograms.png"]
    assert all(f.stat().st_size > 5000 for f in files)


def _cli(argv):
    from pneumo_fmu.cli import _Parser

    parser = _Parser(prog="pneumo-fmu")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_sweep_commands(sub)
    args = parser.parse_args(argv)
    return args.func(args)


@pytest.mark.slow
def test_cli_sweep_on_a_scheduler_then_report(client, fmu_dir, tmp_path, capsys):
    spec = tmp_path / "cli.toml"
    spec.write_text(f'[sweep]\nname = "cli"\n[fixed]\nstop_time = {STOP}\n'
                    '[grid]\nlaw = ["twisting", "prescribed"]\n')
    out = tmp_path / "res"
    argv = ["sweep", str(spec), "--out", str(out), "--csv", "--fmu-dir", str(fmu_dir),
            "--scheduler", client.scheduler.address, "--no-progress"]
    assert _cli(argv) == 0  # the FMUs are shipped to the scheduler's workers as bytes
    text = capsys.readouterr().out
    assert "sweep cli: 2 cases (none skipped); 0 already done, 2 run now: 2 ok, 0 failed" in text
    assert len(read_results(tmp_path / "res.csv")) == 2
    import pandas as pd

    assert len(pd.read_parquet(out)) == 2  # the folder is a plain Parquet dataset
    with pytest.raises(FileExistsError, match="already holds results"):
        _cli(argv)
    assert _cli(argv + ["--resume"]) == 0
    assert "2 already done, 0 run now" in capsys.readouterr().out
    assert _cli(["sweep-report", str(out), "--bound-mm", "1", "--plot", str(tmp_path / "p")]) == 0
    text = capsys.readouterr().out
    assert "max_pos_error_mm <= 1 mm" in text and "twisting" in text and "prescribed" in text
    assert (tmp_path / "p" / "robustness_map.png").is_file()


@pytest.mark.parametrize("argv, error, match", [
    (["sweep", "x.toml", "--workers", "0"], "UsageError", "expected a positive integer"),
    (["sweep-report", "r", "--bound", "speed=3"], "UsageError", "expected METRIC=MAX"),
    (["sweep-report", "r", "--bound-mm", "-1"], "UsageError", "expected a positive number"),
    (["sweep", "no-such-spec.toml"], "OSError", "cannot read sweep spec no-such-spec.toml"),
    (["sweep-report", "no-such-results"], "OSError", "sweep results no-such-results do not"),
])
def test_cli_errors_are_one_line(argv, error, match, tmp_path, monkeypatch):
    from pneumo_fmu.cli import UsageError

    monkeypatch.chdir(tmp_path)
    with pytest.raises({"UsageError": UsageError, "OSError": OSError}[error], match=match):
        _cli(argv)

"""Drift between commissioning and operation: the sweep keys drift.p_s, drift.M and
drift.delay change the plant of a commissioned case after commissioning, never the
controller, and are refused without commissioning or out of range."""

from __future__ import annotations

import dataclasses

import pytest

from pneumo_fmu.model.config import preset_config
from pneumo_fmu.model.params import BENCH_EFFECTS, COMP_DELAY_MAX
from pneumo_fmu.studies import commission as commission_module
from pneumo_fmu.studies.sweep_cases import DRIFT_KEYS, Case, case_plan, drifted, sweep_key
from pneumo_fmu.studies.sweep_run import run_case
from pneumo_fmu.studies.sweep_spec import expand_cases, parse_spec

BENCH = {"fidelity": "bench", "preset": "continuous", "stop_time": 0.5, "commission": True}


def test_the_drift_keys_are_case_keys():
    assert [sweep_key(k) for k in DRIFT_KEYS] == [("drift.p_s", "float"), ("drift.M", "float"),
                                                  ("drift.delay", "int")]
    with pytest.raises(ValueError, match=r"unknown drift key 'drift.T'; the drift keys are "
                       r"drift.p_s, drift.M, drift.delay"):
        sweep_key("drift.T")


def test_a_spec_draws_the_drift_keys_as_nested_tables():
    spec = parse_spec({"sweep": {"samples": 4, "seed": 3},
                       "fixed": BENCH,
                       "random": {"drift": {"p_s": {"uniform": [6e5, 7.5e5]},
                                            "M": {"uniform": [10.0, 30.0]},
                                            "delay": {"integers": [-1, 2]}}}})
    assert ("drift.delay", "int") in spec.input_keys()
    cases = expand_cases(spec).cases
    assert len(cases) == 4
    for case in cases:
        assert 6e5 <= case.inputs["drift.p_s"] < 7.5e5 and 10.0 <= case.inputs["drift.M"] < 30
        assert case.inputs["drift.delay"] in (-1, 0, 1, 2)


@pytest.mark.parametrize(("inputs", "message"), [
    ({**BENCH, "commission": False, "drift.M": 12.0},
     r"drift key 'drift.M' needs commission = true"),
    ({k: v for k, v in BENCH.items() if k != "commission"} | {"drift.p_s": 6e5},
     r"drift key 'drift.p_s' needs commission = true"),
    ({**BENCH, "drift.delay": -2},
     rf"drift.delay = -2: the drifted comp_delay = 1 - 2 = -1 is outside the allowed range "
     rf"\[0, {COMP_DELAY_MAX}\] samples \(drift.delay in \[-1, 3\] here\)"),
    ({**BENCH, "drift.delay": 4}, r"drifted comp_delay = 1 \+ 4 = 5 is outside"),
    ({**BENCH, "fidelity": "realistic", "drift.delay": 1},
     r"drift.delay = 1 changes the bench plant's comp_delay: it needs fidelity 'bench'"),
    ({**BENCH, "drift.p_s": 5e4}, r"drift.p_s = 50000.0 is outside the allowed range"),
    ({**BENCH, "drift.M": -1.0}, r"drift.M = -1.0 is outside the allowed range"),
])
def test_a_bad_drift_is_refused_naming_the_key(inputs, message):
    with pytest.raises(ValueError, match=message):
        case_plan(Case.from_inputs(inputs).inputs)


def test_a_spec_with_a_drift_but_no_commissioning_is_refused():
    spec = parse_spec({"sweep": {"samples": 2},
                       "fixed": {k: v for k, v in BENCH.items() if k != "commission"},
                       "random": {"drift.M": {"uniform": [10.0, 30.0]}}})
    with pytest.raises(ValueError, match=r"2 of 2 cases are invalid, first: .*drift key "
                       r"'drift.M' needs commission = true"):
        expand_cases(spec)


def test_drift_changes_the_plant_only():
    config = preset_config("continuous", plant="bench",
                           bench_effects=BENCH_EFFECTS.replace(comp_delay=0))
    out = drifted(config, {"drift.p_s": 6e5, "drift.M": 30.0, "drift.delay": 2})
    assert (out.bench.p_s, out.bench.M, out.plant_bench_effects().comp_delay) == (6e5, 30.0, 2)
    assert out.bench == config.bench.replace(p_s=6e5, M=30.0)
    assert out.plant_bench_effects() == config.plant_bench_effects().replace(comp_delay=2)
    for name in ("gains", "nominal", "law", "observer", "sensors", "effects", "trajectory"):
        assert getattr(out, name) == getattr(config, name), name
    assert drifted(config, {}) is config


def test_commissioning_runs_on_the_undrifted_plant_and_the_case_on_the_drifted_one(
        monkeypatch):
    """run_case commissions on the case's own plant, then runs the commissioned controller
    (its gains and nominal model) on the drifted plant."""
    seen = {}
    def fake_commissioned(config, force=False):
        seen["commissioned on"] = config
        return dataclasses.replace(config, gains=config.gains.replace(k=12.5),
                                   nominal=config.nominal.replace(p_s=7.1e5))

    class Run:
        metrics = {"max_pos_error_mm": 1.0, "steady_pos_error_mm": 0.1,
                   "max_pressure_error_bar": 0.01, "tv_uP_V_per_s": 1.0,
                   "tv_uN_V_per_s": 1.0, "air_g": 1.0}

    def fake_co_simulate(config, fmu_dir, coupling):
        seen["ran"] = config
        return Run()

    import pneumo_fmu.engines.master as master

    monkeypatch.setattr(commission_module, "commissioned", fake_commissioned)
    monkeypatch.setattr(master, "co_simulate", fake_co_simulate)
    row = run_case({**BENCH, "drift.p_s": 6.2e5, "drift.M": 25.0, "drift.delay": 1}, "none")
    assert row["status"] == "ok", row["error"]
    assert row["drift.p_s"] == 6.2e5 and row["drift.delay"] == 1
    before, after = seen["commissioned on"], seen["ran"]
    assert (before.bench.p_s, before.bench.M) == (7e5, 17.0)
    assert before.plant_bench_effects().comp_delay == BENCH_EFFECTS.comp_delay == 1
    assert (after.bench.p_s, after.bench.M) == (6.2e5, 25.0)
    assert after.plant_bench_effects().comp_delay == 2
    # the controller of the run is the commissioned one, not retuned for the drifted plant
    assert after.gains.k == 12.5 and after.nominal.p_s == 7.1e5


def test_a_drifted_delay_delays_the_bench_plant_by_those_samples():
    config = preset_config("continuous", plant="bench")
    base = config.make_plant()._split(config.Ts)
    late = drifted(config, {"drift.delay": 3}).make_plant()._split(config.Ts)
    assert late == (base[0] + 3, base[1])


@pytest.mark.slow
def test_the_fmus_run_a_drifted_plant_as_the_reference_engine(fmu_dir):
    """A delay drift to COMP_DELAY_MAX samples, a heavier mass and a lower supply reach the
    plant FMU (its bench.comp_delay accepts them) and give the reference engine's run."""
    from conftest import REL_TOL, relative_errors

    from pneumo_fmu.engines.master import co_simulate
    from pneumo_fmu.engines.monolithic import simulate_reference

    config = preset_config("continuous", plant="bench", stop_time=1.0)
    drift = {"drift.p_s": 6e5, "drift.M": 28.0,
             "drift.delay": COMP_DELAY_MAX - BENCH_EFFECTS.comp_delay}
    moved = drifted(config, drift)
    run, ref = co_simulate(moved, fmu_dir, "gauss-seidel"), simulate_reference(moved)
    errors = relative_errors(run.data, ref.data)
    worst = max(errors, key=errors.get)
    assert errors[worst] <= REL_TOL, f"{worst}: relative error {errors[worst]:.3g}"
    assert ref.metrics["max_pos_error_mm"] != simulate_reference(config).metrics[
        "max_pos_error_mm"]

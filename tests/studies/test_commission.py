"""Commissioning: the LuGre friction identified from one run, the observer's LuGre model, the
allocation of a saturated u_N, and the commissioned controller in the FMUs, sweeps and CLI."""

import dataclasses
import math

import numpy as np
import pytest
from conftest import ROOT

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model import control
from pneumo_fmu.model.config import preset_config
from pneumo_fmu.model.metrics import OBJECTIVE_BOUNDS, within_bounds
from pneumo_fmu.model.params import BENCH_EFFECTS, ControllerGains
from pneumo_fmu.studies.commission import (
    COMMISSIONED_GAINS,
    RETUNED,
    commission,
    commissioned,
    commissioned_gains,
    identify_lugre,
    line_delay,
)

#: the preset's friction: a physical pre-sliding (F_s / sigma0 = 56 um) and a dissipative
#: sigma1, the ranges commissioning bounds what it identifies to
PHYSICAL = BENCH_EFFECTS
#: a bench whose friction is far from the preset's (breakaway 1.1x, Coulomb 0.71x, pre-sliding
#: 100 um against 56), on which the uncommissioned preset misses the paper's 3 mm
OFF_NOMINAL = BENCH_EFFECTS.replace(F_s=100.0, F_C=30.0, v_s=0.05, sigma0=1e6)


@pytest.fixture(scope="module")
def off_nominal_bench():
    return preset_config("continuous", plant="bench", bench_effects=OFF_NOMINAL)


@pytest.mark.slow
@pytest.mark.parametrize(("effects", "tolerance"), [(PHYSICAL, 0.25), (OFF_NOMINAL, 0.25)])
def test_identification_recovers_the_benchs_friction(effects, tolerance):
    config = preset_config("continuous", plant="bench", bench_effects=effects)
    found = identify_lugre(simulate_reference(config).data, config.nominal, config.Ts)
    for name in ("F_C", "F_s", "v_s", "sigma0"):
        assert found[f"lugre_{name}"] == pytest.approx(getattr(effects, name), rel=tolerance), name
    # kept, but inside the dissipativity bound
    assert found["lugre_sigma1"] == pytest.approx(min(BENCH_EFFECTS.sigma1, 0.9 * found[
        "lugre_sigma2"] * found["lugre_F_C"] / (found["lugre_F_s"] - found["lugre_F_C"])),
        rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize(("window", "stop_time", "match"), [
    (30, 8.0, "window = 30 must be an odd number"),
    (5, 8.0, "window = 5 must be an odd"),
    (31, 0.2, "too short to identify the friction"),
])
def test_identification_refuses_a_bad_filter_or_a_short_run(window, stop_time, match):
    config = preset_config("continuous", plant="bench", stop_time=stop_time)
    data = simulate_reference(config).data
    with pytest.raises(ValueError, match=match):
        identify_lugre(data, config.nominal, config.Ts, window=window)


@pytest.mark.parametrize(("effects", "samples"), [
    ({}, 1),                                  # the board's period alone
    ({"line_L": 3.0}, 1),                     # no transport delay of the lines: L / c = 8.7 ms
    ({"line_L": 3.0, "comp_delay": 0}, 0),
    ({"lines": 0, "comp_delay": 0}, 0),
])
def test_line_delay_counts_the_board_only(effects, samples):
    effects = BENCH_EFFECTS.replace(**effects)
    assert line_delay(preset_config("continuous", plant="bench", bench_effects=effects)) == samples


def test_line_delay_is_nil_without_a_board():
    assert line_delay(preset_config("continuous", plant="realistic")) == 0


def test_commissioning_needs_the_observer():
    with pytest.raises(ValueError, match="observer 'none'"):
        commission(preset_config("paper", plant="bench"))


@pytest.mark.slow
def test_the_commissioned_controller_meets_the_whole_objective_on_the_bench_preset():
    """``continuous`` commissioned misses the pressure and TV u_N (2.55 mm, 0.062 bar, TV
    u_N 403 V/s); ``holding`` commissioned meets every bound (2.42 mm, 0.056 bar, TV 15.8 /
    131 V/s; docs/controller.md, "Rest hold")."""
    missed = simulate_reference(commissioned(preset_config("continuous", plant="bench")))
    assert not within_bounds(missed.metrics, OBJECTIVE_BOUNDS)["all"]
    after_config = commissioned(preset_config("holding", plant="bench"))
    after = simulate_reference(after_config).metrics
    assert within_bounds(after, OBJECTIVE_BOUNDS) == dict.fromkeys(
        [*OBJECTIVE_BOUNDS, "all"], True), after
    g = after_config.gains
    # the identified Coulomb force as the feedforward, no LuGre model, no allocation, the
    # measured 5 samples of delay
    assert g.obs_F_ff == pytest.approx(BENCH_EFFECTS.F_C, rel=0.05) and g.obs_F_c == 0.0
    assert g.lugre_sigma0 == 0.0 and g.allocate is False and g.obs_delay == 5


@pytest.mark.slow
def test_the_commissioned_controller_on_an_off_nominal_bench_misses_the_objective(
        off_nominal_bench):
    """On a bench with 3.7x stiction ``continuous`` commissioned halves the position error
    (4.13 mm, against 8.79 uncommissioned) but misses 3 mm, the pressure (0.071 bar) and
    TV u_N (451 V/s, against 298; docs/bench.md)."""
    before = simulate_reference(off_nominal_bench).metrics
    after = simulate_reference(commissioned(off_nominal_bench)).metrics
    assert before["tv_uN_V_per_s"] > OBJECTIVE_BOUNDS["tv_uN_V_per_s"]  # 298 V/s
    ok = within_bounds(after, OBJECTIVE_BOUNDS)
    assert not (ok["max_pos_error_mm"] or ok["max_pressure_error_bar"] or ok["tv_uN_V_per_s"])
    assert before["max_pos_error_mm"] > after["max_pos_error_mm"] > 3.0  # 8.79 and 4.13 mm


def test_commissioning_writes_its_gains_and_keeps_the_others():
    base = ControllerGains(lambda_=61.0, obs_delay=3, obs_F_ff=30.0, lugre_sigma0=8e5,
                           allocate=True, start_window=0.25, obs_omega_start=140.0)
    g = commissioned_gains(base, {"lugre_F_C": 33.0, "lugre_F_s": 80.0}, 9)
    assert (g.obs_F_c, g.obs_F_ff, g.lugre_sigma0, g.obs_delay) == (0.0, 33.0, 0.0, 9)
    assert all(getattr(g, n) == v for n, v in RETUNED.items())
    assert g.replace(**{n: getattr(base, n) for n in COMMISSIONED_GAINS}) == base
    assert commissioned_gains(base, {"lugre_F_C": 33.0}, 0).obs_delay == 3  # none measured


def test_lugre_step_is_stable_where_euler_is_not():
    z, F = 0.0, 0.0
    for _ in range(200):  # h sigma0 |v| / g = 1e-3 * 1e6 * 0.1 / 50 = 2: Euler's limit
        z, F = control.lugre_step(z, 0.1, 1e-3, 50.0, 80.0, 0.01, 1e6, 290.0, 77.0)
    assert z == pytest.approx(50.0 / 1e6, rel=1e-12)
    assert F == pytest.approx(50.0 + 77.0 * 0.1, rel=1e-9)


@pytest.mark.parametrize("u_N", [12.0, -15.0])
def test_allocation_solves_the_position_row_with_u_N_saturated(u_N):
    cm = control.ControllerModel()
    y, p_P, p_N, r1 = 0.01, 4e5, 3e5, 2.0e3
    u_P, u_N_out = control.allocate_saturated(r1, 1.0, u_N, y, p_P, p_N, cm)
    assert u_N_out == math.copysign(cm.u_max, u_N)
    V_P, V_N = control.chamber_volumes(y, cm)
    vm = cm.valve
    B11 = cm.S_P / cm.M * cm.krT * vm.psi(p_P, u_P > 0.0) / V_P
    B12 = -cm.krT * cm.S_N * vm.psi(p_N, u_N_out > 0.0) / (cm.M * V_N)
    assert B11 * u_P + B12 * u_N_out == pytest.approx(r1, rel=1e-12)
    assert control.allocate_saturated(r1, 1.0, 9.0, y, p_P, p_N, cm) == (1.0, 9.0)


@pytest.mark.parametrize(("changes", "match"), [
    ({"lugre_F_s": 20.0}, "lugre_F_s = 20.0 is outside"),
    ({"lugre_sigma0": -1.0}, "lugre_sigma0 = -1.0 is outside"),
    ({"lugre_v_s": 0.0}, "lugre_v_s = 0.0 is outside"),
    ({"allocate": 0.5}, "allocate = 0.5 is not 0 or 1"),
])
def test_bad_friction_gains_are_refused(changes, match):
    with pytest.raises(ValueError, match=match):
        ControllerGains(**changes)


@pytest.mark.slow
def test_the_controller_state_holds_the_bristles(off_nominal_bench):
    found = identify_lugre(simulate_reference(off_nominal_bench).data,
                           off_nominal_bench.nominal, off_nominal_bench.Ts)
    config = dataclasses.replace(off_nominal_bench,
                                 gains=off_nominal_bench.gains.replace(**found))
    ctrl = config.make_controller()
    plant = config.make_plant()
    ref = (0.0, 0.05, 0.0, 0.0, 3e5, 0.0)  # moving: the bristles deflect
    for _ in range(300):
        u = ctrl.step(plant.measured, ref)
        plant.step(u[0], u[1], config.Ts)
    state = ctrl.get_state()
    assert state["z_fr"] != 0.0 and state["F_fr"] != 0.0
    measured, first = [], []
    for _ in range(5):
        measured.append(plant.measured)
        first.append(ctrl.step(plant.measured, ref))
        plant.step(first[-1][0], first[-1][1], config.Ts)
    ctrl.reset()
    ctrl.set_state(state)
    again = [ctrl.step(m, ref) for m in measured]
    assert again == first


@pytest.mark.slow
def test_fmu_engine_reproduces_the_commissioned_controller(fmu_dir, off_nominal_bench):
    from pneumo_fmu.engines.master import co_simulate

    config = commissioned(off_nominal_bench)
    ref = simulate_reference(config).metrics
    fmu = co_simulate(config, fmu_dir, "gauss-seidel").metrics
    for key, value in ref.items():
        assert fmu[key] == pytest.approx(value, rel=1e-9, abs=1e-300), key


@pytest.mark.slow
def test_a_sweep_case_commissions_its_controller(fmu_dir):
    pytest.importorskip("distributed")
    from pneumo_fmu.engines.master import co_simulate
    from pneumo_fmu.studies.sweep import run_case
    from pneumo_fmu.studies.sweep_spec import case_config

    inputs = {"preset": "continuous", "fidelity": "bench", "stop_time": 3.0,
              **{f"bench_effects.{n}": getattr(OFF_NOMINAL, n) for n in ("F_s", "F_C", "v_s",
                                                                         "sigma0")},
              "commission": True}
    row = run_case(inputs, fmu_dir)
    assert row["status"] == "ok", row["error"]
    config, coupling = case_config(inputs)
    expected = co_simulate(commissioned(config), fmu_dir, coupling).metrics
    plain = co_simulate(config, fmu_dir, coupling).metrics
    assert row["max_pos_error_mm"] == expected["max_pos_error_mm"]
    assert row["max_pos_error_mm"] != plain["max_pos_error_mm"]


@pytest.mark.slow
def test_cli_simulate_commission_prints_the_gains(capsys):
    from pneumo_fmu.cli import main

    physical = ["--plant-param", f"bench_effects.sigma0={PHYSICAL.sigma0}", "--plant-param",
                f"bench_effects.sigma1={PHYSICAL.sigma1}"]
    assert main(["simulate", "--engine", "reference", "--preset", "continuous", "--plant",
                 "bench", "--stop-time", "3", "--commission", "--json", *physical]) == 0
    out, err = capsys.readouterr()
    assert "commissioning: measured supply 6.9" in err and "at a bound: none" in err
    assert "commissioned gains: --gain obs_F_c=0 --gain obs_F_ff=41." in err  # F_C 41.2 N
    assert all(f"--gain {n}=" in err for n in COMMISSIONED_GAINS)
    assert np.isfinite(__import__("json").loads(out)["max_pos_error_mm"])
    assert main(["simulate", "--engine", "reference", "--preset", "continuous", "--plant",
                 "bench", "--stop-time", "3", "--commission", "--gain", "allocate=1",
                 *physical]) == 0
    err = capsys.readouterr().err
    assert "--gain allocate=1" in err and "--gain allocate=0" not in err  # --gain wins


def test_cli_commission_without_the_observer_is_a_usage_error(capsys):
    from pneumo_fmu.cli import main

    assert main(["simulate", "--engine", "reference", "--preset", "paper", "--plant", "bench",
                 "--stop-time", "1", "--commission"]) == 2
    assert "--commission: commissioning identifies a friction model" in capsys.readouterr().err


def test_the_commissioned_example_draws_the_same_benches():

    from pneumo_fmu.studies.sweep_spec import expand_cases, load_spec

    examples = ROOT / "examples"
    base = load_spec(examples / "bench-uncertainty-continuous.toml")
    spec = load_spec(examples / "bench-uncertainty-continuous-commissioned.toml")
    assert spec.random == base.random and spec.samples == base.samples
    cases = expand_cases(spec).cases
    assert len(cases) == 200 and all(c.inputs["commission"] is True for c in cases)
    assert [c.inputs["bench_effects.F_s"] for c in cases] == [
        c.inputs["bench_effects.F_s"] for c in expand_cases(base).cases]

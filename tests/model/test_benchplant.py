"""The bench plant (docs/bench.md): its compiled twin, its parameters and its calibration."""

import json
import math
import random

import numpy as np
import pytest
from conftest import ROOT

from pneumo_fmu.cli import main
from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model import benchplant
from pneumo_fmu.model.benchplant import (
    BenchConstants,
    BenchPlant,
    integrate_segment_python,
    play,
)
from pneumo_fmu.model.config import SimulationConfig
from pneumo_fmu.model.metrics import PAPER_FIGURES
from pneumo_fmu.model.params import (
    BENCH_EFFECT_GROUPS,
    BENCH_EFFECT_RANGES,
    BENCH_EFFECTS,
    NEUTRAL_BENCH_EFFECTS,
    BenchEffects,
    BenchParameters,
    RealisticEffects,
    SensorParameters,
    bench_effect_alone,
)

needs_twin = pytest.mark.skipif(benchplant._benchc is None,
                                reason="the compiled twin _benchc is not built")

EFFECT_SETS = {
    "preset": BENCH_EFFECTS,
    "neutral": NEUTRAL_BENCH_EFFECTS,
    **{name: bench_effect_alone(name) for name in BENCH_EFFECT_GROUPS},
    "no spool dynamics": NEUTRAL_BENCH_EFFECTS.replace(spool_order=1),
}


@needs_twin
@pytest.mark.parametrize("name", list(EFFECT_SETS))
def test_compiled_twin_gives_the_same_doubles_as_the_definition(name):
    effects = RealisticEffects(tau_spool=0.0) if name == "no spool dynamics" else RealisticEffects()
    c = BenchConstants(BenchParameters(), effects, EFFECT_SETS[name], f_v=150.0)
    rng = random.Random(name)
    x = benchplant.initial_state((0.0, 0.0, 3e5, 3.2e5), BenchParameters(), c)
    fastest = 0.0
    for _ in range(600):  # random held commands, including saturated and fractional spans
        w_P, w_N = rng.uniform(-12.0, 12.0), rng.uniform(-12.0, 12.0)
        span = rng.choice([1e-3, 3.7e-4, 2.5e-5])
        python = integrate_segment_python(x, w_P, w_N, span, c)
        assert benchplant._benchc.integrate(x, w_P, w_N, span, c.native, 1e-4) == python
        x = python
        fastest = max(fastest, abs(x[1]))
    assert fastest > 1e-2  # the piston moved: a real comparison


@needs_twin
def test_closed_loop_through_the_python_integrator_is_the_same_run(monkeypatch):
    cfg = SimulationConfig(plant="bench", stop_time=0.6)
    compiled = simulate_reference(cfg).data
    monkeypatch.setattr(BenchConstants, "compiled", lambda self: None)
    python = simulate_reference(cfg).data
    np.testing.assert_array_equal(compiled, python)


def test_the_preset_lies_inside_every_documented_range():
    assert BENCH_EFFECTS.outside_ranges() == []
    for name, (lo, hi, _) in BENCH_EFFECT_RANGES.items():
        assert lo <= getattr(BENCH_EFFECTS, name) <= hi, name
    # every effect of the preset is on, and the two valves differ
    assert BENCH_EFFECTS.lines and BENCH_EFFECTS.thermal and BENCH_EFFECTS.lugre
    assert BENCH_EFFECTS.spool_order == 2 and BENCH_EFFECTS.R_s > 0
    assert (BENCH_EFFECTS.gain_P, BENCH_EFFECTS.b_cr_P, BENCH_EFFECTS.offset_P) != (
        BENCH_EFFECTS.gain_N, BENCH_EFFECTS.b_cr_N, BENCH_EFFECTS.offset_N)
    assert BenchEffects(line_L=10.0).outside_ranges() == ["line_L"]


@pytest.mark.parametrize(("changes", "message"), [
    ({"line_L": -1.0}, "parameter line_L = -1.0 is outside the allowed range (0, inf)"),
    ({"F_s": 10.0}, "parameter F_s = 10.0 is outside the allowed range [42, inf)"),
    ({"spool_order": 3}, "parameter spool_order = 3 is not one of 1, 2"),
    ({"comp_delay": 5}, "parameter comp_delay = 5 is not one of 0, 1, 2, 3, 4"),
    ({"b_cr_N": 1.0}, "parameter b_cr_N = 1.0 is outside the allowed range (0, 1)"),
    ({"h_wall": math.nan}, "parameter h_wall = nan is outside"),
    ({"hysteresis": 1.5}, "parameter hysteresis = 1.5 is outside the allowed range [0, 1)"),
])
def test_bad_bench_parameters_are_refused_with_name_and_range(changes, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):
        BENCH_EFFECTS.replace(**changes)


def test_play_hysteresis_and_delayed_commands():
    assert play(0.0, 0.3, 0.1) == pytest.approx(0.2)
    assert play(0.2, 0.25, 0.1) == 0.2  # inside the play: no change
    assert play(0.2, -0.5, 0.1) == pytest.approx(-0.4)
    # with the lines and the board's delay the first command reaches the spool late
    plant = BenchPlant(bench_effects=NEUTRAL_BENCH_EFFECTS.replace(comp_delay=1, spool_order=2))
    plant.step(5.0, 5.0, 1e-3)
    assert plant.x[5] == 0.0 and plant.x[6] == 0.0  # one sample of delay: 0 V so far
    plant.step(0.0, 0.0, 1e-3)
    assert plant.x[5] > 0.0


def test_state_save_and_restore_covers_the_bench_states():
    plant = BenchPlant(bench_effects=BENCH_EFFECTS)
    u = [(4.0 * math.sin(0.02 * k), -3.0 * math.cos(0.015 * k)) for k in range(400)]
    for k in range(200):
        plant.step(*u[k], 1e-3)
    state = json.loads(json.dumps(plant.get_state()))  # what the FMU state holds
    assert len(state["x"]) == 23 and len(state["history"]) >= 2 and len(state["hyst"]) == 2
    first = [list(plant.step(*u[k], 1e-3)) for k in range(200, 400)]
    other = BenchPlant(bench_effects=BENCH_EFFECTS)
    other.set_state(state)
    again = [list(other.step(*u[k], 1e-3)) for k in range(200, 400)]
    assert first == again


#: (law, noise seed) of the bench's figures against the paper's: twisting is what the preset
#: is calibrated on; prescribed is predicted, the preset's parameters untouched (docs/bench.md,
#: "Calibration": 1.97, 2.20 and 2.02 mm against 1.6 at seeds 0, 1, 2, x1.23 to x1.37)
BENCH_FIGURE_CASES = [(law, seed) for law in ("twisting", "prescribed") for seed in (0, 1, 2)]


@pytest.mark.parametrize(("law", "seed"), BENCH_FIGURE_CASES)
def test_bench_reproduces_the_papers_figures_within_a_factor_of_1_5(capsys, law, seed):
    assert main(["simulate", "--engine", "reference", "--plant", "bench", "--law", law,
                 "--seed", str(seed), "--json"]) == 0
    m = json.loads(capsys.readouterr().out)
    for key, paper in PAPER_FIGURES[law].items():
        assert paper / 1.5 <= m[key] <= 1.5 * paper, (key, m[key], paper)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_papers_rank_order_holds_on_the_bench(seed):
    sensors = SensorParameters(seed=seed)
    err = {law: simulate_reference(SimulationConfig(law=law, plant="bench", sensors=sensors))
           .metrics["max_pos_error_mm"] for law in ("twisting", "prescribed")}
    assert err["prescribed"] < err["twisting"]


def test_the_uncertainty_example_samples_exactly_the_documented_ranges():
    from pneumo_fmu.studies.sweep_spec import expand_cases, load_spec

    spec = load_spec(ROOT / "examples"
                     / "bench-uncertainty.toml")
    sampled = {k.removeprefix("bench_effects."): v for k, v in spec.random.items()
               if k.startswith("bench_effects.") and k != "bench_effects.comp_delay"}
    assert sampled.keys() == BENCH_EFFECT_RANGES.keys()
    for name, dist in sampled.items():
        assert tuple(dist.args) == BENCH_EFFECT_RANGES[name][:2], name
        assert dist.kind == ("loguniform" if name == "sigma0" else "uniform"), name
    cases = expand_cases(spec).cases
    per_law = {law: sum(c.inputs["law"] == law for c in cases) for law in ("twisting",
                                                                           "prescribed")}
    assert per_law == {"twisting": 200, "prescribed": 200}
    assert {c.inputs["fidelity"] for c in cases} == {"bench"}


def test_the_bench_is_far_from_the_realistic_plant():
    """The calibration is not a rounding: the realistic plant is 10 x kinder."""
    real = simulate_reference(SimulationConfig(plant="realistic")).metrics
    bench = simulate_reference(SimulationConfig(plant="bench")).metrics
    assert bench["max_pos_error_mm"] > 5 * real["max_pos_error_mm"]
    assert bench["max_pressure_error_bar"] > 3 * real["max_pressure_error_bar"]


@pytest.mark.slow
def test_the_one_effect_at_a_time_command_prints_every_row(capsys):
    assert main(["bench-effects"]) == 0
    out = capsys.readouterr().out
    for name in BENCH_EFFECT_GROUPS:
        assert f"realistic + {name}" in out and f"bench without {name}" in out
    assert out.count("paper (experiment)") == 2
    # docs/bench.md shows the table as the command prints it: regenerate the page's block
    # from `pneumo-fmu bench-effects` when a change moves a figure
    table = out.split("\n", 1)[1]
    page = (ROOT / "docs" / "bench.md").read_text()
    assert table in page, "docs/bench.md's one-effect table differs from pneumo-fmu bench-effects"


@pytest.mark.slow
def test_the_band_gives_percentiles_and_the_papers_place(tmp_path):
    pd = pytest.importorskip("pandas")
    from pneumo_fmu.studies.sweep_report import band, format_band, plot_band

    n = 101
    values = np.linspace(0.0, 10.0, n)  # max position error 0..10 mm, 0.1 mm apart
    table = pd.DataFrame({
        "law": ["twisting"] * n + ["prescribed"] * n,
        "status": ["ok"] * (2 * n - 1) + ["failed"],
        "max_pos_error_mm": np.concatenate([values, values / 10]),
        "steady_pos_error_mm": np.concatenate([values / 10, values / 100]),
        "max_pressure_error_bar": np.concatenate([values / 100, values / 100]),
    })
    rows = {(r["law"], r["metric"]): r for r in band(table)}
    tw = rows[("twisting", "max_pos_error_mm")]
    assert (tw["cases"], tw["p5"], tw["p50"], tw["p95"]) == (101, 0.5, 5.0, 9.5)
    assert tw["paper"] == 3.0 and tw["paper_rank"] == pytest.approx(30 / 101)
    pr = rows[("prescribed", "max_pos_error_mm")]
    assert pr["cases"] == 100 and pr["paper_rank"] == 1.0  # every case below 1.6 mm
    assert rows[("prescribed", "steady_pos_error_mm")]["paper"] is None
    text = format_band(band(table))
    assert "inside the 5-95 % band" in text and "OUTSIDE the 5-95 % band" in text
    assert "(no figure in the paper)" in text
    assert plot_band(table, tmp_path).is_file()


@pytest.mark.slow
def test_the_band_keeps_presets_of_one_law_apart(tmp_path):
    # paper and low-chattering both run the twisting law: one band per preset, each against
    # the paper's twisting figure, not one band mixing the two controllers
    pd = pytest.importorskip("pandas")
    from pneumo_fmu.studies.sweep_report import band, format_band, plot_band

    n = 50
    table = pd.DataFrame({
        "law": ["twisting"] * (2 * n),
        "preset": ["paper"] * n + ["low-chattering"] * n,
        "status": ["ok"] * (2 * n),
        "max_pos_error_mm": np.concatenate([np.full(n, 2.0), np.full(n, 4.0)]),
    })
    rows = {r["group"]: r for r in band(table) if r["metric"] == "max_pos_error_mm"}
    assert set(rows) == {"twisting (paper)", "twisting (low-chattering)"}
    assert rows["twisting (paper)"]["p50"] == 2.0 and rows["twisting (paper)"]["cases"] == n
    assert rows["twisting (low-chattering)"]["p95"] == 4.0
    assert {r["paper"] for r in rows.values()} == {3.0}
    assert "twisting (low-chattering)" in format_band(band(table))
    assert plot_band(table, tmp_path).is_file()
    one = band(table[table["preset"] == "paper"])  # one preset: grouped by law, as before
    assert {r["group"] for r in one} == {"twisting"} and one[0]["preset"] is None


def test_the_acceleration_output_is_the_right_hand_sides():
    from pneumo_fmu.model.benchplant import bench_acceleration, bench_rhs

    plant = BenchPlant(bench_effects=BENCH_EFFECTS)
    for k in range(300):
        plant.step(6.0 * math.sin(0.05 * k), -4.0, 1e-3)
        x, c = plant.x, plant.const
        assert bench_acceleration(x, c) == bench_rhs(x, *plant.hyst, c)[1]
    at_stop = list(plant.x)
    at_stop[0], at_stop[1], at_stop[2] = plant.const.half, 0.0, 6e5  # pushed outwards
    assert bench_acceleration(at_stop, plant.const) == 0.0


def _leaks(effects, opening):
    """(supply-path, exhaust-path) flows of valves P and N at the spool opening ``opening``
    (a fraction of the stroke), chamber at 4 bar [kg/s]."""
    c = BenchConstants(BenchParameters(), RealisticEffects(), effects)
    s = opening * c.u_max
    return (benchplant._valve(s, 0.0, 1.0, 0.3, c.leak_P, c.fall_P, 4e5, c.rs, c.p_s, c),
            benchplant._valve(s, 0.0, 1.0, 0.3, c.leak_N, c.fall_N, 4e5, c.rs, c.p_s, c))


def test_valve_leakage_peaks_at_null_and_falls_as_the_spool_opens():
    (sup0, exh0), _ = _leaks(BENCH_EFFECTS, 0.0)
    assert sup0 > 0.0 and exh0 > 0.0  # both paths leak at null
    closed = [_leaks(BENCH_EFFECTS, x)[0][1] for x in (0.0, 0.05, 0.2, 0.5, 1.0)]
    assert all(a > b for a, b in zip(closed, closed[1:], strict=False))  # falls with opening
    assert closed[-1] == pytest.approx(closed[0] / (1.0 + BENCH_EFFECTS.leak_fall_P))
    # the neutral bench keeps the realistic plant's constant leak
    neutral = [_leaks(NEUTRAL_BENCH_EFFECTS, x)[0][1] for x in (0.0, 0.5, 1.0)]
    assert neutral[0] == neutral[1] == neutral[2] == _leaks(
        BENCH_EFFECTS.replace(leak_P=1.0), 0.0)[0][1]  # the bench's leak at null
    # each valve has its own leakage
    own = BENCH_EFFECTS.replace(leak_P=1.0, leak_fall_P=20.0, leak_N=2.0, leak_fall_N=5.0)
    (p_sup, p_exh), (n_sup, n_exh) = _leaks(own, 0.0)
    assert n_exh == pytest.approx(2.0 * p_exh)
    (_, p_half), (_, n_half) = _leaks(own, 0.5)
    assert n_half / n_exh == pytest.approx(1.0 / 3.5) and p_half / p_exh == pytest.approx(1 / 11)

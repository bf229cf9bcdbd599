"""Commissioning that says when it fails: the fit's report, the refusals and
--commission-force, the physical ranges, and the supply and delay measured by a stroke."""

import dataclasses
import math

import pytest

from pneumo_fmu.model.config import preset_config
from pneumo_fmu.model.params import BENCH_EFFECTS
from pneumo_fmu.studies.commission import (
    MAX_RELATIVE_RESIDUAL,
    PRESLIDING_RANGE,
    CommissioningError,
    commission_report,
    dissipative_sigma1,
    line_delay,
    response_delay,
    stroke_test,
)

#: the preset's friction: a physical pre-sliding (56 um) and a dissipative sigma1
PHYSICAL = BENCH_EFFECTS


def _bench(effects=BENCH_EFFECTS, stop_time=3.0, noise=1.0):
    config = preset_config("continuous", plant="bench", bench_effects=effects,
                           stop_time=stop_time)
    if noise != 1.0:
        sensors = config.plant_effects()[1]
        config = dataclasses.replace(config, sensors=sensors.replace(
            sigma_y=noise * sensors.sigma_y))
    return config


@pytest.mark.slow
def test_cli_short_run_exits_1_naming_the_parameter_at_its_bound(capsys):
    from pneumo_fmu.cli import main

    argv = ["simulate", "--engine", "reference", "--plant", "bench", "--preset", "continuous",
            "--stop-time", "0.4", "--commission"]
    assert main(argv) == 1
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and captured.out == ""
    assert lines[0].startswith("pneumo-fmu: error: commissioning refused: F_s / F_C - 1 = "
                               "0.01 at its lower bound 0.01")
    assert main([*argv, "--commission-force", "--json"]) == 0
    err = capsys.readouterr().err
    assert "pneumo-fmu: warning: commissioning: F_s / F_C - 1 = 0.01 at its lower bound" in err
    assert "the gains are kept (--commission-force)" in err


def test_commission_force_needs_commission(capsys):
    from pneumo_fmu.cli import main

    assert main(["simulate", "--engine", "reference", "--plant", "bench", "--stop-time", "0.1",
                 "--commission-force"]) == 2
    assert "--commission-force applies with --commission only" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize(("config", "match"), [
    # no Coulomb friction to speak of (0.1 N)
    (_bench(BENCH_EFFECTS.replace(F_C=0.1, F_s=0.1, sigma0=0.1 / 120e-6, sigma1=0.0)),
     r"F_C = 5 N at its lower bound 5 N"),
    # the realistic plant's regularised Coulomb (30 N, v_c 1 mm/s) and viscous friction, no
    # bristles and no Stribeck effect: the fit puts F_C at its bound, F_s 24 N, v_s 0.3 m/s
    (_bench(BENCH_EFFECTS.replace(lugre=0)), r"F_C = 5 N at its lower bound 5 N"),
], ids=["no-coulomb", "coulomb-viscous"])
def test_failing_identifications_are_refused(config, match):
    with pytest.raises(CommissioningError, match=r"^commissioning refused: " + match):
        commission_report(config)
    forced = commission_report(config, force=True)
    assert forced.problems and forced.fit.at_bound


@pytest.mark.slow
def test_a_physical_bench_is_accepted_with_its_fit_reported():
    found = commission_report(_bench(PHYSICAL))
    fit = found.fit
    assert found.problems == () and fit.at_bound == () and fit.success
    assert fit.relative_residual < 0.1 < MAX_RELATIVE_RESIDUAL  # 3.9 %
    assert all(0.0 < s < 0.05 for s in fit.std.values()), fit.std  # 0.24 to 3.1 %
    g = fit.gains
    assert PRESLIDING_RANGE[0] < g["lugre_F_s"] / g["lugre_sigma0"] < PRESLIDING_RANGE[1]
    assert g["lugre_sigma1"] < g["lugre_sigma2"] * g["lugre_F_C"] / (g["lugre_F_s"]
                                                                     - g["lugre_F_C"])
    assert g["lugre_F_C"] == pytest.approx(PHYSICAL.F_C, rel=0.05)
    assert found.gains.obs_F_ff == g["lugre_F_C"]  # the identified Coulomb force


@pytest.mark.slow
def test_noise_x3_on_a_physical_bench_is_accepted_with_a_larger_residual():
    clean = commission_report(_bench(PHYSICAL)).fit
    noisy = commission_report(_bench(PHYSICAL, noise=3.0)).fit  # accepted: no problem
    assert noisy.relative_residual > 1.5 * clean.relative_residual  # 11.8 % against 6.9 %
    # and still right where the run determines the friction: F_C 41.2 N (42), sigma2 75.9
    # (73)
    g = noisy.gains
    assert g["lugre_F_C"] == pytest.approx(PHYSICAL.F_C, rel=0.05)
    assert g["lugre_sigma2"] == pytest.approx(PHYSICAL.sigma2, rel=0.05)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="with 3 x the position noise the fit's pre-sliding is "
                   "119 um against the preset's 56 um (71 um without the extra noise)")
def test_noise_x3_on_a_physical_bench_still_finds_the_presliding():
    g = commission_report(_bench(PHYSICAL, noise=3.0)).fit.gains
    assert g["lugre_F_s"] / g["lugre_sigma0"] == pytest.approx(
        PHYSICAL.F_s / PHYSICAL.sigma0, rel=0.2)


@pytest.mark.slow
def test_a_static_stribeck_map_is_accepted_with_a_larger_residual():
    # no bristle state: LuGre's sliding curve fits it, its pre-sliding is the map's creep
    clean = commission_report(_bench(PHYSICAL)).fit
    static = commission_report(_bench(PHYSICAL.replace(friction_model="stribeck"))).fit
    assert static.at_bound == () and static.success
    assert static.relative_residual > 1.5 * clean.relative_residual  # 10.6 % against 6.9 %
    g = static.gains  # F_C 40.8 N (42)
    assert g["lugre_F_C"] == pytest.approx(PHYSICAL.F_C, rel=0.05)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the LuGre fit of the static Stribeck map puts sigma2 "
                   "at 77.4 N.s/m against the preset's 73 (x1.06)")
def test_a_static_stribeck_map_gives_the_viscous_slope():
    static = commission_report(_bench(PHYSICAL.replace(friction_model="stribeck"))).fit
    assert static.gains["lugre_sigma2"] == pytest.approx(PHYSICAL.sigma2, rel=0.05)


def test_sigma1_is_held_inside_the_dissipativity_bound():
    assert dissipative_sigma1(290.0, 50.0, 80.0, 77.0) == pytest.approx(0.9 * 77 * 50 / 30)
    assert dissipative_sigma1(50.0, 50.0, 80.0, 77.0) == 50.0
    assert dissipative_sigma1(290.0, 50.0, 50.0, 77.0) == 290.0


@pytest.mark.parametrize("effects", [
    BENCH_EFFECTS, BENCH_EFFECTS.replace(line_L=3.0, comp_delay=0),
    BENCH_EFFECTS.replace(lines=0, comp_delay=0), BENCH_EFFECTS.replace(lines=0)],
    ids=["preset", "long-lines", "no-delay", "board-only"])
@pytest.mark.parametrize("p_s", [7e5, 6e5])
def test_the_stroke_test_measures_the_supply_and_the_delay(effects, p_s):
    config = _bench(effects)
    config = dataclasses.replace(config, bench=config.bench.replace(p_s=p_s))
    supply, delay = stroke_test(config)
    assert supply == pytest.approx(p_s, rel=0.01)  # the regulator's droop: 0.7 %
    # the chamber's response, by the true p_P against the same bench without its delays:
    # the board and the lag of the lines' node and gas column (preset 4, long lines 7, no
    # delay 0, board only 1); the command path's dead time alone is 1, 0, 0, 1
    truth = response_delay(config)
    assert abs(delay - truth) <= 1
    assert truth >= line_delay(config)


@pytest.mark.slow
def test_the_nominal_supply_follows_the_measured_one():
    config = _bench(PHYSICAL)
    config = dataclasses.replace(config, bench=config.bench.replace(p_s=6e5))
    found = commission_report(config)
    assert found.nominal.p_s == found.supply and math.isclose(found.supply, 6e5, rel_tol=0.01)
    assert config.nominal.p_s == 7e5  # what the controller believed before

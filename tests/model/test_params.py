import dataclasses
import math

import pytest

from pneumo_fmu.model.params import (
    BenchParameters,
    ControllerGains,
    RealisticEffects,
    SensorParameters,
    effects_for,
)


def test_defaults_are_the_design_bench():
    b = BenchParameters()
    assert b.M == 17.0
    assert b.l == 0.5
    assert b.S_P == pytest.approx(math.pi * 0.025**2)
    assert b.S_N == pytest.approx(math.pi * (0.025**2 - 0.010**2))
    assert b.F_ext == pytest.approx(1.013e5 * (b.S_P - b.S_N))
    assert b.V_P0 == pytest.approx(5e-5 + b.S_P * 0.25)


def test_parameters_are_immutable():
    b = BenchParameters()
    with pytest.raises(dataclasses.FrozenInstanceError):
        b.M = 3.0


@pytest.mark.parametrize(
    ("name", "value", "allowed"),
    [
        ("M", 0.0, r"\[0.1, 10000\]"),
        ("M", -17.0, r"\[0.1, 10000\]"),
        ("l", 0.0, r"\[0.001, 10\]"),
        ("S_P", -1e-3, r"\[1e-06, 1\]"),
        ("S_N", 0.0, r"\[1e-06, 1\]"),
        ("V_DP", 0.0, r"\[1e-06, 1\]"),
        ("V_DN", -1e-5, r"\[1e-06, 1\]"),
        ("k", 0.99, r"\[1, 1.4\]"),
        ("k", 1.41, r"\[1, 1.4\]"),
        ("p_s", 1.0e5, r"\(101300, 1e\+07\]"),
        ("M", math.nan, "range"),
        ("T", math.inf, "range"),
        ("b", -1.0, r"\[0, 100000\]"),
    ],
)
def test_bad_bench_value_names_parameter_value_and_range(name, value, allowed):
    with pytest.raises(ValueError, match=rf"parameter {name} = {value!r} .*{allowed}"):
        BenchParameters(**{name: value})


def test_supply_must_exceed_atmosphere():
    with pytest.raises(ValueError,
                       match=r"parameter p_s = 100000.0 is outside .*\(110000, 1e\+07\]"):
        BenchParameters(p_atm=1.1e5, p_s=1.0e5)


def test_replace_revalidates_and_rejects_unknown_names():
    assert BenchParameters().replace(M=25.0).M == 25.0
    with pytest.raises(ValueError, match="parameter M = -1"):
        BenchParameters().replace(M=-1.0)
    with pytest.raises(ValueError, match="unknown parameter 'mass'"):
        BenchParameters().replace(mass=3.0)


@pytest.mark.parametrize(
    ("cls", "kwargs", "match"),
    [
        (RealisticEffects, {"tau_spool": -1e-3}, "tau_spool"),
        (RealisticEffects, {"valve": "magic"}, "valve model 'magic'"),
        (SensorParameters, {"sigma_p": math.nan}, "sigma_p"),
        (SensorParameters, {"adc_bits": 40}, "adc_bits"),
        (ControllerGains, {"lambda_": 0.0}, "lambda_"),
        (ControllerGains, {"lambda_m": 200.0, "lambda_M": 100.0}, "must exceed lambda_m"),
    ],
)
def test_other_parameter_sets_validate(cls, kwargs, match):
    with pytest.raises(ValueError, match=match):
        cls(**kwargs)


def test_fidelities():
    ideal, ideal_sensors = effects_for("ideal")
    assert ideal.valve == "affine" and ideal.F_c == 0 and ideal.tau_spool == 0
    assert ideal_sensors.noiseless
    real, real_sensors = effects_for("realistic")
    assert real.valve == "iso6358" and real.F_c == 30.0 and real.b_factor == 2.0
    assert real.tau_spool == 2e-3 and real_sensors.f_v == 150.0
    with pytest.raises(ValueError, match="plant fidelity 'exact'"):
        effects_for("exact")


def test_controller_gains_split_into_groups_by_meaning_and_back():
    from pneumo_fmu.model.gains import GAIN_FIELDS, GAIN_GROUPS, LawGains

    names = [f.name for f in dataclasses.fields(ControllerGains)]
    grouped = [n for group in GAIN_FIELDS.values() for n in group]
    assert sorted(grouped + ["allocate"]) == sorted(names) and len(set(grouped)) == len(grouped)
    g = ControllerGains(lambda_=30.0, obs_omega=90.0, lugre_sigma0=1e5, allocate=1.0)
    assert isinstance(g.laws, LawGains) and g.laws.lambda_ == 30.0
    assert g.estimators.obs_omega == 90.0 and g.friction.lugre_sigma0 == 1e5
    assert ControllerGains.from_groups(g.laws, g.estimators, g.friction, g.allocate) == g
    assert set(GAIN_GROUPS) == set(GAIN_FIELDS)
    # the flat names stay the entry point
    flat = g.as_dict()
    assert ControllerGains(**flat) == g
    assert dataclasses.replace(g, lambda_=25.0).laws.lambda_ == 25.0
    with pytest.raises(ValueError, match="lambda_M"):
        LawGains(lambda_m=200.0)


@pytest.mark.parametrize("name", ["obs_reset", "allocate"])
def test_controller_flags_are_booleans_that_take_0_and_1(name):
    assert getattr(ControllerGains(), name) is False
    assert getattr(ControllerGains(**{name: 1.0}), name) is True
    assert getattr(ControllerGains(**{name: 0}), name) is False
    assert getattr(ControllerGains().replace(**{name: True}), name) is True
    for bad in (0.5, "1", 2):
        with pytest.raises(ValueError, match=f"{name} = .* is not 0 or 1"):
            ControllerGains(**{name: bad})

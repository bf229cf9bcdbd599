"""The friction oracle of ``python benchmarks/friction_oracle.py``: its loop is the reference
engine's, the controller's LuGre state settles on the plant's friction, and the oracle leaves
the control module as it found it."""

import importlib.util
import math
import sys
from pathlib import Path

import pytest

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model import control
from pneumo_fmu.model.benchplant import BenchConstants, bench_force
from pneumo_fmu.model.params import BENCH_EFFECTS, BenchParameters, RealisticEffects
from pneumo_fmu.studies.sweep_spec import case_config

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def oracle():
    sys.path.insert(0, str(BENCHMARKS))  # it imports its draws from sweep_floor.py
    try:
        spec = importlib.util.spec_from_file_location("friction_oracle",
                                                      BENCHMARKS / "friction_oracle.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCHMARKS))
    return module


@pytest.fixture(scope="module")
def draw(oracle):
    return oracle._cases()[123]  # a draw that the preset does not keep within 3 mm


def test_the_preset_row_is_the_reference_engine(oracle, draw):
    config, _ = case_config(draw)
    expected = simulate_reference(config).metrics
    error, tv = oracle.run(draw)
    assert error == expected["max_pos_error_mm"] and error > oracle.BOUND_MM
    assert tv == expected["tv_uN_V_per_s"]


def test_told_the_friction_the_draw_is_kept(oracle, draw):
    error, _ = oracle.run(draw, "true", True, True)
    assert error < 1.0  # 4.85 mm under the preset
    # the hooks are gone after the run
    assert control.feedback_A.__module__ == control.decouple.__module__
    assert control.feedback_A.__module__ == control.feedback.__name__
    assert control.estimation.lugre_step is control.lugre_step
    assert control.lugre_step.__module__ == control.estimators.__name__


@pytest.mark.parametrize("v", [-0.2, -0.01, 0.003, 0.05])
def test_the_lugre_state_settles_on_the_plants_friction_with_stiff_bristles(v):
    params = BENCH_EFFECTS.replace(sigma0=1e6)
    const = BenchConstants(BenchParameters(), RealisticEffects(), params)
    z = 0.0
    for _ in range(2000):  # 2 s at 1 ms: explicit Euler diverges here (h sigma0 |v| / g > 2)
        z, force = control.lugre_step(z, v, 1e-3, params.F_C, params.F_s, params.v_s,
                                      params.sigma0, params.sigma1, params.sigma2)
    f_plant, dz = bench_force(v, z, const)
    assert abs(dz) < 1e-12
    assert force == pytest.approx(f_plant, rel=1e-9)
    g = params.F_C + (params.F_s - params.F_C) * math.exp(-((v / params.v_s) ** 2))
    assert force == pytest.approx(math.copysign(g, v) + params.sigma2 * v, rel=1e-9)


def test_a_perturbed_breakaway_stays_above_the_coulomb_level(oracle):
    effects = BENCH_EFFECTS.replace(F_s=60.0, F_C=59.9)
    for seed in range(20):
        p = oracle._lugre_params("true", effects, 0.5, seed)
        assert p.F_s >= p.F_C

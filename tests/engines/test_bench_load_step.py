"""The disturbance scenario's 50 N load step on the bench plant: the same step as the
realistic plant's (one check of the load, :func:`~pneumo_fmu.model.plant.checked_load`),
through the reference engine and the plant FMU, with the air balance kept."""

import numpy as np
import pytest
from conftest import REL_TOL, relative_errors

from pneumo_fmu.engines.master import co_simulate
from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.fmi.interface import build_plant, start_values
from pneumo_fmu.fmi.servo import _library_params
from pneumo_fmu.fmi.variables import PLANT_VARIABLES
from pneumo_fmu.model.benchplant import BenchPlant
from pneumo_fmu.model.config import LOAD_STEP, SimulationConfig
from pneumo_fmu.model.metrics import air_balance
from pneumo_fmu.model.plant import Plant

#: long enough to cover the load step (3.5 s to 5 s) and its dwell
STOP = 5.5


@pytest.mark.parametrize("cls", [Plant, BenchPlant])
@pytest.mark.parametrize(("load", "message"), [
    ((50.0, -1.0, 5.0), r"parameter t_load_on = -1.0 is outside the allowed range \[0, inf\)"),
    ((50.0, 3.5, 3.0), r"parameter t_load_off = 3.0 is outside the allowed range \(3.5, inf\)"),
    ((float("inf"), 3.5, 5.0), r"parameter F_load_step = inf"),
])
def test_both_plants_refuse_a_bad_load_step_with_the_same_message(cls, load, message):
    with pytest.raises(ValueError, match=message):
        cls(load=load)


def test_the_bench_plant_keeps_its_load_step():
    assert BenchPlant(load=LOAD_STEP).load == LOAD_STEP
    assert BenchPlant(load=(0.0, 1.0, 2.0)).load is None
    plant = SimulationConfig(plant="bench", scenario="disturbance").make_plant()
    assert isinstance(plant, BenchPlant) and plant.load == LOAD_STEP


def test_the_plant_fmu_parameters_reach_the_bench_plant():
    config = SimulationConfig(plant="bench", scenario="disturbance")
    values = start_values(config)["PneumaticPlant"]
    assert (values["F_load_step"], values["t_load_on"], values["t_load_off"]) == LOAD_STEP
    assert values["bench_effects"] == 1
    plant = build_plant(_library_params(PLANT_VARIABLES, values))
    assert isinstance(plant, BenchPlant) and plant.load == LOAD_STEP


@pytest.mark.slow
def test_the_load_step_deflects_the_bench_plant_only_from_t_load_on():
    loaded = simulate_reference(SimulationConfig(plant="bench", scenario="disturbance",
                                                 stop_time=STOP))
    free = simulate_reference(SimulationConfig(plant="bench", scenario="tracking",
                                               stop_time=STOP))
    t, y_l, y_f = loaded.data["time"], loaded.data["y"], free.data["y"]
    before = t <= LOAD_STEP[1]
    np.testing.assert_array_equal(y_l[before], y_f[before])
    # the 50 N step, opposing +y, pushes the rod back (towards -y) while it acts
    window = (t > LOAD_STEP[1]) & (t < LOAD_STEP[2])
    assert (y_f[window] - y_l[window]).max() > 1e-4
    assert loaded.metrics["deflection_mm"] > 0.1
    assert air_balance(loaded.data) <= 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("law", ["twisting", "prescribed"])
def test_the_fmus_give_the_reference_engine_run_with_the_bench_load_step(fmu_dir, law):
    config = SimulationConfig(law=law, plant="bench", scenario="disturbance", stop_time=STOP)
    run, ref = co_simulate(config, fmu_dir, "gauss-seidel"), simulate_reference(config)
    errors = relative_errors(run.data, ref.data)
    worst = max(errors, key=errors.get)
    assert errors[worst] <= REL_TOL, f"{worst}: relative error {errors[worst]:.3g}"
    assert run.metrics["deflection_mm"] == pytest.approx(ref.metrics["deflection_mm"],
                                                         rel=REL_TOL)
    assert ref.metrics["deflection_mm"] > 0.1
    assert air_balance(run.data) <= 1e-6
    for column in ("m_air", "m_exh", "m_held"):
        np.testing.assert_array_equal(run.data[column], ref.data[column], err_msg=column)

"""The FMUs behave as the library does: same metrics through both engines."""

import pytest

from pneumo_fmu.engines.master import co_simulate
from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.config import SimulationConfig


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["realistic", "ideal"])
@pytest.mark.parametrize("scenario", ["tracking", "convergence"])
@pytest.mark.parametrize("law", ["twisting", "prescribed"])
def test_fmu_engine_reproduces_the_reference_engine(fmu_dir, law, scenario, plant):
    config = SimulationConfig(law=law, scenario=scenario, plant=plant)
    ref = simulate_reference(config).metrics
    fmu = co_simulate(config, fmu_dir, "gauss-seidel").metrics
    assert ref.keys() == fmu.keys()
    for key, value in ref.items():
        assert fmu[key] == pytest.approx(value, rel=1e-9, abs=1e-300), key

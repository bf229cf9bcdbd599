"""The bench plant through the FMUs: every engine gives the reference engine's run, the FMU
state covers the bench states, bad bench parameters are refused, the SSP parameter set and
the committed reference results."""

import dataclasses
import re

import pytest
from conftest import REL_TOL, needs_libcosim, relative_errors

from pneumo_fmu.engines.master import CoSimulationError, FmuInstance, co_simulate
from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.fmi.interface import start_values
from pneumo_fmu.fmi.ssp import BENCH_SSV, check_ssp, read_parameter_set, write_ssp
from pneumo_fmu.fmi.validation import (
    REFERENCE_RUNS,
    compare_with_reference,
    default_reference_dir,
    reference_file,
    reference_result,
)
from pneumo_fmu.model.config import SimulationConfig
from pneumo_fmu.model.params import BENCH_EFFECTS
from pneumo_fmu.results import read_csv


def _assert_same_run(a, b):
    errors = relative_errors(a.data, b.data)
    worst = max(errors, key=errors.get)
    assert errors[worst] <= REL_TOL, f"{worst}: relative error {errors[worst]:.3g}"
    for key, value in b.metrics.items():
        assert a.metrics[key] == pytest.approx(value, rel=REL_TOL, abs=1e-300, nan_ok=True), key


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["tracking", "convergence"])
@pytest.mark.parametrize("law", ["twisting", "prescribed"])
def test_fmu_engine_gauss_seidel_reproduces_the_reference_engine_on_bench(fmu_dir, law,
                                                                           scenario):
    config = SimulationConfig(law=law, scenario=scenario, plant="bench")
    _assert_same_run(co_simulate(config, fmu_dir, "gauss-seidel"), simulate_reference(config))


@pytest.mark.slow
@pytest.mark.parametrize("law", ["twisting", "prescribed"])
def test_jacobi_is_the_reference_engine_with_one_sample_of_board_delay(fmu_dir, law):
    """Jacobi coupling delays the controller's output by one sample: on the bench plant
    without its own computation delay it is the reference engine with that delay."""
    jacobi = SimulationConfig(law=law, plant="bench",
                              bench_effects=BENCH_EFFECTS.replace(comp_delay=0))
    delayed = dataclasses.replace(jacobi, bench_effects=BENCH_EFFECTS.replace(comp_delay=1))
    run = co_simulate(jacobi, fmu_dir, "jacobi")
    _assert_same_run(run, simulate_reference(delayed))
    assert run.metrics["max_pos_error_mm"] > 1.0  # the bench, not the realistic plant


@pytest.fixture(scope="module")
def ssp_path(fmu_dir):
    return write_ssp(fmu_dir)


@pytest.mark.slow
@needs_libcosim
@pytest.mark.parametrize("law", ["twisting", "prescribed"])
def test_libcosim_matches_the_master_in_jacobi_coupling_on_bench(fmu_dir, ssp_path, law):
    from pneumo_fmu.engines.libcosim import simulate_libcosim

    cfg = SimulationConfig(law=law, plant="bench")
    _assert_same_run(simulate_libcosim(cfg, ssp_path), co_simulate(cfg, fmu_dir, "jacobi"))


@pytest.mark.slow
def test_the_package_holds_a_schema_valid_bench_parameter_set(ssp_path):
    assert check_ssp(ssp_path) == []
    values = read_parameter_set(ssp_path, BENCH_SSV)
    expected = start_values(SimulationConfig(plant="bench"))["PneumaticPlant"]
    assert values.keys() == expected.keys()
    for name, value in expected.items():
        assert values[name] == pytest.approx(value, rel=1e-15), name
    assert values["bench_effects"] == 1 and values["bench.F_s"] == BENCH_EFFECTS.F_s


# the bench plant's FMU state: tests/fmi/test_fmus.py, parametrized on the plant


@pytest.mark.parametrize(("params", "message"), [
    ({"bench.line_L": -2.0}, "parameter bench.line_L = -2.0 is outside the allowed range "
     "(0, inf)"),
    ({"bench.F_s": 10.0}, "parameter bench.F_s = 10.0 is outside the allowed range [42, inf)"),
    ({"bench.spool_order": 3}, "parameter bench.spool_order = 3 is not one of 1, 2"),
    ({"bench_effects": 2}, "parameter bench_effects = 2 is not one of 0 (False), 1 (True)"),
])
def test_bad_bench_parameters_are_refused_at_initialisation(fmu_dir, params, message):
    inst = FmuInstance(fmu_dir / "PneumaticPlant.fmu", "PneumaticPlant-bad")
    try:
        with pytest.raises(CoSimulationError, match=re.escape(
                "PneumaticPlant-bad: fmi2ExitInitializationMode returned fatal")) as err:
            inst.initialize({"bench_effects": 1, **params}, 0.0, 1.0)
        assert message in str(err.value)
    finally:
        inst.close()


@pytest.mark.slow
@pytest.mark.parametrize(("law", "scenario"), REFERENCE_RUNS)
def test_fmu_outputs_match_the_committed_bench_reference(fmu_dir, law, scenario):
    reference = read_csv(reference_file(default_reference_dir(), law, scenario, "bench"))
    result = reference_result(fmu_dir, law, scenario, "bench")
    assert compare_with_reference(result, reference, f"{law}/{scenario}/bench") == []
    realistic = read_csv(reference_file(default_reference_dir(), law, scenario))
    assert compare_with_reference(result, realistic, "realistic") != []  # a different plant


@pytest.mark.slow
def test_a_bench_run_after_a_realistic_run_in_the_same_process(fmu_dir, tmp_path):
    """Each co-simulation extracts the FMUs afresh and removes them after; the second run
    reuses the bundled package already imported, so the bench plant must not need a late
    import from the first copy's removed folder."""
    import subprocess
    import sys

    script = (
        "from pneumo_fmu.engines.master import co_simulate\n"
        "from pneumo_fmu.model.config import SimulationConfig\n"
        f"fmu_dir = {str(fmu_dir)!r}\n"
        "co_simulate(SimulationConfig(stop_time=0.01), fmu_dir)\n"
        "run = co_simulate(SimulationConfig(plant='bench', stop_time=0.05), fmu_dir)\n"
        "print(run.data.size)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[-1] == "51"

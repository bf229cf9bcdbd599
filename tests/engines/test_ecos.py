"""Vico's ecos engine (ecospy 0.7.2): the master's Jacobi coupling, in process and isolated."""

import importlib.util
import json
from dataclasses import replace

import numpy as np
import pytest

from pneumo_fmu.cli import main
from pneumo_fmu.engines.master import co_simulate
from pneumo_fmu.fmi.interface import SERVO_SOURCES
from pneumo_fmu.model.config import SimulationConfig

pytestmark = pytest.mark.skipif(importlib.util.find_spec("ecospy") is None,
                                reason="ecospy is not installed (extra 'ecos')")


def _max_diff(a, b):
    return max(float(np.max(np.abs(a[n] - b[n]))) for n in b.dtype.names)


@pytest.mark.slow
@pytest.mark.parametrize("config", [
    SimulationConfig(stop_time=1.0),
    SimulationConfig(law="prescribed", scenario="convergence", plant="ideal", stop_time=1.0),
], ids=["tracking", "prescribed-convergence-ideal"])
def test_ecos_is_the_masters_jacobi_coupling(fmu_dir, config):
    from pneumo_fmu.engines.ecos import simulate_ecos

    ecos = simulate_ecos(config, fmu_dir)
    master = co_simulate(config, fmu_dir, "jacobi")
    assert ecos.data.dtype.names == master.data.dtype.names
    # over 1 s ecos's accumulated clock (t += Ts) still gives the FMUs the same doubles
    assert _max_diff(ecos.data, master.data) == 0.0


@pytest.mark.slow
def test_ecos_over_the_whole_run_differs_only_by_its_clock(fmu_dir):
    from pneumo_fmu.engines.ecos import simulate_ecos

    config = SimulationConfig()
    ecos = simulate_ecos(config, fmu_dir)
    master = co_simulate(config, fmu_dir, "jacobi")
    # t_k = t_(k-1) + Ts drifts from k Ts by ulps after ~1000 steps: the reference is
    # evaluated a few ulps off, nothing else
    assert _max_diff(ecos.data, master.data) > 0.0
    assert np.max(np.abs(ecos.data["y"] - master.data["y"])) < 1e-9  # [m]
    for key, value in master.metrics.items():
        assert ecos.metrics[key] == pytest.approx(value, rel=1e-6), key


@pytest.mark.slow
def test_isolated_mode_runs_each_fmu_in_its_own_process(fmu_dir, tmp_path, monkeypatch):
    import os

    from pneumo_fmu.engines.ecos import _import_ecospy, simulate_ecos

    _import_ecospy()  # importing ecospy prepends its binaries to PATH, once: not ours to undo
    monkeypatch.chdir(tmp_path)
    before = dict(os.environ)
    config = SimulationConfig(stop_time=0.2)
    isolated = simulate_ecos(config, fmu_dir, isolated=True)
    master = co_simulate(config, fmu_dir, "jacobi")
    assert _max_diff(isolated.data, master.data) == 0.0
    # the proxies' logs went to the run's temporary folder; the environment is restored
    assert list(tmp_path.iterdir()) == [] and os.getcwd() == str(tmp_path)
    assert dict(os.environ) == before


@pytest.mark.slow
def test_the_closed_loop_fmu_runs_in_ecos(fmu_dir):
    from pneumo_fmu.engines.ecos import run_fmu_in_ecos

    names = [n for n, _ in SERVO_SOURCES]
    rows = run_fmu_in_ecos(fmu_dir / "PneumaticServo.fmu", names, 1e-3, 500)
    master = co_simulate(SimulationConfig(stop_time=0.5), fmu_dir).data
    for j, (name, (_, var)) in enumerate(SERVO_SOURCES):
        # ecos gives the FMU no stop time: at the last point it takes one more sample
        last = -1 if var in ("u_P", "u_N", "s1", "s2") else None
        assert np.array_equal(rows[:last, 1 + j], master[var][:last]), name


@pytest.mark.slow
def test_cli_ecos_engine_prints_clean_json(fmu_dir, capsys):
    assert main(["simulate", "--engine", "ecos", "--fmu-dir", str(fmu_dir), "--stop-time",
                 "0.3", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    want = co_simulate(replace(SimulationConfig(), stop_time=0.3), fmu_dir, "jacobi").metrics
    assert got == pytest.approx(want, rel=0, abs=0)


@pytest.mark.parametrize("argv, message", [
    (["--engine", "ecos", "--coupling", "gauss-seidel"], "does not apply to the ecos engine"),
    (["--isolated"], "--isolated applies to the ecos engine, not fmu"),
])
def test_cli_refuses_options_ecos_cannot_honour(argv, message, capsys):
    assert main(["simulate", *argv]) == 2
    assert message in capsys.readouterr().err

"""The master's two loops (compiled and ctypes) and its reuse of loaded FMUs across runs."""

import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pneumo_fmu.engines import master
from pneumo_fmu.engines.master import (
    CoSimulationError,
    CoupledSystem,
    co_simulate,
    coupled,
    loading,
)
from pneumo_fmu.model.config import SimulationConfig

needs_native = pytest.mark.skipif(not master.native_loop_available(),
                                  reason="the compiled loop _cosim was not built")


def _mappings():
    with open("/proc/self/maps") as maps:
        return sum(1 for _ in maps)


def _rss_kib():
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise AssertionError("no VmRSS in /proc/self/status")


@needs_native
@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("settings", [
    {"law": "twisting", "scenario": "tracking"},
    {"law": "prescribed", "scenario": "convergence", "plant": "ideal"},
    {"law": "twisting", "pressure_law": "super-twisting", "discretization": "implicit"},
])
def test_compiled_and_ctypes_loops_give_the_same_doubles(fmu_dir, coupling, settings):
    config = SimulationConfig(stop_time=2.0, **settings)
    fast = co_simulate(config, fmu_dir, coupling, native=True).data
    slow = co_simulate(config, fmu_dir, coupling, native=False).data
    assert fast.dtype == slow.dtype
    for name in fast.dtype.names:
        np.testing.assert_array_equal(fast[name], slow[name], err_msg=name)
    assert np.ptp(fast["y"]) > 0 and np.ptp(fast["u_P"]) > 0  # a run, not a constant


@needs_native
def test_compiled_loop_fills_a_caller_block_and_streams_like_ctypes(fmu_dir, tmp_path):
    config = SimulationConfig(stop_time=0.6)
    streamed = co_simulate(config, fmu_dir, stream=tmp_path / "fast.csv", block=250,
                           native=True)
    assert streamed.data is None
    co_simulate(config, fmu_dir, stream=tmp_path / "slow.csv", block=250, native=False)
    assert (tmp_path / "fast.csv").read_bytes() == (tmp_path / "slow.csv").read_bytes()
    with CoupledSystem(config, fmu_dir, native=True) as system:
        block = np.full((100, 1 + len(system.record)), np.nan)
        assert system.run(100, out=block) is block
        assert np.isfinite(block).all() and system.k == 100
        np.testing.assert_array_equal(block[:, 0], np.arange(100) * 1e-3)


@needs_native
@pytest.mark.parametrize("native", [True, False])
def test_a_refused_step_is_the_same_clear_error_in_both_loops(fmu_dir, native):
    with CoupledSystem(SimulationConfig(stop_time=0.1), fmu_dir, native=native) as system:
        system.run(5)
        system.values[system.layout.index(("PneumaticPlant", "y_meas"))] = np.nan
        with pytest.raises(CoSimulationError, match=re.escape(
                "SlidingModeController: fmi2DoStep at t = 0.005 s returned discard: "
                "SlidingModeController: input y = nan at t = 0.005 s is not finite")):
            system.run(5)
        assert system.k == 5


def test_native_true_without_the_extension_is_a_clear_error(fmu_dir, monkeypatch):
    monkeypatch.setattr(coupled, "_cosim", None)
    with pytest.raises(ValueError, match="compiled loop pneumo_fmu.engines._cosim is not built"):
        CoupledSystem(SimulationConfig(stop_time=0.01), fmu_dir, native=True)
    # the default falls back to ctypes
    assert co_simulate(SimulationConfig(stop_time=0.01), fmu_dir).data.size == 11


def test_runs_reuse_the_loaded_fmus_and_start_afresh(fmu_dir):
    first = co_simulate(SimulationConfig(stop_time=0.5), fmu_dir).data
    idle = master.loaded_fmus()
    for name in ("PneumaticPlant", "SlidingModeController", "ReferenceTrajectory"):
        assert idle[str(fmu_dir / f"{name}.fmu")] >= 1  # kept, reset, for the next run
    other = co_simulate(SimulationConfig(stop_time=0.5, law="prescribed"), fmu_dir).data
    again = co_simulate(SimulationConfig(stop_time=0.5), fmu_dir).data
    assert not np.array_equal(first["u_N"], other["u_N"])
    for name in first.dtype.names:  # nothing of the prescribed run is left in the instances
        np.testing.assert_array_equal(first[name], again[name], err_msg=name)


@pytest.mark.slow
def test_mappings_and_memory_stay_flat_over_200_runs(fmu_dir):
    config = SimulationConfig(stop_time=0.005)
    for _ in range(5):  # warm-up: first loads, allocator pools
        co_simulate(config, fmu_dir)
    maps, rss = _mappings(), _rss_kib()
    for _ in range(200):
        co_simulate(config, fmu_dir)
    # loading a library copy per run added 18 mappings and 0.85 MiB a run (3600 and 170 MiB
    # here); a few mappings may come from another thread's allocator arena
    assert _mappings() - maps <= 16
    assert _rss_kib() - rss < 20 * 1024


def test_a_file_rebuilt_at_the_same_path_is_loaded_afresh(fmu_dir, tmp_path):
    path = tmp_path / "plant.fmu"
    shutil.copyfile(fmu_dir / "PneumaticPlant.fmu", path)
    config = SimulationConfig(stop_time=0.01)
    assert co_simulate(config, fmu_dir, fmus={"PneumaticPlant": path}).data.size == 11
    old_dir = next(v for v in loading._LOADED.values() if v.path == path).unzipdir
    # another model at that path: refused, not served from the cache
    shutil.copyfile(fmu_dir / "ReferenceTrajectory.fmu", path)
    with pytest.raises(CoSimulationError, match="holds model 'ReferenceTrajectory', expected"):
        co_simulate(config, fmu_dir, fmus={"PneumaticPlant": path})
    assert not Path(old_dir).exists()  # the old extraction went with the old file
    # the plant again, with a modelDescription of another build: the GUID check runs again
    shutil.copyfile(fmu_dir / "PneumaticPlant.fmu", path)
    with zipfile.ZipFile(path) as z:
        items = {i.filename: z.read(i.filename) for i in z.infolist()}
    items["modelDescription.xml"] = re.sub(rb'guid="[^"]+"', b'guid="{0000}"',
                                           items["modelDescription.xml"])
    with zipfile.ZipFile(path, "w") as z:
        for name, data in items.items():
            z.writestr(name, data)
    with pytest.raises(CoSimulationError, match=re.escape("declares GUID {0000} but its binary")):
        co_simulate(config, fmu_dir, fmus={"PneumaticPlant": path})
    # and the good file once more: loaded and run
    shutil.copyfile(fmu_dir / "PneumaticPlant.fmu", path)
    assert co_simulate(config, fmu_dir, fmus={"PneumaticPlant": path}).data.size == 11

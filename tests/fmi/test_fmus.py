"""The built FMUs: modelDescription, each FMU alone, bundling, state, errors."""

import json
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from conftest import rerun_from_saved_state
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from pneumo_fmu.engines.master import CoSimulationError, CoupledSystem, FmuInstance, co_simulate
from pneumo_fmu.fmi.interface import ALL_FMU_NAMES, FMI3_DIR, FMU_NAMES, TABLES
from pneumo_fmu.model.config import SimulationConfig
from pneumo_fmu.model.reference import TrajectoryParameters, reference


@pytest.mark.parametrize("name", ALL_FMU_NAMES)
def test_validate_fmu_reports_no_problem(fmu_dir, name):
    assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []


@pytest.mark.parametrize("name", ALL_FMU_NAMES)
def test_model_description_is_complete(fmu_dir, name):
    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    units = {u.name for u in md.unitDefinitions}
    names = [v.name for v in md.modelVariables]
    assert names == [v.name for v in TABLES[name]]  # exactly the interface contract
    for v in md.modelVariables:
        assert v.description and "[" in v.description, v.name
        assert v.variability in ("fixed", "tunable", "continuous", "discrete")
        if v.type == "Real":
            assert v.unit in units, v.name
    assert md.coSimulation.needsExecutionTool
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    assert float(md.defaultExperiment.stepSize) == 1e-3


@pytest.mark.parametrize("name", FMU_NAMES)
def test_each_fmu_simulates_alone_with_its_default_experiment(fmu_dir, name):
    result = simulate_fmu(str(fmu_dir / f"{name}.fmu"))
    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    assert result["time"][-1] == pytest.approx(float(md.defaultExperiment.stopTime))
    for field in result.dtype.names:
        assert np.all(np.isfinite(result[field])), field
    if name == "ReferenceTrajectory":
        tp = TrajectoryParameters()
        for row in result[::500]:
            assert tuple(row)[1:] == pytest.approx(reference(row["time"], tp), abs=1e-12)
    if name == "PneumaticPlant":  # valves closed: the null leakage moves the piston slowly
        assert np.all(np.abs(result["y"] + 0.125) < 0.05)
        assert np.all((result["p_P"] > 1e5) & (result["p_P"] < 7e5))


def _folder(request, fmi):
    """The FMU folder of FMI version ``fmi`` (the FMI 3.0 variants: tests/fmi/test_fmi3.py)."""
    return request.getfixturevalue("fmu_dir" if fmi == 2 else "fmi3_root")


#: fmpy's names of the calls the state tests make, by FMI version (their case differs)
_CALLS = {
    2: {"set": "setReal", "get_state": "getFMUstate", "set_state": "setFMUstate",
        "serialize": "serializeFMUstate", "deserialize": "deSerializeFMUstate"},
    3: {"set": "setFloat64", "get_state": "getFMUState", "set_state": "setFMUState",
        "serialize": "serializeFMUState", "deserialize": "deserializeFMUState"},
}


@pytest.mark.slow
@pytest.mark.parametrize(("fmi", "modules"), [(2, ["pythonfmu"]),
                                             (3, ["pythonfmu", "pythonfmu3"])])
def test_fmu_runs_where_the_project_is_not_importable(request, fmi, modules):
    path = _folder(request, fmi) / (FMI3_DIR if fmi == 3 else "") / "PneumaticPlant.fmu"
    script = (
        "import sys\n"
        "sys.modules['pneumo_fmu'] = None\n"  # any 'import pneumo_fmu' now fails
        "sys.modules['fmu_src'] = None\n"
        "from fmpy import simulate_fmu\n"
        f"r = simulate_fmu({str(path)!r}, stop_time=0.05)\n"
        f"print(len(r), *(sys.modules[m].__file__ for m in {modules!r}))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd="/", timeout=120)
    assert out.returncode == 0, out.stderr
    rows, *files = out.stdout.split()
    assert rows == "51"
    for file in files:  # the FMU's own copies (FMI 3.0: the runtime imports pythonfmu too)
        assert "site-packages" not in file and "/resources/" in file, file


def test_bundled_library_has_names_unique_to_each_fmu(fmu_dir):
    tops = {}
    for name in FMU_NAMES:
        with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
            entries = {n.split("/")[1] for n in z.namelist() if n.startswith("resources/")}
            module = z.read("resources/slavemodule.txt").decode().strip()
        bundle = [e for e in entries if e.startswith("pneumo_fmu_")]
        assert len(bundle) == 1 and bundle[0].startswith(f"pneumo_fmu_{name}_")
        assert module.startswith(f"{name}_") and module != name
        assert "pneumo_fmu" not in entries  # never the installed package's name
        tops[name] = (bundle[0], module)
    assert len({b for b, _ in tops.values()}) == 3


# the bench plant's state holds temperatures, bristles, spool speeds, supply and delay line
@pytest.mark.slow
@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("plant", ["realistic", "bench"])
def test_fmu_state_save_and_restore_repeats_the_run_exactly(request, plant, fmi):
    with CoupledSystem(SimulationConfig(plant=plant), _folder(request, fmi), fmi=fmi) as system:
        system.run(1000)  # 1 s
        first, again = rerun_from_saved_state(system, 1000)
    np.testing.assert_array_equal(first, again)
    assert np.ptp(first[:, 1]) > 0  # the piston moved: a real comparison


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize(("params_a", "params_b", "names"), [
    ({}, {"seed": 9, "M": 30.0}, ["y", "p_P", "y_meas", "p_N_meas"]),
    ({"bench_effects": 1}, {"bench_effects": 1, "bench.F_s": 100.0},
     ["y", "v", "p_P", "p_N", "a", "y_meas"]),
], ids=["realistic", "bench"])
def test_serialized_fmu_state_restores_a_fresh_instance(request, params_a, params_b, names,
                                                         fmi):
    call = _CALLS[fmi]
    path = _folder(request, fmi) / (FMI3_DIR if fmi == 3 else "") / "PneumaticPlant.fmu"
    with FmuInstance(path, "a", fmi=fmi) as a, FmuInstance(path, "b", fmi=fmi) as b:
        a.initialize(params_a, 0.0, 2.0)
        b.initialize(params_b, 0.0, 2.0)
        u = [(3.0 * np.sin(0.01 * k), -2.0) for k in range(400)]
        vr_u = [a.vr("u_P"), a.vr("u_N")]
        for k in range(200):
            a.call_raw(call["set"], vr_u, list(u[k]))
            a.call_raw("doStep", k * 1e-3, 1e-3)
        blob = a.call_raw(call["serialize"], a.call_raw(call["get_state"]))
        assert json.loads(blob)["fmu"] == "PneumaticPlant"  # the JSON of pythonfmu(3)
        b.call_raw(call["set_state"], b.call_raw(call["deserialize"], blob))
        outs = {}
        for inst in (a, b):
            rows = []
            for k in range(200, 400):
                inst.call_raw(call["set"], vr_u, list(u[k]))
                inst.call_raw("doStep", k * 1e-3, 1e-3)
                rows.append(inst.get(names))
            outs[inst.name] = rows
    assert outs["a"] == outs["b"]
    assert outs["a"][0] != outs["a"][-1]


def test_reset_restores_the_initial_run(fmu_dir):
    with CoupledSystem(SimulationConfig(), fmu_dir) as system:
        first = system.run(500)
        system.reset()
        again = system.run(500)
    np.testing.assert_array_equal(first, again)


@pytest.mark.slow
def test_gauss_seidel_and_jacobi_differ_by_the_sample_of_delay(fmu_dir):
    cfg = SimulationConfig(stop_time=2.0)
    gs = co_simulate(cfg, fmu_dir, "gauss-seidel")
    jac = co_simulate(cfg, fmu_dir, "jacobi")
    assert not np.array_equal(gs.data["u_P"], jac.data["u_P"])
    assert jac.metrics["max_pos_error_mm"] < 2.0  # one sample of delay, still in control
    # the controller output of row k reaches the plant one sample later in Jacobi
    with CoupledSystem(cfg, fmu_dir, "jacobi") as system:
        rows = system.run(3)
        plant = system.inst["PneumaticPlant"]
        assert plant.get(["u_P"])[0] == rows[2, 1 + system.record.index("u_P")]


def test_recording_a_chosen_subset(fmu_dir):
    run = co_simulate(SimulationConfig(stop_time=0.1), fmu_dir, record=["y", "u_N", "y_d"])
    assert run.data.dtype.names == ("time", "y", "u_N", "y_d")
    assert run.data.size == 101
    np.testing.assert_array_equal(run.data["time"], np.arange(101) * 1e-3)
    with pytest.raises(ValueError, match="cannot record 'speed'"):
        co_simulate(SimulationConfig(stop_time=0.1), fmu_dir, record=["speed"])


def test_a_bad_step_becomes_a_clear_error_and_instances_are_freed(fmu_dir):
    system = CoupledSystem(SimulationConfig(stop_time=0.1), fmu_dir)
    with pytest.raises(CoSimulationError,
                       match=r"PneumaticPlant: fmi2DoStep at t = 0 s returned discard: "
                             r".*step size 0.0 s must be finite and > 0"):
        with system:
            system.io_p.do_step(0.0, 0.0)
    for inst in system.inst.values():
        assert inst._unzipdir is None and not inst._instantiated


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda d, tmp: tmp / "missing.fmu", "does not exist"),
        (lambda d, tmp: (tmp / "junk.fmu").write_text("no zip") and tmp / "junk.fmu",
         "is not a valid FMU"),
        (lambda d, tmp: d / "ReferenceTrajectory.fmu", "holds model 'ReferenceTrajectory', "
         "expected 'PneumaticPlant'"),
    ],
)
def test_wrong_fmu_files_are_refused_clearly(fmu_dir, tmp_path, make, match):
    with pytest.raises(CoSimulationError, match=match):
        co_simulate(SimulationConfig(stop_time=0.01), fmu_dir,
                    fmus={"PneumaticPlant": make(fmu_dir, tmp_path)})


def test_streamed_run_equals_the_in_memory_run(fmu_dir, tmp_path):
    from pneumo_fmu.results import read_csv

    config = SimulationConfig(stop_time=0.6)
    kept = co_simulate(config, fmu_dir).data
    streamed = co_simulate(config, fmu_dir, stream=tmp_path / "s.csv", block=250)
    assert streamed.data is None
    back = read_csv(tmp_path / "s.csv")
    assert back.dtype.names == kept.dtype.names
    for name in kept.dtype.names:
        np.testing.assert_array_equal(back[name], kept[name])


def test_interrupted_stream_leaves_no_file(fmu_dir, tmp_path, monkeypatch):
    calls = []
    original = CoupledSystem.run

    def run_then_interrupt(self, n, out=None):
        calls.append(n)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return original(self, n, out)

    monkeypatch.setattr(CoupledSystem, "run", run_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        co_simulate(SimulationConfig(stop_time=1.0), fmu_dir, stream=tmp_path / "s.csv",
                    block=100)
    assert list(tmp_path.iterdir()) == []

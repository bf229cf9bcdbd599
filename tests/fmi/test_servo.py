"""PneumaticServo.fmu (the closed loop as one FMU), reproducible builds, what each FMU bundles."""

import hashlib
import json
import shutil
import subprocess
import sys
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from pneumo_fmu.engines.master import co_simulate
from pneumo_fmu.fmi.build import PACKAGE_DIR, build_all, import_closure
from pneumo_fmu.fmi.interface import ALL_FMU_NAMES, SERVO_SOURCES, servo_config

NAMES = [n for n, _ in SERVO_SOURCES]


def _servo_run(fmu_dir, params, stop_time, step_size=1e-3):
    return simulate_fmu(str(fmu_dir / "PneumaticServo.fmu"), start_values=params,
                        stop_time=stop_time, step_size=step_size, output_interval=step_size,
                        output=NAMES)


@pytest.mark.parametrize("params", [
    {},
    {"law": 2, "scenario": 2, "plant": 2},
    {"law": 2, "M": 24.0, "seed": 7},
], ids=["paper", "prescribed-convergence-ideal", "heavier-other-seed"])
def test_simulate_fmu_gives_the_masters_gauss_seidel_rows_bit_for_bit(fmu_dir, params):
    config = replace(servo_config(params), stop_time=1.5)
    servo = _servo_run(fmu_dir, params, 1.5)
    master = co_simulate(config, fmu_dir, "gauss-seidel").data
    assert servo.size == master.size == 1501
    for name, (_, var) in SERVO_SOURCES:
        assert np.array_equal(servo[name], master[var]), name


@pytest.mark.slow
def test_a_step_of_several_periods_gives_every_fifth_row(fmu_dir):
    servo = _servo_run(fmu_dir, {}, 0.5, step_size=5e-3)
    master = co_simulate(servo_config({}), fmu_dir).data[:501]
    for name, (_, var) in SERVO_SOURCES:
        # the controller samples inside the step; its output at the step's end is sample k
        assert np.array_equal(servo[name][:-1], master[var][:-1:5]), name


@pytest.mark.parametrize("t, h, message", [
    (0.0, 1.5e-3, r"must be a whole number of controller periods Ts = 0.001 s"),
    # the calling rules of every slave (fmi/slave.py) refuse it before the loop sees it
    (0.002, 1e-3, r"communication point t = 0.002 s is not the previous one plus its step, "
                  r"0.0 s"),
])
def test_a_step_the_loop_cannot_take_is_refused_with_a_message(fmu_dir, t, h, message):
    from pneumo_fmu.engines.master import CoSimulationError, FmuInstance

    with FmuInstance(fmu_dir / "PneumaticServo.fmu", "servo", "PneumaticServo") as inst:
        inst.initialize({}, 0.0, 1.0)
        with pytest.raises(CoSimulationError, match=rf"fmi2DoStep returned discard: .*{message}"):
            inst.call_raw("doStep", t, h)
        inst.call_raw("doStep", 0.0, 1e-3)  # the loop is intact: the right step goes on


@pytest.mark.parametrize("params, message", [
    ({"law": 3}, r"parameter law = 3 is not one of 1 \(twisting\), 2 \(prescribed\)"),
    ({"plant": 0}, r"parameter plant = 0 is not one of 1 \(realistic\), 2 \(ideal\)"),
    ({"M": -1.0}, r"parameter M = -1.0"),
])
def test_bad_parameters_are_refused_with_a_message(fmu_dir, params, message):
    from pneumo_fmu.engines.master import CoSimulationError, FmuInstance

    with FmuInstance(fmu_dir / "PneumaticServo.fmu", "servo", "PneumaticServo") as inst:
        with pytest.raises(CoSimulationError, match=message):
            inst.initialize(params, 0.0, 1.0)


def test_the_interface_has_the_outputs_and_parameters_of_the_closed_loop(fmu_dir):
    md = read_model_description(str(fmu_dir / "PneumaticServo.fmu"))
    outputs = {v.name: v for v in md.modelVariables if v.causality == "output"}
    assert list(outputs) == NAMES
    assert {n: outputs[n].unit for n in ("y", "v", "p_P", "u_P", "s1", "s2", "m_air")} == {
        "y": "m", "v": "m/s", "p_P": "Pa", "u_P": "V", "s1": "m/s", "s2": "Pa", "m_air": "kg"}
    params = [v.name for v in md.modelVariables if v.causality == "parameter"]
    assert params == ["law", "scenario", "plant", "M", "seed"]


@pytest.mark.slow
def test_fmu_manipulation_toolboxs_checker_finds_it_compliant(fmu_dir):
    pytest.importorskip("fmu_manipulation_toolbox", reason="extra 'check' not installed")
    out = subprocess.run(
        [sys.executable, "-c", "import sys; from fmu_manipulation_toolbox.cli.fmutool import "
         "fmutool; sys.argv[0] = 'fmutool'; sys.exit(fmutool())",
         "-input", str(fmu_dir / "PneumaticServo.fmu"), "-check"],
        capture_output=True, text=True, timeout=300)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "This FMU seems to be compliant with FMI-2.0." in text
    assert "No semantic error against the FMI-2 standard." in text
    assert "ERROR" not in text


def _digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


@pytest.mark.slow
def test_two_builds_give_the_same_bytes(fmu_dir, tmp_path):
    build_all(tmp_path / "again")
    first, again = _digests(fmu_dir), _digests(tmp_path / "again")
    assert sorted(first) == sorted([f"{n}.fmu" for n in ALL_FMU_NAMES] + ["PneumaticServo.ssp"])
    assert first == again


@pytest.mark.slow
def test_source_date_epoch_sets_every_timestamp(tmp_path, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")  # 2023-11-14T22:13:20Z
    build_all(tmp_path)
    for path in sorted(tmp_path.iterdir()):
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
            assert [i.filename for i in infos] == sorted(i.filename for i in infos)
            assert {i.date_time for i in infos} == {(2023, 11, 14, 22, 13, 20)}, path.name
            xml = z.read("modelDescription.xml" if path.suffix == ".fmu"
                         else "SystemStructure.ssd")
        assert b'generationDateAndTime="2023-11-14T22:13:20Z"' in xml, path.name


def _bundled(fmu):
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
    bundle = next(n.split("/")[1] for n in names if n.startswith("resources/pneumo_fmu_"))
    prefix = f"resources/{bundle}/"
    return {n[len(prefix):] for n in names if n.startswith(prefix)}


@pytest.mark.slow
def test_each_fmu_bundles_only_what_its_slave_imports(fmu_dir):
    sources = PACKAGE_DIR.parent / "fmu_src"
    for name in ALL_FMU_NAMES:
        want = {p.as_posix() for p in import_closure(sources / f"{name}.py")}
        assert _bundled(fmu_dir / f"{name}.fmu") == want, name
    plant = _bundled(fmu_dir / "PneumaticPlant.fmu")
    assert "model/_plantc.abi3.so" in plant or not list(PACKAGE_DIR.glob("model/*.abi3.so"))
    for name in ("ReferenceTrajectory", "SlidingModeController"):
        bundled = _bundled(fmu_dir / f"{name}.fmu")
        assert not any(n.startswith(("model/plant", "model/_plantc")) for n in bundled), name
        assert not any(n.startswith(("engines/", "studies/", "cli")) for n in bundled), name


def test_the_compiled_core_is_stripped_and_carries_no_build_path():
    cores = list(PACKAGE_DIR.glob("model/_plantc*.so"))
    if not cores:
        pytest.skip("the compiled plant core was not built (no C compiler at install time)")
    assert [p.name for p in cores] == ["_plantc.abi3.so"]
    data = cores[0].read_bytes()
    assert str(PACKAGE_DIR.parent).encode() not in data
    assert sys.base_prefix.encode() not in data  # no -rpath of the interpreter
    if shutil.which("readelf"):
        sections = subprocess.run(["readelf", "-S", "-W", str(cores[0])], capture_output=True,
                                  text=True, check=True).stdout
        assert ".debug_" not in sections and ".symtab" not in sections
    assert Path(cores[0]).stat().st_size < 100_000


@pytest.mark.slow
def test_a_build_leaves_the_modules_of_a_loaded_fmu_of_the_same_content(tmp_path):
    """A build imports its staged copy under the names of the bundle it makes; an FMU of the
    same content loaded in this process holds its modules under those names, and the build
    leaves them as they were instead of dropping them (a slave made later by that FMU would
    otherwise come from a fresh import of its runtime)."""
    import importlib

    from pneumo_fmu.fmi.build import MANIFEST, build_fmu

    fmu = build_fmu("ReferenceTrajectory", tmp_path / "first")
    with zipfile.ZipFile(fmu) as z:
        info = json.loads(z.read(MANIFEST))
        z.extractall(tmp_path / "unzipped")
    prefixes = (info["slave_module"], info["bundle"])

    def held():
        return {m: sys.modules[m] for m in sys.modules if m.split(".")[0] in prefixes}

    before = held()  # an earlier test of the session may have loaded this FMU already
    resources = str(tmp_path / "unzipped" / "resources")
    sys.path.insert(0, resources)  # as the FMU's runtime imports its slave module
    try:
        importlib.import_module(info["slave_module"])
        loaded = held()
        assert info["slave_module"] in loaded and any("." in m for m in loaded)
        build_fmu("ReferenceTrajectory", tmp_path / "second")
        after = held()
        assert after.keys() == loaded.keys()
        assert all(after[m] is loaded[m] for m in loaded)
    finally:
        sys.path.remove(resources)
        for m in held():
            del sys.modules[m]
        sys.modules.update(before)

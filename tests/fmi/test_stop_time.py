"""The stop time of fmi2SetupExperiment bounds every doStep, and the closed loop's step is
bounded as the plant's is: a step past either is refused (fmi2Discard), the state kept."""

import math
import time

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from pneumo_fmu.fmi.interface import ALL_FMU_NAMES
from pneumo_fmu.model.plant import DT_MAX

STOP = 0.05
H = 1e-3


def _instance(fmu_dir, name, stop=STOP):
    path = fmu_dir / f"{name}.fmu"
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    if stop is None:
        fmu.setupExperiment(startTime=0.0)
    else:
        fmu.setupExperiment(startTime=0.0, stopTime=stop)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vrs = [v.valueReference for v in md.modelVariables
           if v.type == "Real" and v.causality == "output"]
    return fmu, vrs


def _run_to_stop(fmu):
    n = round(STOP / H)
    for k in range(n):
        fmu.doStep(k * H, H)
    return n * H


@pytest.mark.parametrize("name", ALL_FMU_NAMES)
def test_a_step_past_the_stop_time_is_refused_and_the_outputs_kept(fmu_dir, name):
    fmu, vrs = _instance(fmu_dir, name)
    try:
        t = _run_to_stop(fmu)
        before = fmu.getReal(vrs)
        with pytest.raises(FMICallException, match="status 2"):  # fmi2Discard
            fmu.doStep(t, H)
        assert fmu.getReal(vrs) == before
        fmu.terminate()
    finally:
        fmu.freeInstance()


@pytest.mark.parametrize("name", ["PneumaticPlant", "PneumaticServo"])
def test_without_a_stop_time_the_steps_go_on(fmu_dir, name):
    fmu, vrs = _instance(fmu_dir, name, stop=None)
    try:
        t = _run_to_stop(fmu)
        fmu.doStep(t, H)  # past STOP: no stop time was set
        assert all(math.isfinite(v) for v in fmu.getReal(vrs))
        fmu.terminate()
    finally:
        fmu.freeInstance()


def test_a_stop_time_before_the_start_time_is_refused(fmu_dir):
    path = fmu_dir / "PneumaticPlant.fmu"
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="p")
    fmu.instantiate()
    try:
        with pytest.raises(FMICallException):
            fmu.setupExperiment(startTime=1.0, stopTime=0.5)
    finally:
        fmu.freeInstance()


@pytest.mark.parametrize("step", [DT_MAX * 1.05, 1e4, 1e300])
def test_the_closed_loop_refuses_a_step_longer_than_the_plant_takes(fmu_dir, step):
    fmu, vrs = _instance(fmu_dir, "PneumaticServo", stop=None)
    try:
        before = fmu.getReal(vrs)
        start = time.perf_counter()
        with pytest.raises(FMICallException, match="status 2"):
            fmu.doStep(0.0, step)
        assert time.perf_counter() - start < 5.0  # refused, not run
        assert fmu.getReal(vrs) == before
        fmu.doStep(0.0, H)  # the instance goes on
        fmu.terminate()
    finally:
        fmu.freeInstance()

"""Each FMU runs on its own bundled pythonfmu, whatever another FMU loaded into the process
first (docs/fmus.md, "What is inside")."""

import json
import subprocess
import sys
import textwrap
import zipfile

import pytest

from pneumo_fmu.engines.master import FmuInstance
from pneumo_fmu.fmi.interface import FMI3_DIR

#: a slave of another project, built with plain pythonfmu
FOREIGN = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Foreign(Fmi2Slave):
    author = "another project"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 1.0
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        return True
'''

#: appended to the foreign FMU's bundled pythonfmu: its serialised states say where from
ALTERATION = '''

def _foreign_state_to_bytes(state):
    return b"FOREIGN-PYTHONFMU " + json.dumps(state).encode("utf-8")


Fmi2Slave._fmu_state_to_bytes = staticmethod(_foreign_state_to_bytes)
'''

#: run in a fresh interpreter: the foreign FMU first, then the plant, through fmpy
SCRIPT = textwrap.dedent('''
    import json, os, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    def load(path, name):
        md = read_model_description(path)
        cls, kind = (FMU3Slave, md.coSimulation) if md.fmiVersion == "3.0" else (
            FMU2Slave, md.coSimulation)
        slave = cls(guid=md.guid, unzipDirectory=extract(path), instanceName=name,
                    modelIdentifier=kind.modelIdentifier)
        slave.instantiate()
        if md.fmiVersion == "3.0":
            slave.enterInitializationMode(startTime=0.0)
        else:
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
        slave.exitInitializationMode()
        return slave, md

    def state_bytes(slave, fmi3):
        get, ser = ("getFMUState", "serializeFMUState") if fmi3 else (
            "getFMUstate", "serializeFMUstate")
        state = getattr(slave, get)()
        return bytes(getattr(slave, ser)(state)), state

    foreign, _ = load(sys.argv[1], "foreign")
    foreign_bytes, _ = state_bytes(foreign, False)
    plant, md = load(sys.argv[2], "plant")
    fmi3 = md.fmiVersion == "3.0"
    vr = {v.name: v.valueReference for v in md.modelVariables}
    set_real, get_real = ("setFloat64", "getFloat64") if fmi3 else ("setReal", "getReal")
    getattr(plant, set_real)([vr["u_P"]], [4.0])
    for k in range(10):
        plant.doStep(k * 1e-3, 1e-3)
    plant_bytes, _ = state_bytes(plant, fmi3)
    y = getattr(plant, get_real)([vr["y"]])[0]
    plant.doStep(0.01, 1e-3)
    deser = "deserializeFMUState" if fmi3 else "deSerializeFMUstate"
    setter = "setFMUState" if fmi3 else "setFMUstate"
    getattr(plant, setter)(getattr(plant, deser)(plant_bytes))
    again = getattr(plant, get_real)([vr["y"]])[0]
    print(json.dumps({"foreign": foreign_bytes[:7].decode("latin-1"),
                      "plant": plant_bytes[:7].decode("latin-1"), "y": y, "again": again}))
    sys.stdout.flush()
    os._exit(0)
''')


@pytest.fixture(scope="module")
def foreign_fmu(tmp_path_factory):
    """A pythonfmu FMU of another project, its bundled pythonfmu altered."""
    folder = tmp_path_factory.mktemp("foreign")
    (folder / "foreign.py").write_text(FOREIGN)
    build = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", "foreign.py",
                            "-d", "out", "--handle-state", "--serialize-state"],
                           cwd=folder, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr
    built, altered = folder / "out" / "Foreign.fmu", folder / "Foreign.fmu"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(altered, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "resources/pythonfmu/fmi2slave.py":
                data += ALTERATION.encode()
            dst.writestr(item, data)
    return altered


def _plant_y(path, fmi):
    with FmuInstance(path, f"isolation-{fmi}", fmi=fmi) as inst:
        inst.initialize({}, 0.0, None)
        inst.set({"u_P": 4.0})
        for k in range(10):
            inst.call_raw("doStep", k * 1e-3, 1e-3)
        return inst.get(["y"])[0]


@pytest.mark.slow
@pytest.mark.parametrize("fmi", [2, 3])
def test_the_plant_runs_on_its_own_pythonfmu_after_a_foreign_one(foreign_fmu, fmu_dir,
                                                                  fmi3_root, fmi):
    plant = (fmu_dir if fmi == 2 else fmi3_root / FMI3_DIR) / "PneumaticPlant.fmu"
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(foreign_fmu), str(plant)],
                         capture_output=True, text=True, cwd="/", timeout=300)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["foreign"] == "FOREIGN"  # the foreign FMU runs on its altered pythonfmu
    assert got["plant"] == '{"fmu":'  # the plant on its own: plain JSON
    assert got["y"] == _plant_y(plant, fmi) == got["again"]  # and runs as it does alone

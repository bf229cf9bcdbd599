"""Tampered FMUs are refused before they are loaded; validate survives an FMU that ends its
process."""

import hashlib
import json
import re
import zipfile

import pytest
from conftest import copy_fmus

from pneumo_fmu.cli import main
from pneumo_fmu.engines.master import CoSimulationError, co_simulate
from pneumo_fmu.fmi.build import MANIFEST
from pneumo_fmu.model.config import SimulationConfig


def _members(fmu):
    with zipfile.ZipFile(fmu) as z:
        return {i.filename: z.read(i.filename) for i in z.infolist()}


def _write(fmu, items):
    with zipfile.ZipFile(fmu, "w") as z:
        for name, data in items.items():
            z.writestr(name, data)


def _drop(member):
    def damage(items):
        del items[member]
    return damage


def _edit_physics(items):
    (name,) = [n for n in items if n.endswith("/model/plant.py")]
    items[name] = items[name].replace(b"H_MAX = 1e-4", b"H_MAX = 1e-3")


@pytest.mark.slow
@pytest.mark.parametrize(
    ("damage", "match"),
    [
        (_drop(MANIFEST), f"{MANIFEST} is missing: not an FMU built by pneumo-fmu"),
        (_drop("resources/slavemodule.txt"), "resources/slavemodule.txt is missing: pythonfmu "
         "cannot find the slave"),
        (_edit_physics, "/model/plant.py differs from the file built into the FMU"),
    ],
)
def test_tampered_fmu_is_refused_by_simulate_and_reported_by_validate(
        fmu_dir, tmp_path, capsys, damage, match):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    fmu = d / "PneumaticPlant.fmu"
    items = _members(fmu)
    damage(items)
    _write(fmu, items)
    with pytest.raises(CoSimulationError, match="PneumaticPlant: .* was altered since it was "
                       "built, not loaded: .*" + re.escape(match)) as err:
        co_simulate(SimulationConfig(stop_time=0.01), d)
    assert err.value.infrastructure
    status = main(["simulate", "--fmu-dir", str(d), "--stop-time", "0.01"])
    err_text = capsys.readouterr().err
    assert status == 1 and match in err_text and err_text.count("\n") == 1
    assert main(["validate", "--fmu-dir", str(d)]) == 1  # one problem, not a crash
    out = capsys.readouterr().out
    assert "1 problem(s)" in out and match in out


@pytest.mark.slow
def test_validate_reports_an_fmu_that_exits_its_process(fmu_dir, tmp_path, capsys):
    """A slave calling os._exit(3) must not make validate exit 3 ("3 problems")."""
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    fmu = d / "PneumaticPlant.fmu"
    items = _members(fmu)
    module = "resources/" + items["resources/slavemodule.txt"].decode().strip()
    if not module.endswith(".py"):
        module += ".py"
    items[module] += (b"\n\ndef _exit_step(self, t, h):\n    import os\n    os._exit(3)\n\n\n"
                      b"PneumaticPlant.do_step = _exit_step\n")
    info = json.loads(items[MANIFEST])  # a consistent manifest: a buggy build, not tampering
    info["files"][module] = hashlib.sha256(items[module]).hexdigest()
    items[MANIFEST] = json.dumps(info).encode()
    _write(fmu, items)
    status = main(["validate", "--fmu-dir", str(d)])
    out = capsys.readouterr().out
    assert status == 1, out
    assert "the FMU checks did not finish: their process ended with status 3" in out

"""The FMUs under every CPython 3.10-3.13 this machine has, with only fmpy and numpy installed.

Each interpreter gets a virtual environment with fmpy (the project's version) and numpy and
nothing else: no scipy, no pneumo_fmu. The venvs are made once and kept under the system's
temporary folder (a marker file says they are complete), so a test session pays for them at
most once. An interpreter the machine lacks is skipped, with the reason.
"""

import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pneumo_fmu.engines.master import co_simulate
from pneumo_fmu.fmi.interface import SERVO_SOURCES, servo_config

FMPY = "fmpy==0.3.32"
MINORS = (10, 11, 12, 13)
CACHE = Path(tempfile.gettempdir()) / "pneumo-fmu-test-venvs"

PROBE = r'''
import json, sys
from fmpy import simulate_fmu
fmu_dir, stop = sys.argv[1], float(sys.argv[2])
out = {"python": list(sys.version_info[:2])}
for mod in ("scipy", "pneumo_fmu"):
    try:
        __import__(mod)
        out[mod] = True
    except ImportError:
        out[mod] = False
names = sys.argv[3].split(",")
r = simulate_fmu(f"{fmu_dir}/PneumaticServo.fmu", stop_time=stop, step_size=1e-3,
                 output_interval=1e-3, output=names)
out["servo"] = {n: r[n].tolist() for n in names}
p = simulate_fmu(f"{fmu_dir}/PneumaticPlant.fmu", stop_time=0.2, output=["y", "p_P"])
out["plant_rows"] = int(p.size)
# the bundled copies of the plant module pythonfmu loaded in this interpreter
plants = [m for name, m in sys.modules.items() if name.endswith(".model.plant")]
out["compiled"] = [getattr(m, "_plantc", None) is not None for m in plants]
# and of the slave runtime, with its compiled hot path
slaves = [m for name, m in sys.modules.items() if name.endswith(".fmi.slave")]
out["slave_core"] = [getattr(m, "_slavec", None) is not None for m in slaves]
out["numpy"] = __import__("numpy").__version__
print(json.dumps(out))
'''


def _interpreter(minor):
    found = sorted(glob.glob(os.path.expanduser(f"~/.pyenv/versions/3.{minor}.*/bin/python3")))
    if found:
        return found[-1]
    return shutil.which(f"python3.{minor}")


def _venv(minor):
    """A venv of CPython 3.<minor> with fmpy and numpy only (made once, then reused).

    numpy is this interpreter's version where it installs for 3.<minor> (the claim tested is
    that the Python version changes nothing; numpy releases may move the last bits of its
    least-squares fits), the newest one otherwise.
    """
    python = _interpreter(minor)
    if python is None:
        pytest.skip(f"no CPython 3.{minor} on this machine (pyenv or python3.{minor} on PATH)")
    target = CACHE / f"py3{minor}-{FMPY.replace('==', '-')}-numpy{np.__version__}"
    if not (target / "complete").is_file():
        CACHE.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=f"py3{minor}-", dir=CACHE))
        try:
            subprocess.run([python, "-m", "venv", str(work)], check=True, timeout=300)
            pip = [str(work / "bin" / "python"), "-m", "pip", "install", "--quiet", FMPY]
            for numpy in (f"numpy=={np.__version__}", "numpy"):
                out = subprocess.run([*pip, numpy], capture_output=True, text=True,
                                     timeout=900)
                if out.returncode == 0:
                    break
            else:
                pytest.skip(f"cannot install {FMPY} and numpy for 3.{minor}: "
                            f"{out.stderr.strip().splitlines()[-1:]}")
            (work / "complete").write_text(f"{FMPY} {numpy}\n")
            # bin/python finds its venv from pyvenv.cfg beside it: the folder can move
            shutil.rmtree(target, ignore_errors=True)
            work.rename(target)
        finally:
            shutil.rmtree(work, ignore_errors=True)
    return target / "bin" / "python"


@pytest.fixture(scope="session")
def gauss_seidel(fmu_dir):
    return co_simulate(replace(servo_config({}), stop_time=0.5), fmu_dir).data


@pytest.mark.slow
@pytest.mark.parametrize("minor", MINORS, ids=[f"3.{m}" for m in MINORS])
def test_the_fmus_run_with_the_compiled_core_under_python(minor, fmu_dir, gauss_seidel):
    python = _venv(minor)
    names = [n for n, _ in SERVO_SOURCES]
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    out = subprocess.run([str(python), "-c", PROBE, str(fmu_dir), "0.5", ",".join(names)],
                         capture_output=True, text=True, timeout=600, env=env, cwd=fmu_dir)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["python"] == [3, minor]
    assert got["scipy"] is False and got["pneumo_fmu"] is False  # numpy (and fmpy) only
    assert got["plant_rows"] == 201
    # the closed-loop FMU and the plant FMU both loaded the stable-ABI core
    assert got["compiled"] and all(got["compiled"]), got["compiled"]
    assert len(got["slave_core"]) == 2 and all(got["slave_core"]), got["slave_core"]
    for name, (_, var) in SERVO_SOURCES:
        value = np.asarray(got["servo"][name])
        if got["numpy"] == np.__version__:  # same numpy: the same doubles, bit for bit
            assert np.array_equal(value, gauss_seidel[var]), name
        else:  # another numpy release: its fits may differ in the last bits
            np.testing.assert_allclose(value, gauss_seidel[var], rtol=1e-9, atol=1e-12,
                                       err_msg=name)


def test_this_interpreter_is_one_of_them():
    assert sys.version_info[:2] >= (3, 10)

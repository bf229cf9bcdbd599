"""A host with no Python in it.

``tests/fmi/c_host/fmu_host.c`` is a small C FMI 2.0 co-simulation importer. It is compiled here
with the system C compiler against fmpy's bundled FMI headers, loads the plant FMU's shared
library with ``dlopen``, drives it with a fixed input sequence defined in C and prints the
outputs; the same sequence run through fmpy's ``FMU2Slave`` in this process gives the same
numbers (bit-identical when this test was written: maximum difference 0 over 1001 rows).

The host runs with :func:`pneumo_fmu.fmi.hostenv.host_environment` and a bare ``PATH``
(``os.defpath``), so nothing else of this Python's environment reaches it. A stub FMU written
in C (``tests/fmi/c_host/stub_fmu.c``) checks the host's own logic: value references read from
the model description, every status checked, cleanup after errors.
"""

from __future__ import annotations

import math
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pneumo_fmu.fmi import hostenv

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"),
    reason="the C host uses dlopen and the FMUs' binaries/linux64 (Linux only)",
)

HOST_DIR = Path(__file__).parent / "c_host"
COLUMNS = ("time", "u_P", "u_N", "y", "v", "p_P", "p_N", "m_air")
STOP_TIME = 1.0
STEP = 1e-3
CFLAGS = ["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off"]


def _compiler():
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _fmi_headers():
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def _compile(sources, output, flags=(), libs=()):
    """Compile ``sources`` into ``output`` with :data:`CFLAGS`; no warning is tolerated."""
    compiler = _compiler()
    if compiler is None:
        pytest.skip("no C compiler found (looked for cc, gcc, clang on PATH)")
    cmd = [compiler, *CFLAGS, f"-I{_fmi_headers()}", *flags, "-o", str(output)]
    cmd += [*map(str, sources), *libs]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout}{proc.stderr}"
    assert proc.stderr == "", f"compiler warnings:\n{proc.stderr}"
    return output


def input_sequence(t):
    """The host's fixed inputs (fmu_host.c), with the same C library sin and cos."""
    return 3.0 * math.sin(2.0 * math.pi * t), -2.0 + math.cos(3.0 * math.pi * t)


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    """The compiled host executable: the FMI calling sequence and nothing else."""
    out = tmp_path_factory.mktemp("c_host") / "fmu_host"
    return _compile([HOST_DIR / "fmu_host.c"], out, libs=["-ldl", "-lm"])


@pytest.fixture(scope="module")
def host_with_finalize(tmp_path_factory):
    """The host built to call pythonfmu's non-standard ``finalizePythonInterpreter()`` too."""
    out = tmp_path_factory.mktemp("c_host_finalize") / "fmu_host"
    return _compile([HOST_DIR / "fmu_host.c"], out, ["-DFMU_HOST_CALL_FINALIZE"], ["-ldl", "-lm"])


@pytest.fixture(scope="module")
def plant_dir(fmu_dir, tmp_path_factory):
    """The plant FMU, unzipped."""
    from fmpy import extract

    return Path(extract(fmu_dir / "PneumaticPlant.fmu", tmp_path_factory.mktemp("plant")))


def _bare_env(**extra):
    """An environment with nothing of this process in it but ``extra``."""
    return {"PATH": os.defpath, **extra}


def run_host(host, fmu, env, stop=STOP_TIME, step=STEP, name="c_host_plant"):
    return subprocess.run(
        [str(host), str(fmu), name, repr(stop), repr(step)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def parse_csv(text):
    lines = text.splitlines()
    assert lines[0] == ",".join(COLUMNS)
    return np.array([[float(x) for x in line.split(",")] for line in lines[1:]])


def run_fmpy(plant_dir, stop=STOP_TIME, step=STEP):
    """The host's run through fmpy's FMU2Slave, in this process."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(plant_dir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=str(plant_dir),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="fmpy_plant",
    )
    inputs = [vr["u_P"], vr["u_N"]]
    outputs = [vr[name] for name in COLUMNS[3:]]
    n = round(stop / step)
    rows = []
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0, stopTime=stop)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        for k in range(n + 1):
            t = k * step
            u = input_sequence(t)
            fmu.setReal(inputs, list(u))
            rows.append([t, *u, *fmu.getReal(outputs)])
            if k < n:
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return np.array(rows)


# --- the plant FMU in the C host ---------------------------------------------------------


def test_host_has_no_python_in_it(host):
    readelf = shutil.which("readelf")
    if readelf is not None:
        dynamic = subprocess.run([readelf, "-d", str(host)], capture_output=True, text=True)
        needed = re.findall(r"\(NEEDED\).*\[(.+)\]", dynamic.stdout)
        symbols = subprocess.run(
            [readelf, "--dyn-syms", "-W", str(host)], capture_output=True, text=True
        ).stdout
        assert needed, dynamic.stdout
        assert not re.search(r"\b_?Py\w+", symbols), "the host references Python C API symbols"
    else:
        needed = subprocess.run(["ldd", str(host)], capture_output=True, text=True).stdout
        needed = needed.splitlines()
    assert not [lib for lib in needed if "python" in lib], needed


@pytest.mark.slow
def test_host_matches_fmpy(host, plant_dir):
    env = _bare_env(**hostenv.host_environment())
    proc = run_host(host, plant_dir, env)
    assert proc.returncode == 0, proc.stderr
    assert "fmi2Error" not in proc.stderr and "fmi2Fatal" not in proc.stderr, proc.stderr
    got = parse_csv(proc.stdout)
    want = run_fmpy(plant_dir)
    assert got.shape == want.shape == (round(STOP_TIME / STEP) + 1, len(COLUMNS))
    # time and inputs: the same arithmetic and the same C library on both sides
    np.testing.assert_array_equal(got[:, :3], want[:, :3])
    # the outputs: the same slave code on the same inputs (bit-identical when written)
    np.testing.assert_allclose(got[:, 3:], want[:, 3:], rtol=1e-12, atol=0.0)
    y, p_P, m_air = got[:, 3], got[:, 5], got[:, 7]
    assert np.ptp(y) > 1e-3 and np.ptp(p_P) > 1e4 and m_air[-1] > 0.0  # the piston moved


@pytest.mark.slow
@pytest.mark.parametrize("calls_finalize", [False, True], ids=["fmi-only", "with-finalize"])
def test_host_exits_cleanly_after_compiling_the_slave(
    host, host_with_finalize, plant_dir, tmp_path, calls_finalize
):
    # Regression: pythonfmu 0.7.0's library destructor writes to freed memory at process exit;
    # a host that made only FMI calls aborted with "free(): corrupted unsorted chunks" (exit
    # 134) after every run. The FMUs register pythonfmu's finalizePythonInterpreter with the C
    # library's exit handlers (pythonfmu_exit.register_exit_hook); a host that calls it itself
    # must still exit cleanly. A fresh FMU folder (the bundled modules compiled and their .pyc
    # written) and the same folder again.
    exe = host_with_finalize if calls_finalize else host
    fresh = shutil.copytree(plant_dir, tmp_path / "plant", ignore=shutil.ignore_patterns("*.pyc"))
    for _ in range(2):  # first with the slave's sources compiled, then from the .pyc files
        proc = run_host(exe, fresh, _bare_env(**hostenv.host_environment()), stop=0.01)
        assert proc.returncode == 0, proc.stderr
        assert len(proc.stdout.splitlines()) == 12


# --- every FMU's lifecycle in a host that makes only FMI calls ----------------------------

FMI2_NAMES = ("PneumaticPlant", "SlidingModeController", "ReferenceTrajectory", "PneumaticServo")
FMI3_NAMES = ("PneumaticPlant", "SlidingModeController", "ReferenceTrajectory")
#: lifecycle_host options: one run; 3 cycles of 2 instances alive together; one run, then
#: one more instance driven into Fatal and left unfreed
SEQUENCES = {"one-run": [], "several-instances": ["-n", "3", "-p", "2"], "after-fatal": ["-f"]}


@pytest.fixture(scope="module")
def lifecycle_host(tmp_path_factory):
    """``tests/c_host/lifecycle_host.c``: instantiate ... freeInstance, dlclose, exit."""
    out = tmp_path_factory.mktemp("lifecycle_host") / "lifecycle_host"
    return _compile([HOST_DIR / "lifecycle_host.c"], out, libs=["-ldl"])


@pytest.fixture(scope="module")
def unzipped(fmu_dir, fmi3_root, tmp_path_factory):
    """``(fmi, name) -> folder`` of every FMU, unzipped once."""
    from fmpy import extract

    cache = {}

    def get(fmi, name):
        if (fmi, name) not in cache:
            fmu = (fmu_dir if fmi == 2 else fmi3_root / "fmi3") / f"{name}.fmu"
            cache[fmi, name] = Path(extract(fmu, tmp_path_factory.mktemp(f"fmi{fmi}_{name}")))
        return cache[fmi, name]

    return get


def run_lifecycle(exe, *args, timeout=600):
    """Run ``lifecycle_host`` on ``args`` (FMU folders and options, options last)."""
    folders = [str(a) for a in args if isinstance(a, Path)]
    options = [a for a in args if not isinstance(a, Path)]
    return subprocess.run(
        [str(exe), *options, *folders],
        env=_bare_env(**hostenv.host_environment()),
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def assert_clean_exit(proc):
    assert proc.returncode == 0, f"exit status {proc.returncode}:\n{proc.stderr[-3000:]}"
    assert proc.stderr.endswith("lifecycle_host: done\n"), proc.stderr[-3000:]
    assert "free()" not in proc.stderr and "corrupted" not in proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("sequence", list(SEQUENCES))
@pytest.mark.parametrize(
    ("fmi", "name"), [(2, n) for n in FMI2_NAMES] + [(3, n) for n in FMI3_NAMES]
)
def test_every_fmu_exits_cleanly_after_the_fmi_calling_sequence(
    lifecycle_host, unzipped, fmi, name, sequence
):
    # FMUComplianceChecker's order too: instantiate, simulate, terminate, free, dlclose, exit
    proc = run_lifecycle(lifecycle_host, unzipped(fmi, name), *SEQUENCES[sequence])
    assert_clean_exit(proc)
    if sequence == "after-fatal":
        assert "lifecycle_host: Fatal as expected" in proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize(
    ("fmi", "name"), [(2, n) for n in FMI2_NAMES] + [(3, n) for n in FMI3_NAMES]
)
def test_a_host_that_calls_finalize_itself_exits_cleanly(lifecycle_host, unzipped, fmi, name):
    proc = run_lifecycle(lifecycle_host, unzipped(fmi, name), "-n", "2", "-F")
    assert_clean_exit(proc)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
@pytest.mark.parametrize("fmi", [2, 3])
def test_no_freed_memory_is_touched_at_exit(lifecycle_host, unzipped, fmi):
    # Whether the exit-time write into freed memory aborts depends on the heap's layout (the
    # paths' lengths, glibc's tcache); valgrind sees it every time: before the fix, "Invalid
    # read of size 4 ... in finalizePythonInterpreter ... inside a block of size 128 free'd".
    proc = subprocess.run(
        ["valgrind", str(lifecycle_host), "-k", "1", str(unzipped(fmi, "PneumaticPlant"))],
        env=_bare_env(**hostenv.host_environment()),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "free'd" not in proc.stderr, proc.stderr[-6000:]
    assert "finalizePythonInterpreter" not in proc.stderr, proc.stderr[-6000:]


@pytest.mark.slow
def test_all_fmus_in_one_host_process_exit_cleanly(lifecycle_host, unzipped):
    # seven libraries loaded together (as an SSP tool loads the components), each run in
    # turn, the last one ending in Fatal: every library's hook is registered after its load
    folders = [unzipped(2, n) for n in FMI2_NAMES] + [unzipped(3, n) for n in FMI3_NAMES]
    proc = run_lifecycle(lifecycle_host, *folders, "-n", "2", "-f")
    assert_clean_exit(proc)


# --- the host's own logic, on a stub FMU in C ----------------------------------------------

STUB_XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Stub" guid="{stub-guid}">
  <CoSimulation modelIdentifier='Stub' canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="m_air" causality="output" valueReference="24"><Real/></ScalarVariable>
    <ScalarVariable valueReference = "10" name="u_P" causality="input"
        description="a &quot;quoted&quot; &amp; multi-line tag"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="u_N" valueReference="11" causality="input"><Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="n" valueReference="12" causality="parameter"><Integer/></ScalarVariable>
    <ScalarVariable name="y" valueReference="20" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="v" valueReference="21" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="p_P" valueReference="22" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="p_N" valueReference="23" causality="output"><Real/></ScalarVariable>
    <!-- <ScalarVariable name="u_P" valueReference="9"> is a comment, not a variable -->
  </ModelVariables>
</fmiModelDescription>
"""


@pytest.fixture(scope="module")
def stub_libs(tmp_path_factory):
    """The stub FMU's library, complete and without fmi2DoStep."""
    out = tmp_path_factory.mktemp("stub_lib")
    source = HOST_DIR / "stub_fmu.c"
    full = _compile([source], out / "full.so", ["-shared", "-fPIC"])
    partial = _compile([source], out / "partial.so", ["-shared", "-fPIC", "-DSTUB_OMIT_DOSTEP"])
    return {"full": full, "partial": partial}


def make_stub_fmu(root, lib, xml=STUB_XML):
    (root / "binaries" / "linux64").mkdir(parents=True)
    (root / "resources").mkdir()
    shutil.copy(lib, root / "binaries" / "linux64" / "Stub.so")
    (root / "modelDescription.xml").write_text(xml)
    return root


def test_host_addresses_variables_by_their_value_references(host, stub_libs, tmp_path):
    fmu = make_stub_fmu(tmp_path / "stub", stub_libs["full"])
    proc = run_host(host, fmu, _bare_env(), stop=0.004, step=0.001)
    assert proc.returncode == 0, proc.stderr
    rows = parse_csv(proc.stdout)
    k = np.arange(5)
    np.testing.assert_array_equal(rows[:, 0], k * 0.001)
    np.testing.assert_array_equal(rows[:, 1:3], [input_sequence(t) for t in k * 0.001])
    np.testing.assert_array_equal(rows[:, 3:5], rows[:, 1:3])  # y, v echo u_P, u_N
    np.testing.assert_array_equal(rows[:, 5], rows[:, 0])  # p_P: the stub's time
    np.testing.assert_array_equal(rows[:, 6], k)  # p_N: doStep calls so far
    np.testing.assert_array_equal(rows[:, 7], 42.0)
    assert proc.stderr == "stub: fmi2Terminate\nstub: fmi2FreeInstance\n"


@pytest.mark.parametrize(
    ("function", "status", "at", "message", "freed"),
    [
        ("fmi2SetupExperiment", 3, 1, "fmi2SetupExperiment at t = 0 returned fmi2Error", True),
        (
            "fmi2ExitInitializationMode",
            4,
            1,
            "fmi2ExitInitializationMode at t = 0 returned fmi2Fatal",
            False,
        ),
        ("fmi2SetReal", 3, 2, "fmi2SetReal at t = 0.001 returned fmi2Error", True),
        ("fmi2GetReal", 2, 1, "fmi2GetReal at t = 0 returned fmi2Discard", True),
        ("fmi2DoStep", 3, 3, "fmi2DoStep at t = 0.002 returned fmi2Error", True),
        ("fmi2DoStep", 4, 1, "fmi2DoStep at t = 0 returned fmi2Fatal", False),
        (
            "fmi2Terminate",
            3,
            1,
            "fmi2Terminate at t = 0.0040000000000000001 returned fmi2Error",
            True,
        ),
        ("fmi2Instantiate", 3, 1, "fmi2Instantiate returned NULL", False),
    ],
)
def test_host_checks_every_status(host, stub_libs, tmp_path, function, status, at, message, freed):
    fmu = make_stub_fmu(tmp_path / "stub", stub_libs["full"])
    env = _bare_env(FMU_STUB_FAIL=function, FMU_STUB_STATUS=str(status), FMU_STUB_AT=str(at))
    proc = run_host(host, fmu, env, stop=0.004, step=0.001)
    assert proc.returncode == 1
    assert f"fmu_host: {message}" in proc.stderr, proc.stderr
    if function != "fmi2Instantiate":
        assert "injected failure" in proc.stderr  # the FMU's log message reached stderr
    assert ("stub: fmi2FreeInstance" in proc.stderr) == freed


def test_host_accepts_warnings(host, stub_libs, tmp_path):
    fmu = make_stub_fmu(tmp_path / "stub", stub_libs["full"])
    env = _bare_env(FMU_STUB_FAIL="fmi2DoStep", FMU_STUB_STATUS="1")
    proc = run_host(host, fmu, env, stop=0.004, step=0.001)
    assert proc.returncode == 0, proc.stderr
    assert "fmi2Warning stub: injected failure" in proc.stderr
    assert len(parse_csv(proc.stdout)) == 5


def test_host_reports_a_missing_function(host, stub_libs, tmp_path):
    fmu = make_stub_fmu(tmp_path / "stub", stub_libs["partial"])
    proc = run_host(host, fmu, _bare_env(), stop=0.004, step=0.001)
    assert proc.returncode == 1
    assert re.search(r"fmu_host: .*Stub\.so does not export fmi2DoStep", proc.stderr), proc.stderr


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda x: x.replace('name="u_N"', 'name="u_X"'), "no variable named u_N"),
        (
            lambda x: x.replace('name="y"', 'name="n2"').replace('"n"', '"y"'),
            "variable y is Integer, expected Real",
        ),
        (
            lambda x: x.replace('"u_P" causality="input"', '"u_P" causality="output"'),
            "variable u_P has causality output, expected input",
        ),
        (lambda x: x.replace('fmiVersion="2.0"', 'fmiVersion="3.0"'), "imports FMI 2.0 only"),
        (lambda x: x.replace("modelIdentifier='Stub'", ""), "no CoSimulation element"),
        (
            lambda x: x.replace('valueReference="20"', 'valueReference="-1"'),
            'bad valueReference "-1" of variable y',
        ),
        (
            lambda x: x.replace(' name="v" valueReference', ' name="v valueReference'),
            "malformed XML",
        ),
    ],
)
def test_host_rejects_a_bad_model_description(host, stub_libs, tmp_path, edit, message):
    fmu = make_stub_fmu(tmp_path / "stub", stub_libs["full"], edit(STUB_XML))
    proc = run_host(host, fmu, _bare_env(), stop=0.004, step=0.001)
    assert proc.returncode == 1
    assert message in proc.stderr, proc.stderr
    assert proc.stdout == ""


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["x", "i", "1"], "usage: "),
        (["x", "i", "one", "0.001"], 'STOP_TIME must be a finite number, got "one"'),
        (["x", "i", "1", "nan"], 'STEP must be a finite number, got "nan"'),
        (["x", "i", "1", "-0.001"], "must be positive"),
        (["x", "i", "1", "0.3"], "is not a whole multiple"),
    ],
)
def test_host_rejects_bad_arguments(host, args, message):
    proc = subprocess.run([str(host), *args], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert message in proc.stderr


def test_host_reports_a_missing_fmu_directory(host, tmp_path):
    proc = run_host(host, tmp_path / "nowhere", _bare_env())
    assert proc.returncode == 1
    assert f"fmu_host: FMU directory {tmp_path / 'nowhere'}: No such file" in proc.stderr


# --- pneumo_fmu.fmi.hostenv ----------------------------------------------------------------------


def test_host_environment_of_this_interpreter():
    import numpy

    env = hostenv.host_environment()
    assert set(env) == {"LD_PRELOAD", "PYTHONHOME", "PYTHONPATH"}
    lib = Path(env["LD_PRELOAD"])
    assert lib.is_file() and lib.name.startswith("libpython")
    assert env["PYTHONHOME"] == sys.base_prefix
    path = env["PYTHONPATH"].split(os.pathsep)
    for module in (numpy,):
        assert os.path.dirname(os.path.dirname(os.path.abspath(module.__file__))) in path


def test_env_lines_for_sh():
    lines = hostenv.env_lines("sh")
    assert lines == hostenv.env_lines()
    assert lines[0].startswith("# ")
    env = hostenv.host_environment()
    assert lines[1:] == [f"export {k}={shlex.quote(v)}" for k, v in env.items()]


def test_env_lines_for_windows_on_linux_is_refused():
    with pytest.raises(hostenv.HostEnvironmentError, match="cmd lines describe a Windows Python"):
        hostenv.env_lines("cmd")
    with pytest.raises(ValueError, match="unknown shell 'fish'"):
        hostenv.env_lines("fish")


def test_line_formats():
    settings = [("PATH", r"C:\Program Files\Python311", True), ("PYTHONHOME", "/a b/it's", False)]
    assert hostenv._format_lines(settings, "cmd") == [
        r'set "PATH=C:\Program Files\Python311;%PATH%"',
        """set "PYTHONHOME=/a b/it's\"""",
    ]
    assert hostenv._format_lines(settings, "powershell") == [
        r"$env:PATH = 'C:\Program Files\Python311' + ';' + $env:PATH",
        "$env:PYTHONHOME = '/a b/it''s'",
    ]
    assert hostenv._format_lines(settings, "sh") == [
        """export PATH='C:\\Program Files\\Python311'"${PATH:+:$PATH}\"""",
        """export PYTHONHOME='/a b/it'"'"'s'""",
    ]


def test_static_python_is_explained(tmp_path):
    config = {
        "Py_ENABLE_SHARED": 0,
        "LDLIBRARY": "libpython3.11.a",
        "VERSION": "3.11",
        "ABIFLAGS": "",
        "LIBDIR": str(tmp_path),
        "INSTSONAME": "libpython3.11.a",
    }
    with pytest.raises(hostenv.HostEnvironmentError, match=r"statically linked.*--enable-shared"):
        hostenv._find_libpython(config.get, str(tmp_path))
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "libpython3.11.so.1.0").write_bytes(b"")  # e.g. conda: shared lib beside
    assert hostenv._find_libpython(config.get, str(tmp_path)) == str(
        tmp_path / "lib" / "libpython3.11.so.1.0"
    )


def test_windows_dll_dir(tmp_path):
    with pytest.raises(hostenv.HostEnvironmentError, match="python3.dll and python311.dll"):
        hostenv._windows_dll_dir([tmp_path], (3, 11))
    (tmp_path / "python3.dll").write_bytes(b"")
    (tmp_path / "python311.dll").write_bytes(b"")
    assert hostenv._windows_dll_dir([tmp_path / "x", tmp_path], (3, 11)) == str(tmp_path)

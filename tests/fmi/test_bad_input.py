"""Bad input, clear failure, nothing lost: each FMU and the CLI."""

import math
import re
import zipfile

import numpy as np
import pytest
from conftest import copy_fmus

from pneumo_fmu.cli import main
from pneumo_fmu.engines.master import CoSimulationError, CoupledSystem, FmuInstance
from pneumo_fmu.model.config import SimulationConfig


def _fmu(fmu_dir, name):
    return fmu_dir / f"{name}.fmu"


@pytest.mark.parametrize(
    ("fmu", "var", "value"),
    [
        ("PneumaticPlant", "u_P", math.nan),
        ("PneumaticPlant", "u_N", math.inf),
        ("SlidingModeController", "y", math.nan),
        ("SlidingModeController", "dp_Pd", -math.inf),
    ],
)
def test_non_finite_input_refuses_the_step_and_keeps_the_state(fmu_dir, fmu, var, value):
    with FmuInstance(_fmu(fmu_dir, fmu), fmu) as inst:
        inst.initialize({}, 0.0, 1.0)
        outputs = [v.name for v in inst.md.modelVariables if v.causality == "output"]
        for k in range(20):
            inst.call_raw("doStep", k * 1e-3, 1e-3)
        before = inst.get(outputs)
        good = inst.call_raw("getFMUstate")
        inst.set({var: value})
        with pytest.raises(CoSimulationError, match=re.escape(
                f"{fmu}: fmi2DoStep at t = 0.02 s returned discard: {fmu}: input {var} = "
                f"{value!r} at t = 0.02 s is not finite; step refused, state kept")):
            io = inst.io([], [])
            io.do_step(0.02, 1e-3)
        assert inst.get(outputs) == before  # nothing lost
        # the last good state is retrievable and the instance goes on
        inst.call_raw("setFMUstate", good)
        inst.set({var: 0.0})
        inst.call_raw("doStep", 0.02, 1e-3)
        assert all(math.isfinite(x) for x in inst.get(outputs))
        inst.call_raw("freeFMUstate", good)


@pytest.mark.parametrize(
    ("fmu", "params", "message"),
    [
        ("PneumaticPlant", {"M": -1.0}, "parameter M = -1.0 is outside the allowed range "
         "[0.1, 10000]"),
        ("PneumaticPlant", {"k": 1.6}, "parameter k = 1.6 is outside the allowed range [1, 1.4]"),
        ("PneumaticPlant", {"p_s": 0.9e5}, "parameter p_s = 90000.0 is outside"),
        ("PneumaticPlant", {"y0": 0.4}, "parameter y0 = 0.4 is outside the allowed range "
         "[-0.25, 0.25]"),
        ("PneumaticPlant", {"valve_model": 7}, "parameter valve_model = 7 is not one of"),
        ("SlidingModeController", {"lambda": 0.0}, "parameter lambda = 0.0 is outside"),
        ("SlidingModeController", {"nominal.M": math.nan}, "parameter nominal.M = nan"),
        ("SlidingModeController", {"law": 6}, "parameter law = 6 is not one of 1 (twisting), "
         "2 (prescribed), 3 (continuous-twisting)"),
        ("ReferenceTrajectory", {"t_move": 0.0}, "parameter t_move = 0.0 is outside"),
    ],
)
def test_out_of_range_parameter_is_refused_at_initialisation(fmu_dir, fmu, params, message):
    inst = FmuInstance(_fmu(fmu_dir, fmu), f"{fmu}-bad")
    try:
        with pytest.raises(CoSimulationError, match=re.escape(
                f"{fmu}-bad: fmi2ExitInitializationMode returned fatal")) as err:
            inst.initialize(params, 0.0, 1.0)
        assert message in str(err.value)
        assert inst.fatal  # no further call, and not freed (pythonfmu released it already)
    finally:
        inst.close()


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
@pytest.mark.parametrize("fmu", ["PneumaticPlant", "SlidingModeController",
                                 "ReferenceTrajectory"])
def test_bad_step_size_is_an_error(fmu_dir, fmu, h):
    with FmuInstance(_fmu(fmu_dir, fmu), fmu) as inst:
        inst.initialize({}, 0.0, 1.0)
        with pytest.raises(CoSimulationError,
                           match=rf"{fmu}: communication step size {re.escape(repr(h))} s "
                                 r"must be finite and > 0"):
            inst.io([], []).do_step(0.0, h)
        inst.call_raw("doStep", 0.0, 1e-3)  # still alive


def test_voltage_out_of_range_is_saturated_and_reported_once(fmu_dir):
    with FmuInstance(_fmu(fmu_dir, "PneumaticPlant"), "sat") as inst, \
            FmuInstance(_fmu(fmu_dir, "PneumaticPlant"), "ref") as ref:
        inst.initialize({}, 0.0, 1.0)
        ref.initialize({}, 0.0, 1.0)
        for k in range(50):
            inst.set({"u_P": 25.0, "u_N": -3.0})
            ref.set({"u_P": 10.0, "u_N": -3.0})
            inst.call_raw("doStep", k * 1e-3, 1e-3)
            ref.call_raw("doStep", k * 1e-3, 1e-3)
        assert inst.get(["y", "p_P", "p_N"]) == ref.get(["y", "p_P", "p_N"])
        warnings = [m for s, m in inst.log if s == 1]
        assert len(warnings) == 1
        assert "input u_P = 25.0 V at t = 0.0 s is outside +/- 10 V: saturated" in warnings[0]


def test_other_step_sizes_follow_the_documented_handling(fmu_dir):
    """A controller stepped at 2 ms samples every 2 ms; the loop still tracks."""
    run = CoupledSystem(SimulationConfig(Ts=2e-3, stop_time=3.0), fmu_dir)
    with run:
        rows = run.run(1500)
    err = np.abs(rows[:, 1 + run.record.index("y")] - rows[:, 1 + run.record.index("y_d")])
    assert err.max() < 2e-3


@pytest.mark.slow
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_plant_against_an_end_stop_for_60_s_stays_bounded(fmu_dir, direction):
    with FmuInstance(_fmu(fmu_dir, "PneumaticPlant"), "stop") as inst:
        inst.initialize({}, 0.0, 60.0)
        inst.set({"u_P": 10.0 * direction, "u_N": -10.0 * direction})
        io = inst.io([], ["y", "v", "p_P", "p_N"])
        peak = settled = 0.0
        for k in range(6000):  # 60 s in 10 ms steps (the plant integrates in 0.1 ms sub-steps)
            io.do_step(k * 1e-2, 1e-2)
            y, v, p_P, p_N = io.outputs()
            assert all(math.isfinite(x) for x in (y, v, p_P, p_N))
            assert p_P > 0.0 and p_N > 0.0
            peak = max(peak, p_P, p_N)
            if k >= 100:
                settled = max(settled, p_P, p_N)
        assert y == pytest.approx(0.25 * direction) and v == 0.0
        # once stopped the pressures stay within (0, 1.01 p_s]; the impact itself compresses
        # the closing dead volume a little above p_s for a few ms (no cushioning)
        assert settled <= 1.01 * 7e5
        assert peak <= 1.05 * 7e5


def test_two_plant_instances_with_different_parameters_share_nothing(fmu_dir):
    params = {"a": {"M": 17.0, "seed": 1}, "b": {"M": 25.0, "F_c": 50.0, "seed": 2}}
    u = [(4.0 * math.sin(0.02 * k), -3.0 * math.cos(0.013 * k)) for k in range(300)]
    names = ["y", "v", "p_P", "p_N", "y_meas", "p_P_meas", "m_air"]
    path = _fmu(fmu_dir, "PneumaticPlant")

    def alone(key):
        with FmuInstance(path, f"alone-{key}") as inst:
            inst.initialize(params[key], 0.0, 1.0)
            out = []
            for k, (uP, uN) in enumerate(u):
                inst.set({"u_P": uP, "u_N": uN})
                inst.call_raw("doStep", k * 1e-3, 1e-3)
                out.append(inst.get(names))
            return out

    together = {"a": [], "b": []}
    with FmuInstance(path, "both-a") as a, FmuInstance(path, "both-b") as b:
        a.initialize(params["a"], 0.0, 1.0)
        b.initialize(params["b"], 0.0, 1.0)
        for k, (uP, uN) in enumerate(u):  # one master loop, interleaved
            for key, inst in (("a", a), ("b", b)):
                inst.set({"u_P": uP, "u_N": uN})
                inst.call_raw("doStep", k * 1e-3, 1e-3)
                together[key].append(inst.get(names))
    assert together["a"] == alone("a")
    assert together["b"] == alone("b")
    assert together["a"] != together["b"]


def _cli_error(capsys, args):
    status = main(args)
    err = capsys.readouterr().err
    assert status != 0
    assert err.count("\n") == 1 and err.startswith("pneumo-fmu: error: "), repr(err)
    assert "Traceback" not in err
    return err


def _rewrite_member(fmu, member, edit):
    with zipfile.ZipFile(fmu) as z:
        items = {i.filename: z.read(i.filename) for i in z.infolist()}
    items[member] = edit(items[member])
    with zipfile.ZipFile(fmu, "w") as z:
        for name, data in items.items():
            z.writestr(name, data)


@pytest.mark.slow
def test_cli_missing_fmu(fmu_dir, tmp_path, capsys):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "SlidingModeController.fmu").unlink()
    # simulate would rebuild a missing FMU: validate reports it, and the master refuses it
    junit = tmp_path / "junit.xml"
    assert main(["validate", "--fmu-dir", str(d), "--junit", str(junit)]) == 1
    assert "SlidingModeController.fmu: missing" in capsys.readouterr().out
    from lxml import etree

    suite = etree.parse(str(junit)).getroot().find("testsuite")
    assert suite.get("failures") == "1"
    failed = [(c.get("classname"), c.get("name")) for c in suite.iter("testcase")
              if c.find("failure") is not None]
    assert failed == [("fmu.validate_fmu", "SlidingModeController")]
    # the reference runs are reported as not run, not as passed
    assert {c.find("skipped").get("message") for c in suite.iter("testcase")
            if c.get("classname") == "reference"} == {"not run: the FMU checks failed"}


@pytest.mark.slow
@pytest.mark.parametrize(
    ("damage", "match"),
    [
        (lambda p: p.write_text("not a zip"), "is not a valid FMU"),
        (lambda p: _rewrite_member(p, "modelDescription.xml",
                                   lambda x: re.sub(rb'guid="[^"]+"', b'guid="{0000}"', x)),
         "declares GUID {0000} but its binary and resources were built as"),
        (lambda p: _rewrite_member(p, "modelDescription.xml",
                                   lambda x: x.replace(b'name="u_N"', b'name="u_Nx"')),
         "has no variable 'u_N'"),
    ],
)
def test_cli_corrupt_or_wrong_fmu_is_a_one_line_error(fmu_dir, tmp_path, capsys, damage, match):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    damage(d / "PneumaticPlant.fmu")
    from pneumo_fmu.engines.master import co_simulate

    with pytest.raises(CoSimulationError, match=re.escape(match)):
        co_simulate(SimulationConfig(stop_time=0.01), d)
    err = _cli_error(capsys, ["simulate", "--fmu-dir", str(d), "--stop-time", "0.01",
                              "--out", str(tmp_path / "r.csv")])
    assert "PneumaticPlant" in err and match in err
    assert not (tmp_path / "r.csv").exists()


def test_interrupted_write_leaves_no_file_that_looks_complete(tmp_path, monkeypatch):
    import fmpy.util

    from pneumo_fmu.engines.monolithic import simulate_reference
    from pneumo_fmu.results import write_csv

    data = simulate_reference(SimulationConfig(stop_time=0.05)).data
    target = tmp_path / "out.csv"

    def interrupted(filename, result, columns=None):
        with open(filename, "w") as f:
            f.write('"time","y"\n0.0,1.0\n')
        raise KeyboardInterrupt

    monkeypatch.setattr(fmpy.util, "write_csv", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_csv(target, data)
    assert list(tmp_path.iterdir()) == []  # neither a truncated out.csv nor a leftover part


@pytest.mark.slow
def test_interrupted_simulation_writes_nothing(fmu_dir, tmp_path, monkeypatch, capsys):
    import pneumo_fmu.engines.master as master

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(master.CoupledSystem, "run", interrupted)
    out = tmp_path / "r.csv"
    assert main(["simulate", "--fmu-dir", str(fmu_dir), "--out", str(out)]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert not out.exists()

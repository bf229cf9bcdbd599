"""The FMI 2.0 calling rules: a call the FMU cannot honour is refused with a message naming
the call and the state, never answered OK (docs/fmus.md, "Calling rules")."""

import json
import math
import re

import pytest

from pneumo_fmu.engines.master import CoSimulationError, FmuInstance
from pneumo_fmu.fmi.interface import TABLES


def _open(fmu_dir, name, tag):
    return FmuInstance(fmu_dir / f"{name}.fmu", f"{name}-{tag}", name)


def _vr(name, var):
    return [v.name for v in TABLES[name]].index(var)


def _fatal(inst, match, call, *args):
    with pytest.raises(CoSimulationError, match=match):
        inst.call_raw(call, *args)
    assert inst.fatal  # the master stops calling it (FMI 2.0) and does not free it


@pytest.mark.parametrize("name", list(TABLES))
def test_do_step_before_initialisation_is_refused_naming_the_state(fmu_dir, name):
    with _open(fmu_dir, name, "early") as inst:
        with pytest.raises(CoSimulationError, match=re.escape(
                "returned discard: " + name + ": fmi2DoStep called in state instantiated; "
                "allowed only after fmi2ExitInitializationMode")):
            inst.io([], []).do_step(0.0, 1e-3)
        inst.initialize({}, 0.0, 1.0)  # the refusal changed nothing: the instance goes on
        inst.call_raw("doStep", 0.0, 1e-3)


def test_do_step_after_terminate_is_refused(fmu_dir):
    with _open(fmu_dir, "PneumaticPlant", "late") as inst:
        inst.initialize({}, 0.0, 1.0)
        inst.call_raw("doStep", 0.0, 1e-3)
        inst.call_raw("terminate")
        inst._initialized = False  # terminated already: close() only frees it
        with pytest.raises(CoSimulationError, match="fmi2DoStep called in state terminated"):
            inst.io([], []).do_step(1e-3, 1e-3)


def test_enter_initialization_mode_mid_run_is_refused(fmu_dir):
    with _open(fmu_dir, "PneumaticPlant", "reinit") as inst:
        inst.initialize({}, 0.0, 1.0)
        inst.set({"u_P": 5.0})
        for k in range(20):
            inst.call_raw("doStep", k * 1e-3, 1e-3)
        _fatal(inst, "fmi2EnterInitializationMode called in state stepComplete; allowed only "
               "once, after fmi2Instantiate or fmi2Reset", "enterInitializationMode")


_SEED = _vr("PneumaticPlant", "seed")
_LAST = len(TABLES["PneumaticPlant"]) - 1


@pytest.mark.parametrize(
    ("call", "args", "match"),
    [
        ("setReal", ([_vr("PneumaticPlant", "y")], [0.1]),
         f"fmi2SetReal in state stepComplete refused: value reference {_vr('PneumaticPlant', 'y')} "
         "is output y \\(Real\\): an output cannot be set"),
        ("setReal", ([_vr("PneumaticPlant", "M")], [1e-6]),
         "fmi2SetReal in state stepComplete refused: value reference 0 is parameter M "
         "\\(Real\\): a fixed parameter can be set only before fmi2ExitInitializationMode"),
        ("setInteger", ([_vr("PneumaticPlant", "seed")], [3]),
         f"fmi2SetInteger in state stepComplete refused: value reference {_SEED} is parameter seed "
         "\\(Integer\\): a fixed parameter"),
        ("setReal", ([999], [1.0]),
         f"fmi2SetReal: no variable has value reference 999 \\(valid: 0 to {_LAST}\\)"),
        ("getReal", ([999],), "fmi2GetReal: no variable has value reference 999"),
        ("getReal", ([_vr("PneumaticPlant", "seed")],),
         f"fmi2GetReal: value reference {_SEED} is parameter seed \\(Integer\\), not a Real"),
        ("getInteger", ([_vr("PneumaticPlant", "M")],),
         "fmi2GetInteger: value reference 0 is parameter M \\(Real\\), not a Integer"),
        ("getBoolean", ([0],), "fmi2GetBoolean: value reference 0 is parameter M \\(Real\\), "
         "not a Boolean"),
    ],
)
def test_calls_on_the_wrong_variable_are_refused(fmu_dir, call, args, match):
    with _open(fmu_dir, "PneumaticPlant", "vr") as inst:
        inst.initialize({}, 0.0, 1.0)
        inst.call_raw("doStep", 0.0, 1e-3)
        _fatal(inst, match, call, *args)


def test_fixed_parameter_set_before_initialisation_is_taken(fmu_dir):
    with _open(fmu_dir, "PneumaticPlant", "ok") as inst:
        inst.call_raw("setupExperiment", None, 0.0, 1.0)
        inst.set({"M": 30.0})
        inst.call_raw("enterInitializationMode")
        inst.set({"F_c": 10.0})  # initialisation mode: still allowed
        inst.call_raw("exitInitializationMode")
        inst._initialized = True
        assert inst.get(["M", "F_c"]) == [30.0, 10.0]


def _controller_step(inst, k, **inputs):
    inst.set(inputs)
    inst.call_raw("doStep", k * 1e-3, 1e-3)
    return inst.get(["s1"])[0]


def test_tunable_gain_set_after_initialisation_is_applied_at_the_next_step(fmu_dir):
    with _open(fmu_dir, "SlidingModeController", "tune") as inst:
        inst.initialize({}, 0.0, 1.0)
        # s1 = lambda (y - y_d) + (v - v_d): 20 x 0.01 m, then 1e4 x 0.01 m
        assert _controller_step(inst, 0, y=0.01, y_d=0.0) == pytest.approx(0.2)
        inst.set({"lambda": 1e4})
        assert _controller_step(inst, 1) == pytest.approx(100.0)


@pytest.mark.parametrize(
    ("gains", "message"),
    [
        ({"lambda": -1.0}, "tunable parameter lambda = -1.0 is outside the allowed range"),
        ({"lambda_m": 200.0}, "tunable parameter lambda_M = 150.0 must exceed lambda_m = 200.0"),
        ({"C1": math.nan}, "tunable parameter C1 = nan is outside"),
    ],
)
def test_bad_tunable_gain_refuses_the_step_and_keeps_the_running_gains(fmu_dir, gains, message):
    with _open(fmu_dir, "SlidingModeController", "badtune") as inst:
        inst.initialize({}, 0.0, 1.0)
        assert _controller_step(inst, 0, y=0.01, y_d=0.0) == pytest.approx(0.2)
        inst.set(gains)
        for _ in range(2):  # refused until a valid value is set
            with pytest.raises(CoSimulationError, match=re.escape(message)):
                inst.io([], []).do_step(1e-3, 1e-3)
        inst.set({"lambda": 20.0, "lambda_m": 40.0, "C1": 1e5})
        assert _controller_step(inst, 1) == pytest.approx(0.2)


@pytest.mark.parametrize("t", [0.0, 5e-3, 1.0, math.nan, -math.inf])
def test_communication_point_out_of_sequence_is_refused(fmu_dir, t):
    with _open(fmu_dir, "PneumaticPlant", "time") as inst:
        inst.initialize({}, 0.0, 1.0)
        inst.set({"u_P": 4.0})
        for k in range(3):
            inst.call_raw("doStep", k * 1e-3, 1e-3)
        before = inst.get(["y", "p_P"])
        with pytest.raises(CoSimulationError, match=re.escape(
                f"communication point t = {t!r} s is not the previous one plus its step, "
                "0.003 s; step refused")):
            inst.io([], []).do_step(t, 1e-3)
        assert inst.get(["y", "p_P"]) == before
        inst.call_raw("doStep", 3e-3, 1e-3)  # the right point goes on


def test_communication_points_follow_a_restored_state(fmu_dir):
    with _open(fmu_dir, "PneumaticPlant", "rewind") as inst:
        inst.initialize({}, 0.0, 1.0)
        state = inst.call_raw("getFMUstate")
        for k in range(5):
            inst.call_raw("doStep", k * 1e-3, 1e-3)
        inst.call_raw("setFMUstate", state)
        inst.call_raw("doStep", 0.0, 1e-3)  # a restored state continues from its own time
        inst.call_raw("freeFMUstate", state)


@pytest.mark.parametrize("inputs", [{"y": 1e300, "p_P": 1e300}, {"v": 1e308}])
def test_finite_absurd_inputs_never_give_non_finite_outputs_with_status_ok(fmu_dir, inputs):
    outputs = [v.name for v in TABLES["SlidingModeController"] if v.causality == "output"]
    with _open(fmu_dir, "SlidingModeController", "absurd") as inst:
        inst.initialize({}, 0.0, 1.0)
        before = inst.get(outputs)
        good = inst.call_raw("getFMUstate")
        inst.set(inputs)
        with pytest.raises(CoSimulationError,
                           match=r"output \w+ became nan over the step from t = 0.0 s"):
            inst.io([], []).do_step(0.0, 1e-3)
        assert inst.get(outputs) == before  # the outputs stay the last good ones
        with pytest.raises(CoSimulationError, match="restore a saved state"):
            inst.io([], []).do_step(0.0, 1e-3)  # still refused: the state is not finite
        inst.call_raw("setFMUstate", good)
        inst.set({n: 0.0 for n in inputs})
        inst.call_raw("doStep", 0.0, 1e-3)
        assert all(math.isfinite(x) for x in inst.get(outputs))
        inst.call_raw("freeFMUstate", good)


@pytest.mark.parametrize("h", [10.5, 1e6, 1e15, 1e300])
def test_plant_step_above_the_documented_maximum_is_refused(fmu_dir, h):
    with _open(fmu_dir, "PneumaticPlant", "huge") as inst:
        inst.initialize({}, 0.0, None)
        inst.set({"u_P": 5.0})
        before = inst.get(["y", "p_P"])
        with pytest.raises(CoSimulationError, match=re.escape(
                f"plant step dt = {h!r} s is outside (0, 10] s")):
            inst.io([], []).do_step(0.0, h)
        assert inst.get(["y", "p_P"]) == before
        inst.call_raw("doStep", 0.0, 10.0)  # the maximum itself is integrated
        assert inst.get(["y"])[0] != before[0]


def _tampered(inst, edit):
    blob = inst.call_raw("serializeFMUstate", inst.call_raw("getFMUstate"))
    state = json.loads(bytes(blob).decode())
    edit(state)
    return inst.call_raw("deSerializeFMUstate", json.dumps(state).encode())


def _set_x(i, value):
    def edit(state):
        state["core"]["x"][i] = value
    return edit


def _set_value(name, value):
    def edit(state):
        state["values"][name] = value
    return edit


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (_set_x(0, 7.0), "state y = 7.0 is outside the allowed range [-0.25, 0.25]"),
        (_set_x(2, -5e5), "state p_P = -500000.0 is outside the allowed range (0, inf)"),
        (_set_x(4, -1e-3), "state m_air = -0.001 is outside"),
        (_set_x(1, math.nan), "its internal state holds a NaN or an infinity"),
        (_set_value("y", math.nan), "y = nan is not finite"),
        (_set_value("M", -1.0), "parameter M = -1.0 is outside the allowed range"),
        (lambda s: s["values"].pop("u_P"), "not a state of PneumaticPlant: it lacks u_P"),
        (lambda s: s.update(mode="running"), "unknown FMI state 'running'"),
    ],
)
def test_invalid_fmu_state_is_refused_on_restore_and_changes_nothing(fmu_dir, edit, match):
    with _open(fmu_dir, "PneumaticPlant", "restore") as inst:
        inst.initialize({}, 0.0, 1.0)
        inst.set({"u_P": 4.0})
        for k in range(10):
            inst.call_raw("doStep", k * 1e-3, 1e-3)
        bad = _tampered(inst, edit)
        _fatal(inst, "fmi2SetFMUstate refused, nothing changed: .*" + re.escape(match),
               "setFMUstate", bad)


def test_state_of_another_fmu_is_refused_naming_both(fmu_dir):
    with _open(fmu_dir, "ReferenceTrajectory", "other") as traj, \
            _open(fmu_dir, "PneumaticPlant", "target") as plant:
        traj.initialize({}, 0.0, 1.0)
        plant.initialize({}, 0.0, 1.0)
        blob = traj.call_raw("serializeFMUstate", traj.call_raw("getFMUstate"))
        state = plant.call_raw("deSerializeFMUstate", blob)
        _fatal(plant, "fmi2SetFMUstate refused, nothing changed: a state of "
               "'ReferenceTrajectory', not of PneumaticPlant", "setFMUstate", state)


def test_master_makes_no_call_to_an_instance_after_fatal(fmu_dir):
    with _open(fmu_dir, "PneumaticPlant", "dead") as inst:
        inst.initialize({}, 0.0, 1.0)
        _fatal(inst, "fmi2EnterInitializationMode called in state stepComplete",
               "enterInitializationMode")
        with pytest.raises(CoSimulationError, match="doStep not called: the instance "
                           "returned fatal earlier"):
            inst.call_raw("doStep", 0.0, 1e-3)

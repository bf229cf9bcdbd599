"""A restored FMU state is checked whole before anything changes: every key known, of its type,
in its range, finite, the outputs inside their declared range and matching the internal state;
a refused one changes nothing and the message names the key (docs/fmus.md, "FMU state")."""

import copy
import json
import re

import pytest

from fmu_src.PneumaticPlant import PneumaticPlant
from fmu_src.PneumaticServo import PneumaticServo
from fmu_src.SlidingModeController import SlidingModeController
from pneumo_fmu.engines.master import CoSimulationError, FmuInstance
from pneumo_fmu.fmi.interface import FMI3_DIR


def _running(cls, steps=5, **params):
    slave = cls(instance_name="restore")
    slave.setup_experiment(0.0, 1.0)
    for name, value in params.items():
        slave.set_value(name, value)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    for k in range(steps):
        assert slave.do_step(k * 1e-3, 1e-3)
    return slave


def _snapshot(slave):
    """Everything the FMU state holds, and the library object's own parameters."""
    return json.dumps(slave._get_fmu_state(), sort_keys=True)


def _values(**changes):
    def edit(state):
        state["values"].update(changes)
    return edit


def _keys(**changes):
    def edit(state):
        state.update(changes)
    return edit


EDITS = [
    # the values are taken only once everything else is checked: M = 20 is never half applied
    (lambda s: s["values"].update(M=20.0) or s.update(reported=5),
     "reported = 5 is not a list of warning keys (texts)"),
    (_keys(reported=["u_P", 3]), "reported = ['u_P', 3] is not a list of warning keys"),
    (_keys(failure=42), "failure = 42 is neither null nor a text"),
    (_keys(retune="yes"), "retune = 'yes' is not true or false"),
    (_keys(retune=True), "retune = True, but PneumaticPlant has no tunable parameter"),
    (_keys(t_next=1e300), "t_next = 1e+300 s does not match the internal state's time, "
     "0.005 s"),
    (_keys(t_next=-1.0), "t_next = -1.0 s is before start_time = 0.0 s"),
    (_keys(t_next=5.0), "t_next = 5.0 s does not match the internal state's time, 0.005 s"),
    (_keys(t_next=None), "t_next = None: FMI state stepComplete needs the next "
     "communication point"),
    (_keys(start_time=-1e300), "t_next = 0.005 s does not match the internal state's time, "
     "-1e+300 s"),
    (_keys(start_time="0"), "start_time = '0' is not a finite time"),
    (_keys(extra=1, more=2), "it has unknown keys 'extra', 'more'"),
    (_keys(fmu=3), "a state of 3, not of PneumaticPlant"),
    (_values(y=5.0), "output y = 5.0 is outside its declared range [-1.0, 1.0]"),
    (_values(y=0.2), "output y = 0.2 does not match the internal state, -0.1249999"),
    (_values(p_P_meas=1.0), "output p_P_meas = 1.0 does not match the internal state"),
    (_values(m_air=-1.0), "output m_air = -1.0 is outside its declared range [0.0, inf]"),
    (_values(M=-1.0), "parameter M = -1.0 is outside the allowed range"),  # the library's
]


@pytest.mark.parametrize(("edit", "match"), EDITS)
def test_a_refused_restore_names_the_key_and_changes_nothing(edit, match):
    slave = _running(PneumaticPlant, M=11.0)
    state = slave._get_fmu_state()
    for k in range(5, 8):  # the instance moves on, then the edited state is offered
        slave.do_step(k * 1e-3, 1e-3)
    before = _snapshot(slave)
    bad = copy.deepcopy(state)
    edit(bad)
    with pytest.raises(ValueError, match=re.escape(
            "PneumaticPlant: fmi2SetFMUstate refused, nothing changed: " + match)):
        slave._set_fmu_state(bad)
    assert _snapshot(slave) == before
    assert slave.M == 11.0 and slave.core.bench.M == 11.0
    slave._set_fmu_state(state)  # the state as saved is taken, and the run goes on
    assert slave.do_step(5e-3, 1e-3)


def test_a_state_before_initialisation_has_no_next_communication_point():
    slave = PneumaticPlant(instance_name="early")
    state = slave._get_fmu_state()
    assert state["t_next"] is None and state["mode"] == "instantiated"
    with pytest.raises(ValueError, match=re.escape(
            "t_next = 0.5 s: FMI state instantiated has no communication point yet")):
        slave._set_fmu_state({**state, "t_next": 0.5})
    slave._set_fmu_state(state)


def test_a_tunable_retune_flag_is_taken_where_there_are_tunable_parameters():
    slave = _running(SlidingModeController)
    slave._set_fmu_state({**slave._get_fmu_state(), "retune": True})
    assert slave._retune_pending and slave.do_step(5e-3, 1e-3)


def test_a_library_refusing_half_way_leaves_its_object_as_it_was():
    # the closed loop restores its step count, its reference, the plant, then the
    # controller: a controller state of the wrong size is found last
    slave = _running(PneumaticServo)
    state = slave._get_fmu_state()
    for k in range(5, 8):
        slave.do_step(k * 1e-3, 1e-3)
    before = _snapshot(slave)
    bad = copy.deepcopy(state)
    bad["core"]["ctrl"]["outputs"] = [0.0]
    with pytest.raises(ValueError, match="refused, nothing changed: controller state: wrong "
                       "number of outputs"):
        slave._set_fmu_state(bad)
    assert _snapshot(slave) == before
    assert slave.do_step(8e-3, 1e-3)


def _tampered(inst, fmi, edit):
    calls = (("serializeFMUstate", "getFMUstate", "deSerializeFMUstate") if fmi == 2
             else ("serializeFMUState", "getFMUState", "deserializeFMUState"))
    blob = inst.call_raw(calls[0], inst.call_raw(calls[1]))
    state = json.loads(bytes(blob).decode())
    edit(state)
    return inst.call_raw(calls[2], json.dumps(state).encode())


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize(("edit", "match"), [
    (_keys(reported=5), "reported = 5 is not a list"),
    (_keys(failure=42), "failure = 42 is neither null nor a text"),
    (_keys(retune="yes"), "retune = 'yes' is not true or false"),
    (_keys(t_next=1e300), "t_next = 1e+300 s does not match the internal state's time"),
    (_values(y=5.0), "output y = 5.0 is outside its declared range [-1.0, 1.0]"),
])
def test_an_edited_serialised_state_is_refused_by_the_fmu(fmu_dir, fmi3_root, fmi, edit,
                                                           match):
    path = (fmu_dir if fmi == 2 else fmi3_root / FMI3_DIR) / "PneumaticPlant.fmu"
    set_state = "setFMUstate" if fmi == 2 else "setFMUState"
    with FmuInstance(path, f"edited-{fmi}", fmi=fmi) as inst:
        inst.initialize({}, 0.0, 1.0)
        inst.set({"u_P": 4.0})
        for k in range(5):
            inst.call_raw("doStep", k * 1e-3, 1e-3)
        bad = _tampered(inst, fmi, edit)
        with pytest.raises(CoSimulationError, match=re.escape(
                f"fmi{fmi}SetFMU{'state' if fmi == 2 else 'State'} refused, nothing changed: "
                + match)):
            inst.call_raw(set_state, bad)
        assert inst.fatal

"""The slaves' whole-list get_real / set_real fast paths against the per-variable ones."""

import math

import pytest

from fmu_src.SlidingModeController import SlidingModeController


@pytest.fixture
def slave():
    s = SlidingModeController(instance_name="fast")
    s.setup_experiment(0.0, 1.0)
    s.enter_initialization_mode()  # the FMI 2.0 calling sequence (fmi/slave.py checks it)
    s.exit_initialization_mode()
    return s


def _vrs(causality):
    return [i for i, v in enumerate(SlidingModeController.VARIABLES)
            if v.causality == causality]


def test_repeated_lists_give_what_each_variable_holds(slave):
    ins, outs = _vrs("input"), _vrs("output")
    for k in range(3):  # the first call is generic, the next ones take the cached paths
        values = [0.1 * k + i for i in range(len(ins))]
        slave.set_real(list(ins), values)
        assert [slave.value(SlidingModeController.VARIABLES[vr].name) for vr in ins] == values
        slave.do_step(k * 1e-3, 1e-3)
        got = slave.get_real(list(outs))
        assert type(got) is list
        assert got == [slave.value(SlidingModeController.VARIABLES[vr].name) for vr in outs]
    # another list in between, then the whole one again
    slave.set_real([ins[2]], [7.0])
    assert slave.value("p_P") == 7.0 and slave.get_real([outs[0]]) == [slave.u_P]
    slave.set_real(list(ins), [1.0] * len(ins))
    assert slave.p_P == 1.0 and slave.get_real(list(outs))[0] == slave.u_P


def test_fast_set_still_flags_non_finite_inputs_and_checks_lengths(slave):
    ins = _vrs("input")
    slave.set_real(list(ins), [0.0] * len(ins))
    slave.set_real(list(ins), [0.0] * len(ins))
    assert not slave._check_inputs or slave.do_step(0.0, 1e-3)
    values = [0.0] * len(ins)
    values[0] = math.nan
    slave.set_real(list(ins), values)  # the cached path
    assert slave._check_inputs and slave.do_step(0.0, 1e-3) is False
    with pytest.raises(ValueError, match=r"fmi2SetReal: \d+ value references but 1 values"):
        slave.set_real(list(ins), [0.0])

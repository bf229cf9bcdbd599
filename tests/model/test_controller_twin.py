"""The compiled twin of the controller step against its Python definition, bit for bit."""

import math
import random

import numpy as np
import pytest

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model import control
from pneumo_fmu.model.config import SimulationConfig
from pneumo_fmu.model.control import SlidingModeController

needs_twin = pytest.mark.skipif(control._controlc is None,
                                reason="the compiled twin _controlc was not built")


def _bits(values):
    return [float(v).hex() for v in values]  # tells -0.0 from 0.0, and every NaN apart


def _pair(**options):
    twin = SlidingModeController(**options)
    python = SlidingModeController(**options)
    python.native = None
    return twin, python


@needs_twin
@pytest.mark.parametrize("law", ["twisting", "prescribed"])
@pytest.mark.parametrize("accel", ["differentiate", "model"])
@pytest.mark.parametrize(("plant", "scenario"), [("realistic", "tracking"),
                                                 ("ideal", "convergence")])
def test_reference_runs_are_identical_with_and_without_the_twin(monkeypatch, law, accel, plant,
                                                                scenario):
    config = SimulationConfig(law=law, accel=accel, plant=plant, scenario=scenario,
                              stop_time=2.0)
    assert config.make_controller(config.controller_model()).native is not None
    twin = simulate_reference(config).data
    monkeypatch.setattr(control.controller, "_controlc", None)
    python = simulate_reference(config).data
    for name in twin.dtype.names:
        np.testing.assert_array_equal(twin[name].view(np.uint64), python[name].view(np.uint64),
                                      err_msg=name)
    assert np.ptp(twin["u_P"]) > 0


@needs_twin
@pytest.mark.parametrize("law", ["twisting", "prescribed"])
@pytest.mark.parametrize("accel", ["differentiate", "model"])
def test_every_output_and_state_bit_for_bit_on_random_and_edge_samples(law, accel):
    twin, python = _pair(law=law, accel=accel)
    rng = random.Random(13)
    edges = [0.0, -0.0, 1e-300, -1e-300, 5e-324]
    for k in range(3000):
        meas = (rng.uniform(-0.25, 0.25), rng.gauss(0.0, 0.5), rng.uniform(1e5, 7e5),
                rng.uniform(1e5, 7e5))
        ref = tuple(rng.gauss(0.0, 1.0) for _ in range(4)) + (rng.uniform(1e5, 7e5),
                                                              rng.gauss(0.0, 1e5))
        if k % 7 == 0:  # s1 = 0, s2 = 0 and s1' = 0 exactly, signed zeros
            ref = (meas[0], meas[1], ref[2], ref[3], meas[2], ref[5])
            meas = (meas[0], meas[1], meas[2], rng.choice(edges) + meas[3])
        dt = None if k % 3 else rng.choice([1e-3, 2e-3, 5e-4])
        out_twin = twin.step(meas, ref, dt)
        out_python = python.step(meas, ref, dt)
        assert _bits(out_twin) == _bits(out_python), k
        t, p = twin.accel_estimator, python.accel_estimator
        assert _bits((t.v_prev, t.a_est)) == _bits((p.v_prev, p.a_est)), k
        assert t.started is p.started
    assert twin.get_state() == python.get_state()


@pytest.mark.parametrize("options", [
    {"discretization": "implicit"},
    {"pressure_law": "super-twisting"},
    {"equivalent_control": True},
    {"differentiator": "levant"},
])
def test_options_beyond_the_twin_run_the_python_definition(options):
    assert SlidingModeController(**options).native is None


@needs_twin
def test_the_twin_declines_what_python_would_compute_otherwise():
    twin, python = _pair()
    ref = (0.0, 0.0, 0.0, 0.0, 3e5, 0.0)
    # not floats (ints, NumPy scalars): declined, and the step runs in Python
    assert control._controlc.step(twin.native, (0, 0, 300000, 200000), ref, 1e-3, 0.0, 0.0,
                                  False) is None
    meas = tuple(np.float64(x) for x in (0.01, 0.0, 3.1e5, 2.5e5))
    assert _bits(twin.step(meas, ref)) == _bits(python.step(meas, ref))
    # a zero time step after the first sample: Python divides by zero, so does the twin's
    # caller (the twin declines and the Python definition raises)
    plain = tuple(float(x) for x in meas)
    twin, python = _pair()
    assert _bits(twin.step(plain, ref)) == _bits(python.step(plain, ref))
    with pytest.raises(ZeroDivisionError):
        python.step(plain, ref, 0.0)
    with pytest.raises(ZeroDivisionError):
        twin.step(plain, ref, 0.0)


def test_forcing_python_gives_a_working_controller():
    ctrl = SlidingModeController()
    ctrl.native = None
    u = ctrl.step((0.0, 0.0, 3e5, 2.5e5), (0.01, 0.0, 0.0, 0.0, 3e5, 0.0))
    assert all(math.isfinite(x) for x in u)


def test_one_place_decides_which_presets_the_twin_runs():
    from pneumo_fmu.model.config import preset_config

    def controller(name):
        config = preset_config(name)
        return config.make_controller(config.controller_model())

    assert control.twin_refusal(controller("paper"), options_only=True) is None
    for name in ("low-chattering", "continuous"):
        assert "the twin has" in control.twin_refusal(controller(name))
        assert controller(name).native is None


@needs_twin
def test_a_request_for_the_twin_where_it_cannot_run_is_refused():
    assert SlidingModeController(compiled=True).native is not None
    assert SlidingModeController(compiled=False).native is None
    with pytest.raises(ValueError, match="compiled=True: .* 'super-twisting'"):
        SlidingModeController(pressure_law="super-twisting", compiled=True)
    ctrl = SlidingModeController(compiled=True)
    with pytest.raises(ValueError, match="compiled=True: .* allocate"):
        ctrl.set_gains(ctrl.gains.replace(allocate=1.0))
    assert ctrl.native is not None and not ctrl.gains.allocate
    with pytest.raises(ValueError, match="compiled"):
        SlidingModeController(compiled=1)

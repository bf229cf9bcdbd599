import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pneumo_fmu.model.config import SimulationConfig
from pneumo_fmu.model.params import BenchParameters, SensorParameters, effects_for
from pneumo_fmu.model.plant import Plant, SensorChain, equilibrium_p_N, integrate, rhs
from pneumo_fmu.model.reference import reference

BENCH = BenchParameters()


def _recorded_inputs(fidelity, stop_time=1.6):
    """Closed-loop inputs and states of a tracking run (the start of the upward move)."""
    cfg = SimulationConfig(plant=fidelity, stop_time=stop_time)
    model = cfg.controller_model()
    plant = cfg.make_plant(valve_model=model.valve if fidelity == "ideal" else None)
    ctrl = cfg.make_controller(model)
    tp = cfg.trajectory_params()
    xs, us = [], []
    for k in range(cfg.n_steps):
        u = ctrl.step(plant.measured, reference(k * cfg.Ts, tp))
        xs.append(list(plant.x))
        us.append(u[:2])
        plant.step(u[0], u[1], cfg.Ts)
    return plant.const, xs, us


@pytest.mark.slow
@pytest.mark.parametrize("fidelity", ["realistic", "ideal"])
def test_fixed_step_integration_matches_radau(fidelity):
    c, xs, us = _recorded_inputs(fidelity)
    k0, n, dt = 1400, 120, 1e-3
    x_ref = np.array(xs[k0], dtype=float)
    if not c.inv_tau:
        x_ref[5], x_ref[6] = us[k0]
    if not c.w_v:
        x_ref[7] = x_ref[1]
    x_fix = list(x_ref)
    ref, fix = [x_ref.copy()], [list(x_fix)]
    for k in range(k0, k0 + n):
        u_P, u_N = us[k]
        sol = solve_ivp(
            lambda t, x, u_P=u_P, u_N=u_N: rhs(x, u_P, u_N, c),
            (0.0, dt), x_ref, method="Radau", rtol=1e-10,
            atol=1e-12 * np.maximum(1.0, np.abs(x_ref)),
        )
        assert sol.success
        x_ref = sol.y[:, -1]
        if not c.w_v:
            x_ref[7] = x_ref[1]
        ref.append(x_ref.copy())
        x_fix = integrate(x_fix, u_P, u_N, dt, c)
        fix.append(list(x_fix))
    ref, fix = np.array(ref), np.array(fix)
    # y, v, p_P, p_N, m_air, and the velocity filter where there is one
    cols = [0, 1, 2, 3, 4] + ([7] if c.w_v else [])
    rel = np.abs(fix[:, cols] - ref[:, cols]).max(axis=0) / np.abs(ref[:, cols]).max(axis=0)
    assert rel.max() < 1e-6, rel


def test_equilibrium_pressures_hold_the_piston_at_rest():
    effects, _ = effects_for("realistic")
    p_P = 3.5e5
    plant = Plant(BENCH, effects, SensorParameters(), (0.0, 0.0, p_P, equilibrium_p_N(p_P, BENCH)))
    assert rhs(plant.x, 0.0, 0.0, plant.const)[1] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("fidelity", ["realistic", "ideal"])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_end_stops_hold_and_pressures_stay_physical(fidelity, direction):
    effects, sensors = effects_for(fidelity)
    plant = Plant(BENCH, effects, sensors)
    for k in range(3000):  # 3 s driven hard towards one end
        x = plant.step(10.0 * direction, -10.0 * direction, 1e-3)
        assert all(math.isfinite(v) for v in x)
        assert abs(x[0]) <= BENCH.l / 2
        # the piston's impact on the stop compresses the closing chamber above p_s for a
        # few ms (physics, not the valve); once stopped, the supply never fills above p_s
        bound = 1.2 * BENCH.p_s if k < 1000 else 1.001 * BENCH.p_s
        assert 0.0 < x[2] <= bound and 0.0 < x[3] <= bound
    assert x[0] == pytest.approx(direction * BENCH.l / 2)
    assert x[1] == 0.0


def test_velocity_does_not_push_through_the_stop():
    effects, sensors = effects_for("ideal")
    plant = Plant(BENCH, effects, sensors, (0.249, 0.5, 6e5, 1.5e5))
    plant.step(10.0, -10.0, 1e-2)
    assert plant.x[0] == BENCH.l / 2 and plant.x[1] == 0.0


def test_sensor_chain_is_seeded_and_reproducible():
    effects, sensors = effects_for("realistic")
    runs = []
    for _ in range(2):
        plant = Plant(BENCH, effects, sensors)
        runs.append([plant.step(1.0, -1.0, 1e-3) and plant.measured for _ in range(50)])
    assert runs[0] == runs[1]
    other = Plant(BENCH, effects, SensorParameters(seed=7))
    other.step(1.0, -1.0, 1e-3)
    assert other.measured != runs[0][0]


def test_sensor_quantisation_and_noise_level():
    effects, _ = effects_for("realistic")
    sensors = SensorParameters()
    plant = Plant(BENCH, effects, sensors)
    samples = []
    for _ in range(2000):
        plant.chain.measure(plant.x)
        samples.append(plant.chain.measure(plant.x))
    y = np.array([s[0] for s in samples])
    p = np.array([s[2] for s in samples])
    lsb_y = BENCH.l / 2**16
    assert np.allclose((y + BENCH.l / 2) / lsb_y, np.round((y + BENCH.l / 2) / lsb_y))
    assert np.std(y) == pytest.approx(10e-6, rel=0.15)
    assert np.std(p) == pytest.approx(500.0, rel=0.15)


def test_state_round_trip_restores_the_noise_sequence():
    plant = Plant()
    for _ in range(10):
        plant.step(2.0, -2.0, 1e-3)
    saved = plant.get_state()
    first = [plant.step(2.0, -2.0, 1e-3) and plant.measured for _ in range(10)]
    plant.set_state(saved)
    again = [plant.step(2.0, -2.0, 1e-3) and plant.measured for _ in range(10)]
    assert first == again


def _noise_of(chain, n):
    """The next n rows of noise of a chain without converters, measuring a zero state."""
    return [chain.measure([0.0] * 8) for _ in range(n)]


def test_noise_drawn_in_chunks_is_the_sequence_of_whole_blocks():
    sensors = SensorParameters(adc_bits=0, seed=3)
    gen = np.random.Generator(np.random.PCG64(3))
    scale = np.array((sensors.sigma_y, sensors.sigma_v, sensors.sigma_p, sensors.sigma_p))
    n = 2 * SensorChain.BLOCK + 100  # across chunks and blocks
    whole = [tuple(row) for _ in range(3)
             for row in (gen.standard_normal((SensorChain.BLOCK, 4)) * scale).tolist()][:n]
    chain = SensorChain(sensors, BENCH.l)
    assert _noise_of(chain, n) == whole
    assert len(chain._block) == SensorChain.CHUNK  # of the third block, only its first chunk
    chain.reset()
    assert _noise_of(chain, 10) == whole[:10]


@pytest.mark.parametrize("done", [0, 1, SensorChain.CHUNK - 1, SensorChain.CHUNK, 300,
                                  SensorChain.BLOCK - 1, SensorChain.BLOCK,
                                  SensorChain.BLOCK + 5])
def test_noise_state_restores_the_sequence_anywhere_in_a_block(done):
    sensors = SensorParameters(adc_bits=0)
    chain = SensorChain(sensors, BENCH.l)
    _noise_of(chain, done)
    saved = chain.get_state()
    ahead = _noise_of(chain, 600)
    other = SensorChain(sensors, BENCH.l)
    other.set_state(saved)
    assert _noise_of(other, 600) == ahead


def test_bad_initial_state_is_refused():
    with pytest.raises(ValueError, match=r"parameter y0 = 0.3 .*\[-0.25, 0.25\]"):
        Plant(x0=(0.3, 0.0, 3e5, 3e5))


@pytest.mark.parametrize("fidelity", ["realistic", "ideal"])
def test_compiled_integrator_is_bit_identical_to_the_python_definition(fidelity):
    from pneumo_fmu.model import plant as plant_module

    if plant_module._plantc is None:
        pytest.skip("the compiled integrator was not built (no C compiler at install time)")
    c, xs, us = _recorded_inputs(fidelity, stop_time=0.6)
    rng = np.random.default_rng(3)
    extreme = [tuple(rng.uniform(-15.0, 15.0, 2)) for _ in range(200)]
    x = xs[0]
    for k, (u_P, u_N) in enumerate(list(us) + extreme):
        x0 = xs[k] if k < len(xs) else x
        fast = integrate(x0, u_P, u_N, 1e-3, c)
        slow = plant_module.integrate_python(x0, u_P, u_N, 1e-3, c)
        assert fast == slow, k
        x = fast

"""The plant at the edges of every accepted parameter range against scipy's Radau.

Each parameter of the bench, of the plant effects and of the sensing chain's filter is set
to each end of its accepted range (``params.BENCH_RANGES``, ``EFFECT_RANGES``,
``SENSOR_RANGES``), the others at their defaults; the plant is integrated over 30 ms with
its valves closed and with its valves driven, by :class:`Plant` (fixed-step RK4, sub-step
from :func:`substep`) and by scipy's Radau on the model's definition :func:`rhs`.
"""

import math

import numpy as np
import pytest

from pneumo_fmu.model.params import (
    BENCH_RANGES,
    EFFECT_RANGES,
    SENSOR_RANGES,
    BenchParameters,
    RealisticEffects,
    SensorParameters,
)
from pneumo_fmu.model.plant import Plant, rhs

scipy_integrate = pytest.importorskip("scipy.integrate")

DT = 1e-3
STEPS = 30


def _edges(ranges):
    for name, (low, high, low_open, high_open) in ranges.items():
        yield name, "low", (low * 1.001 + 1e-3 if low == 0 else low * 1.001) if low_open else low
        yield name, "high", (high * (1 - 1e-3)) if high_open else high


CASES = (
    [("bench", n, e, v) for n, e, v in _edges(BENCH_RANGES) if n != "p_s"]
    + [("bench", "p_s", "low", 1.013e5 * 1.05), ("bench", "p_s", "high", 1e7)]
    + [("effects", n, e, v) for n, e, v in _edges(EFFECT_RANGES)]
    + [("sensors", "f_v", e, v) for n, e, v in _edges(SENSOR_RANGES) if n == "f_v"]
)


def _plant(group, name, value):
    bench, effects, sensors = BenchParameters(), RealisticEffects(), SensorParameters()
    if group == "bench":
        bench = bench.replace(**{name: value})
    elif group == "effects":
        effects = effects.replace(**{name: value})
    else:
        sensors = sensors.replace(**{name: value})
    p0 = bench.p_atm + 0.5 * (bench.p_s - bench.p_atm)  # between exhaust and supply
    return Plant(bench, effects, sensors, (0.0, 0.0, p0, p0))


@pytest.mark.slow
@pytest.mark.parametrize("drive", [0.0, 0.3], ids=["closed", "driven"])
@pytest.mark.parametrize(("group", "name", "edge", "value"), CASES,
                         ids=[f"{n}-{e}" for _, n, e, _ in CASES])
def test_plant_matches_radau_at_the_edges_of_every_accepted_range(group, name, edge, value,
                                                                  drive):
    plant = _plant(group, name, value)
    bench = plant.bench
    u_P, u_N = drive * bench.u_max, -drive * bench.u_max
    x0 = list(plant.x)
    ours = [list(plant.x)]
    for _ in range(STEPS):
        ours.append(list(plant.step(u_P, u_N, DT)))
    ours = np.array(ours)
    half = bench.l / 2
    # compare while the piston is clear of the end stops (the definition rhs has no stops)
    free = np.flatnonzero(np.abs(ours[:, 0]) > 0.5 * half)
    n = STEPS + 1 if free.size == 0 else int(free[0])
    assert n >= 4, "the piston reaches an end stop at once: the case compares nothing"
    t_eval = np.arange(n) * DT
    sol = scipy_integrate.solve_ivp(lambda t, x: rhs(x, u_P, u_N, plant.const),
                                    (0.0, t_eval[-1]), x0, method="Radau", t_eval=t_eval,
                                    rtol=1e-10, atol=1e-14 * np.maximum(np.abs(x0), 1.0))
    assert sol.success, sol.message
    ref = sol.y.T
    ours = ours[:n]
    for i, (what, atol) in enumerate([("y", 1e-7 * bench.l), ("v", 1e-7), ("p_P", 1e-6 * bench.p_s),
                                      ("p_N", 1e-6 * bench.p_s), ("m_air", 1e-12)]):
        scale = float(np.max(np.abs(ref[:, i] - ref[0, i]))) if i != 2 and i != 3 else bench.p_s
        err = float(np.max(np.abs(ours[:, i] - ref[:, i])))
        assert err <= 1e-3 * scale + atol, f"{what}: error {err:.3g} against a scale {scale:.3g}"
    # physical: pressures positive (a moving piston may compress a chamber above the
    # supply: no cushioning), air drawn never decreasing while no chamber is above the
    # supply (only then can air flow back into the supply line)
    assert np.all(ours[:, 2:4] > 0) and math.isfinite(float(np.sum(ours)))
    below = np.all(ours[:, 2:4] <= bench.p_s, axis=1)
    steps = below[:-1] & below[1:]
    assert np.all(np.diff(ours[:, 4])[steps] >= -1e-15 * max(1e-9, float(np.max(ours[:, 4]))))


@pytest.mark.parametrize(("make", "match"), [
    (lambda: BenchParameters(M=0.05), r"parameter M = 0.05 is outside the allowed range \[0.1"),
    (lambda: BenchParameters(V_DP=1e-12), r"parameter V_DP = 1e-12 is outside the allowed range"),
    (lambda: BenchParameters(V_DN=1e-7), r"parameter V_DN = 1e-07 is outside"),
    (lambda: BenchParameters(p_s=1e12), r"parameter p_s = 1000000000000.0 is outside the "
     r"allowed range \(101300, 1e\+07\]"),
    (lambda: BenchParameters(T=1e-300), r"parameter T = 1e-300 is outside the allowed range "
     r"\[200, 400\]"),
    (lambda: BenchParameters(b_cr=0.9999999), r"parameter b_cr = 0.9999999 is outside the "
     r"allowed range \(0, 0.9\]"),
    (lambda: RealisticEffects(tau_spool=2.0), r"parameter tau_spool = 2.0 is outside the "
     r"allowed range \[0, 1\]"),
    (lambda: SensorParameters(f_v=2e6), r"parameter f_v = 2000000.0 is outside the allowed "
     r"range \[0, 10000\]"),
    (lambda: Plant(x0=(0.0, 0.0, 2e7, 3e5)), r"parameter p_P0 = 20000000.0 is outside the "
     r"allowed range \(0, 700000\]"),
    (lambda: Plant(BenchParameters(p_s=1.013e5 + 10)), r"parameter p_P0 = 300000.0 is outside "
     r"the allowed range \(0, 101310\]"),
])
def test_values_where_the_physics_went_silently_wrong_are_refused(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_t_move_too_short_is_refused_naming_it():
    from pneumo_fmu.model.reference import TrajectoryParameters

    with pytest.raises(ValueError, match=r"parameter t_move = 1e-300 is outside the allowed "
                       r"range \[0.001, 1e\+06\]"):
        TrajectoryParameters(t_move=1e-300)


@pytest.mark.parametrize(("effects", "bench", "mode"), [
    ({"F_c": 1e4, "v_c": 1e-6}, {}, "friction"),
    ({"F_c": 0.0}, {"M": 0.1, "S_P": 1.0, "S_N": 1.0, "V_DP": 1e-6, "V_DN": 1e-6,
                    "p_s": 1e7}, "pneumatic spring"),
])
def test_a_combination_too_stiff_to_integrate_is_refused(effects, bench, mode):
    with pytest.raises(ValueError, match=rf"the plant's {mode} mode, .* 1/s, is too stiff to "
                       r"integrate \(sub-steps below 1e-07 s\): change"):
        Plant(BenchParameters(**bench), RealisticEffects(**effects), x0=(0.0, 0.0, 3e5, 3e5))


def test_the_paper_bench_keeps_its_sub_step():
    from pneumo_fmu.model.params import IDEAL_EFFECTS, IDEAL_SENSORS
    from pneumo_fmu.model.plant import H_MAX, substep

    assert substep(BenchParameters(), RealisticEffects(), SensorParameters()) == H_MAX
    assert substep(BenchParameters(), IDEAL_EFFECTS, IDEAL_SENSORS) == H_MAX


def test_cli_refuses_a_supply_below_the_initial_pressure(capsys):
    from pneumo_fmu.cli import main

    assert main(["simulate", "--engine", "reference", "--stop-time", "0.01",
                 "--plant-param", "p_s=101310"]) == 1
    err = capsys.readouterr().err
    assert "parameter p_P0 = 300000.0 is outside the allowed range (0, 101310]" in err

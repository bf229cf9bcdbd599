"""The bench's lumped line against the same line cut into segments
(:mod:`pneumo_fmu.studies.line_wave`, docs/notes/2026-12-18-line-delay.md)."""

import pytest

from pneumo_fmu.studies.line_wave import (
    Distributed,
    check_n1,
    constants,
    equilibrium,
    lumped_response,
    metrics,
    scenarios,
    shifted,
)


def test_one_segment_is_the_bench_line():
    # the reference at N = 1 is the bench's own right-hand side (node, column, chamber)
    c = constants(1.5, 5.2e-3)
    assert check_n1(c, 0.0) < 1e-12
    assert check_n1(c, -c.bench.l / 2) < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize(("name", "where"), [("fill", "end"), ("vent", "end"), ("fill", "mid")])
def test_the_lumped_line_responds_when_the_distributed_line_does(name, where):
    # the preset line (1.5 m, 5.2 mm); the chamber's dead volume alone ("end"), or the
    # chamber at mid-stroke; the 10 % delay of the chamber pressure within 1.5 ms of the
    # line cut into 20 segments (1.06, 1.30, 0.83 ms; 5.43, 5.67, 5.20 ms with the transport
    # delay L / c = 4.37 ms on top of the node and column)
    c = constants(1.5, 5.2e-3)
    y = -c.bench.l / 2 if where == "end" else 0.0
    s0, s1 = scenarios(c)[name]
    p0, p1 = equilibrium(s0, c), equilibrium(s1, c)
    t_end = 0.02 if where == "end" else 0.04
    t, p, balance = Distributed(c, 20, c.V_P0 + c.S_P * y).response(s0, s1, t_end)
    ref = metrics(t, p, p0, p1)
    lumped = shifted(metrics(*lumped_response(c, s0, s1, y, t_end), p0, p1), c.delay)
    assert balance < 1e-9  # the reference conserves its air
    assert ref["t10"] is not None and lumped["t10"] is not None
    assert abs(lumped["t10"] - ref["t10"]) <= 1.5e-3

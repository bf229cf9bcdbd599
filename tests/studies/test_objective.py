"""The whole objective: position, pressure and valve activity scored together, on the
bench by default, each bound's own fraction, and the activity bound from the twisting law."""

import math

import pandas as pd
import pytest

from pneumo_fmu.model.metrics import (
    OBJECTIVE_BOUNDS,
    TWISTING_BENCH_ACTIVITY,
    within_bounds,
)
from pneumo_fmu.studies.sweep import add_sweep_commands
from pneumo_fmu.studies.sweep_report import (
    format_summary,
    measure_twisting_bench_activity,
    score_objective,
    summarize,
)

#: (max pos error, max pressure error, TV u_P, TV u_N) of five bench cases: one meets every
#: bound, each of the others fails exactly one
BENCH_CASES = [(1.0, 0.05, 10.0, 130.0), (1.0, 0.07, 10.0, 130.0), (4.0, 0.05, 10.0, 130.0),
               (1.0, 0.05, 40.0, 130.0), (1.0, 0.05, 10.0, 180.0)]


def results(fidelity="bench", cases=BENCH_CASES):
    rows = []
    for i, (e, p, tp, tn) in enumerate(cases):
        row = {"case_id": f"{i:016x}", "case_index": i, "law": "continuous", "status": "ok",
               "error": None, "max_pos_error_mm": e, "steady_pos_error_mm": e / 10,
               "max_pressure_error_bar": p, "tv_uP_V_per_s": tp, "tv_uN_V_per_s": tn,
               "air_g": 10.0}
        if fidelity is not None:
            row["fidelity"] = fidelity
        rows.append(row)
    return pd.DataFrame(rows)


def test_the_activity_bound_is_a_tenth_of_the_twisting_law_on_the_bench():
    assert OBJECTIVE_BOUNDS["tv_uP_V_per_s"] == pytest.approx(17.0956)
    assert OBJECTIVE_BOUNDS["tv_uN_V_per_s"] == pytest.approx(152.200)
    assert OBJECTIVE_BOUNDS["max_pos_error_mm"] == 3.0
    assert OBJECTIVE_BOUNDS["max_pressure_error_bar"] == 0.06


@pytest.mark.slow
def test_the_stored_twisting_activity_is_what_the_bench_gives_today():
    fresh = measure_twisting_bench_activity()
    for name, value in TWISTING_BENCH_ACTIVITY.items():
        assert fresh[name] == pytest.approx(value, rel=1e-5), name


def test_a_bench_sweep_is_scored_on_the_whole_objective_by_default():
    (group,) = summarize(results())
    assert group["bounds"] == dict(OBJECTIVE_BOUNDS)
    assert (group["cases"], group["within"]) == (5, 1)
    assert group["within_per_bound"] == {"max_pos_error_mm": 4, "max_pressure_error_bar": 4,
                                         "tv_uP_V_per_s": 4, "tv_uN_V_per_s": 4}
    assert group["fraction_per_bound"]["tv_uN_V_per_s"] == 0.8
    text = format_summary([group])
    assert "tv_uN_V_per_s <= 152.20 V/s" in text and "20.0%" in text and "80.0%" in text
    assert "valve-activity bound: tv_uP_V_per_s <= 17.10 V/s, tv_uN_V_per_s <= 152.20 V/s" in text


@pytest.mark.parametrize("fidelity", [None, "realistic"])
def test_other_plants_keep_the_position_bound(fidelity):
    (group,) = summarize(results(fidelity))
    assert group["bounds"] == {"max_pos_error_mm": 3.0}
    assert group["within"] == 4


def test_changes_replace_one_default_bound():
    (group,) = summarize(results(), changes={"tv_uN_V_per_s": 200.0})
    assert group["within"] == 2 and group["bounds"]["max_pressure_error_bar"] == 0.06


def test_a_failed_or_nan_case_is_within_no_bound():
    table = results(cases=[(1.0, 0.05, 10.0, math.nan), (1.0, 0.05, 10.0, 130.0)])
    table.loc[1, "status"] = "failed"
    (group,) = summarize(table)
    assert group["within"] == 0 and group["within_per_bound"]["max_pos_error_mm"] == 1


def test_compare_rows_are_scored_the_same_way():
    rows = [dict(zip(("max_pos_error_mm", "max_pressure_error_bar", "tv_uP_V_per_s",
                      "tv_uN_V_per_s"), c, strict=True)) for c in BENCH_CASES]
    scores = score_objective(rows, "bench")
    assert [s["within"] for s in scores] == [True, False, False, False, False]
    assert scores[4]["within_tv_uN_V_per_s"] is False and scores[4]["within_tv_uP_V_per_s"]
    assert [s["within"] for s in score_objective(rows, "realistic")] == [True] * 2 + [
        False] + [True] * 2
    (group,) = summarize(results())
    assert sum(s["within"] for s in scores) == group["within"]


def test_within_bounds_needs_every_bounded_metric():
    with pytest.raises(ValueError, match="no metric column 'max_pressure_error_bar'"):
        within_bounds({"max_pos_error_mm": 1.0}, OBJECTIVE_BOUNDS)


def _cli(argv):
    from pneumo_fmu.cli import _Parser

    parser = _Parser(prog="pneumo-fmu")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_sweep_commands(sub)
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_sweep_report_scores_a_bench_sweep_on_the_whole_objective(tmp_path, capsys):
    path = tmp_path / "bench.csv"
    results().to_csv(path, index=False)
    assert _cli(["sweep-report", str(path)]) == 0
    out = capsys.readouterr().out
    assert "max_pressure_error_bar <= 0.06 bar" in out and "20.0%" in out
    assert _cli(["sweep-report", str(path), "--bound-mm", "0.5", "--json"]) == 0
    import json

    (group,) = json.loads(capsys.readouterr().out)
    assert group["bounds"]["max_pos_error_mm"] == 0.5 and group["within"] == 0
    assert group["bounds"]["tv_uP_V_per_s"] == OBJECTIVE_BOUNDS["tv_uP_V_per_s"]

"""sweep-report --per: the whole-objective fraction and each bound's own per class of an
input column (a value of a categorical column, an equal bin of a numeric one)."""

from __future__ import annotations

import json
import math

import pytest

pytest.importorskip("pandas")

from pneumo_fmu.studies.sweep_classes import (  # noqa: E402
    DEFAULT_BINS,
    classes,
    format_per,
    parse_per,
    summarize_per,
)
from pneumo_fmu.studies.sweep_report import summarize  # noqa: E402

#: (friction_model, drift.p_s [Pa], drift.delay, max pos error [mm], press [bar], status)
ROWS = [
    ("lugre", 6.0e5, -2, 1.0, 0.01, "ok"),
    ("lugre", 6.4e5, 0, 4.0, 0.01, "ok"),        # out on position
    ("lugre", 7.5e5, 2, 1.0, 0.09, "ok"),        # out on pressure
    ("stribeck", 6.6e5, -2, 1.0, 0.02, "ok"),
    ("stribeck", 7.0e5, 0, math.nan, math.nan, "failed"),
    ("elastoplastic", 7.2e5, 2, 2.0, 0.03, "ok"),
    ("elastoplastic", 6.1e5, 0, 2.5, 0.05, "ok"),
]


def results():
    import pandas as pd

    return pd.DataFrame([
        {"case_id": f"{i:016x}", "case_index": i, "law": "super-twisting", "fidelity": "bench",
         "bench_effects.friction_model": fm, "drift.p_s": ps, "drift.delay": d,
         "status": status, "error": None if status == "ok" else "ValueError: boom",
         "max_pos_error_mm": err, "steady_pos_error_mm": err / 10,
         "max_pressure_error_bar": press, "tv_uP_V_per_s": 1.0, "tv_uN_V_per_s": 10.0,
         "air_g": 10.0, "wall_time_s": 1.0, "worker": "w", "finished_at": "t"}
        for i, (fm, ps, d, err, press, status) in enumerate(ROWS)])


def _by_class(per):
    return {c["class"]: (c["cases"], sum(g["within"] for g in c["groups"])) for c in per}


def test_a_string_column_classes_by_value():
    per = summarize_per(results(), "bench_effects.friction_model")
    assert _by_class(per) == {"elastoplastic": (2, 2), "lugre": (3, 1), "stribeck": (2, 1)}
    lugre = next(c for c in per if c["class"] == "lugre")["groups"][0]
    assert lugre["group"] == {"bench_effects.friction_model": "lugre", "law": "super-twisting"}
    assert lugre["within_per_bound"]["max_pos_error_mm"] == 2
    assert lugre["within_per_bound"]["max_pressure_error_bar"] == 2
    assert lugre["fraction_per_bound"]["max_pos_error_mm"] == pytest.approx(2 / 3)
    # the whole objective of the bench: the same bounds as the whole sweep's
    assert lugre["bounds"] == summarize(results())[0]["bounds"]


def test_an_integer_column_of_few_values_classes_by_value():
    assert _by_class(summarize_per(results(), "drift.delay")) == {
        "-2": (2, 2), "0": (3, 1), "2": (2, 1)}


def test_a_real_column_is_cut_in_equal_bins():
    per = summarize_per(results(), "drift.p_s")
    assert len(per) == DEFAULT_BINS
    assert [c["class"] for c in per] == ["[6e+05, 6.5e+05)", "[6.5e+05, 7e+05)",
                                         "[7e+05, 7.5e+05]"]
    assert _by_class(per) == {"[6e+05, 6.5e+05)": (3, 2), "[6.5e+05, 7e+05)": (1, 1),
                              "[7e+05, 7.5e+05]": (3, 1)}  # 7.5e5 in the last, closed bin
    two = summarize_per(results(), "drift.p_s", bins=2)
    assert [(c["low"], c["high"]) for c in two] == [(6e5, 6.75e5), (6.75e5, 7.5e5)]
    assert sum(c["cases"] for c in two) == len(ROWS)


def test_bins_of_an_integer_column_when_asked():
    per = summarize_per(results(), "drift.delay", bins=2)
    assert [c["class"] for c in per] == ["[-2, 0)", "[0, 2]"]
    assert [c["cases"] for c in per] == [2, 5]


def test_rows_without_a_value_are_their_own_class_and_an_empty_bin_stays():
    table = results()
    table.loc[0, "drift.p_s"] = math.nan
    per = summarize_per(table, "drift.p_s", bins=10)
    assert per[-1]["class"] == "none" and per[-1]["cases"] == 1
    text = format_per(per)
    assert text.startswith("  per drift.p_s:")
    empty = [c["class"] for c in per if not c["groups"]]
    assert empty and f"(no case in {', '.join(empty)})" in text


@pytest.mark.parametrize(("column", "bins", "message"), [
    ("speed", None, r"the results have no input column 'speed'; input columns: law, "),
    ("max_pos_error_mm", None, r"no input column 'max_pos_error_mm'"),
    ("bench_effects.friction_model", 3,
     r"--per bench_effects.friction_model:3: the column is not numeric"),
])
def test_a_bad_class_column_is_refused(column, bins, message):
    with pytest.raises(ValueError, match=message):
        classes(results(), column, bins)


@pytest.mark.parametrize("text", ["drift.p_s:0", "drift.p_s:x", ":3", "drift.p_s:101"])
def test_a_bad_per_option_is_refused(text):
    with pytest.raises(ValueError, match=r"expected COLUMN or COLUMN:N with N an integer in "
                       r"\[1, 100\]"):
        parse_per(text)


def _cli(argv):
    from pneumo_fmu.cli import _Parser
    from pneumo_fmu.studies.sweep import add_sweep_commands

    parser = _Parser(prog="pneumo-fmu")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_sweep_commands(sub)
    args = parser.parse_args(argv)
    return args.func(args)


@pytest.mark.slow
def test_the_cli_prints_the_classes_as_text_and_json(tmp_path, capsys):
    path = tmp_path / "res.csv"
    results().to_csv(path, index=False)
    argv = ["sweep-report", str(path), "--per", "bench_effects.friction_model",
            "--per", "drift.p_s:3"]
    assert _cli(argv) == 0
    text = capsys.readouterr().out
    assert "per bench_effects.friction_model:" in text and "per drift.p_s:" in text
    assert "lugre, super-twisting" in text and "[7e+05, 7.5e+05], super-twisting" in text
    assert _cli(argv + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["summary"][0]["within"] == 4
    assert _by_class(out["per"]["drift.p_s"]) == {"[6e+05, 6.5e+05)": (3, 2),
                                                 "[6.5e+05, 7e+05)": (1, 1),
                                                 "[7e+05, 7.5e+05]": (3, 1)}
    assert _cli(["sweep-report", str(path), "--json"]) == 0  # without --per: as before
    assert isinstance(json.loads(capsys.readouterr().out), list)


def test_the_cli_refuses_a_bad_per_in_one_line(tmp_path):
    from pneumo_fmu.cli import UsageError

    with pytest.raises(UsageError, match=r"expected COLUMN or COLUMN:N"):
        _cli(["sweep-report", str(tmp_path), "--per", "drift.p_s:0"])

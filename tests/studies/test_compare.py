"""``pneumo-fmu compare``: the table, its files and figures, the command's registration."""

import csv

import pytest
from conftest import ROOT

from pneumo_fmu.cli import UsageError, _Parser
from pneumo_fmu.model.metrics import rms_position_error
from pneumo_fmu.studies.compare import (
    COLUMNS,
    COMMITTED_TABLES,
    CONFIGURATIONS,
    DEFAULT_OUT,
    add_compare_command,
    amplitude_spectrum,
    compare,
    default_scenarios,
    format_table,
    markdown_table,
)


def _parser():
    parser = _Parser(prog="pneumo-fmu")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_compare_command(sub)
    return parser


@pytest.mark.slow
def test_compare_writes_one_table_csv_markdown_and_figures(tmp_path):
    configs = CONFIGURATIONS[:1] + CONFIGURATIONS[-2:-1]
    rows = compare(configs, ("tracking", "convergence"), stop_time=0.3, out=tmp_path)
    assert [(r["scenario"], r["configuration"]) for r in rows] == [
        (s, c[0]) for s in ("tracking", "convergence") for c in configs]
    assert all(r["rms_pos_error_mm"] <= r["max_pos_error_mm"] for r in rows)
    with open(tmp_path / "compare.csv") as fh:
        table = list(csv.DictReader(fh))
    assert list(table[0]) == [k for k, _, _ in COLUMNS] and len(table) == 4
    assert (tmp_path / "compare.md").read_text() == markdown_table(rows)
    for scenario in ("tracking", "convergence"):
        assert (tmp_path / f"compare_{scenario}.png").stat().st_size > 10_000
    text = format_table(rows)
    assert len(text.splitlines()) == 2 + len(rows) and "TV u_N [V/s]" in text


def test_compare_command_is_registered_with_its_options(tmp_path, capsys):
    args = _parser().parse_args(["compare", "--out", str(tmp_path), "--scenario", "tracking",
                                 "--stop-time", "0.2", "--no-plot"])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert out.count("tracking") == len(CONFIGURATIONS) + 1
    assert (tmp_path / "compare.csv").exists() and not list(tmp_path.glob("*.png"))
    with pytest.raises(UsageError, match="invalid choice"):
        _parser().parse_args(["compare", "--scenario", "dance"])


def test_compare_rejects_an_unknown_engine():
    with pytest.raises(ValueError, match="engine 'matlab'"):
        compare(CONFIGURATIONS[:1], ("tracking",), engine="matlab", stop_time=0.1)


def test_spectrum_and_rms_metric():
    import numpy as np

    t = np.arange(4000) * 1e-3
    f, amp = amplitude_spectrum(t, 0.5 + 2.0 * np.sin(2 * np.pi * 50.0 * t))
    assert f[np.argmax(amp)] == pytest.approx(50.0) and amp.max() == pytest.approx(2.0, rel=0.02)
    data = np.zeros(3, dtype=[("y", float), ("y_d", float)])
    data["y"] = [1e-3, -1e-3, 1e-3]
    assert rms_position_error(data) == pytest.approx(1.0)


def test_compare_on_the_bench_plant_runs_every_scenario_but_the_load_step(tmp_path, capsys):
    args = _parser().parse_args(["compare", "--out", str(tmp_path), "--plant", "bench",
                                 "--stop-time", "0.1", "--no-plot"])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "plant bench, scenarios tracking, convergence\n" in out
    assert out.count("--preset continuous ") == 2 * sum(
        1 for _, preset, _ in CONFIGURATIONS if preset == "continuous")  # two scenarios
    with open(tmp_path / "compare.csv") as fh:
        table = list(csv.DictReader(fh))
    assert {r["scenario"] for r in table} == {"tracking", "convergence"}


DOCS = ROOT / "docs"


@pytest.mark.slow
@pytest.mark.parametrize("folder", sorted(COMMITTED_TABLES))
def test_the_committed_table_is_what_its_command_prints(folder):
    """The whole committed compare.md equals the table its command writes (figures aside)."""
    command = COMMITTED_TABLES[folder]
    args = _parser().parse_args(command.split()[1:])
    assert args.out == f"docs/{folder}"
    rows = compare(scenarios=tuple(args.scenario or ()) or default_scenarios(args.plant),
                   plant=args.plant, stop_time=args.stop_time, plot=False)
    assert markdown_table(rows) == (DOCS / folder / "compare.md").read_text(), (
        f"docs/{folder}/compare.md differs from what `{command}` writes: run it and commit")


def test_compare_writes_into_results_by_default():
    args = _parser().parse_args(["compare"])
    assert args.out == DEFAULT_OUT and DEFAULT_OUT.startswith("results/")

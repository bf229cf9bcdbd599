"""examples/bench-objective.toml: the commissioned bench draws, three friction structures
and three drifts, at least 40 draws in every class, shipped with the other examples."""

from __future__ import annotations

import pytest

pytest.importorskip("pandas")

from conftest import ROOT  # noqa: E402

from pneumo_fmu.model.params import COMP_DELAY_MAX  # noqa: E402
from pneumo_fmu.studies.examples import copy_examples, example_names, resolve_spec  # noqa: E402
from pneumo_fmu.studies.sweep_classes import classes  # noqa: E402
from pneumo_fmu.studies.sweep_spec import expand_cases, load_spec  # noqa: E402

EXAMPLES = ROOT / "examples"
#: the classes the spec's header promises >= 40 draws each: (column, bins)
CLASSES = (("bench_effects.friction_model", None), ("bench_effects.friction_p", 3),
           ("bench_effects.friction_dir", 3), ("drift.p_s", 3), ("drift.M", 3),
           ("drift.delay", None))
MIN_DRAWS = 40


@pytest.fixture(scope="module")
def spec():
    return load_spec(EXAMPLES / "bench-objective.toml")


@pytest.fixture(scope="module")
def cases(spec):
    return expand_cases(spec).cases


def test_it_draws_the_commissioned_benches_and_the_new_classes(spec):
    base = load_spec(EXAMPLES / "bench-uncertainty-continuous-commissioned.toml")
    new = {"bench_effects.friction_model", "drift.p_s", "drift.M", "drift.delay"}
    # every range of the commissioned sweep but the board delay, fixed to allow -2 samples
    assert {k: v for k, v in spec.random.items() if k not in new} == {
        k: v for k, v in base.random.items() if k != "bench_effects.comp_delay"}
    assert spec.seed == base.seed and spec.samples >= 200
    assert spec.fixed["commission"] is True and spec.fixed["fidelity"] == "bench"
    assert spec.fixed["preset"] == "holding" and spec.fixed["bench_effects.comp_delay"] == 2
    assert spec.random["bench_effects.friction_model"].args == ("lugre", "stribeck",
                                                               "elastoplastic")
    assert spec.random["drift.p_s"].args == (6e5, 7.5e5)
    assert spec.random["drift.M"].args == (10.0, 30.0)
    assert (spec.random["drift.delay"].kind, spec.random["drift.delay"].args) == ("integers",
                                                                                (-2, 2))


@pytest.mark.slow
def test_its_first_draws_are_the_commissioned_sweeps_benches(cases):
    base = expand_cases(load_spec(EXAMPLES / "bench-uncertainty-continuous-commissioned.toml"))
    assert [c.inputs["bench_effects.F_s"] for c in cases[:len(base.cases)]] == [
        c.inputs["bench_effects.F_s"] for c in base.cases]


@pytest.mark.slow
def test_every_class_holds_at_least_40_draws_and_every_case_is_valid(spec, cases):
    import pandas as pd

    assert len(cases) == spec.samples  # none invalid, none twice
    table = pd.DataFrame([{**c.inputs, "case_id": c.case_id, "status": "ok"} for c in cases])
    for column, bins in CLASSES:
        got = {info["class"]: int(mask.sum()) for info, mask in classes(table, column, bins)}
        assert len(got) == (5 if column == "drift.delay" else 3), column
        assert min(got.values()) >= MIN_DRAWS, (column, got)
    delays = table["bench_effects.comp_delay"] + table["drift.delay"]
    assert delays.min() == 0 and delays.max() == 4 <= COMP_DELAY_MAX


def test_it_ships_with_the_examples(tmp_path):
    assert "bench-objective" in example_names()
    assert resolve_spec("example:bench-objective").name == "bench-objective.toml"
    copied = copy_examples(tmp_path / "specs")
    assert (tmp_path / "specs" / "bench-objective.toml") in copied

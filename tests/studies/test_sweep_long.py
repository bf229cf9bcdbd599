"""A long sweep in one Dask worker keeps its memory and mappings flat (the 5,000-case figure
is ``python benchmarks/long_sweep.py``)."""

import pytest

pytest.importorskip("distributed")

from pneumo_fmu.studies.sweep_resources import long_sweep  # noqa: E402


@pytest.mark.slow
def test_a_long_sweep_in_one_worker_has_flat_resources_and_no_failure(fmu_dir, tmp_path):
    r = long_sweep(400, fmu_dir=fmu_dir, out=tmp_path / "long")
    assert (r["cases"], r["ok"], r["failed"], r["infrastructure"]) == (400, 400, 0, 0)
    # before the FMUs were loaded once per process: +18 mappings and +0.85 MiB per case,
    # i.e. +7,200 mappings and +340 MiB here; an allocator arena of another thread may
    # still add a few mappings once
    assert r["maps_after"] - r["maps_before"] <= 16, r
    assert r["rss_after_MiB"] - r["rss_before_MiB"] < 20.0, r

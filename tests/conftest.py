import contextlib
from pathlib import Path

import numpy as np
import pytest

try:
    import libcosimpy.CosimExecution  # noqa: F401

    LIBCOSIM_ERROR = None
except (ImportError, OSError) as exc:  # the optional extra is missing or does not load
    LIBCOSIM_ERROR = f"libcosimpy cannot be imported ({exc}); pip install 'libcosimpy==0.0.6'"

#: The repository's root folder (``ROOT / "docs"``, ``ROOT / "examples"``).
ROOT = Path(__file__).resolve().parents[1]

#: for the tests that run libcosim (``from conftest import needs_libcosim``)
needs_libcosim = pytest.mark.skipif(LIBCOSIM_ERROR is not None, reason=str(LIBCOSIM_ERROR))

#: The must-show bound of two engines' runs: per signal, max |a - b| / max |b|.
REL_TOL = 1e-9


def relative_errors(a, b):
    """Per column of ``b``: max |a - b| / max |b| (the absolute difference if b is all zero)."""
    out = {}
    for name in b.dtype.names:
        scale = float(np.max(np.abs(b[name])))
        diff = float(np.max(np.abs(a[name] - b[name])))
        out[name] = diff / scale if scale > 0 else diff
    return out



def copy_fmus(src, dst):
    """Copy the FMUs of folder ``src`` into the new folder ``dst`` (for tests that alter
    them); returns ``dst``."""
    dst.mkdir()
    for f in src.glob("*.fmu"):
        (dst / f.name).write_bytes(f.read_bytes())
    return dst


def rerun_from_saved_state(system, steps):
    """Run a :class:`~pneumo_fmu.engines.master.CoupledSystem` ``steps`` periods from a saved
    state, restore the state and run them again: ``(first, again)``, the two runs' rows."""
    state = system.get_state()
    first = system.run(steps)
    system.set_state(state)
    again = system.run(steps)
    system.free_state(state)
    return first, again


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The three FMUs, built once for the whole test session."""
    from pneumo_fmu.fmi.build import build_all

    out = tmp_path_factory.mktemp("fmus")
    build_all(out)
    return out


@pytest.fixture(scope="session")
def fmi3_root(tmp_path_factory):
    """A folder whose ``fmi3/`` holds the FMI 3.0 variants, built once for the session (apart
    from ``fmu_dir``, whose listing the reproducibility tests compare)."""
    from pneumo_fmu.fmi.build import build_all

    out = tmp_path_factory.mktemp("fmus3")
    build_all(out, fmi="3")
    return out


@contextlib.contextmanager
def _dask_client(n_workers):
    """A Client on a real LocalCluster as sweeps start it (``local_cluster``), closed after."""
    from distributed import Client

    from pneumo_fmu.studies.sweep import local_cluster

    cluster = local_cluster(n_workers)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


@pytest.fixture(scope="session")
def dask_client():
    """``with dask_client(n) as client:`` a Client on a real LocalCluster of ``n`` workers."""
    return _dask_client


#: The fixtures that build FMUs: a test that uses one is marked ``fmu``.
FMU_FIXTURES = {"fmu_dir", "fmi3_root"}


def pytest_collection_modifyitems(items):
    """Mark ``fmu`` every test that needs the built FMUs (``pytest -m "not fmu"``)."""
    for item in items:
        if FMU_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.fmu)

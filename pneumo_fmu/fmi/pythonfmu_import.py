"""Import the FMU's own pythonfmu (or pythonfmu3), whatever another FMU loaded first.

Standard library only: bundled into every FMU with the slave runtime. pythonfmu runs all its
FMUs in one interpreter with one ``sys.modules``, and every pythonfmu FMU ships the package
under its plain name (``resources/pythonfmu/``), so a plain ``import pythonfmu`` gives every
FMU the copy of the first one loaded, of whatever build or project. :func:`own_package`
takes the package already imported only if its files are byte for byte those the FMU ships
beside its bundled library; otherwise it loads the FMU's own copy under a name private to
the bundle (``<bundle>._pythonfmu``), so that the slave classes, their logging and the
serialised FMU states are those the FMU was built and checked with.

Outside an FMU (this package imported from a checkout or an installed wheel) nothing ships
beside the package but the installed pythonfmu itself, which is then what is imported.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path

__all__ = ["own_package", "package_digest"]

#: the folder holding the bundled library: the FMU's ``resources/`` (``<bundle>/fmi/`` here)
_BESIDE = Path(__file__).resolve().parent.parent.parent
#: the top-level name of this copy of the library (``pneumo_fmu_<FMU>_<hash>`` in an FMU)
_BUNDLE = __name__.split(".")[0]


def package_digest(folder):
    """SHA-256 over the names and bytes of the ``*.py`` files of a package ``folder``, or
    None if it holds none (the content a package is compared by)."""
    files = sorted(Path(folder).glob("*.py"))
    if not files:
        return None
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _digest_of(module):
    file = getattr(module, "__file__", None)
    return None if file is None else package_digest(Path(file).parent)


def _load_private(name, folder):
    """The package in ``folder`` imported as ``<bundle>._<name>`` (once per process)."""
    private = f"{_BUNDLE}._{name}"
    if private in sys.modules:
        return sys.modules[private]
    spec = importlib.util.spec_from_file_location(
        private, folder / "__init__.py", submodule_search_locations=[str(folder)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[private] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        for mod in [m for m in sys.modules if m == private or m.startswith(private + ".")]:
            del sys.modules[mod]
        raise
    return module


def own_package(name):
    """The package ``name`` (``"pythonfmu"`` or ``"pythonfmu3"``) this FMU ships.

    Parameters
    ----------
    name : str
        Top-level name of the package.

    Returns
    -------
    module
        The package already imported (or found by a plain import) if its files are those
        of ``<resources>/<name>/``; otherwise that folder's copy, loaded under the private
        name ``<bundle>._<name>``. Without such a folder (outside an FMU), the plain import.
    """
    folder = _BESIDE / name
    own = package_digest(folder) if folder.is_dir() else None
    module = sys.modules.get(name)
    if module is None:
        # in an FMU, pythonfmu has put its resources/ first on sys.path: this finds the
        # FMU's own copy, unless another folder holding the name comes first (checked below)
        try:
            module = importlib.import_module(name)
        except ImportError:
            if own is None:
                raise
    if own is None or (module is not None and _digest_of(module) == own):
        return module
    return _load_private(name, folder)

"""What an FMU bundles: its slave script and the part of the library that script imports.

For each slave script of ``fmu_src/``, :func:`import_closure` follows its imports (with ast)
through the package, so that an FMU carries what it can execute and nothing else;
:func:`content_hash` names the result (8 hex digits of the sha256 of the script and of every
bundled file), and :func:`rewrite_imports` points the script at the bundled copy
(``pneumo_fmu_<Slave>_<hash>/``, which imports itself relatively), so that several FMUs, or
FMUs of different versions, load side by side in one interpreter. The build itself is
:mod:`pneumo_fmu.fmi.build`.
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import importlib.machinery
import re
import shutil
from pathlib import Path

from .pythonfmu_import import package_digest

__all__ = [
    "COMPILED_SUFFIXES",
    "PACKAGE_DIR",
    "SLAVE_FOLDERS",
    "content_hash",
    "fmi3_source",
    "fmu_sources",
    "check_relative_only",
    "import_closure",
    "package_files",
    "rewrite_imports",
    "runtime_packages",
    "slave_script",
    "stage_pythonfmu",
]

#: The root of the ``pneumo_fmu`` package.
PACKAGE_DIR = Path(__file__).resolve().parent.parent
#: File-name suffixes of compiled modules, most portable first: the compiled plant core is
#: built on CPython's stable ABI (``.abi3.so``, every Python >= 3.10); the controller's twin
#: for this interpreter only (its FMU runs the Python step, with the same results, elsewhere).
COMPILED_SUFFIXES = (".abi3.so", *(s for s in importlib.machinery.EXTENSION_SUFFIXES
                                    if s != ".abi3.so"))


#: Where the slave scripts are, first found first: an installed wheel ships the repository's
#: ``fmu_src/`` as package data of ``pneumo_fmu`` (``pneumo_fmu/_slaves/``, setup.py); a
#: checkout, or an editable install, has them in ``fmu_src/`` beside the package.
SLAVE_FOLDERS = (PACKAGE_DIR / "_slaves", PACKAGE_DIR.parent / "fmu_src")


def fmu_sources():
    """Folder of the slave scripts (the first of :data:`SLAVE_FOLDERS` that holds them).

    Returns
    -------
    Path

    Raises
    ------
    FileNotFoundError
        If neither folder holds them (a package installed without its package data).
    """
    for folder in SLAVE_FOLDERS:
        if (folder / "PneumaticPlant.py").is_file():
            return folder
    raise FileNotFoundError("the FMUs' slave scripts are in none of "
                            f"{', '.join(str(f) for f in SLAVE_FOLDERS)}: reinstall pneumo-fmu")


class _Module:
    """What one module imports, read with ast: at import time, and inside each top-level
    function or class (with the top-level names each of those refers to)."""

    def __init__(self, path):
        tree = ast.parse(path.read_text(), str(path))
        self.eager = []  # imports run when the module is imported
        self.lazy = {}  # top-level def/class name -> imports inside it
        self.refs = {}  # top-level def/class name -> names it refers to
        self.module_refs = set()  # names the module-level code refers to
        for node in tree.body:
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                self.lazy[node.name] = [n for n in ast.walk(node) if _is_import(n)]
                self.refs[node.name] = {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}
            else:
                self.eager += [n for n in ast.walk(node) if _is_import(n)]
                self.module_refs |= {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}

    def needed_defs(self, names):
        """Top-level defs reached from ``names`` (None: all) and the module-level code."""
        if names is None:
            return set(self.lazy)
        todo = (set(names) | self.module_refs) & set(self.lazy)
        seen = set()
        while todo:
            name = todo.pop()
            seen.add(name)
            todo |= (self.refs[name] & set(self.lazy)) - seen
        return seen


def _is_import(node):
    return isinstance(node, ast.Import | ast.ImportFrom)


def _module_file(dotted):
    """Package-relative file of ``pneumo_fmu.<dotted>`` ("" is the package), or None."""
    base = PACKAGE_DIR.joinpath(*dotted.split(".")) if dotted else PACKAGE_DIR
    for candidate in (base / "__init__.py", base.with_suffix(".py"),
                      *(base.with_name(base.name + sfx) for sfx in COMPILED_SUFFIXES)):
        if dotted or candidate.name == "__init__.py":
            if candidate.is_file():
                return candidate
    return None


def _targets(node, package):
    """``(dotted module, names or None)`` that an import in module ``package.x`` loads."""
    if isinstance(node, ast.Import):
        mods = [a.name for a in node.names]
        return [(m.split(".", 1)[1] if "." in m else "", None)
                for m in mods if m.split(".")[0] == "pneumo_fmu"]
    if node.level == 0:
        if not node.module or node.module.split(".")[0] != "pneumo_fmu":
            return []
        base = node.module.split(".", 1)[1] if "." in node.module else ""
    else:
        parts = package.split(".") if package else []
        if node.level > 1:
            parts = parts[:len(parts) - (node.level - 1)]
        base = ".".join(parts + ([node.module] if node.module else []))
    out = [(base, [a.name for a in node.names])]
    for a in node.names:  # "from . import name" may load a submodule
        sub = f"{base}.{a.name}" if base else a.name
        if _module_file(sub) is not None:
            out.append((sub, None))
    return out


def import_closure(script, source=None):
    """Package-relative paths of the ``pneumo_fmu`` files a slave script imports.

    Follows, with ast, the script's imports and those of every module they reach: the
    imports a module runs when it is imported, and those inside the top-level functions and
    classes that are imported by name (or reached from them, or from module-level code), so
    an FMU bundles what it can execute and nothing else. The compiled plant core
    (``model/_plantc.abi3.so``) comes with the module that imports it.

    Parameters
    ----------
    script : str or Path
        A slave script of ``fmu_src/``.
    source : str, optional
        The script's text, if not the file's (the generated FMI 3.0 variant).

    Returns
    -------
    list of Path
        Sorted paths relative to :data:`PACKAGE_DIR`.
    """
    script = Path(script)
    tree = ast.parse(script.read_text() if source is None else source, str(script))
    todo = [t for n in ast.walk(tree) if _is_import(n) for t in _targets(n, "")]
    infos, needed, done = {}, {}, set()  # needed: module -> names used (None: all)
    while todo:
        dotted, names = todo.pop()
        parts = dotted.split(".") if dotted else []
        for i in range(len(parts)):  # importing a.b imports the package a first
            todo.append((".".join(parts[:i]), []))
        path = _module_file(dotted)
        if path is None:
            raise ValueError(f"{script.name}: 'pneumo_fmu.{dotted}' is not a module of the "
                             "package")
        if path.suffix != ".py":  # the compiled core
            needed[dotted] = None
            continue
        first = dotted not in needed
        current = needed.get(dotted, set())
        if current is None:
            continue
        wanted = None if names is None else current | set(names)
        if not first and wanted == current:
            continue
        needed[dotted] = wanted
        info = infos.setdefault(dotted, _Module(path))
        imports = list(info.eager) if first else []
        for name in sorted(info.needed_defs(wanted)):
            if (dotted, name) not in done:
                done.add((dotted, name))
                imports += info.lazy[name]
        package = dotted if path.name == "__init__.py" else dotted.rpartition(".")[0]
        for node in imports:
            todo += _targets(node, package)
    return sorted(_module_file(d).relative_to(PACKAGE_DIR) for d in needed)


def package_files(script, source=None):
    """Absolute paths of the library files a slave script bundles (:func:`import_closure`).

    Parameters
    ----------
    script : str or Path
        A slave script of ``fmu_src/``.
    source : str, optional
        The script's text, if not the file's.

    Yields
    ------
    Path
    """
    for rel in import_closure(script, source):
        yield PACKAGE_DIR / rel


def runtime_packages(source=None):
    """The pythonfmu packages an FMU runs on, which its builder bundles under their plain
    names and its slave imports (:mod:`.pythonfmu_import`): ``pythonfmu``, and for the FMI 3.0
    variant (a generated ``source``) ``pythonfmu3`` too."""
    return ("pythonfmu",) if source is None else ("pythonfmu", "pythonfmu3")


def content_hash(script, source=None):
    """8-hex-digit hash of a slave script (or its generated ``source``), of the library
    files it bundles and of the pythonfmu packages it runs on (:func:`runtime_packages`, as
    installed here: the builder bundles these), so that FMUs of one hash run the same code."""
    h = hashlib.sha256()
    script = Path(script)
    text = script.read_bytes() if source is None else source.encode()
    h.update(script.name.encode() + b"\0" + text + b"\0")
    for f in package_files(script, source):
        h.update(f.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    for name in runtime_packages(source):
        folder = Path(importlib.import_module(name).__file__).parent
        h.update(name.encode() + b"\0" + package_digest(folder).encode() + b"\0")
    return h.hexdigest()[:8]


def check_relative_only(script, source=None):
    """Raise ValueError if a bundled library module imports ``pneumo_fmu`` absolutely.

    The bundled copy is renamed (``pneumo_fmu_<Slave>_<hash>``), so it must import itself
    relatively; the parameters are those of :func:`package_files`.
    """
    for f in package_files(script, source):
        if f.suffix != ".py":
            continue
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                if name.split(".")[0] == "pneumo_fmu":
                    raise ValueError(
                        f"{f.name}:{node.lineno}: absolute import of {name!r}; the bundled "
                        "library must import itself relatively"
                    )


def rewrite_imports(source, old, new):
    """Point a slave script's ``from pneumo_fmu... import`` lines at the bundled copy."""
    pattern = re.compile(rf"^(\s*)from\s+{old}(\.[\w.]+)?\s+import\s", re.MULTILINE)
    out = pattern.sub(lambda m: m.group(0).replace(f"from {old}", f"from {new}", 1), source)
    for node in ast.walk(ast.parse(out)):
        mods = []
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            mods = [node.module]
        if any(m.split(".")[0] == old for m in mods):
            raise ValueError(
                f"line {node.lineno}: only 'from {old}[.module] import ...' can be bundled"
            )
    return out


def fmi3_source(name):
    """Text of the FMI 3.0 slave script of ``name``: its FMI 2.0 script, then the FMI 3.0
    class in front of it (:class:`pneumo_fmu.fmi.slave3.Fmi3Table`), so the variables and
    the behaviour are declared once."""
    script = fmu_sources() / f"{name}.py"
    return script.read_text() + (
        f"\n\n# FMI 3.0 variant, generated by pneumo_fmu.fmi.build from fmu_src/{name}.py\n"
        "from pneumo_fmu.fmi.slave3 import Fmi3Slave, Fmi3Table  # noqa: E402\n\n\n"
        f"class {name}(Fmi3Table, {name}, Fmi3Slave):\n"
        f"    __doc__ = {name}.__doc__\n"
    )


def stage_pythonfmu(staging):
    """A copy of pythonfmu's Python modules (the FMI 3.0 slave imports the shared runtime,
    which imports pythonfmu); its binaries and tests stay out."""
    import pythonfmu

    src = Path(pythonfmu.__file__).parent
    dst = staging / "pythonfmu"
    dst.mkdir()
    for f in sorted(src.glob("*.py")):
        shutil.copy2(f, dst / f.name)
    return dst


def slave_script(name, fmi):
    """The slave script of an FMU for one FMI version.

    Parameters
    ----------
    name : str
        FMU name (``fmu_src/<name>.py``).
    fmi : {2, 3}
        FMI version.

    Returns
    -------
    tuple of (Path, str or None)
        The script's path, and its text for FMI 3.0 (:func:`fmi3_source`; None: the file's).
    """
    script = fmu_sources() / f"{name}.py"
    return script, (fmi3_source(name) if fmi == 3 else None)

"""Build the three FMUs with pythonfmu and complete their modelDescription.

Pipeline, for each slave script of ``fmu_src/``:

1. hash = sha256 of the slave's source and of every bundled ``pneumo_fmu`` file (8 hex);
2. stage ``<Slave>_<hash>.py`` (its ``pneumo_fmu`` imports rewritten) and a copy of the
   library as ``pneumo_fmu_<Slave>_<hash>/`` (the library uses only relative imports), so
   that several FMUs, or FMUs of different versions, load side by side in one interpreter
   (pythonfmu shares ``sys.modules`` between all its FMUs in a process);
3. ``pythonfmu.builder.FmuBuilder.build_FMU`` with the staged files as project files;
4. rewrite ``modelDescription.xml`` from the variable table of :mod:`pneumo_fmu.fmi.interface`:
   UnitDefinitions and a ``unit`` on every Real, min/max, exact start values, a ModelStructure
   with Outputs and InitialUnknowns, the DefaultExperiment, and the capability flags.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.machinery
import json
import re
import shutil
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path

from .interface import (
    ALL_FMU_NAMES,
    DEFAULT_EXPERIMENTS,
    ENUMERATIONS,
    FMI3_DIR,
    FMU_NAMES,
    TABLES,
    Var,
)
from .reproducible import iso_timestamp, normalize_zip

__all__ = [
    "COSIM_FLAGS",
    "COSIM_FLAGS_FMI3",
    "FMI3_DIR",
    "FMI_CHOICES",
    "fmi3_source",
    "patch_model_description3",
    "build_fmu",
    "build_all",
    "content_hash",
    "fmu_sources",
    "import_closure",
    "needs_build",
    "ensure_fmus",
    "patch_model_description",
]

#: The root of the ``pneumo_fmu`` package.
PACKAGE_DIR = Path(__file__).resolve().parent.parent
#: File-name suffixes of compiled modules, most portable first: the compiled plant core is
#: built on CPython's stable ABI (``.abi3.so``, every Python >= 3.10); the controller's twin
#: for this interpreter only (its FMU runs the Python step, with the same results, elsewhere).
COMPILED_SUFFIXES = (".abi3.so", *(s for s in importlib.machinery.EXTENSION_SUFFIXES
                                    if s != ".abi3.so"))
MANIFEST = "resources/bundle_manifest.json"
#: The SSP package written beside the FMUs.
SSP_NAME = "PneumaticServo.ssp"

#: Capability flags, set deliberately (docs/fmus.md, "Capability flags").
COSIM_FLAGS = {
    # the binary calls the Python interpreter of the host process: it needs a Python
    # (with numpy) to run, which FMI calls an execution tool
    "needsExecutionTool": "true",
    # the plant and trajectory integrate any step; the controller samples at each call
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    # every internal state is captured (TableSlave), as JSON
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}

#: Capability flags of the FMI 3.0 variants (the same choices, FMI 3.0 attribute names; FMI
#: 3.0 has no canInterpolateInputs, canRunAsynchronuously nor memory-management functions).
COSIM_FLAGS_FMI3 = {
    "needsExecutionTool": "true",
    "canHandleVariableCommunicationStepSize": "true",
    "maxOutputDerivativeOrder": "0",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "true",
    "canSerializeFMUState": "true",
    "providesDirectionalDerivatives": "false",
    "hasEventMode": "false",
}
#: The independent variable FMI 3.0 asks for (fmpy's validation requires exactly one); it is
#: no variable of the slave (the FMU's time is its doStep arguments), so it is declared in the
#: modelDescription only, after the table's value references.
INDEPENDENT_TIME = Var("time", "independent", "continuous", "s", "Simulation time")
#: Values of ``pneumo-fmu build --fmi``.
FMI_CHOICES = ("2", "3", "both")

#: SI base-unit exponents of the units in the tables (None: no base-unit form).
UNIT_BASE = {
    "1": {},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "m2": {"m": 2},
    "m3": {"m": 3},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "Hz": {"s": -1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m/s3": {"m": 1, "s": -3},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "Pa/s": {"kg": 1, "m": -1, "s": -3},
    "K": {"K": 1},
    "J/(kg.K)": {"m": 2, "s": -2, "K": -1},
    "m3/(s.Pa)": {"kg": -1, "m": 4, "s": 1},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "Pa/s2": {"kg": 1, "m": -1, "s": -4},
    "m^(1/2)/s^(3/2)": None,  # fractional exponents have no BaseUnit form in FMI 2.0
    "m/s^(n+2)": None,  # depends on the differentiator's order n
    "m/s4": {"m": 1, "s": -4},
    "rad/s": {"rad": 1, "s": -1},
    # the bench plant's effects
    "N/m": {"kg": 1, "s": -2},
    "W/(m2.K)": {"kg": 1, "s": -3, "K": -1},
    "Pa.s/kg": {"m": -1, "s": -1},
}


def fmu_sources():
    """Folder of the slave scripts (``fmu_src/``, installed as a package beside the library)."""
    import fmu_src

    return Path(fmu_src.__file__).resolve().parent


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


def _package_files(script, source=None):
    for rel in import_closure(script, source):
        yield PACKAGE_DIR / rel


def content_hash(script, source=None):
    """8-hex-digit hash of a slave script (or its generated ``source``) and of the library
    files it bundles."""
    h = hashlib.sha256()
    script = Path(script)
    text = script.read_bytes() if source is None else source.encode()
    h.update(script.name.encode() + b"\0" + text + b"\0")
    for f in _package_files(script, source):
        h.update(f.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:8]


def _check_relative_only(script, source=None):
    for f in _package_files(script, source):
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


def _fmt(value, vtype):
    return repr(float(value)) if vtype == "Real" else str(int(value))


def _unit_definitions(etree, table):
    """The UnitDefinitions element of every unit of the table's Reals (both FMI versions)."""
    unit_defs = etree.Element("UnitDefinitions")
    for unit in sorted({v.unit for v in table if v.type == "Real"}):
        if unit not in UNIT_BASE:
            raise KeyError(f"unit {unit!r} has no entry in UNIT_BASE")
        node = etree.SubElement(unit_defs, "Unit", name=unit)
        if UNIT_BASE[unit] is not None:
            etree.SubElement(node, "BaseUnit", **{k: str(e) for k, e in UNIT_BASE[unit].items()})
    return unit_defs


def _prepare_root(etree, xml_bytes, table, experiment, flags):
    """Parse pythonfmu's modelDescription and write what both FMI versions share: naming
    convention, build time, capability flags, UnitDefinitions and DefaultExperiment."""
    root = etree.fromstring(xml_bytes, etree.XMLParser(remove_blank_text=True))
    root.set("variableNamingConvention", "flat")
    # the build time of docs/fmus.md ("Reproducible builds"), not the wall clock
    root.set("generationDateAndTime", iso_timestamp())
    cs = root.find("CoSimulation")
    for key, value in flags.items():
        cs.set(key, value)
    # schema order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories,
    # DefaultExperiment, (FMI 2.0: VendorAnnotations), ModelVariables, ModelStructure
    for old in root.findall("UnitDefinitions") + root.findall("DefaultExperiment"):
        root.remove(old)
    unit_defs = _unit_definitions(etree, table)
    cs.addnext(unit_defs)
    if experiment:
        de = etree.Element(
            "DefaultExperiment", **{k: repr(float(v)) for k, v in experiment.items()}
        )
        anchor = root.find("LogCategories")
        (unit_defs if anchor is None else anchor).addnext(de)
    for old in root.findall("ModelStructure"):
        root.remove(old)
    return root


def _set_attributes(node, var, name, vtype):
    """Description, initial, min, max and start of one variable on its XML ``node``."""
    if var.min is not None:
        node.set("min", _fmt(var.min, vtype))
    if var.max is not None:
        node.set("max", _fmt(var.max, vtype))
    if var.effective_initial in ("exact", "approx") or var.causality == "input":
        start = var.start
        if (var.min is not None and start < var.min) or (
            var.max is not None and start > var.max
        ):
            raise ValueError(f"{name}: start {start!r} outside [{var.min}, {var.max}]")
        node.set("start", _fmt(start, vtype))


def _check_registered(by_name, index_of):
    missing = set(by_name) - set(index_of)
    if missing:
        raise KeyError(f"table variables not registered by the slave: {sorted(missing)}")


def _table_var(by_name, name):
    var = by_name.get(name)
    if var is None:
        raise KeyError(f"variable {name!r} is registered by the slave but not in its table")
    return var


def patch_model_description(xml_bytes, table, experiment=None, flags=None, guid=None):
    """Complete pythonfmu's modelDescription.xml from a variable table.

    Parameters
    ----------
    xml_bytes : bytes
        The modelDescription written by pythonfmu.
    table : sequence of interface.Var
        The variables, in registration order.
    experiment : dict, optional
        DefaultExperiment attributes.
    flags : dict, optional
        CoSimulation capability flags (default :data:`COSIM_FLAGS`).
    guid : str, optional
        GUID to write (default: keep pythonfmu's).

    Returns
    -------
    bytes
        The new modelDescription.xml.
    """
    from lxml import etree

    flags = COSIM_FLAGS if flags is None else flags
    root = _prepare_root(etree, xml_bytes, table, experiment, flags)
    by_name = {v.name: v for v in table}
    if guid is not None:
        root.set("guid", guid)

    index_of = {}
    svs = root.find("ModelVariables").findall("ScalarVariable")
    for idx, sv in enumerate(svs, start=1):
        name = sv.get("name")
        var = _table_var(by_name, name)
        index_of[name] = idx
        sv.set("description", var.full_description)
        initial = var.effective_initial
        if initial:
            sv.set("initial", initial)
        elif "initial" in sv.attrib:
            del sv.attrib["initial"]
        te = sv[0]
        if te.tag != var.type:
            raise ValueError(f"{name}: type {te.tag} differs from the table's {var.type}")
        te.attrib.clear()
        if var.type == "Real":
            te.set("unit", var.unit)
        _set_attributes(te, var, name, var.type)
    _check_registered(by_name, index_of)

    ms = etree.SubElement(root, "ModelStructure")
    outputs = [v for v in table if v.causality == "output"]
    if outputs:
        node = etree.SubElement(ms, "Outputs")
        for v in outputs:
            etree.SubElement(node, "Unknown", index=str(index_of[v.name]))
        node = etree.SubElement(ms, "InitialUnknowns")
        for v in outputs:
            if v.effective_initial in ("approx", "calculated"):
                # no dependencies attribute: depends on all knowns (conservative, valid)
                etree.SubElement(node, "Unknown", index=str(index_of[v.name]))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def fmi3_type(var):
    """FMI 3.0 element of a table row: Float64, Enumeration (codes of
    :data:`~.interface.ENUMERATIONS`) or Int64."""
    if var.type == "Real":
        return "Float64"
    return "Enumeration" if var.name in ENUMERATIONS else "Int64"


def patch_model_description3(xml_bytes, table, experiment=None, flags=None, guid=None):
    """Complete pythonfmu3's modelDescription.xml from a variable table (FMI 3.0).

    The same completion as :func:`patch_model_description`, in FMI 3.0 form: a ``unit`` on
    every Float64, min/max and exact start values on the variable elements, the
    EnumerationTypes pythonfmu3 declared kept, a ModelStructure of ``Output`` and
    ``InitialUnknown`` by value reference, and ``instantiationToken`` for the GUID.

    The parameters and the result are those of :func:`patch_model_description`, for the
    modelDescription pythonfmu3 wrote; ``flags`` defaults to :data:`COSIM_FLAGS_FMI3` and
    ``guid`` is written as the instantiationToken.
    """
    from lxml import etree

    flags = COSIM_FLAGS_FMI3 if flags is None else flags
    root = _prepare_root(etree, xml_bytes, (*table, INDEPENDENT_TIME), experiment, flags)
    by_name = {v.name: v for v in table}
    if guid is not None:
        root.set("instantiationToken", guid)
    vr_of = {}
    for node in root.find("ModelVariables"):
        name = node.get("name")
        var = _table_var(by_name, name)
        if node.tag != fmi3_type(var):
            raise ValueError(f"{name}: type {node.tag} differs from the table's "
                             f"{fmi3_type(var)}")
        vr_of[name] = node.get("valueReference")
        keep = {k: node.get(k) for k in ("name", "valueReference", "causality", "variability",
                                         "declaredType") if node.get(k) is not None}
        node.attrib.clear()
        node.attrib.update(keep)
        node.set("description", var.full_description)
        initial = var.effective_initial
        if initial:
            node.set("initial", initial)
        if var.type == "Real":
            node.set("unit", var.unit)
        _set_attributes(node, var, name, var.type)
    _check_registered(by_name, vr_of)
    t = INDEPENDENT_TIME
    etree.SubElement(root.find("ModelVariables"), "Float64", name=t.name,
                     valueReference=str(len(table)), causality=t.causality,
                     variability=t.variability, description=t.full_description, unit=t.unit)

    ms = etree.SubElement(root, "ModelStructure")
    outputs = [v for v in table if v.causality == "output"]
    for v in outputs:
        etree.SubElement(ms, "Output", valueReference=vr_of[v.name])
    for v in outputs:
        if v.effective_initial in ("approx", "calculated"):
            # no dependencies attribute: depends on all knowns (conservative, valid)
            etree.SubElement(ms, "InitialUnknown", valueReference=vr_of[v.name])
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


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


def _stage_pythonfmu(staging):
    """A copy of pythonfmu's Python modules (the FMI 3.0 slave imports the shared runtime,
    which imports pythonfmu); its binaries and tests stay out."""
    import pythonfmu

    src = Path(pythonfmu.__file__).parent
    dst = staging / "pythonfmu"
    dst.mkdir()
    for f in sorted(src.glob("*.py")):
        shutil.copy2(f, dst / f.name)
    return dst


def _script(name, fmi):
    """(path, text or None) of the slave script of ``name`` for FMI version ``fmi``."""
    script = fmu_sources() / f"{name}.py"
    return script, (fmi3_source(name) if fmi == 3 else None)


def build_fmu(name, out_dir, fmi=2):
    """Build ``<out_dir>/<name>.fmu`` from ``fmu_src/<name>.py``.

    Parameters
    ----------
    name : str
        One of :data:`pneumo_fmu.fmi.interface.ALL_FMU_NAMES` (FMI 2.0), or of
        :data:`~pneumo_fmu.fmi.interface.FMU_NAMES` (FMI 3.0).
    out_dir : str or Path
    fmi : {2, 3}
        FMI version: 2.0 with pythonfmu, 3.0 with pythonfmu3 (:func:`fmi3_source`).

    Returns
    -------
    Path
        The FMU.
    """
    names = FMU_NAMES if fmi == 3 else ALL_FMU_NAMES
    if fmi not in (2, 3):
        raise ValueError(f"FMI version {fmi!r} is not 2 or 3")
    if name not in names:
        raise ValueError(f"FMU {name!r} is not one of {', '.join(names)} (FMI {fmi})")
    if fmi == 3:
        from pythonfmu3.builder import FmuBuilder
    else:
        from pythonfmu.builder import FmuBuilder

    script, source = _script(name, fmi)
    _check_relative_only(script, source)
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    digest = content_hash(script, source)
    module = f"{name}_{digest}"
    bundle = f"pneumo_fmu_{name}_{digest}"
    staging = Path(tempfile.mkdtemp(prefix=f"pneumo_fmu_build_{name}_"))
    # an FMU of this content may be loaded in this process already, its modules under the
    # same names: put back what was there before the builder imported the staged copy
    loaded = {mod: sys.modules[mod] for mod in list(sys.modules)
              if mod.split(".")[0] in (module, bundle)}
    try:
        staged = staging / f"{module}.py"
        text = script.read_text() if source is None else source
        staged.write_text(rewrite_imports(text, "pneumo_fmu", bundle))
        pkg = staging / bundle
        pkg.mkdir()
        for f in _package_files(script, source):
            dst = pkg / f.relative_to(PACKAGE_DIR)
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, dst)
        manifest = staging / "bundle_manifest.json"
        manifest.write_text(
            json.dumps({"fmu": name, "slave_module": module, "bundle": bundle, "hash": digest,
                        **({"fmiVersion": "3.0"} if fmi == 3 else {})})
        )
        project = [pkg, manifest] + ([_stage_pythonfmu(staging)] if fmi == 3 else [])
        # the builder writes <dest>/<class name>.fmu; build into the staging folder and move
        # the finished FMU into place, so out_dir never holds a half-built FMU
        fmu = Path(FmuBuilder.build_FMU(staged, dest=staging, project_files=project))
        with zipfile.ZipFile(fmu) as z:
            md = z.read("modelDescription.xml")
        # pythonfmu draws a time-based GUID at each build: derive it from the content
        # instead, so that two builds of one commit give the same bytes (the binary does
        # not check it; the master compares it with the manifest's)
        guid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"pneumo-fmu:{name}:{digest}"))
        # (the FMI 3.0 variant has its own digest: its generated script differs)
        info = json.loads(manifest.read_text())
        info["guid"] = guid  # lets a master detect a modelDescription from another build
        patch = patch_model_description3 if fmi == 3 else patch_model_description
        normalize_zip(fmu, {
            "modelDescription.xml": patch(md, TABLES[name], DEFAULT_EXPERIMENTS[name],
                                          guid=guid),
        })
        # the SHA-256 of every other file of the FMU, checked by the master before it loads
        # one (an edited physics module or binary is refused, not run)
        with zipfile.ZipFile(fmu) as z:
            info["files"] = {
                item.filename: hashlib.sha256(z.read(item.filename)).hexdigest()
                for item in z.infolist() if not item.is_dir()
                and item.filename not in (MANIFEST, "modelDescription.xml")
            }  # the modelDescription is checked by its GUID and by its variables
        normalize_zip(fmu, {MANIFEST: json.dumps(info, sort_keys=True).encode()})
        target = out_dir / f"{name}.fmu"
        shutil.move(str(fmu), target)
        return target
    finally:
        # undo the builder's side effects on this interpreter
        while str(staging) in sys.path:
            sys.path.remove(str(staging))
        for mod in list(sys.modules):
            if mod.split(".")[0] in (module, bundle):
                del sys.modules[mod]
        sys.modules.update(loaded)
        shutil.rmtree(staging, ignore_errors=True)


def check_extracted(unzipdir):
    """Problems of an extracted FMU against its bundle manifest (empty list: intact).

    Checks that the manifest is there and readable, that ``resources/slavemodule.txt``
    names the slave module it records (pythonfmu 0.7.0 crashes the process on an FMU
    without it), and that every file the manifest lists has its recorded SHA-256 (no file
    missing, none edited). A file added since the build is not looked for.

    Parameters
    ----------
    unzipdir : str or Path
        Folder the FMU was extracted into.

    Returns
    -------
    list of str
    """
    root = Path(unzipdir)
    try:
        info = json.loads((root / MANIFEST).read_text())
    except OSError:
        return [f"{MANIFEST} is missing: not an FMU built by pneumo-fmu, or altered since"]
    except ValueError:
        return [f"{MANIFEST} is not valid JSON: the FMU was altered since it was built"]
    problems = []
    try:
        named = (root / "resources" / "slavemodule.txt").read_text().strip()
    except OSError:
        named = None
        problems.append("resources/slavemodule.txt is missing: pythonfmu cannot find the "
                        "slave (loading it would crash the process)")
    module = info.get("slave_module") if isinstance(info, dict) else None
    if named is not None and module and named != f"{module}.py" and named != module:
        problems.append(f"resources/slavemodule.txt names {named!r}, the build made "
                        f"{module!r}")
    files = info.get("files") if isinstance(info, dict) else None
    if not isinstance(files, dict):
        return problems + [f"{MANIFEST} lists no file hashes (built by an older pneumo-fmu): "
                           "rebuild the FMU"]
    for name, digest in sorted(files.items()):
        if name == "resources/slavemodule.txt" and named is None:
            continue  # reported above
        try:
            data = (root / name).read_bytes()
        except OSError:
            problems.append(f"{name} is missing (it was in the FMU when it was built)")
            continue
        if hashlib.sha256(data).hexdigest() != digest:
            problems.append(f"{name} differs from the file built into the FMU (edited since)")
    return problems


def check_fmu(fmu):
    """:func:`check_extracted` of an ``.fmu`` file (extracted into a temporary folder)."""
    tmp = Path(tempfile.mkdtemp(prefix="pneumo_fmu_check_"))
    try:
        with zipfile.ZipFile(fmu) as z:
            z.extractall(tmp)
        return check_extracted(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def bundled_hash(fmu):
    """Hash recorded in a built FMU's manifest, or None if it has none."""
    try:
        with zipfile.ZipFile(fmu) as z:
            return json.loads(z.read(MANIFEST))["hash"]
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None


def needs_build(out_dir, names=None, fmi=2):
    """Names of the FMUs in ``out_dir`` that are missing or were built from other sources.

    A file that is not an FMU built by this project (unreadable, corrupt, or without its
    manifest) is never listed: it is not overwritten, and loading it gives a clear error.
    ``names`` defaults to every FMU of FMI version ``fmi`` (the FMI 3.0 variants are the
    three of the loop).
    """
    out_dir = Path(out_dir)
    if names is None:
        names = FMU_NAMES if fmi == 3 else ALL_FMU_NAMES
    todo = []
    for name in names:
        path = out_dir / f"{name}.fmu"
        if not path.exists():
            todo.append(name)
            continue
        digest = bundled_hash(path)
        if digest is not None and digest != content_hash(*_script(name, fmi)):
            todo.append(name)
    return todo


def fmi3_dir(out_dir):
    """Folder of the FMI 3.0 variants built with the FMI 2.0 FMUs of ``out_dir``."""
    return Path(out_dir) / FMI3_DIR


def build_all(out_dir="dist", only_if_needed=False, fmi="2"):
    """Build every FMU into ``out_dir``: the three of the loop and the closed loop.

    Parameters
    ----------
    out_dir : str or Path
    only_if_needed : bool
        Rebuild only the FMUs that are missing or whose bundled sources differ.
    fmi : {"2", "3", "both"}
        FMI 2.0 FMUs in ``out_dir``, FMI 3.0 variants of the three of the loop in
        ``out_dir/fmi3/`` (:func:`fmi3_dir`, same file names), or both.

    Returns
    -------
    dict
        ``{name: Path}`` of the FMUs: FMI 2.0 (:data:`~.interface.ALL_FMU_NAMES`) unless
        ``fmi`` is "3" (FMI 3.0, :data:`~.interface.FMU_NAMES`).
        ``PneumaticServo.ssp``, the SSP package wiring the three, is written beside them
        (in ``fmi3/`` too, with the FMI 3.0 FMUs);
        every archive is reproducible (:mod:`.reproducible`).
    """
    fmi = str(fmi)
    if fmi not in FMI_CHOICES:
        raise ValueError(f"fmi = {fmi!r} is not one of {', '.join(FMI_CHOICES)}")
    out_dir = Path(out_dir)
    built = {}
    if fmi in ("3", "both"):
        d3 = fmi3_dir(out_dir)
        todo = needs_build(d3, fmi=3) if only_if_needed else list(FMU_NAMES)
        for name in todo:
            build_fmu(name, d3, fmi=3)
        if todo or not (d3 / SSP_NAME).is_file():
            from .ssp import write_ssp

            write_ssp(d3)  # the same package with the FMI 3.0 FMUs (ecos reads it)
        built = {name: d3 / f"{name}.fmu" for name in FMU_NAMES}
    if fmi == "3":
        return built
    todo = needs_build(out_dir) if only_if_needed else list(ALL_FMU_NAMES)
    for name in todo:
        build_fmu(name, out_dir)
    ours = all(bundled_hash(out_dir / f"{name}.fmu") is not None for name in FMU_NAMES)
    loop_changed = any(name in FMU_NAMES for name in todo)
    if ours and (loop_changed or not (out_dir / SSP_NAME).is_file()):
        from .ssp import write_ssp

        write_ssp(out_dir)  # the SSP package embeds copies of the FMUs
    return {name: out_dir / f"{name}.fmu" for name in ALL_FMU_NAMES}


def ensure_fmus(out_dir, echo=None, fmi=2):
    """Build the FMUs into ``out_dir`` that are missing or were built from other sources.

    Parameters
    ----------
    out_dir : str or Path
    echo : callable, optional
        Called with one line naming the FMUs it builds, if any.
    fmi : {2, 3}
        The FMI 2.0 FMUs of ``out_dir``, or the FMI 3.0 variants in ``out_dir/fmi3/``.

    Returns
    -------
    list of str
        The names of the FMUs built.
    """
    folder = fmi3_dir(out_dir) if fmi == 3 else Path(out_dir)
    todo = needs_build(folder, fmi=fmi)
    if todo:
        if echo:
            echo(f"building {', '.join(todo)} into {folder}/")
        build_all(out_dir, only_if_needed=True, fmi=str(fmi))
    return todo

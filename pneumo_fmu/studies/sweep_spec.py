"""Sweep specifications: TOML parsing, validation, case expansion and case identity.

A sweep spec is a TOML file with up to four tables (see :func:`load_spec` for the format).
Every parameter is addressed by a *dotted name*; the cases are the full product of the
``[grid]`` values times ``samples`` seeded Monte Carlo draws of the ``[random]``
distributions, on top of the ``[fixed]`` values. Each case is identified by a hash of a
canonical JSON of its inputs, stable across runs, processes and machines.

Parameter names
---------------
``preset`` (a name of :data:`~pneumo_fmu.model.config.PRESETS`, default ``paper``), ``law``,
``pressure_law``, ``discretization``, ``equivalent_control``, ``differentiator``, ``accel``
(the controller options: the preset's unless given), ``scenario``, ``fidelity`` (the plant
fidelity, ``ideal``, ``realistic`` or ``bench``), ``coupling`` (``gauss-seidel`` or ``jacobi``),
``stop_time`` [s], ``Ts`` [s], ``y0`` [m]
    Run settings (:class:`~pneumo_fmu.model.config.SimulationConfig`); any other scalar
    field of SimulationConfig is a run setting under its own name too.
``commission`` (true or false, default false)
    Commission the case's controller on its plant before the case runs: one run in the
    reference engine, from whose measurements the plant's friction is identified into the
    observer (:func:`pneumo_fmu.studies.commission.commission`).
``plant.<name>`` (alias ``bench.<name>``)
    The true plant's bench (:class:`~pneumo_fmu.model.params.BenchParameters`), e.g. ``plant.M``
    [kg], ``plant.p_s`` [Pa, absolute], ``plant.leak`` [-].
``nominal.<name>``
    The bench the controller believes (default: the representative bench). Sweeping
    ``plant.*`` with ``nominal.*`` left alone is a study of modelling errors.
``effects.<name>``
    Effects of the plant (:class:`~pneumo_fmu.model.params.RealisticEffects`): ``effects.F_c``
    [N], ``effects.b_factor`` [-], ``effects.tau_spool`` [s], ...; they start from the
    fidelity's values.
``bench_effects.<name>``
    Effects of the bench plant (:class:`~pneumo_fmu.model.params.BenchEffects`, docs/bench.md),
    e.g. ``bench_effects.line_L`` [m], ``bench_effects.F_s`` [N]; they start from the
    ``bench`` preset and apply to ``fidelity = "bench"`` only.
``sensors.<name>``, ``sensors.noise_scale``
    Sensing chain (:class:`~pneumo_fmu.model.params.SensorParameters`), starting from the
    fidelity's values; ``sensors.noise_scale`` [-] multiplies ``sigma_y``, ``sigma_v`` and
    ``sigma_p`` together.
``gains.<name>`` (``gains.lambda`` is an alias of ``gains.lambda_``)
    Controller gains (:class:`~pneumo_fmu.model.params.ControllerGains`).
``trajectory.<name>``
    Reference trajectory (:class:`~pneumo_fmu.model.reference.TrajectoryParameters`).
``scale.<parameter>``
    A multiplier [-] on the base value of a numeric parameter of the groups above: the value
    the spec fixes, or else the fidelity's or the library's default. For instance
    ``scale.plant.leak`` in [0, 3] is 0 to 3 times the bench's 2 % null leakage, and
    ``scale.effects.b_factor`` in [0.5, 3] is 0.5 to 3 times the realistic plant's viscous
    friction (2 x the nominal b).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import zlib
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from ..engines.couplings import COUPLINGS
from ..model.config import DEFAULT_STOP_TIME, PRESETS, SimulationConfig, preset_config
from ..model.control import ACCEL_ESTIMATORS, DIFFERENTIATORS, DISCRETIZATIONS, LAWS, PRESSURE_LAWS
from ..model.params import (
    BENCH_EFFECTS,
    PLANT_FIDELITIES,
    BenchEffects,
    BenchParameters,
    ControllerGains,
    RealisticEffects,
    SensorParameters,
    effects_for,
)
from ..model.reference import SCENARIOS, TrajectoryParameters

__all__ = [
    "SPEC_FORMAT",
    "INVALID_POLICIES",
    "COUPLINGS",
    "Distribution",
    "SweepSpec",
    "Case",
    "Expansion",
    "load_spec",
    "parse_spec",
    "expand_cases",
    "case_id",
    "canonical_json",
    "case_config",
    "parameter_kind",
]

#: Version of the case-identity scheme (part of every case hash).
SPEC_FORMAT = 1
#: What to do with a case whose parameters are invalid (e.g. lambda_M <= lambda_m).
INVALID_POLICIES = ("error", "skip", "row")

_RUN_KEYS = {
    "preset": ("str", tuple(PRESETS)),
    "law": ("str", tuple(LAWS)),
    "scenario": ("str", SCENARIOS),
    "fidelity": ("str", PLANT_FIDELITIES),
    "coupling": ("str", COUPLINGS),
    "accel": ("str", ACCEL_ESTIMATORS),
    "pressure_law": ("str", tuple(PRESSURE_LAWS)),
    "discretization": ("str", tuple(DISCRETIZATIONS)),
    "equivalent_control": ("bool", None),
    "differentiator": ("str", tuple(DIFFERENTIATORS)),
    "stop_time": ("float", None),
    "Ts": ("float", None),
    "y0": ("float", None),
    "commission": ("bool", None),
}
#: Other scalar settings of SimulationConfig are run keys too (validated by it).
_CONFIG_GROUPS = ("plant", "gains", "bench", "nominal", "effects", "sensors", "trajectory",
                  "bench_effects")
for _f in fields(SimulationConfig):
    _kind = str(_f.type).split("|")[0].strip()
    if _f.name not in _CONFIG_GROUPS and _f.name not in _RUN_KEYS and \
            _kind in ("str", "float", "int", "bool"):
        _RUN_KEYS[_f.name] = (_kind, None)
_RUN_KEYS_OWN = ("preset", "law", "scenario", "fidelity", "coupling", "accel", "pressure_law",
                 "discretization", "equivalent_control", "differentiator", "stop_time", "Ts",
                 "y0", "commission")
_RUN_DEFAULTS = {"law": "twisting", "scenario": "tracking", "fidelity": "realistic",
                 "coupling": "gauss-seidel", "Ts": 1e-3}
_GROUPS = {
    "plant": BenchParameters,
    "nominal": BenchParameters,
    "effects": RealisticEffects,
    "bench_effects": BenchEffects,
    "sensors": SensorParameters,
    "gains": ControllerGains,
    "trajectory": TrajectoryParameters,
}
_GROUP_ALIASES = {"bench": "plant"}
_FIELD_ALIASES = {("gains", "lambda"): "lambda_"}
_EXCLUDED = {("trajectory", "scenario"): "use the run setting 'scenario'"}
_VIRTUAL = {"sensors.noise_scale": "float"}
_NOISE_FIELDS = ("sigma_y", "sigma_v", "sigma_p")
_SWEEP_KEYS = ("name", "description", "samples", "seed", "invalid")
_TABLES = ("sweep", "fixed", "grid", "random")
_RANDOM_KINDS = ("uniform", "loguniform", "integers", "choice")
_GRID_KINDS = ("values", "linspace", "geomspace")
_MAX_CASES = 10_000_000

_KEY_HELP = (
    "preset, law, pressure_law, discretization, equivalent_control, differentiator, accel, "
    "scenario, fidelity, coupling, stop_time, Ts, y0, plant.<name> (alias "
    "bench.<name>), nominal.<name>, effects.<name>, bench_effects.<name>, sensors.<name>, "
    "sensors.noise_scale, "
    "gains.<name>, trajectory.<name>, scale.<numeric parameter>, or another scalar setting "
    "of SimulationConfig"
)


def _field_kinds(cls):
    return {f.name: str(f.type).split("|")[0].strip() for f in fields(cls)}


def parameter_kind(key):
    """Normalise a dotted parameter name and return it with its kind.

    Parameters
    ----------
    key : str
        Dotted name, e.g. ``"plant.M"``, ``"bench.leak"``, ``"scale.plant.leak"``.

    Returns
    -------
    (str, str)
        The canonical name (aliases resolved: ``bench.`` -> ``plant.``, ``gains.lambda`` ->
        ``gains.lambda_``) and its kind, ``"float"``, ``"int"`` or ``"str"``.

    Raises
    ------
    ValueError
        If the name is not a sweep parameter; the message lists the valid names.

    Examples
    --------
    >>> parameter_kind("bench.M")
    ('plant.M', 'float')
    >>> parameter_kind("scale.bench.leak")
    ('scale.plant.leak', 'float')
    """
    if not isinstance(key, str) or not key:
        raise ValueError(f"parameter name {key!r} is not a non-empty string")
    if key.startswith("scale."):
        inner, kind = parameter_kind(key[len("scale."):])
        if inner in _RUN_KEYS or inner in _VIRTUAL or inner.startswith("scale.") or kind != "float":
            raise ValueError(
                f"{key!r}: scale. applies to a real-valued parameter of plant, nominal, "
                f"effects, sensors, gains or trajectory"
            )
        return "scale." + inner, "float"
    if key in _RUN_KEYS:
        return key, _RUN_KEYS[key][0]
    group, dot, name = key.partition(".")
    group = _GROUP_ALIASES.get(group, group)
    if not dot or group not in _GROUPS or not name:
        raise ValueError(f"unknown parameter {key!r}; sweep parameters are {_KEY_HELP}")
    canonical = f"{group}.{_FIELD_ALIASES.get((group, name), name)}"
    if canonical in _VIRTUAL:
        return canonical, _VIRTUAL[canonical]
    name = canonical.partition(".")[2]
    if (group, name) in _EXCLUDED:
        raise ValueError(f"parameter {key!r} cannot be swept: {_EXCLUDED[(group, name)]}")
    kinds = _field_kinds(_GROUPS[group])
    if name not in kinds:
        known = sorted(n for n in kinds if (group, n) not in _EXCLUDED)
        if group == "sensors":
            known.append("noise_scale")
        raise ValueError(
            f"unknown parameter {key!r}: {group} has no parameter {name!r}; "
            f"known: {', '.join(known)}"
        )
    return canonical, kinds[name]


def _coerce(where, key, kind, value):
    """A TOML value as the parameter's kind, or a ValueError naming the key."""
    if kind == "bool":
        if not isinstance(value, bool):
            raise ValueError(f"{where} {key!r}: expected true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ValueError(f"{where} {key!r}: expected a string, got {value!r}")
        choices = _RUN_KEYS.get(key, (None, None))[1]
        if choices is not None and value not in choices:
            raise ValueError(
                f"{where} {key!r}: {value!r} is not one of {', '.join(choices)}"
            )
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} {key!r}: expected a number, got {value!r}")
    if kind == "int":
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f"{where} {key!r}: expected an integer, got {value!r}")
        return int(value)
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{where} {key!r}: {value!r} is not a finite number")
    return value


@dataclass(frozen=True)
class Distribution:
    """A ``[random]`` distribution.

    Parameters
    ----------
    kind : {"uniform", "loguniform", "integers", "choice"}
        ``uniform = [low, high]``: uniform on [low, high); ``loguniform = [low, high]``:
        log-uniform, 0 < low < high; ``integers = [low, high]``: uniform integers, both ends
        included; ``choice = [a, b, ...]``: one of the values, equally likely.
    args : tuple
        The bounds or the choices, in the parameter's unit.
    """

    kind: str
    args: tuple

    def sample(self, rng, n):
        """Draw ``n`` values with the numpy Generator ``rng`` (a list of Python scalars)."""
        if self.kind == "uniform":
            return [float(x) for x in rng.uniform(self.args[0], self.args[1], n)]
        if self.kind == "loguniform":
            lo, hi = math.log(self.args[0]), math.log(self.args[1])
            return [float(math.exp(x)) for x in rng.uniform(lo, hi, n)]
        if self.kind == "integers":
            return [int(x) for x in rng.integers(self.args[0], self.args[1], n, endpoint=True)]
        idx = rng.integers(0, len(self.args), n)
        return [self.args[i] for i in idx]

    def as_toml(self):
        """The distribution as its TOML inline-table dictionary."""
        return {self.kind: list(self.args)}


def _parse_distribution(key, kind, spec):
    where = f"[random] {key!r}"
    if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in _RANDOM_KINDS:
        raise ValueError(
            f"{where}: expected one of {{ uniform = [low, high] }}, {{ loguniform = [low, high] "
            f"}}, {{ integers = [low, high] }}, {{ choice = [values] }}; got {spec!r}"
        )
    dist, args = next(iter(spec.items()))
    if not isinstance(args, list) or not args:
        raise ValueError(f"{where}: {dist} needs a non-empty list, got {args!r}")
    if dist == "choice":
        values = tuple(_coerce(where, key, kind, v) for v in args)
        if len(set(values)) != len(values):
            raise ValueError(f"{where}: choice lists a value twice: {list(args)!r}")
        return Distribution("choice", values)
    if kind == "str":
        raise ValueError(f"{where}: a string parameter takes {{ choice = [...] }}, not {dist}")
    if len(args) != 2:
        raise ValueError(f"{where}: {dist} needs [low, high], got {args!r}")
    lo, hi = (_coerce(where, key, "int" if dist == "integers" else "float", v) for v in args)
    if dist == "integers":
        if not lo <= hi:
            raise ValueError(f"{where}: integers needs low <= high, got [{lo}, {hi}]")
    elif kind == "int":
        raise ValueError(f"{where}: an integer parameter takes integers or choice, not {dist}")
    elif not lo < hi:
        raise ValueError(f"{where}: {dist} needs low < high, got [{lo:g}, {hi:g}]")
    if dist == "loguniform" and lo <= 0:
        raise ValueError(f"{where}: loguniform needs 0 < low, got [{lo:g}, {hi:g}]")
    return Distribution(dist, (lo, hi))


def _parse_grid_axis(key, kind, spec):
    where = f"[grid] {key!r}"
    if isinstance(spec, dict):
        if len(spec) != 1 or next(iter(spec)) not in _GRID_KINDS:
            raise ValueError(
                f"{where}: expected a list of values, {{ values = [...] }}, "
                f"{{ linspace = [start, stop, n] }} or {{ geomspace = [start, stop, n] }}; "
                f"got {spec!r}"
            )
        how, args = next(iter(spec.items()))
        if how == "values":
            spec = args
        else:
            if kind == "str":
                raise ValueError(f"{where}: a string parameter takes a list of values")
            if (not isinstance(args, list) or len(args) != 3 or isinstance(args[2], bool)
                    or not isinstance(args[2], int) or args[2] < 1):
                raise ValueError(f"{where}: {how} needs [start, stop, n] with n >= 1 an "
                                 f"integer, got {args!r}")
            a, b = (_coerce(where, key, "float", v) for v in args[:2])
            if how == "geomspace" and (a <= 0 or b <= 0):
                raise ValueError(f"{where}: geomspace needs start, stop > 0, got {args!r}")
            fn = np.linspace if how == "linspace" else np.geomspace
            spec = [float(x) for x in fn(a, b, args[2])]
    if not isinstance(spec, list) or not spec:
        raise ValueError(f"{where}: expected a non-empty list of values, got {spec!r}")
    values = [_coerce(where, key, kind, v) for v in spec]
    if len(set(values)) != len(values):
        raise ValueError(f"{where}: a value is listed twice in {values!r}")
    return tuple(values)


def _is_parameter(name):
    try:
        parameter_kind(name)
    except ValueError:
        return False
    return True


def _flatten(table, where, is_leaf, prefix=""):
    """Flatten TOML nested tables (``plant.M = 1`` is ``{"plant": {"M": 1}}``) to dotted keys."""
    out = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and not is_leaf(value) and not _is_parameter(name):
            out.update(_flatten(value, where, is_leaf, name + "."))
        else:
            out[name] = value
    return out


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep specification (see :func:`load_spec`).

    Parameters
    ----------
    name : str
        Name of the sweep (default: the spec file's stem).
    fixed : dict
        ``{canonical name: value}`` applied to every case.
    grid : dict
        ``{canonical name: tuple of values}``; the cases are their full product.
    random : dict
        ``{canonical name: Distribution}``, each drawn ``samples`` times.
    samples : int
        Monte Carlo samples (0 without ``[random]``).
    seed : int
        Seed of the draws; each parameter has its own stream, derived from the seed and its
        name, so adding a parameter does not change the draws of the others.
    invalid : {"error", "skip", "row"}
        A case whose parameters are rejected (e.g. ``gains.lambda_M <= gains.lambda_m``):
        refuse the spec, skip the case, or run it as a failed row with the message.
    description : str
    source : str
        File the spec was read from ('' if parsed from a string).
    """

    name: str = "sweep"
    fixed: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    random: dict = field(default_factory=dict)
    samples: int = 0
    seed: int = 0
    invalid: str = "error"
    description: str = ""
    source: str = ""

    def input_keys(self):
        """``[(name, kind)]`` of every input column of a case, run settings first."""
        keys = dict.fromkeys((*_RUN_DEFAULTS, "stop_time"))
        keys.update(dict.fromkeys((*self.fixed, *self.grid, *self.random)))
        run_first = [k for k in _RUN_KEYS if k in keys]
        rest = [k for k in keys if k not in _RUN_KEYS]
        return [(k, parameter_kind(k)[1]) for k in (*run_first, *rest)]

    @property
    def swept(self):
        """Names of the parameters that vary between cases (grid, then random)."""
        return [*self.grid, *self.random]

    @property
    def n_cases(self):
        """Number of cases before invalid ones are skipped."""
        n = 1
        for values in self.grid.values():
            n *= len(values)
        return n * (self.samples if self.random else 1)

    def as_dict(self):
        """The spec as a JSON-friendly dictionary (the TOML tables)."""
        return {
            "sweep": {"name": self.name, "description": self.description,
                      "samples": self.samples, "seed": self.seed, "invalid": self.invalid},
            "fixed": dict(self.fixed),
            "grid": {k: list(v) for k, v in self.grid.items()},
            "random": {k: d.as_toml() for k, d in self.random.items()},
        }


def parse_spec(data, name="sweep", source=""):
    """Validate a spec given as the dictionary of its TOML tables.

    Parameters
    ----------
    data : dict
        ``{"sweep": {...}, "fixed": {...}, "grid": {...}, "random": {...}}``.
    name : str
        Default name of the sweep.
    source : str
        Where the spec comes from, for messages.

    Returns
    -------
    SweepSpec

    Raises
    ------
    ValueError
        On any problem, with a one-line message naming the table and the key.
    """
    if not isinstance(data, dict):
        raise ValueError("a sweep spec is a TOML document of tables")
    unknown = [k for k in data if k not in _TABLES]
    if unknown:
        raise ValueError(f"unknown table [{unknown[0]}]; a sweep spec has [sweep], [fixed], "
                         f"[grid] and [random]")
    for table in _TABLES:
        if table in data and not isinstance(data[table], dict):
            raise ValueError(f"[{table}] must be a table, got {data[table]!r}")
    head = data.get("sweep", {})
    bad = [k for k in head if k not in _SWEEP_KEYS]
    if bad:
        raise ValueError(f"[sweep] has no setting {bad[0]!r}; settings: {', '.join(_SWEEP_KEYS)}")
    sweep_name = head.get("name", name)
    if not isinstance(sweep_name, str) or not sweep_name:
        raise ValueError(f"[sweep] 'name': expected a non-empty string, got {sweep_name!r}")
    description = head.get("description", "")
    if not isinstance(description, str):
        raise ValueError(f"[sweep] 'description': expected a string, got {description!r}")
    invalid = head.get("invalid", "error")
    if invalid not in INVALID_POLICIES:
        raise ValueError(f"[sweep] 'invalid': {invalid!r} is not one of "
                         f"{', '.join(INVALID_POLICIES)}")
    seed = head.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ValueError(f"[sweep] 'seed': expected an integer in [0, 2**63), got {seed!r}")

    def is_distribution(v):
        return len(v) == 1 and next(iter(v)) in _RANDOM_KINDS

    def is_axis(v):
        return len(v) == 1 and next(iter(v)) in _GRID_KINDS

    seen = {}
    fixed, grid, random = {}, {}, {}
    for table, is_leaf, target in (("fixed", lambda v: False, fixed),
                                   ("grid", is_axis, grid),
                                   ("random", is_distribution, random)):
        for raw, value in _flatten(data.get(table, {}), table, is_leaf).items():
            try:
                key, kind = parameter_kind(raw)
            except ValueError as exc:
                raise ValueError(f"[{table}] {exc}") from None
            if key in seen:
                raise ValueError(f"parameter {key!r} is given twice ([{seen[key]}] and "
                                 f"[{table}]); give each parameter once")
            seen[key] = table
            if table == "fixed":
                target[key] = _coerce("[fixed]", key, kind, value)
            elif table == "grid":
                target[key] = _parse_grid_axis(key, kind, value)
            else:
                target[key] = _parse_distribution(key, kind, value)
    samples = head.get("samples")
    if random:
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise ValueError(f"[sweep] 'samples': [random] needs a number of Monte Carlo "
                             f"samples >= 1, got {samples!r}")
    elif samples is not None:
        raise ValueError("[sweep] 'samples' is given but there is no [random] table to sample")
    spec = SweepSpec(sweep_name, fixed, grid, random, samples or 0, seed, invalid,
                     description, source)
    if spec.n_cases > _MAX_CASES:
        raise ValueError(f"the spec expands to {spec.n_cases} cases, more than {_MAX_CASES}")
    return spec


def load_spec(path):
    """Read and validate a sweep spec from a TOML file.

    The format::

        [sweep]                      # settings, all optional
        name = "robustness"          # default: the file's stem
        samples = 200                # Monte Carlo samples, required with [random]
        seed = 2026                  # seed of the draws (default 0)
        invalid = "error"            # invalid case: "error" (refuse), "skip" or "row"

        [fixed]                      # one value per parameter, for every case
        scenario = "tracking"
        fidelity = "realistic"
        stop_time = 8.0              # [s]

        [grid]                       # lists of values; the cases are their full product
        law = ["twisting", "prescribed"]
        "gains.lambda_m" = { linspace = [20.0, 80.0, 4] }   # also geomspace, values

        [random]                     # distributions, drawn `samples` times
        "plant.M" = { uniform = [10.0, 30.0] }              # [kg]
        "scale.plant.leak" = { uniform = [0.0, 3.0] }       # x the bench's 2 % leak
        "sensors.seed" = { integers = [0, 999999] }         # also loguniform, choice

    The cases are ``samples`` x the product of the grid (each draw is combined with every
    grid point, so two laws see the same sampled plants); without ``[random]`` there is one
    case per grid point. Parameter names are those of this module's docstring; dotted
    names may be quoted keys or TOML nested tables. Values are SI, pressures absolute [Pa].

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    SweepSpec

    Raises
    ------
    OSError
        If the file cannot be read.
    ValueError
        If it is not valid TOML or not a valid spec (the message names the key).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise OSError(f"cannot read sweep spec {path}: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: invalid TOML: {exc}") from None
    try:
        return parse_spec(data, name=path.stem, source=str(path))
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def canonical_json(obj):
    """Canonical JSON text: sorted keys, no spaces, shortest round-trip floats, no NaN."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False)


def case_id(inputs):
    """Identity of a case: the first 16 hex digits of the SHA-256 of its canonical JSON.

    Parameters
    ----------
    inputs : dict
        ``{canonical parameter name: value}`` of the case (run settings included).

    Examples
    --------
    >>> case_id({"law": "twisting", "plant.M": 17.0})
    '10f3f593e961c11a'
    """
    payload = canonical_json({"format": SPEC_FORMAT, "inputs": inputs})
    return hashlib.sha256(payload.encode("ascii")).hexdigest()[:16]


@dataclass(frozen=True)
class Case:
    """One case of a sweep.

    Parameters
    ----------
    case_id : str
        :func:`case_id` of ``inputs``.
    index : int
        Position in the expansion of its spec (informational).
    inputs : dict
        ``{canonical parameter name: value}``: run settings and parameters.
    """

    case_id: str
    index: int
    inputs: dict

    @classmethod
    def from_inputs(cls, inputs, index=0):
        """Make a case from ``{name: value}``, names normalised and values coerced.

        Raises
        ------
        ValueError
            If a name is unknown or a value has the wrong type.
        """
        clean = {}
        for raw, value in inputs.items():
            key, kind = parameter_kind(raw)
            clean[key] = _coerce("case", key, kind, value)
        preset = PRESETS.get(clean.get("preset", "paper"), PRESETS["paper"])
        for key, value in _RUN_DEFAULTS.items():
            clean.setdefault(key, preset.options.get(key, value))
        if "stop_time" not in clean and clean["scenario"] in DEFAULT_STOP_TIME:
            clean["stop_time"] = float(DEFAULT_STOP_TIME[clean["scenario"]])
        return cls(case_id(clean), index, clean)


def case_config(inputs):
    """The :class:`SimulationConfig` and the coupling of a case.

    Parameters
    ----------
    inputs : dict
        ``{canonical parameter name: value}`` (see the module docstring). A run key it leaves
        out (``law``, ``scenario``, ``fidelity``, ``coupling``, ``Ts``) takes its preset's
        value, then the default, as in :meth:`Case.from_inputs`.

    Returns
    -------
    (SimulationConfig, str)

    Raises
    ------
    ValueError
        If a parameter is out of its range or parameters contradict each other; the message
        comes from the parameter classes and names the parameter and its allowed range.
    """
    run = {}
    changes = {g: {} for g in _GROUPS}
    scales, noise_scale = {}, None
    for raw, value in inputs.items():
        key, _ = parameter_kind(raw)
        if key in _RUN_KEYS:
            run[key] = value
        elif key == "sensors.noise_scale":
            noise_scale = value
        elif key.startswith("scale."):
            group, _, name = key[len("scale."):].partition(".")
            scales[(group, name)] = value
        else:
            group, _, name = key.partition(".")
            changes[group][name] = value
    preset = run.get("preset", "paper")
    if preset not in PRESETS:
        raise ValueError(f"preset {preset!r} is not one of {', '.join(PRESETS)}")
    for key, value in _RUN_DEFAULTS.items():  # what a case leaves out: its preset's, as a Case
        run.setdefault(key, PRESETS[preset].options.get(key, value))
    effects0, sensors0 = effects_for(run["fidelity"])
    bases = {
        "plant": BenchParameters(), "nominal": BenchParameters(), "effects": effects0,
        "bench_effects": BENCH_EFFECTS, "sensors": sensors0,
        "gains": PRESETS[preset].controller_gains(),
        "trajectory": TrajectoryParameters(scenario=run.get("scenario", "tracking")),
    }
    for (group, name), factor in scales.items():
        base = changes[group].get(name, getattr(bases[group], name))
        changes[group][name] = factor * base
    if noise_scale is not None:
        for name in _NOISE_FIELDS:
            base = changes["sensors"].get(name, getattr(bases["sensors"], name))
            changes["sensors"][name] = noise_scale * base
    objs = {g: (bases[g].replace(**changes[g]) if changes[g] else bases[g]) for g in _GROUPS}
    # the preset's controller options, then the case's explicit ones
    config = preset_config(
        preset, law=run["law"], scenario=run.get("scenario", "tracking"),
        plant=run["fidelity"], stop_time=run.get("stop_time"), Ts=run["Ts"],
        gains=objs["gains"], bench=objs["plant"], nominal=objs["nominal"],
        effects=objs["effects"], sensors=objs["sensors"],
        bench_effects=objs["bench_effects"] if changes["bench_effects"] else None,
        trajectory=objs["trajectory"] if changes["trajectory"] else None,
        y0=run.get("y0"),
        **{k: run.get(k) for k in ("accel", "pressure_law", "discretization",
                                   "equivalent_control", "differentiator")},
        **{k: v for k, v in run.items() if k not in _RUN_KEYS_OWN and k in _RUN_KEYS},
    )
    return config, run["coupling"]


def _explain_invalid(case, swept, error):
    """One line naming the key (or keys together) that make a case invalid."""
    run = {k: v for k, v in case.inputs.items() if k in _RUN_KEYS}
    for key in [k for k in case.inputs if k not in _RUN_KEYS]:
        try:
            case_config({**run, key: case.inputs[key]})
        except ValueError:
            return f"key {key!r} = {case.inputs[key]!r}: {error}"
    together = ", ".join(f"{k} = {case.inputs[k]!r}" for k in swept if k in case.inputs)
    return f"keys {together} together: {error}" if together else str(error)


@dataclass
class Expansion:
    """The cases of a spec.

    Parameters
    ----------
    cases : list of Case
        Cases to run, in expansion order, unique by ``case_id``.
    skipped : list of (Case, str)
        Invalid cases dropped by ``invalid = "skip"``, with the reason.
    duplicates : int
        Cases dropped because an earlier case had the same inputs.
    """

    cases: list
    skipped: list
    duplicates: int = 0


def expand_cases(spec):
    """Expand a spec into its cases and check each one's parameters.

    Order: for each Monte Carlo draw (outer), every grid point (inner, product of the grid
    axes in spec order). Invalid cases follow ``spec.invalid``.

    Parameters
    ----------
    spec : SweepSpec

    Returns
    -------
    Expansion

    Raises
    ------
    ValueError
        With ``invalid = "error"``, for the first invalid case: the message names the key
        (or the keys together) and the allowed range, and counts the invalid cases.
    """
    n = spec.samples if spec.random else 1
    draws = {}
    for key, dist in spec.random.items():
        seq = np.random.SeedSequence(spec.seed, spawn_key=(zlib.crc32(key.encode("utf-8")),))
        draws[key] = dist.sample(np.random.default_rng(seq), n)
    grid_keys = list(spec.grid)
    points = list(itertools.product(*(spec.grid[k] for k in grid_keys)))
    cases, skipped, invalid, seen, dup = [], [], [], set(), 0
    for i in range(n):
        sample = {k: draws[k][i] for k in spec.random}
        for point in points:
            inputs = {**spec.fixed, **dict(zip(grid_keys, point, strict=True)), **sample}
            case = Case.from_inputs(inputs, index=len(cases) + len(skipped) + len(invalid))
            if case.case_id in seen:
                dup += 1
                continue
            seen.add(case.case_id)
            try:
                case_config(case.inputs)
            except ValueError as exc:
                why = _explain_invalid(case, spec.swept, exc)
                if spec.invalid == "skip":
                    skipped.append((case, why))
                    continue
                if spec.invalid == "error":
                    invalid.append((case, why))
                    continue
            cases.append(case)
    if invalid:
        total = len(cases) + len(invalid)
        where = f"{spec.source}: " if spec.source else ""
        raise ValueError(
            f"{where}{len(invalid)} of {total} cases are invalid, first: {invalid[0][1]} "
            f"(set invalid = \"skip\" or \"row\" in [sweep] to skip them or record them as "
            f"failed rows)"
        )
    return Expansion(cases, skipped, dup)

"""Sweep specifications: TOML parsing and validation.

A sweep spec is a TOML file with up to four tables (see :func:`load_spec` for the format).
Every parameter is addressed by a *dotted name*, as in :mod:`.codec` (whose docstring lists
the names); the cases are the full product of the ``[grid]`` values times ``samples`` seeded
Monte Carlo draws of the ``[random]`` distributions, on top of the ``[fixed]`` values
(:mod:`.sweep_cases` expands them). Each case is identified by a hash of a canonical JSON of
its inputs, stable across runs, processes and machines.

The names of :mod:`.codec` and :mod:`.sweep_cases` that sweeps use are importable from here
too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from .codec import COUPLINGS, RUN_DEFAULTS, RUN_KEYS, case_config, coerce, parameter_kind
from .sweep_cases import (
    DRIFT_KEYS,
    SPEC_FORMAT,
    Case,
    Expansion,
    canonical_json,
    case_id,
    expand_cases,
    sweep_key,
)

__all__ = [
    "SPEC_FORMAT",
    "DRIFT_KEYS",
    "INVALID_POLICIES",
    "MAX_CASES",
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

#: What to do with a case whose parameters are invalid (e.g. lambda_M <= lambda_m).
INVALID_POLICIES = ("error", "skip", "row")
_SWEEP_KEYS = ("name", "description", "samples", "seed", "invalid")
#: Characters a sweep name may not hold: it becomes a folder name under results/.
_NAME_FORBIDDEN = ("/", "\\", "\0")
_TABLES = ("sweep", "fixed", "grid", "random")
_RANDOM_KINDS = ("uniform", "loguniform", "integers", "choice")
_GRID_KINDS = ("values", "linspace", "geomspace")
#: The most cases a spec may expand to. Every case is held (about 750 bytes) and checked (1
#: to 4 ms on a 2-core machine) before the first one runs, so 100 000 cases are about 75 MB
#: and 2 to 7 minutes of checks (shown as they go); split a larger study into several specs.
MAX_CASES = 100_000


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
        values = tuple(coerce(where, key, kind, v) for v in args)
        if len(set(values)) != len(values):
            raise ValueError(f"{where}: choice lists a value twice: {list(args)!r}")
        return Distribution("choice", values)
    if kind == "str":
        raise ValueError(f"{where}: a string parameter takes {{ choice = [...] }}, not {dist}")
    if len(args) != 2:
        raise ValueError(f"{where}: {dist} needs [low, high], got {args!r}")
    lo, hi = (coerce(where, key, "int" if dist == "integers" else "float", v) for v in args)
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
            if args[2] > MAX_CASES:  # refused before the values are made
                raise ValueError(f"{where}: {how} asks for {args[2]} values, more than "
                                 f"MAX_CASES = {MAX_CASES}, the most cases a sweep holds")
            a, b = (coerce(where, key, "float", v) for v in args[:2])
            if how == "geomspace" and (a <= 0 or b <= 0):
                raise ValueError(f"{where}: geomspace needs start, stop > 0, got {args!r}")
            fn = np.linspace if how == "linspace" else np.geomspace
            spec = [float(x) for x in fn(a, b, args[2])]
    if not isinstance(spec, list) or not spec:
        raise ValueError(f"{where}: expected a non-empty list of values, got {spec!r}")
    values = [coerce(where, key, kind, v) for v in spec]
    if len(set(values)) != len(values):
        raise ValueError(f"{where}: a value is listed twice in {values!r}")
    return tuple(values)


def _is_parameter(name):
    try:
        sweep_key(name)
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
        keys = dict.fromkeys((*RUN_DEFAULTS, "stop_time"))
        keys.update(dict.fromkeys((*self.fixed, *self.grid, *self.random)))
        run_first = [k for k in RUN_KEYS if k in keys]
        rest = [k for k in keys if k not in RUN_KEYS]
        return [(k, sweep_key(k)[1]) for k in (*run_first, *rest)]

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
    if any(c in sweep_name for c in _NAME_FORBIDDEN) or ".." in sweep_name:
        raise ValueError(f"[sweep] 'name': {sweep_name!r} names the results folder "
                         "results/sweep-<name>: no '/', '\\', '..' nor NUL in it")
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
                key, kind = sweep_key(raw)
            except ValueError as exc:
                raise ValueError(f"[{table}] {exc}") from None
            if key in seen:
                raise ValueError(f"parameter {key!r} is given twice ([{seen[key]}] and "
                                 f"[{table}]); give each parameter once")
            seen[key] = table
            if table == "fixed":
                target[key] = coerce("[fixed]", key, kind, value)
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
    if spec.n_cases > MAX_CASES:
        raise ValueError(f"the spec expands to {spec.n_cases} cases, more than MAX_CASES = "
                         f"{MAX_CASES}, the most a sweep holds and checks before it starts "
                         "(about 750 bytes and 1-4 ms each): split it into several specs")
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
    case per grid point. A spec of more than :data:`MAX_CASES` (100 000) cases is refused.
    The drift keys ``drift.p_s``, ``drift.M`` and ``drift.delay`` (:mod:`.sweep_cases`) change
    the plant between a case's commissioning and its run (``commission = true`` only).
    Parameter names are those of this module's docstring; dotted names may be quoted keys
    or TOML nested tables. Values are SI, pressures absolute [Pa].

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
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
                         f"{exc.start}); a sweep spec is a TOML file, UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: invalid TOML: {exc}") from None
    try:
        return parse_spec(data, name=path.stem, source=str(path))
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None

"""The cases of a sweep: their identity, their expansion from a spec and their checks.

A case is ``{canonical parameter name: value}`` (the names of :mod:`.codec`, and the drift
keys below); its identity is a hash of a canonical JSON of its inputs, stable across runs,
processes and machines.

Drift between commissioning and operation
-----------------------------------------
A case with ``commission = true`` commissions its controller on its plant, then runs. The
drift keys (:data:`DRIFT_KEYS`) change the plant of that run, after commissioning (which
runs on the undrifted plant); the controller keeps its commissioned gains and nominal model:

``drift.p_s`` [Pa, absolute]
    The operating supply pressure (the plant's ``plant.p_s`` during the run).
``drift.M`` [kg]
    The operating moving mass (the plant's ``plant.M`` during the run).
``drift.delay`` [samples, an integer, may be negative]
    Added to the plant's ``bench_effects.comp_delay`` (``fidelity = "bench"`` only); the sum
    must lie in [0, :data:`~pneumo_fmu.model.params.COMP_DELAY_MAX`].

A drift key without ``commission = true`` is refused (:func:`case_plan`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import time
import zlib
from dataclasses import dataclass

import numpy as np

from ..model.config import DEFAULT_STOP_TIME, PRESETS
from ..model.params import COMP_DELAY_MAX
from .codec import RUN_DEFAULTS, RUN_KEYS, case_config, coerce, parameter_kind

__all__ = ["SPEC_FORMAT", "DRIFT_KEYS", "Case", "Expansion", "canonical_json", "case_id",
           "expand_cases", "sweep_key", "case_plan", "drifted"]

#: Version of the case-identity scheme (part of every case hash).
SPEC_FORMAT = 1


#: The drift keys of a case: ``{name: kind}`` (module docstring).
DRIFT_KEYS = {"drift.p_s": "float", "drift.M": "float", "drift.delay": "int"}


def sweep_key(raw):
    """The canonical name and kind of a case's key: a drift key (:data:`DRIFT_KEYS`) or a
    parameter of :func:`~.codec.parameter_kind` (whose errors it raises).

    >>> sweep_key("drift.delay"), sweep_key("bench.M")
    (('drift.delay', 'int'), ('plant.M', 'float'))
    """
    if raw in DRIFT_KEYS:
        return raw, DRIFT_KEYS[raw]
    if isinstance(raw, str) and raw.startswith("drift."):
        raise ValueError(f"unknown drift key {raw!r}; the drift keys are "
                         f"{', '.join(DRIFT_KEYS)}")
    return parameter_kind(raw)


def drifted(config, drift):
    """``config`` with its plant drifted: the operating plant of a commissioned case.

    Parameters
    ----------
    config : SimulationConfig
        The case's configuration (commissioned or not: only its plant changes).
    drift : dict
        ``{drift key: value}`` (:data:`DRIFT_KEYS`): ``drift.p_s`` [Pa] and ``drift.M`` [kg]
        replace the plant's ``p_s`` and ``M``; ``drift.delay`` [samples] adds to the bench
        plant's ``comp_delay``.

    Returns
    -------
    SimulationConfig
        Its gains, nominal model and options unchanged.

    Raises
    ------
    ValueError
        A drifted value out of its range (one line naming the drift key and the range), or
        ``drift.delay`` on a plant other than the bench.
    """
    if not drift:
        return config
    changes = {}
    bench = config.bench
    for name in ("p_s", "M"):
        if f"drift.{name}" in drift:
            try:
                bench = bench.replace(**{name: drift[f"drift.{name}"]})
            except ValueError as exc:  # named as the drift key, with the plant's range
                raise ValueError(str(exc).replace(f"parameter {name} ", f"drift.{name} ", 1)
                                 ) from None
    if bench is not config.bench:
        changes["bench"] = bench
    if "drift.delay" in drift:
        delay = drift["drift.delay"]
        if config.plant != "bench":
            raise ValueError(f"drift.delay = {delay!r} changes the bench plant's comp_delay: "
                             f"it needs fidelity 'bench', not {config.plant!r}")
        effects = config.plant_bench_effects()
        total = effects.comp_delay + delay
        if not 0 <= total <= COMP_DELAY_MAX:
            raise ValueError(
                f"drift.delay = {delay!r}: the drifted comp_delay = {effects.comp_delay} "
                f"{'-' if delay < 0 else '+'} {abs(delay)} = {total} is outside the allowed "
                f"range [0, {COMP_DELAY_MAX}] samples "
                f"(drift.delay in [{-effects.comp_delay}, "
                f"{COMP_DELAY_MAX - effects.comp_delay}] here)")
        changes["bench_effects"] = effects.replace(comp_delay=total)
    return dataclasses.replace(config, **changes)


def case_plan(inputs):
    """What a case runs: its configuration, its coupling and its drift, checked.

    Parameters
    ----------
    inputs : dict
        ``{canonical name: value}`` of the case.

    Returns
    -------
    (SimulationConfig, str, dict)
        The configuration of the undrifted plant (the one commissioning runs on), the
        coupling, and ``{drift key: value}`` (empty without drift) for :func:`drifted`.

    Raises
    ------
    ValueError
        A parameter out of its range, a drift key without ``commission = true``, or a
        drifted value out of its range.
    """
    drift = {k: v for k, v in inputs.items() if k in DRIFT_KEYS and v is not None}
    config, coupling = case_config({k: v for k, v in inputs.items() if k not in DRIFT_KEYS})
    if drift:
        if not inputs.get("commission"):
            raise ValueError(
                f"drift key {next(iter(drift))!r} needs commission = true: a drift is the "
                "change of the plant between commissioning and operation")
        drifted(config, drift)  # checked now, applied after commissioning
    return config, coupling, drift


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
            key, kind = sweep_key(raw)
            clean[key] = coerce("case", key, kind, value)
        preset = PRESETS.get(clean.get("preset", "paper"), PRESETS["paper"])
        for key, value in RUN_DEFAULTS.items():
            clean.setdefault(key, preset.options.get(key, value))
        if "stop_time" not in clean and clean["scenario"] in DEFAULT_STOP_TIME:
            clean["stop_time"] = float(DEFAULT_STOP_TIME[clean["scenario"]])
        return cls(case_id(clean), index, clean)



def _explain_invalid(case, swept, error):
    """One line naming the key (or keys together) that make a case invalid."""
    run = {k: v for k, v in case.inputs.items() if k in RUN_KEYS}
    for key in [k for k in case.inputs if k not in RUN_KEYS and k not in DRIFT_KEYS]:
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


def expand_cases(spec, report=None, every=5.0):
    """Expand a spec into its cases and check each one's parameters.

    Order: for each Monte Carlo draw (outer), every grid point (inner, product of the grid
    axes in spec order). Invalid cases follow ``spec.invalid``.

    Parameters
    ----------
    spec : SweepSpec
    report : callable, optional
        ``report(done, total)``, the cases checked so far of ``spec.n_cases``, every
        ``every`` seconds while the expansion runs (the checks take 1 to 4 ms a case).
    every : float
        [s]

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
    total, done, next_report = spec.n_cases, 0, time.monotonic() + every
    for i in range(n):
        sample = {k: draws[k][i] for k in spec.random}
        for point in points:
            done += 1
            if report is not None and time.monotonic() >= next_report:
                report(done - 1, total)
                next_report = time.monotonic() + every
            inputs = {**spec.fixed, **dict(zip(grid_keys, point, strict=True)), **sample}
            case = Case.from_inputs(inputs, index=len(cases) + len(skipped) + len(invalid))
            if case.case_id in seen:
                dup += 1
                continue
            seen.add(case.case_id)
            try:
                case_plan(case.inputs)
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

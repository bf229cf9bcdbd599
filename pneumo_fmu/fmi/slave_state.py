"""The FMU state of the slaves: what ``fmi2GetFMUstate`` saves and ``fmi2SetFMUstate`` checks.

:class:`FmuStateMixin` is the state half of :class:`~pneumo_fmu.fmi.slave.TableSlave`: the
saved state is the variables' values, the library object's own state (``core_state``), the
FMI state and the step bookkeeping, as plain JSON data. A restore checks the whole state
before it changes anything (known keys, types, finite values, outputs inside their declared
range, the next communication point against the library object's clock) and refuses with a
message naming the key, so that a refused restore leaves the instance as it was.
"""

from __future__ import annotations

import copy
import math
import sys

__all__ = ["FmuStateMixin", "MODES", "TIME_TOLERANCE", "STATE_TIME_TOLERANCE"]

#: The FMI 2.0 co-simulation states this runtime tracks, in their order of a run.
MODES = ("instantiated", "initializationMode", "stepComplete", "terminated")
_INST, _INIT, _STEP, _TERM = MODES
#: A communication point may differ from the previous one plus the previous step by this
#: much, relative to max(1 s, |t|) [-]: rounding of t0 + k h against a running sum.
TIME_TOLERANCE = 1e-9
#: A restored state's next communication point may differ from its start time plus the time
#: its library object has integrated by this much, relative to max(1 s, |t|) [-]: the
#: master's t0 + k h against the library's running sum of the steps, over any run.
STATE_TIME_TOLERANCE = 1e-6
_FLOAT_MAX = sys.float_info.max


def _is_time(t):
    """Whether ``t`` (plain JSON data) is a finite number of seconds."""
    return (not isinstance(t, bool) and isinstance(t, (int, float))
            and abs(t) <= _FLOAT_MAX)  # False for NaN; a huge int compares without overflow


def _non_finite(data):
    """Whether plain JSON-like ``data`` holds a NaN or an infinity."""
    if isinstance(data, float):
        return not math.isfinite(data)
    if isinstance(data, dict):
        return any(_non_finite(v) for v in data.values())
    if isinstance(data, (list, tuple)):
        return any(_non_finite(v) for v in data)
    return False



class FmuStateMixin:
    """Save and restore of a :class:`~pneumo_fmu.fmi.slave.TableSlave`'s FMU state.

    Uses the slave's ``VARIABLES``, ``value``/``set_value``, ``core``, ``_make_core``,
    ``_fmi_name``, ``_output_values``, ``_set_mode`` and its bookkeeping attributes, and the
    library hooks ``core_state``, ``restore_core``, ``core_elapsed`` and ``state_outputs``.
    """

    def _get_fmu_state(self):
        values = {var.name: self.value(var.name) for var in self.VARIABLES}
        core = None if self.core is None else copy.deepcopy(self.core_state())
        return {"fmu": type(self).__name__, "values": values, "core": core,
                "start_time": getattr(self, "start_time", 0.0),
                "reported": sorted(self.reported), "mode": self.mode, "t_next": self._t_next,
                "failure": self._failure, "retune": self._retune_pending}

    #: the keys of the state :meth:`_get_fmu_state` makes (a state may lack all but
    #: ``values``: a state of an older build gets their defaults)
    STATE_KEYS = ("fmu", "values", "core", "start_time", "reported", "mode", "t_next",
                  "failure", "retune")

    def _check_state(self, state):
        """Why ``state`` cannot be restored into this FMU, or None.

        Everything but the library object's own state (which the library checks before it
        takes it) is checked here, so that a refused restore changes nothing: the known
        keys, their types, finite values, the outputs inside their declared range, the FMI
        state, the warnings given, the failure, the retune flag, the start time and the next
        communication point. What contradicts the library object's state is checked once the
        library has taken it (:meth:`_check_against_core`), before anything else changes.
        """
        name = type(self).__name__
        if not isinstance(state, dict) or not isinstance(state.get("values"), dict):
            return "not an FMU state of this project"
        unknown_keys = sorted(map(str, set(state) - set(self.STATE_KEYS)))
        if unknown_keys:
            return f"it has unknown keys {', '.join(map(repr, unknown_keys[:5]))}"
        if state.get("fmu", name) != name:
            return f"a state of {state.get('fmu')!r}, not of {name}"
        problem = self._check_values(state["values"])
        if problem:
            return problem
        core = state.get("core")
        mode = state.get("mode", _STEP if core is not None else _INST)
        if not isinstance(mode, str) or mode not in MODES:
            return f"unknown FMI state {mode!r}"
        if (mode in (_STEP, _TERM)) != (core is not None):
            return f"FMI state {mode} does not match the saved internal state"
        if core is not None and _non_finite(core):
            return "its internal state holds a NaN or an infinity"
        reported = state.get("reported", [])
        if not isinstance(reported, list) or not all(isinstance(k, str) for k in reported):
            return f"reported = {reported!r} is not a list of warning keys (texts)"
        failure = state.get("failure")
        if failure is not None and not isinstance(failure, str):
            return f"failure = {failure!r} is neither null nor a text"
        retune = state.get("retune", False)
        if not isinstance(retune, bool):
            return f"retune = {retune!r} is not true or false"
        if retune and not self._tunable:
            return f"retune = True, but {name} has no tunable parameter"
        if retune and mode not in (_STEP, _TERM):
            return f"retune = True in FMI state {mode}: parameters are retuned only after " \
                   "initialisation"
        start = state.get("start_time", 0.0)
        if not _is_time(start):
            return f"start_time = {start!r} is not a finite time"
        return self._check_t_next(state, mode, start)

    def _check_values(self, values):
        """Why the variable ``values`` of a state cannot be restored, or None."""
        name = type(self).__name__
        names = {v.name for v in self.VARIABLES}
        missing = sorted(names - set(values))
        unknown = sorted(map(str, set(values) - names))
        if missing or unknown:
            return (f"not a state of {name}: "
                    + "; ".join(p for p in (
                        f"it lacks {', '.join(missing[:5])}" if missing else "",
                        f"it has unknown variables {', '.join(unknown[:5])}" if unknown else "")
                        if p))
        for var in self.VARIABLES:
            value = values[var.name]
            kind = float if var.type == "Real" else int
            if isinstance(value, bool) or not isinstance(value, (int, float)) or (
                    kind is int and not (isinstance(value, int) or value.is_integer())):
                return f"{var.name} = {value!r} is not a{'n Integer' if kind is int else ' Real'}"
            if not abs(value) <= _FLOAT_MAX:  # NaN, an infinity, an int no double holds
                return f"{var.name} = {value!r} is not finite"
            if var.causality != "output":
                # a master may set any finite input or parameter (the FMU saturates an input;
                # the library checks the parameters when it is built, at initialisation)
                continue
            low = -math.inf if var.min is None else var.min
            high = math.inf if var.max is None else var.max
            if not low <= value <= high:
                return (f"output {var.name} = {value!r} is outside its declared range "
                        f"[{low!r}, {high!r}]")
        return None

    def _check_t_next(self, state, mode, start):
        """Why the next communication point of ``state`` cannot be restored, or None."""
        t_next = state.get("t_next")
        if mode in (_INST, _INIT):
            if t_next is not None:
                return (f"t_next = {t_next!r} s: FMI state {mode} has no communication point "
                        "yet")
            return None
        if "t_next" not in state:
            return None  # an older state: the internal state's clock gives it
        if t_next is None:
            return f"t_next = None: FMI state {mode} needs the next communication point"
        if not _is_time(t_next):
            return f"t_next = {t_next!r} is not a finite time"
        if t_next < start - TIME_TOLERANCE * max(1.0, abs(start)):
            return f"t_next = {t_next!r} s is before start_time = {start!r} s"
        return None

    def _check_against_core(self, state, core):
        """Why the outputs or the next communication point of ``state`` contradict its
        internal state ``core`` (checked by the library, taken into a library object, so
        that the library's own message comes first), or None."""
        for var_name, value in self.state_outputs(core).items():
            saved = state["values"][var_name]
            if saved != value:
                return (f"output {var_name} = {saved!r} does not match the internal state, "
                        f"{value!r}")
        elapsed, t_next = self.core_elapsed(core), state.get("t_next")
        if elapsed is not None and t_next is not None:
            clock = state.get("start_time", 0.0) + elapsed
            if not abs(t_next - clock) <= STATE_TIME_TOLERANCE * max(1.0, abs(clock)):
                return (f"t_next = {t_next!r} s does not match the internal state's time, "
                        f"{clock!r} s")
        return None

    def _set_fmu_state(self, state):
        name = type(self).__name__
        problem = self._check_state(state)
        if problem:
            raise ValueError(f"{name}: fmi2SetFMUstate refused, nothing changed: {problem}")
        values = state["values"]
        core = state.get("core")
        key = tuple(values[v.name] for v in self.VARIABLES if v.causality == "parameter")
        target = self.core
        if core is not None:
            backup = None
            try:
                if target is None or self._params_key != key:
                    params = {v.library_field: values[v.name]
                              for v in self.VARIABLES if v.causality == "parameter"}
                    target = self._make_core(params)
                else:
                    # a library object may take its parts in turn and refuse a late one (the
                    # closed loop): its own state is put back then
                    backup = copy.deepcopy(self.core_state())
                # the library object checks the state (physical ranges) before taking it
                self.restore_core_into(target, copy.deepcopy(core))
                problem = self._check_against_core(state, core)
                if problem:
                    raise ValueError(problem)
            except Exception as exc:  # any refusal of the library: nothing may have changed
                if backup is not None:
                    self.restore_core_into(target, backup)
                raise ValueError(f"{name}: fmi2SetFMUstate refused, nothing changed: "
                                 f"{self._fmi_name(str(exc)).removeprefix(name + ': ')}") from None
        # everything below was checked by _check_state: nothing can fail half-way
        for var in self.VARIABLES:
            kind = float if var.type == "Real" else int
            self.set_value(var.name, kind(values[var.name]))
        self.start_time = float(state.get("start_time", 0.0))
        self.reported = set(state.get("reported", ()))
        self._check_inputs = True
        self._failure = state.get("failure")
        self._retune_pending = state.get("retune", False)
        mode = state.get("mode", _STEP if core is not None else _INST)
        self._t_next = state.get("t_next")
        if core is None:
            self.core = None
            self._params_key = None
        else:
            self.core = target
            self._params_key = key
            if self._t_next is None:
                self._t_next = float(getattr(target, "time", self.start_time))
            self._t_next = float(self._t_next)
        self._good_outputs = self._output_values(self)
        self._set_mode(mode)

    def restore_core_into(self, core, state):
        """Restore :meth:`core_state` into the library object ``core`` (a new or the own)."""
        own, self.core = self.core, core
        try:
            self.restore_core(state)
        finally:
            self.core = own

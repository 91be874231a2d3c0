"""The FMU state of the project's pythonfmu slaves: its format, and the checks a state must pass.

Bundled as the top-level module ``armcosim_fmu_state`` into every pythonfmu FMU that
``cosim.fmi.build`` writes, beside ``armcosim_fmi_support`` (whose ``CosimSlave`` gets and sets the
states). An FMU state is a JSON object (pythonfmu serialises what the slave returns): the slave's
lifecycle and every variable's value, plus the model's hidden state (``"hidden"``, what the slave's
``hidden_state`` returns). A state restored with fmi2SetFMUstate may come from a file, another build
or another model, so it is checked as strictly as a parameter before any of it is used: every
problem is named (:func:`state_problems`; the hidden state by each model with
:func:`schema_problems` and the checkers below).
"""
from __future__ import annotations

import json
import math

__all__ = [
    "MODES",
    "STATE_FORMAT",
    "STATE_KEYS",
    "SUPPORT_VERSION",
    "boolean",
    "finite_numbers",
    "is_finite_number",
    "optional",
    "schema_problems",
    "state_from_bytes",
    "state_problems",
    "state_to_bytes",
    "whole_number",
]

#: Version of the state format and of the slaves' behaviour it records (a state of another version is
#: refused).
SUPPORT_VERSION = 2
#: The "format" entry of every FMU state.
STATE_FORMAT = "armcosim-fmu-state"
#: The entries of an FMU state, each required.
STATE_KEYS = ("format", "support_version", "model", "guid", "mode", "start_time", "time", "stale", "lazy_stale",
              "values", "fresh", "hidden")
#: The lifecycle states of a slave, as a state records them.
MODES = ("instantiated", "initialization", "step", "terminated")


def is_finite_number(value):
    """A JSON number that is finite (``true``/``false`` are not numbers here)."""
    return type(value) in (int, float) and math.isfinite(value)


_TYPE_CHECKS = {
    "Real": is_finite_number,
    "Integer": lambda value: type(value) is int,
    "Boolean": lambda value: type(value) is bool,
}
_TYPE_TEXT = {"Real": "a finite number", "Integer": "a whole number", "Boolean": "true or false"}


def finite_numbers(length):
    """Checker of :func:`schema_problems`: a list of ``length`` finite numbers."""

    def check(value):
        if isinstance(value, list) and len(value) == length and all(map(is_finite_number, value)):
            return None
        size = f"{len(value)} entries" if isinstance(value, list) else repr(value)
        return f"must be a list of {length} finite numbers; got {size}"

    return check


def optional(checker):
    """Checker of :func:`schema_problems`: null, or what ``checker`` accepts."""

    def check(value):
        if value is None:
            return None
        problem = checker(value)
        return None if problem is None else f"{problem} (or null)"

    return check


def boolean(value):
    """Checker of :func:`schema_problems`: true or false."""
    return None if type(value) is bool else f"must be true or false; got {value!r}"


def whole_number(minimum=0):
    """Checker of :func:`schema_problems`: a whole number >= ``minimum``."""

    def check(value):
        return None if type(value) is int and value >= minimum else f"must be a whole number >= {minimum}; got {value!r}"

    return check


def _entry_problems(data, names):
    """The missing and the unknown entries of the JSON object ``data`` (at most two messages)."""
    problems = []
    missing = [name for name in names if name not in data]
    unknown = sorted(str(name) for name in data if name not in names)
    if missing:
        problems.append(f"missing {', '.join(missing)}")
    if unknown:
        problems.append(f"unknown entries {', '.join(unknown)}")
    return problems


def schema_problems(data, schema):
    """Every way ``data`` (a JSON object) differs from ``schema`` (entry name -> checker).

    A checker returns None for an accepted value, else what is wrong ("must be ...; got ...").

    Returns
    -------
    list of str
        Each names its entry: missing ones, unknown ones, and those a checker refuses.

    Examples
    --------
    >>> schema_problems({"x": [1.0, float("nan")], "y": 2}, {"x": finite_numbers(2)})
    ['unknown entries y', 'x must be a list of 2 finite numbers; got 2 entries']
    """
    if not isinstance(data, dict):
        return [f"must be a JSON object; got {data!r}"]
    problems = _entry_problems(data, schema)
    for name, checker in schema.items():
        if name in data:
            problem = checker(data[name])
            if problem is not None:
                problems.append(f"{name} {problem}")
    return problems


def state_problems(state, *, model, guid, variables, input_vrs):
    """Every reason to refuse ``state`` for an instance, before any of it is restored.

    The hidden state is the model's to check (its ``hidden_state_problems``); here only its presence
    for the state's mode.

    Parameters
    ----------
    state : object
        What fmi2SetFMUstate was given, deserialised.
    model : str
        The slave's class name.
    guid : str or None
        The GUID of the instance's FMU.
    variables : sequence of armcosim_model_description.Var
        The instance's variables, in value-reference order.
    input_vrs : collection of int
        The value references of its inputs.

    Returns
    -------
    list of str
        Empty if the state can be restored.

    Examples
    --------
    >>> state_problems({"format": STATE_FORMAT, "model": "M"}, model="M", guid=None, variables=(), input_vrs=())
    ['missing support_version, guid, mode, start_time, time, stale, lazy_stale, values, fresh, hidden']
    """
    if not isinstance(state, dict):
        return [f"an FMU state is a JSON object; got {type(state).__name__}"]
    if state.get("format") != STATE_FORMAT:
        reason = state.get("error") if state.get("format") == "invalid" else None
        return [f"not an FMU state of this FMU ({reason or 'format ' + repr(state.get('format'))})"]
    problems = _entry_problems(state, STATE_KEYS)
    if problems:
        return problems
    if state["model"] != model or state["support_version"] != SUPPORT_VERSION:
        return [f"a state of {state['model']!r} (support version {state['support_version']!r}) cannot be "
                f"restored into {model} (support version {SUPPORT_VERSION})"]
    if state["guid"] != guid:
        problems.append(f"guid is {state['guid']!r}: a state of another build of {model} (this FMU: {guid!r})")
    mode = state["mode"]
    if mode not in MODES:
        problems.append(f"mode must be one of {', '.join(MODES)}; got {mode!r}")
    for key in ("start_time", "time"):
        if not is_finite_number(state[key]):
            problems.append(f"{key} must be a finite number [s]; got {state[key]!r}")
    if not problems and state["time"] < state["start_time"]:
        problems.append(f"time {state['time']!r} s is before start_time {state['start_time']!r} s")
    for key in ("stale", "lazy_stale"):
        if not isinstance(state[key], bool):
            problems.append(f"{key} must be true or false; got {state[key]!r}")
    values = state["values"]
    if not (isinstance(values, list) and len(values) == len(variables)):
        problems.append(f"values must be a list of the {len(variables)} variables' values; got "
                        f"{len(values) if isinstance(values, list) else type(values).__name__}")
    else:
        for vr, (spec, value) in enumerate(zip(variables, values)):
            if not _TYPE_CHECKS[spec.type](value):
                problems.append(f"values[{vr}] ({spec.name}) must be {_TYPE_TEXT[spec.type]}; got {value!r}")
    fresh = state["fresh"]
    if not (isinstance(fresh, list) and all(type(vr) is int and vr in input_vrs for vr in fresh)
            and len(set(fresh)) == len(fresh)):
        problems.append(f"fresh must list value references of inputs, each once; got {fresh!r}")
    hidden = state["hidden"]
    if mode == "instantiated" and hidden is not None:
        problems.append("hidden must be null in mode instantiated (nothing is built yet)")
    elif mode in ("step", "terminated") and not isinstance(hidden, dict):
        problems.append(f"hidden must be the model's state (a JSON object) in mode {mode}; got {hidden!r}")
    elif mode == "initialization" and not (hidden is None or isinstance(hidden, dict)):
        problems.append(f"hidden must be null or the model's state (a JSON object); got {hidden!r}")
    return problems


def state_to_bytes(state) -> bytes:
    """An FMU state as UTF-8 JSON (fmi2SerializeFMUstate); what cannot be serialised becomes a state
    that :func:`state_problems` refuses with the reason, never an exception."""
    try:
        return json.dumps(state, allow_nan=True).encode("utf-8")
    except (TypeError, ValueError) as error:
        return json.dumps({"format": "invalid", "error": f"cannot serialise: {error}"}).encode("utf-8")


def state_from_bytes(data: bytes):
    """The FMU state of :func:`state_to_bytes` (fmi2DeSerializeFMUstate); bytes that are no JSON
    become a state that :func:`state_problems` refuses with the reason."""
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as error:
        return {"format": "invalid", "error": f"cannot deserialise: {error}"}

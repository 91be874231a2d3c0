"""FMI 2.0 co-simulation support shared by the project's pythonfmu slaves.

Bundled, identically, as the top-level module ``armcosim_fmi_support`` into every FMU that
``cosim.fmi.build`` writes (all pythonfmu FMUs of a process share one interpreter and import their modules
by name, hence the project prefix). It gives a slave:

* a declarative variable table (:class:`Var`) from which the complete ``modelDescription.xml`` is
  written by ``armcosim_model_description`` (the writer the native C FMUs share, bundled beside this
  module): units, descriptions, ModelStructure, DefaultExperiment and the capability flags, which
  pythonfmu 0.7.0 does not write;
* an explicit lifecycle (instantiated -> initialization -> step -> terminated) with validation of every
  ``set``/``doStep``: a bad value is logged with the variable's name and the call fails;
* FMU state get/set (and serialisation) covering all hidden state: what the slave returns from
  :meth:`CosimSlave.hidden_state` travels with the registered variables;
* :class:`InputHistory`, the polynomial extrapolation of inputs from the last 1, 2 or 3 communication
  points (pythonfmu answers fmi2SetRealInputDerivatives with fmi2Error, so an FMU can only
  extrapolate what it was given).

How pythonfmu 0.7.0 reports a failure (read from its C++ sources and measured): every Python exception
escaping a slave method becomes ``fmi2Fatal`` (there is no way for Python code to return fmi2Error),
and its handler releases the slave's Python objects (instance, class, log queue) once more than it
owns them -- again in ``fmi2FreeInstance``/``fmi2Reset``. :meth:`CosimSlave._pin` therefore keeps one
extra reference to each of them per exception raised, so that a failed instance can still be freed or
reset without a use-after-free. The messages logged before the exception reach the master's logger
only if it instantiated the FMU with ``loggingOn = fmi2True`` (pythonfmu filters on that flag).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import json
import math
import sys
import uuid
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Dict, List, Optional, Sequence
from xml.etree.ElementTree import Element, tostring

from pythonfmu import Fmi2Slave
from pythonfmu import __version__ as pythonfmu_version
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real

from controller_fmu.discretization import extrapolation_coefficients

try:  # bundled into the FMU as a top-level module, like this one
    import armcosim_model_description as _description
except ImportError:  # imported from the installed package (tests)
    from fmu_src import armcosim_model_description as _description

Var = _description.Var
UNITS = _description.UNITS
real_input = _description.real_input
real_output = _description.real_output
boolean_output = _description.boolean_output
real_parameter = _description.real_parameter
integer_parameter = _description.integer_parameter
calculated_parameter = _description.calculated_parameter

__all__ = [
    "FmuError",
    "Var",
    "CosimSlave",
    "InputHistory",
    "StepMapCache",
    "canonical_step",
    "UNITS",
    "real_input",
    "real_output",
    "boolean_output",
    "real_parameter",
    "integer_parameter",
    "calculated_parameter",
]

#: Version of this support module's state format and behaviour.
SUPPORT_VERSION = 1

# Kinds of variables, as used in the dispatch tables.
_INPUT, _PARAMETER, _READ_ONLY = 0, 1, 2

# One extra reference to (class, instance, log queue) per exception raised out of a slave; see the
# module docstring. Never emptied: pythonfmu may release these objects at any later call.
_PINNED: List[tuple] = []

# (module name, resources directory) pairs already compared with their bundled copies.
_SOURCES_CHECKED: Dict[tuple, Optional[str]] = {}


class FmuError(ValueError):
    """A call into the FMU was refused; ``problems`` lists every reason (each names a variable)."""

    def __init__(self, problems):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


def _guarded(method):
    """Pin the slave's objects whenever an exception leaves ``method`` (see the module docstring)."""

    @functools.wraps(method)
    def wrapper(self, *args):
        try:
            return method(self, *args)
        except FmuError:
            self._pin()
            raise
        except BaseException as error:  # noqa: BLE001 - re-raised; pythonfmu turns it into fmi2Fatal
            self._log_error(f"{type(self).__name__}.{method.__name__}: internal error: {error!r}")
            self._pin()
            raise

    return wrapper


class InputHistory:
    """The two inputs of a pair (u1, u2 or y1, y2) at the last (up to three) communication points,
    for extrapolation over the next step.

    The polynomial through the last ``order + 1`` points (fewer while the history is short) comes
    from :func:`controller_fmu.discretization.extrapolation_coefficients`, in the local time
    ``tau = s - t`` of the step starting at the newest point ``t``: ``p(tau) = c0 + c1 tau + c2 tau^2``.

    Parameters
    ----------
    channels : int
        Number of inputs: 2.
    order : int
        0 hold, 1 linear, 2 quadratic.
    """

    __slots__ = ("channels", "order", "times", "values")

    def __init__(self, channels, order):
        if channels != 2:
            raise FmuError(f"an input history holds a pair of inputs; got {channels} channels")
        self.channels = channels
        self.order = order
        self.times: List[float] = []
        self.values: List[tuple] = []

    def clear(self):
        self.times = []
        self.values = []

    def push(self, t, values):
        """Record the inputs at communication point ``t`` (newest first; a repeated t replaces)."""
        times, past = self.times, self.values
        if times and times[0] == t:
            past[0] = tuple(values)
            return
        times.insert(0, t)
        past.insert(0, tuple(values))
        if len(times) > self.order + 1:
            times.pop()
            past.pop()

    def coefficients(self):
        """``[c0 of every channel, c1 of every channel, ...]`` up to the order the history allows.

        Returns
        -------
        list of float
            Length ``2 (effective order + 1)``, a new list.
        """
        if not self.times:
            raise FmuError("input history is empty")
        return extrapolation_coefficients(self.times, self.values)

    def push_coefficients(self, t, values):
        """:meth:`push` then :meth:`coefficients` (the hot path of a doStep)."""
        self.push(t, values)
        return extrapolation_coefficients(self.times, self.values)

    def evaluate(self, coefficients, tau):
        """Evaluate coefficients from :meth:`coefficients` at local time ``tau``."""
        n = len(coefficients)
        if n == 6:
            a0, b0, a1, b1, a2, b2 = coefficients
            return [a0 + tau * (a1 + tau * a2), b0 + tau * (b1 + tau * b2)]
        if n == 4:
            a0, b0, a1, b1 = coefficients
            return [a0 + tau * a1, b0 + tau * b1]
        return list(coefficients)

    def to_json(self):
        return {"times": list(self.times), "values": [list(v) for v in self.values]}

    def restore(self, data):
        self.times = [float(t) for t in data["times"]]
        self.values = [tuple(float(x) for x in v) for v in data["values"]]


def canonical_step(h):
    """``h`` rounded to 12 significant digits: the step a cached step map is computed for.

    Masters often compute ``h`` as a difference of communication points, so the "same" step
    arrives with different last bits; every one of them maps to the same canonical step (a relative
    change below 1e-12), so the cache stays small and the result depends on ``h`` only, never on
    what the cache held before (FMU-state replay stays bit-identical).
    """
    return float(f"{h:.12g}")


class StepMapCache:
    """Step maps (e.g. rows of an exact discretisation) per ``(h, *rest)``, built on first use.

    ``build(h_canonical, *rest)`` computes a map; lookups by the exact ``h`` are aliased to the
    canonical one. At ``size`` entries the cache starts afresh.
    """

    __slots__ = ("maps", "_build", "_size")

    def __init__(self, build, size=64):
        self.maps = {}
        self._build = build
        self._size = size

    def clear(self):
        self.maps = {}

    def get(self, key):
        """The map for ``key = (h, *rest)`` (hot path: ``cache.maps.get(key) or cache.get(key)``)."""
        maps = self.maps
        found = maps.get(key)
        if found is None:
            canonical = (canonical_step(key[0]),) + tuple(key[1:])
            found = maps.get(canonical)
            if found is None:
                found = self._build(*canonical)
            if len(maps) >= self._size:
                maps.clear()
            maps[canonical] = found
            maps[key] = found
        return found


class CosimSlave(Fmi2Slave):
    """Base of the project's co-simulation slaves.

    A subclass declares ``VARIABLES`` (a sequence of :class:`Var`; their order fixes the value
    references 0, 1, ...), ``MODEL_DESCRIPTION`` and ``DEFAULT_EXPERIMENT`` ``(start, stop, step)``,
    and implements

    * ``build(p)``: check the parameters ``p`` (dict name -> value) and prepare the model; raise a
      ``ValueError`` whose ``problems`` (or message) name the offending parameters;
    * ``reset_state()``: set the hidden state to its initial value for the built parameters;
    * ``compute_outputs()``: write the outputs (and calculated parameters) into ``self._val``
      (``LAZY_OUTPUTS`` apart: ``compute_lazy_outputs()`` writes those when they are read);
    * ``step(t, h)``: advance the hidden state over one communication step;
    * ``hidden_state()`` / ``restore_hidden_state(data)``: JSON-able copy of all hidden state.

    Values live in ``self._val`` (a list indexed by value reference); ``self._vr`` maps names to
    value references; ``self._fresh`` holds the inputs set since the last doStep.
    """

    VARIABLES: Sequence[Var] = ()
    MODEL_DESCRIPTION = ""
    DEFAULT_EXPERIMENT = (0.0, 6.0, 2.5e-4)
    #: Names of outputs whose reads are reported to :meth:`on_read`.
    WATCHED_READS: Sequence[str] = ()
    #: Outputs computed only when read (by :meth:`compute_lazy_outputs`), for costly, rarely read ones.
    LAZY_OUTPUTS: Sequence[str] = ()
    #: Top-level modules this slave imports that are bundled in its FMU (checked at instantiation).
    BUNDLED_MODULES: Sequence[str] = ("armcosim_fmi_support", "armcosim_model_description", "plant_fmu",
                                      "controller_fmu")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = self.MODEL_DESCRIPTION
        self.author = "planar-arm-cosim"
        self._specs = tuple(self.VARIABLES)
        self._val: list = []
        self._vr: Dict[str, int] = {}
        self._kind_by_type: Dict[str, Dict[int, int]] = {"Real": {}, "Integer": {}, "Boolean": {}}
        self._readable: Dict[str, frozenset] = {}
        self._parameter_vrs: List[int] = []
        self._output_vrs: List[int] = []
        for spec in self._specs:
            self._register(spec)
        for type_name, kinds in self._kind_by_type.items():
            self._readable[type_name] = frozenset(kinds)
        self._readable_real = self._readable["Real"]
        self._real_kind = self._kind_by_type["Real"]
        self._computed = frozenset(self._output_vrs)
        self._watched = frozenset(self._vr[name] for name in self.WATCHED_READS)
        self._lazy = frozenset(self._vr[name] for name in self.LAZY_OUTPUTS)
        self._lazy_stale = True
        self._fresh = set()
        self._mode = "instantiated"
        self._start_time = 0.0
        self._time = 0.0
        self._stale = True
        self._built_for = None
        self._check_bundled_sources()

    # ------------------------------------------------------------------ variables and XML
    def _register(self, spec):
        vr = len(self._val)
        self._val.append(spec.start if spec.start is not None else (False if spec.type == "Boolean" else 0))
        self._vr[spec.name] = vr
        kind = {"input": _INPUT, "parameter": _PARAMETER}.get(spec.causality, _READ_ONLY)
        self._kind_by_type[spec.type][vr] = kind
        if spec.causality == "parameter":
            self._parameter_vrs.append(vr)
        elif spec.causality in ("output", "calculatedParameter"):
            self._output_vrs.append(vr)
        cls = {"Real": Real, "Integer": Integer, "Boolean": Boolean}[spec.type]
        variable = cls(
            spec.name,
            start=spec.start,
            causality=getattr(Fmi2Causality, spec.causality),
            variability=getattr(Fmi2Variability, spec.variability),
            description=spec.description,
            getter=lambda vr=vr: self._val[vr],
            setter=None,
        )
        self.register_variable(variable, nested=False)
        if variable.value_reference != vr:  # pragma: no cover - pythonfmu's numbering changed
            raise RuntimeError("value references out of step with pythonfmu's registration")

    def to_xml(self, model_options: Optional[Dict[str, str]] = None) -> Element:
        """The complete model description (replaces pythonfmu's, which lacks units and structure)."""
        root = self._model_description_element(guid="")
        digest = hashlib.sha256(tostring(root))
        for relative, path in self._bundled_source_files():
            digest.update(relative.encode())
            digest.update(path.read_bytes())
        root.set("guid", "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, "urn:planar-arm-cosim:" + digest.hexdigest()))
        return root

    def _bundled_source_files(self):
        if not self.resources:
            return []
        base = Path(self.resources)
        return sorted(
            (p.relative_to(base).as_posix(), p) for p in base.rglob("*.py") if "__pycache__" not in p.parts
        )

    def _model_description_element(self, guid):
        name = type(self).__name__
        try:
            package_version = version("planar-arm-cosim")
        except PackageNotFoundError:
            package_version = "unknown"
        capabilities = {"modelIdentifier": name, "needsExecutionTool": "true"}
        capabilities.update(_description.CO_SIMULATION_CAPABILITIES)
        return _description.model_description(
            model_name=name,
            guid=guid,
            description=self.MODEL_DESCRIPTION,
            variables=self._specs,
            generation_tool=f"PythonFMU {pythonfmu_version} (planar-arm-cosim armcosim_fmi_support {SUPPORT_VERSION})",
            co_simulation=capabilities,
            log_categories=tuple(self.log_categories.items()),
            default_experiment=self.DEFAULT_EXPERIMENT,
            version=package_version,
        )

    # ------------------------------------------------------------------ errors and logging
    def _log_error(self, message):
        # FMI loggers treat the message as a printf format string.
        self.log(message.replace("%", "%%"), Fmi2Status.error)

    def _log_warning(self, message):
        self.log(message.replace("%", "%%"), Fmi2Status.warning)

    def _fail(self, problems):
        """Log every problem (each names its variable) and raise :class:`FmuError`."""
        if isinstance(problems, str):
            problems = [problems]
        for problem in problems:
            self._log_error(f"{self.instance_name}: {problem}")
        raise FmuError(problems)

    def _pin(self):
        pinned = (type(self), self, self.log_queue)
        _PINNED.append(pinned)
        # and one reference that nothing ever releases, not even the interpreter's finalisation (which
        # clears _PINNED): a master that, as FMI 2.0 requires, makes no further call on an instance
        # that returned fmi2Fatal never frees it, and its over-released objects must outlive the process
        for obj in pinned:
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))

    def _check_bundled_sources(self):
        """Warn if a bundled module was imported from elsewhere with different code."""
        if not self.resources:
            return
        resources = Path(self.resources)
        for name in tuple(self.BUNDLED_MODULES) + (type(self).__module__,):
            key = (name, str(resources))
            if key in _SOURCES_CHECKED:
                message = _SOURCES_CHECKED[key]
            else:
                message = _compare_with_bundle(name, resources)
                _SOURCES_CHECKED[key] = message
            if message:
                self._log_warning(message)

    # ------------------------------------------------------------------ lifecycle
    @_guarded
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        if self._mode != "instantiated":
            self._fail(f"fmi2SetupExperiment is only allowed after fmi2Instantiate (state: {self._mode})")
        if not math.isfinite(start_time):
            self._fail(f"startTime must be finite, got {start_time!r}")
        self._start_time = float(start_time)
        self._time = float(start_time)

    @_guarded
    def enter_initialization_mode(self):
        if self._mode != "instantiated":
            self._fail(f"fmi2EnterInitializationMode is not allowed in state {self._mode}")
        self._mode = "initialization"

    @_guarded
    def exit_initialization_mode(self):
        if self._mode != "initialization":
            self._fail(f"fmi2ExitInitializationMode is not allowed in state {self._mode}")
        self._ensure_built()
        self.reset_state()
        self._time = self._start_time
        self._fresh = set()
        self._stale = True
        self._mode = "step"

    @_guarded
    def terminate(self):
        self._mode = "terminated"

    @_guarded
    def do_step(self, current_time, step_size):
        if not (
            self._mode == "step"
            and 0.0 < step_size < math.inf
            and abs(current_time - self._time) <= 1e-9 * (abs(current_time) + 1.0)
        ):
            self._step_problems(current_time, step_size)
        self.step(current_time, step_size)
        self._time = current_time + step_size
        self._fresh.clear()
        self._stale = True
        return True

    def _step_problems(self, current_time, step_size):
        if self._mode != "step":
            self._fail(f"fmi2DoStep is only allowed after fmi2ExitInitializationMode (state: {self._mode})")
        problems = []
        if not (math.isfinite(step_size) and step_size > 0.0):
            problems.append(f"communicationStepSize must be a finite number > 0 [s], got {step_size!r}")
        if not math.isfinite(current_time):
            problems.append(f"currentCommunicationPoint must be finite, got {current_time!r}")
        elif not abs(current_time - self._time) <= 1e-9 * (abs(current_time) + 1.0):
            problems.append(
                f"currentCommunicationPoint {current_time!r} does not continue from the last "
                f"communication point {self._time!r} (restore an FMU state to go back)"
            )
        if problems:
            self._fail(problems)

    # ------------------------------------------------------------------ parameters and outputs
    def parameters(self):
        """Current parameter values, name -> value."""
        val = self._val
        specs = self._specs
        return {specs[vr].name: val[vr] for vr in self._parameter_vrs}

    def _ensure_built(self):
        key = tuple(self._val[vr] for vr in self._parameter_vrs)
        if key == self._built_for:
            return
        self._built_for = None
        try:
            self.build(self.parameters())
        except ValueError as error:  # FmuError, InvalidParameterError, DesignError, ...
            problems = getattr(error, "problems", None) or [str(error)]
            self._fail([f"invalid parameters: {p}" for p in problems])
        self._built_for = key

    def _refresh(self):
        if self._mode in ("step", "terminated"):
            self.compute_outputs()
        else:
            self._ensure_built()
            self.reset_state()
            self.compute_outputs()
        self._stale = False
        self._lazy_stale = True

    # ------------------------------------------------------------------ get / set
    def _name(self, vr):
        return self._specs[vr].name if 0 <= vr < len(self._specs) else f"<value reference {vr}>"

    def _check_readable(self, vrs, type_name):
        readable = self._readable[type_name]
        if not readable.issuperset(vrs):
            bad = [vr for vr in vrs if vr not in readable]
            self._fail([f"{self._name(vr)} (value reference {vr}) is not a {type_name} variable" for vr in bad])

    @_guarded
    def get_real(self, vrs):
        if not self._readable_real.issuperset(vrs):
            self._check_readable(vrs, "Real")
        if self._stale and not self._computed.isdisjoint(vrs):
            self._refresh()
        if self._lazy_stale and not self._lazy.isdisjoint(vrs):
            self.compute_lazy_outputs()
            self._lazy_stale = False
        val = self._val
        values = [val[vr] for vr in vrs]
        if self._watched and not self._watched.isdisjoint(vrs):
            self.on_read(vrs, values)
        return values

    @_guarded
    def get_integer(self, vrs):
        self._check_readable(vrs, "Integer")
        if self._stale and not self._computed.isdisjoint(vrs):
            self._refresh()
        return [int(self._val[vr]) for vr in vrs]

    @_guarded
    def get_boolean(self, vrs):
        self._check_readable(vrs, "Boolean")
        if self._stale and not self._computed.isdisjoint(vrs):
            self._refresh()
        return [bool(self._val[vr]) for vr in vrs]

    @_guarded
    def get_string(self, vrs):
        self._fail([f"{self._name(vr)} (value reference {vr}) is not a String variable" for vr in vrs])

    def _set(self, vrs, values, type_name, convert):
        kinds = self._kind_by_type[type_name]
        val = self._val
        fresh = self._fresh
        problems = []
        for vr, value in zip(vrs, values):
            kind = kinds.get(vr)
            if kind == _INPUT:
                if type_name == "Real" and not math.isfinite(value):
                    problems.append(f"input {self._name(vr)} must be finite, got {value!r}")
                    continue
                val[vr] = convert(value)
                fresh.add(vr)
                self._stale = True
            elif kind == _PARAMETER:
                if self._mode in ("step", "terminated"):
                    problems.append(
                        f"parameter {self._name(vr)} is fixed: it can only be set before "
                        f"fmi2ExitInitializationMode (state: {self._mode})"
                    )
                    continue
                if type_name == "Real" and not math.isfinite(value):
                    problems.append(f"parameter {self._name(vr)} must be finite, got {value!r}")
                    continue
                val[vr] = convert(value)
                self._stale = True
            elif kind is None:
                problems.append(f"{self._name(vr)} (value reference {vr}) is not a {type_name} variable")
            else:
                problems.append(
                    f"{self._name(vr)} has causality {self._specs[vr].causality} and cannot be set"
                )
        if problems:
            self._fail(problems)

    @_guarded
    def set_real(self, vrs, values):
        kinds = self._real_kind
        val = self._val
        fresh = self._fresh
        isfinite = math.isfinite
        for vr, value in zip(vrs, values):
            if kinds.get(vr) != _INPUT or not isfinite(value):
                return self._set(vrs, values, "Real", float)  # slow path: validates everything
        for vr, value in zip(vrs, values):
            val[vr] = value
        fresh.update(vrs)
        self._stale = True

    @_guarded
    def set_integer(self, vrs, values):
        self._set(vrs, values, "Integer", int)

    @_guarded
    def set_boolean(self, vrs, values):
        self._set(vrs, values, "Boolean", bool)

    @_guarded
    def set_string(self, vrs, values):
        self._fail([f"{self._name(vr)} (value reference {vr}) is not a String variable" for vr in vrs])

    # ------------------------------------------------------------------ FMU state
    @_guarded
    def _get_fmu_state(self):
        return {
            "format": "armcosim-fmu-state",
            "support_version": SUPPORT_VERSION,
            "model": type(self).__name__,
            "mode": self._mode,
            "start_time": self._start_time,
            "time": self._time,
            "stale": self._stale,
            "lazy_stale": self._lazy_stale,
            "values": list(self._val),
            "fresh": sorted(self._fresh),
            "hidden": self.hidden_state() if self._built_for is not None and self._mode != "instantiated" else None,
        }

    @_guarded
    def _set_fmu_state(self, state):
        if not isinstance(state, dict) or state.get("format") != "armcosim-fmu-state":
            reason = state.get("error") if isinstance(state, dict) else None
            self._fail(f"not an FMU state of this FMU{': ' + reason if reason else ''}")
        if state.get("model") != type(self).__name__ or state.get("support_version") != SUPPORT_VERSION:
            self._fail(
                f"FMU state of {state.get('model')!r} (support version {state.get('support_version')!r}) "
                f"cannot be restored into {type(self).__name__} (support version {SUPPORT_VERSION})"
            )
        values = list(state["values"])
        if len(values) != len(self._val):
            self._fail("FMU state has the wrong number of variables")
        self._val = values
        self._fresh = set(int(vr) for vr in state["fresh"])
        self._mode = state["mode"]
        self._start_time = float(state["start_time"])
        self._time = float(state["time"])
        if state["hidden"] is not None:
            self._ensure_built()
            self.restore_hidden_state(state["hidden"])
        self._stale = bool(state["stale"])
        self._lazy_stale = bool(state["lazy_stale"])

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        try:
            return json.dumps(state, allow_nan=True).encode("utf-8")
        except (TypeError, ValueError) as error:
            return json.dumps({"format": "invalid", "error": f"cannot serialise: {error}"}).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        try:
            return json.loads(state.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as error:
            return {"format": "invalid", "error": f"cannot deserialise: {error}"}

    # ------------------------------------------------------------------ hooks
    def build(self, p):  # pragma: no cover - abstract
        raise NotImplementedError

    def reset_state(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def compute_outputs(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def step(self, t, h):  # pragma: no cover - abstract
        raise NotImplementedError

    def hidden_state(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def restore_hidden_state(self, data):  # pragma: no cover - abstract
        raise NotImplementedError

    def compute_lazy_outputs(self):
        """Write the ``LAZY_OUTPUTS`` (after :meth:`compute_outputs` has run for the current state)."""

    def on_read(self, vrs, values):
        """Called after a getReal that returned some of ``WATCHED_READS``."""


def _module_files(module):
    """(relative path, file) of the module's sources: one file, or every .py of a package."""
    path = Path(module.__file__)
    if path.name == "__init__.py":
        root = path.parent
        return [
            (Path(root.name) / p.relative_to(root), p)
            for p in sorted(root.rglob("*.py"))
            if "__pycache__" not in p.parts
        ]
    return [(Path(path.name), path)]


def _compare_with_bundle(name, resources):
    module = sys.modules.get(name)
    if module is None or getattr(module, "__file__", None) is None:
        return None
    try:
        files = _module_files(module)
        if not files or resources in Path(module.__file__).resolve().parents:
            return None
        bundled = [resources / rel for rel, _ in files]
        if not (resources / files[0][0]).exists():
            return None  # not bundled in this FMU
        for (rel, loaded), copy in zip(files, bundled):
            if not copy.exists() or copy.read_bytes() != loaded.read_bytes():
                return (
                    f"module {name} was imported from {module.__file__}, whose {rel.as_posix()} differs "
                    f"from the copy bundled in this FMU ({resources}); all pythonfmu FMUs of a process "
                    f"share one interpreter, so the first copy imported is used"
                )
    except OSError:
        return None
    return None

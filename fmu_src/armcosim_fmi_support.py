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
from abc import ABCMeta
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Dict, List, Optional, Sequence
from xml.etree import ElementTree
from xml.etree.ElementTree import Element, tostring

from pythonfmu import Fmi2Slave
from pythonfmu import __version__ as pythonfmu_version
from pythonfmu.enums import Fmi2Status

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
    "schema_problems",
    "finite_numbers",
    "optional",
    "boolean",
    "whole_number",
]

#: Version of this support module's state format and behaviour.
SUPPORT_VERSION = 2
#: The "format" entry of an FMU state (what _get_fmu_state returns and serialises as JSON).
STATE_FORMAT = "armcosim-fmu-state"
_STATE_KEYS = ("format", "support_version", "model", "guid", "mode", "start_time", "time", "stale", "lazy_stale",
               "values", "fresh", "hidden")
_MODES = ("instantiated", "initialization", "step", "terminated")

# Kinds of variables, as used in the dispatch tables.
_INPUT, _PARAMETER, _READ_ONLY = 0, 1, 2

# One extra reference to (class, instance, log queue) per exception raised out of a slave; see the
# module docstring. Never emptied: pythonfmu may release these objects at any later call.
_PINNED: List[tuple] = []

# resources directory -> GUID of its FMU (read once from modelDescription.xml).
_GUIDS: Dict[str, Optional[str]] = {}

# (module name, resources directory) pairs already compared with their bundled copies.
_SOURCES_CHECKED: Dict[tuple, Optional[str]] = {}


class FmuError(ValueError):
    """A call into the FMU was refused; ``problems`` lists every reason (each names a variable)."""

    def __init__(self, problems):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


def _is_finite_number(value):
    """A JSON number that is finite (``true``/``false`` are not numbers here)."""
    return type(value) in (int, float) and math.isfinite(value)


_TYPE_CHECKS = {
    "Real": _is_finite_number,
    "Integer": lambda value: type(value) is int,
    "Boolean": lambda value: type(value) is bool,
}
_TYPE_TEXT = {"Real": "a finite number", "Integer": "a whole number", "Boolean": "true or false"}


def finite_numbers(length):
    """Checker of :func:`schema_problems`: a list of ``length`` finite numbers."""

    def check(value):
        if isinstance(value, list) and len(value) == length and all(map(_is_finite_number, value)):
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
    problems = []
    missing = [name for name in schema if name not in data]
    unknown = sorted(str(name) for name in data if name not in schema)
    if missing:
        problems.append(f"missing {', '.join(missing)}")
    if unknown:
        problems.append(f"unknown entries {', '.join(unknown)}")
    for name, checker in schema.items():
        if name in data:
            problem = checker(data[name])
            if problem is not None:
                problems.append(f"{name} {problem}")
    return problems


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

    def problems(self, data):
        """What is wrong with ``data`` as this history's :meth:`to_json` (None if nothing): at most
        ``order + 1`` points, times finite and strictly decreasing (newest first), pairs of finite values."""
        if not (isinstance(data, dict) and set(data) == {"times", "values"}):
            return f"must be an object with times and values; got {data!r}"
        times, values = data["times"], data["values"]
        if not (isinstance(times, list) and isinstance(values, list) and len(times) == len(values)
                and len(times) <= self.order + 1):
            return (f"must hold as many times as values, at most {self.order + 1} (input_extrapolation_order "
                    f"{self.order} + 1); got {times!r} and {values!r}")
        if not (all(map(_is_finite_number, times)) and all(a > b for a, b in zip(times, times[1:]))):
            return f"times must be finite and strictly decreasing (newest first); got {times!r}"
        if not all(isinstance(v, list) and len(v) == self.channels and all(map(_is_finite_number, v)) for v in values):
            return f"values must be pairs of finite numbers; got {values!r}"
        return None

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


class _SlaveClass(ABCMeta):
    """The metaclass of the slaves: a slave class is created once per process.

    pythonfmu 0.7.0 imports the slave script once, then on every fmi2Instantiate compiles and runs
    the script's text again (its ``findClass``: the module's globals, a fresh locals dict), and takes
    the class from the imported module anyway. It keeps a reference to every class that run defines
    (a list of its ``__mro__`` it never releases) and releases the module's globals once more than
    it owns them. Each instantiation thus left a new, unused copy of the class behind, with its
    methods, their byte code and the class body's tables (20-50 kB). When the class statement runs
    again in such a rerun, this metaclass returns the class the module already has (nothing new is
    created, nothing is kept) and gives the module's globals back the reference pythonfmu takes.
    An import or ``importlib.reload`` (globals and locals the same dict) creates the class as usual.
    """

    def __new__(mcls, name, bases, namespace, **kwargs):
        frame = sys._getframe(1)  # the module-level code running the class statement
        if frame.f_code.co_name == "<module>" and frame.f_locals is not frame.f_globals:
            module = sys.modules.get(frame.f_globals.get("__name__"))
            existing = getattr(module, name, None)
            if isinstance(existing, mcls) and vars(module) is frame.f_globals:
                cell = namespace.get("__classcell__")  # zero-argument super() in the discarded body
                if cell is not None:
                    cell.cell_contents = existing
                if not frame.f_locals.get("__armcosim_rerun__"):  # once per rerun of the script
                    frame.f_locals["__armcosim_rerun__"] = True
                    ctypes.pythonapi.Py_IncRef(ctypes.py_object(frame.f_globals))
                return existing
        return super().__new__(mcls, name, bases, namespace, **kwargs)


class CosimSlave(Fmi2Slave, metaclass=_SlaveClass):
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
        cls = type(self)
        if "_start_values" not in cls.__dict__:
            cls._prepare_class_tables()
        self.description = self.MODEL_DESCRIPTION
        self.author = "planar-arm-cosim"
        self._val: list = list(cls._start_values)
        self._lazy_stale = True
        self._fresh = set()
        self._mode = "instantiated"
        self._start_time = 0.0
        self._time = 0.0
        self._stale = True
        self._built_for = None
        self._check_bundled_sources()

    # ------------------------------------------------------------------ variables and XML
    @classmethod
    def _prepare_class_tables(cls):
        """The tables every instance of ``cls`` shares, built once per class and process: the
        variables, value references by name, the dispatch tables of get/set, the start values.

        The variables are not registered with pythonfmu (``Fmi2Slave.register_variable``): every
        call pythonfmu forwards (get/set, FMU state, the model description) is answered from these
        tables, so per-instance variable objects would only cost memory.
        """
        specs = tuple(cls.VARIABLES)
        vr_by_name: Dict[str, int] = {}
        kind_by_type: Dict[str, Dict[int, int]] = {"Real": {}, "Integer": {}, "Boolean": {}}
        parameter_vrs: List[int] = []
        output_vrs: List[int] = []
        start_values = []
        for vr, spec in enumerate(specs):
            start_values.append(spec.start if spec.start is not None else (False if spec.type == "Boolean" else 0))
            if spec.name in vr_by_name:
                raise ValueError(f"{cls.__name__}: variable {spec.name!r} is declared twice")
            vr_by_name[spec.name] = vr
            kind_by_type[spec.type][vr] = {"input": _INPUT, "parameter": _PARAMETER}.get(spec.causality, _READ_ONLY)
            if spec.causality == "parameter":
                parameter_vrs.append(vr)
            elif spec.causality in ("output", "calculatedParameter"):
                output_vrs.append(vr)
        cls._specs = specs
        cls._vr = vr_by_name
        cls._kind_by_type = kind_by_type
        cls._readable = {type_name: frozenset(kinds) for type_name, kinds in kind_by_type.items()}
        cls._readable_real = cls._readable["Real"]
        cls._real_kind = kind_by_type["Real"]
        cls._parameter_vrs = tuple(parameter_vrs)
        cls._output_vrs = tuple(output_vrs)
        cls._input_vrs = frozenset(vr for kinds in kind_by_type.values() for vr, kind in kinds.items() if kind == _INPUT)
        cls._computed = frozenset(output_vrs)
        cls._watched = frozenset(vr_by_name[name] for name in cls.WATCHED_READS)
        cls._lazy = frozenset(vr_by_name[name] for name in cls.LAZY_OUTPUTS)
        cls.prepare_class()
        cls._start_values = tuple(start_values)  # last: marks the class as prepared

    @classmethod
    def prepare_class(cls):
        """Hook: class-level tables of a subclass (value-reference tuples and the like), built once per
        class and process after the variable tables (``cls._vr``)."""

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

    def _ensure_built(self, context="invalid parameters"):
        key = tuple(self._val[vr] for vr in self._parameter_vrs)
        if key == self._built_for:
            return
        self._built_for = None
        try:
            self.build(self.parameters())
        except ValueError as error:  # FmuError, InvalidParameterError, DesignError, ...
            problems = getattr(error, "problems", None) or [str(error)]
            self._fail([f"{context}: {p}" for p in problems])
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
            "format": STATE_FORMAT,
            "support_version": SUPPORT_VERSION,
            "model": type(self).__name__,
            "guid": self._guid(),
            "mode": self._mode,
            "start_time": self._start_time,
            "time": self._time,
            "stale": self._stale,
            "lazy_stale": self._lazy_stale,
            "values": list(self._val),
            "fresh": sorted(self._fresh),
            "hidden": self.hidden_state() if self._built_for is not None and self._mode != "instantiated" else None,
        }

    def _guid(self):
        """The GUID of the FMU this instance was instantiated from (its modelDescription.xml), or None."""
        if not self.resources:
            return None
        key = str(self.resources)
        if key not in _GUIDS:
            try:
                root = ElementTree.parse(Path(self.resources).parent / "modelDescription.xml").getroot()
                _GUIDS[key] = root.get("guid")
            except (OSError, ElementTree.ParseError):
                _GUIDS[key] = None
        return _GUIDS[key]

    def _state_problems(self, state):
        """Every reason to refuse ``state`` before any of it is restored (the hidden state aside)."""
        if not isinstance(state, dict):
            return [f"an FMU state is a JSON object; got {type(state).__name__}"]
        if state.get("format") != STATE_FORMAT:
            reason = state.get("error") if state.get("format") == "invalid" else None
            return [f"not an FMU state of this FMU ({reason or 'format ' + repr(state.get('format'))})"]
        problems = []
        missing = [key for key in _STATE_KEYS if key not in state]
        unknown = sorted(str(key) for key in state if key not in _STATE_KEYS)
        if missing:
            problems.append(f"missing {', '.join(missing)}")
        if unknown:
            problems.append(f"unknown entries {', '.join(unknown)}")
        if problems:
            return problems
        if state["model"] != type(self).__name__ or state["support_version"] != SUPPORT_VERSION:
            return [f"a state of {state['model']!r} (support version {state['support_version']!r}) cannot be "
                    f"restored into {type(self).__name__} (support version {SUPPORT_VERSION})"]
        if state["guid"] != self._guid():
            problems.append(f"guid is {state['guid']!r}: a state of another build of {type(self).__name__} "
                            f"(this FMU: {self._guid()!r})")
        mode = state["mode"]
        if mode not in _MODES:
            problems.append(f"mode must be one of {', '.join(_MODES)}; got {mode!r}")
        for key in ("start_time", "time"):
            if not _is_finite_number(state[key]):
                problems.append(f"{key} must be a finite number [s]; got {state[key]!r}")
        if not problems and state["time"] < state["start_time"]:
            problems.append(f"time {state['time']!r} s is before start_time {state['start_time']!r} s")
        for key in ("stale", "lazy_stale"):
            if not isinstance(state[key], bool):
                problems.append(f"{key} must be true or false; got {state[key]!r}")
        values = state["values"]
        if not (isinstance(values, list) and len(values) == len(self._specs)):
            problems.append(f"values must be a list of the {len(self._specs)} variables' values; got "
                            f"{len(values) if isinstance(values, list) else type(values).__name__}")
        else:
            for vr, (spec, value) in enumerate(zip(self._specs, values)):
                if not _TYPE_CHECKS[spec.type](value):
                    problems.append(f"values[{vr}] ({spec.name}) must be {_TYPE_TEXT[spec.type]}; got {value!r}")
        fresh = state["fresh"]
        if not (isinstance(fresh, list) and all(type(vr) is int and vr in self._input_vrs for vr in fresh)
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

    @_guarded
    def _set_fmu_state(self, state):
        """Restore a state after checking it as strictly as a parameter: keys, types, sizes,
        finiteness, model, support version and GUID, then the parameters (the model is built for
        them) and the hidden state (:meth:`hidden_state_problems`). A refused state is logged and
        ends the call with an exception (pythonfmu: fmi2Fatal); outputs are always recomputed from
        the restored state, never taken from it."""
        problems = self._state_problems(state)
        if problems:
            self._fail([f"FMU state refused: {problem}" for problem in problems])
        previous, values = self._val, [float(v) if spec.type == "Real" else v
                                       for spec, v in zip(self._specs, state["values"])]
        key = tuple(values[vr] for vr in self._parameter_vrs)
        if self._built_for is not None and key == self._built_for:
            for vr in self._output_vrs:  # the calculated parameters of the design built for these parameters
                if self._specs[vr].causality == "calculatedParameter":
                    values[vr] = previous[vr]
        else:
            self._built_for = None
        self._val = values
        self._fresh = set(state["fresh"])
        self._mode = state["mode"]
        self._start_time = float(state["start_time"])
        self._time = float(state["time"])
        hidden = state["hidden"]
        if hidden is not None:
            # refuses parameters the model refuses (an unstable pole set, a negative mass)
            self._ensure_built("FMU state refused: invalid parameters")
            problems = self.hidden_state_problems(hidden)
            if problems:
                self._fail([f"FMU state refused: hidden.{problem}" for problem in problems])
            self.restore_hidden_state(hidden)
        self._stale = True
        self._lazy_stale = True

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
        except (UnicodeDecodeError, ValueError, RecursionError) as error:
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

    def hidden_state_problems(self, data):  # pragma: no cover - abstract
        """Every reason to refuse ``data`` as this model's hidden state (for the parameters now built),
        each naming its entry: see :func:`schema_problems`."""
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

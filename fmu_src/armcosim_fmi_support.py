"""The FMI 2.0 lifecycle of the project's pythonfmu co-simulation slaves: :class:`CosimSlave`.

Bundled, identically, as the top-level module ``armcosim_fmi_support`` into every FMU that
``cosim.fmi.build`` writes (all pythonfmu FMUs of a process share one interpreter and import their modules
by name, hence the project prefix). A slave declares its variables (a table of
``armcosim_model_description.Var``) and implements its model's hooks (``build``, ``reset_state``,
``compute_outputs``, ``step``, the hidden state); :class:`CosimSlave` gives it

* the complete ``modelDescription.xml``, written by ``armcosim_model_description`` from the table
  (units, descriptions, ModelStructure, DefaultExperiment, capability flags; pythonfmu 0.7.0 writes
  none of them), with a GUID derived from it and the bundled sources (``armcosim_bundle``);
* an explicit lifecycle (instantiated -> initialization -> step -> terminated) with validation of every
  ``set``/``doStep``: a bad value is logged with the variable's name and the call fails;
* FMU state get/set (and serialisation) covering all hidden state, checked before anything is
  restored (``armcosim_fmu_state``).

How a failure is reported: pythonfmu 0.7.0 turns every Python exception escaping a slave method into
``fmi2Fatal`` (Python code cannot return fmi2Error), so a refused call logs its problems and raises
:class:`FmuError`; ``armcosim_pythonfmu_workarounds`` keeps the objects that pythonfmu then releases
once too often alive. The messages logged before the exception reach the master's logger only if
it instantiated the FMU with ``loggingOn = fmi2True`` (pythonfmu filters on that flag).
"""

from __future__ import annotations

import functools
import hashlib
import math
import uuid
from importlib.metadata import PackageNotFoundError, version
from typing import Dict, List, Optional, Sequence
from xml.etree.ElementTree import Element, tostring

from pythonfmu import Fmi2Slave
from pythonfmu import __version__ as pythonfmu_version
from pythonfmu.enums import Fmi2Status

try:  # bundled into the FMU as top-level modules, like this one
    import armcosim_bundle as bundle
    import armcosim_fmu_state as fmu_state
    import armcosim_model_description as description_writer
    import armcosim_pythonfmu_workarounds as workarounds
except ImportError:  # imported from the installed package (tests)
    from fmu_src import armcosim_bundle as bundle
    from fmu_src import armcosim_fmu_state as fmu_state
    from fmu_src import armcosim_model_description as description_writer
    from fmu_src import armcosim_pythonfmu_workarounds as workarounds

__all__ = ["FmuError", "CosimSlave"]

# Kinds of variables, as used in the dispatch tables.
_INPUT, _PARAMETER, _READ_ONLY = 0, 1, 2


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
            workarounds.pin(self)
            raise
        except BaseException as error:  # noqa: BLE001 - re-raised; pythonfmu turns it into fmi2Fatal
            self._log_error(f"{type(self).__name__}.{method.__name__}: internal error: {error!r}")
            workarounds.pin(self)
            raise

    return wrapper


class CosimSlave(Fmi2Slave, metaclass=workarounds.SlaveClass):
    """Base of the project's co-simulation slaves.

    A subclass declares ``VARIABLES`` (a sequence of ``armcosim_model_description.Var``; their order fixes the value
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

    VARIABLES: Sequence[description_writer.Var] = ()
    MODEL_DESCRIPTION = ""
    DEFAULT_EXPERIMENT = (0.0, 6.0, 2.5e-4)
    #: Names of outputs whose reads are reported to :meth:`on_read`.
    WATCHED_READS: Sequence[str] = ()
    #: Outputs computed only when read (by :meth:`compute_lazy_outputs`), for costly, rarely read ones.
    LAZY_OUTPUTS: Sequence[str] = ()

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
        workarounds.release_at_exit(self.resources)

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
        for relative, path in bundle.bundled_source_files(self.resources):
            digest.update(relative.encode())
            digest.update(path.read_bytes())
        root.set("guid", "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, "urn:planar-arm-cosim:" + digest.hexdigest()))
        return root

    def _model_description_element(self, guid):
        name = type(self).__name__
        try:
            package_version = version("planar-arm-cosim")
        except PackageNotFoundError:
            package_version = "unknown"
        capabilities = {"modelIdentifier": name, "needsExecutionTool": "true"}
        capabilities.update(description_writer.CO_SIMULATION_CAPABILITIES)
        return description_writer.model_description(
            model_name=name,
            guid=guid,
            description=self.MODEL_DESCRIPTION,
            variables=self._specs,
            generation_tool=f"PythonFMU {pythonfmu_version} (planar-arm-cosim armcosim_fmi_support {fmu_state.SUPPORT_VERSION})",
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

    def _check_bundled_sources(self):
        """Warn if a bundled module was imported from elsewhere with different code."""
        for message in bundle.bundle_warnings(self.resources):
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

    def _get(self, vrs, type_name, convert):
        self._check_readable(vrs, type_name)
        if self._stale and not self._computed.isdisjoint(vrs):
            self._refresh()
        return [convert(self._val[vr]) for vr in vrs]

    @_guarded
    def get_integer(self, vrs):
        return self._get(vrs, "Integer", int)

    @_guarded
    def get_boolean(self, vrs):
        return self._get(vrs, "Boolean", bool)

    def _refuse_strings(self, vrs):
        self._fail([f"{self._name(vr)} (value reference {vr}) is not a String variable" for vr in vrs])

    @_guarded
    def get_string(self, vrs):
        self._refuse_strings(vrs)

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
        self._refuse_strings(vrs)

    # ------------------------------------------------------------------ FMU state
    @_guarded
    def _get_fmu_state(self):
        return {
            "format": fmu_state.STATE_FORMAT,
            "support_version": fmu_state.SUPPORT_VERSION,
            "model": type(self).__name__,
            "guid": bundle.fmu_guid(self.resources),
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
        """Restore a state after checking it as strictly as a parameter: keys, types, sizes,
        finiteness, model, support version and GUID, then the parameters (the model is built for
        them) and the hidden state (:meth:`hidden_state_problems`). A refused state is logged and
        ends the call with an exception (pythonfmu: fmi2Fatal); outputs are always recomputed from
        the restored state, never taken from it."""
        problems = fmu_state.state_problems(state, model=type(self).__name__, guid=bundle.fmu_guid(self.resources),
                                            variables=self._specs, input_vrs=self._input_vrs)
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
        return fmu_state.state_to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return fmu_state.state_from_bytes(state)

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
        each naming its entry: see ``armcosim_fmu_state.schema_problems``."""
        raise NotImplementedError

    def compute_lazy_outputs(self):
        """Write the ``LAZY_OUTPUTS`` (after :meth:`compute_outputs` has run for the current state)."""

    def on_read(self, vrs, values):
        """Called after a getReal that returned some of ``WATCHED_READS``."""

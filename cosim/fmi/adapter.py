"""One FMI 2.0 co-simulation instance behind a status-checked interface.

:class:`FmuInstance` owns every FMI call this project makes on an FMU: the lifecycle through fmpy's
:class:`fmpy.fmi2.FMU2Slave` (instantiate, set up, initialise, terminate, free) and the hot calls of
a co-simulation step (``fmi2DoStep``, ``fmi2GetReal``, ``fmi2SetReal``) straight through the FMU's
shared library with prebuilt ctypes arrays (one Python call each, no per-call conversion).

Every call's status is checked. A status above fmi2Warning raises :class:`~cosim.errors.CoSimulationError`
naming the FMU, the call and the reason the FMU logged (an FMU says *why* only through its logger,
so instances are created with logging on). After fmi2Error an instance may only be freed; after
fmi2Fatal no further call at all is made on it (FMI 2.0, section 2.1.3): :meth:`FmuInstance.free`
then only releases our side. pythonfmu 0.7.0 turns every exception of a Python slave into
fmi2Fatal, so a refused input of our pythonfmu FMUs ends its instance this way.
"""
import ctypes
import math
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference
from fmpy.fmi2 import defaultCallbacks

from cosim.errors import CoSimulationError, InputError, UnknownVariableError

from . import extraction
from .compiled_loop import Copy, DoStepCall, GetRealCall, InputCall, SetRealCall, jacobi_steps_function
from .identity import FileVersionCache

__all__ = ["FMI2_OK", "FMI2_WARNING", "FMI2_ERROR", "FMI2_FATAL", "FmuInstance", "RealAccessor", "RawReader",
           "JacobiCalls", "model_description"]

FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL = 0, 1, 2, 3, 4
_STATUS_NAMES = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")


class RealAccessor:
    """Prebuilt ctypes arrays for a fixed list of Real variables of one instance.

    Attributes
    ----------
    names : tuple of str
    references : ctypes array of fmi2ValueReference
    values : ctypes array of fmi2Real
        Filled by :meth:`FmuInstance.get_reals`, read by :meth:`FmuInstance.set_reals`.
    """

    __slots__ = ("names", "references", "values", "count")

    def __init__(self, names, references):
        self.names = tuple(names)
        self.count = len(references)
        self.references = (fmi2ValueReference * self.count)(*references)
        self.values = (fmi2Real * self.count)()


_DESCRIPTIONS = FileVersionCache()


def model_description(fmu):
    """fmpy's ``read_model_description`` of an FMU file, parsed once per version of the file in this
    process (a study loads the same FMUs many times, and asks their kind and settings for every loop;
    read only: nothing here changes it)."""
    return _DESCRIPTIONS.get(fmu, lambda: read_model_description(str(fmu)))


class _LoadedSlave(FMU2Slave):
    """fmpy's FMU2Slave over a library that another FMU2Slave of this process loaded from the same file
    and keeps loaded (a shared :class:`~cosim.fmi.extraction.Extraction`'s ``library``).

    It loads the library itself (its own reference, released by ``freeInstance`` as fmpy does), but
    takes the FMI functions fmpy configured for the other (``_loadFunctions`` inspects the signatures
    of all of them, about 2 ms an instance): the same handle, so the same functions.
    """

    def __init__(self, loaded, **kwargs):
        self._loaded = loaded
        super().__init__(**kwargs)

    def _loadFunctions(self):
        if self.dll._handle != self._loaded.dll._handle:  # not the library loaded before: configure it
            super()._loadFunctions()
            return
        self.dll = self._loaded.dll
        self._functions = dict(self._loaded._functions)


class FmuInstance:
    """A co-simulation FMU, extracted and loaded, with an explicit, status-checked lifecycle.

    Parameters
    ----------
    name : str
        Instance name (also the name in error messages).
    fmu : path-like
        The ``.fmu`` archive.
    directory : path-like, optional
        Extract it there for this instance alone (and leave it). Default: the extraction of this
        version of the file that every instance in this process shares, its library loaded once
        (:mod:`cosim.fmi.extraction`; an FMU that says it can be instantiated only once per process
        gets a temporary folder of its own, removed by :meth:`free`).

    Examples
    --------
    >>> unit = FmuInstance("plant", "PlanarArm.fmu")                # doctest: +SKIP
    >>> unit.instantiate(); unit.setup_experiment(0.0, 1.0)          # doctest: +SKIP
    >>> unit.enter_initialization_mode(); unit.exit_initialization_mode()  # doctest: +SKIP
    >>> theta = unit.real_accessor(["theta1"]); unit.do_step(0.0, 1e-3)    # doctest: +SKIP
    >>> unit.get_reals(theta)[0]; unit.terminate(); unit.free()      # doctest: +SKIP
    """

    def __init__(self, name, fmu, directory=None):
        self.name = name
        self.messages = []  # (status, text) as the FMU logged them
        self.description = model_description(fmu)
        if self.description.coSimulation is None:
            raise InputError(f"{name}: {Path(fmu).name} is not a co-simulation FMU")
        self.variables = {v.name: v for v in self.description.modelVariables}
        self._extraction = extraction.acquire(fmu, self.description, directory)
        self._freed = False
        try:
            arguments = dict(guid=self.description.guid, unzipDirectory=str(self._extraction.folder),
                             modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=name)
            loaded = self._extraction.library
            self._slave = FMU2Slave(**arguments) if loaded is None else _LoadedSlave(loaded, **arguments)
        except BaseException:
            extraction.release(self._extraction)
            raise
        self._logger = fmi2CallbackLoggerTYPE(self._log)  # kept alive as long as the instance
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        library = self._slave.dll
        self._library = library
        self._handle = None
        self._do_step = library.fmi2DoStep
        self._get_real = library.fmi2GetReal
        self._set_real = library.fmi2SetReal
        self._component = None
        self.status = None  # the worst status seen: None, or FMI2_ERROR / FMI2_FATAL after a failure
        self.instantiated = False

    # -- logging and failures ------------------------------------------------------------------

    def _log(self, environment, instance, status, category, message):
        self.messages.append((int(status), message.decode("utf-8", "replace") if message else ""))

    def reason(self):
        """Why a call failed, as the FMU logged it: its last fmi2Error message, else its last fatal
        or warning message, else ``""``. (Our pythonfmu slaves log the cause as an error; pythonfmu
        then adds a generic fatal line of its own.)"""
        for wanted in (FMI2_ERROR, FMI2_FATAL, FMI2_WARNING):
            found = [text for status, text in self.messages if status == wanted]
            if found:
                return found[-1]
        return ""

    def _fail(self, call, status, detail=""):
        """Record the failed status and raise with the FMU's own reason; never call the FMU again
        to find out (after fmi2Fatal that is forbidden)."""
        self.status = max(self.status or 0, int(status))
        name = _STATUS_NAMES[status] if 0 <= status < len(_STATUS_NAMES) else f"status {status}"
        reason = self.reason()
        raise CoSimulationError(
            f"{self.name}: {call}{detail} returned {name}" + (f" ({reason})" if reason else "")
        )

    def _check_usable(self, call):
        if self.status is not None:
            raise CoSimulationError(
                f"{self.name}: {call} not made: the instance already returned {_STATUS_NAMES[self.status]}"
            )

    def _lifecycle(self, call, method, *args, **kwargs):
        self._check_usable(call)
        try:
            return method(*args, **kwargs)
        except FMICallException as error:
            self._fail(call, error.status)

    # -- variables -----------------------------------------------------------------------------

    def variable(self, name):
        """The fmpy ModelVariable called ``name``."""
        try:
            return self.variables[name]
        except KeyError:
            raise UnknownVariableError(
                f"{self.name} has no variable {name!r}; known: {', '.join(sorted(self.variables))}"
            ) from None

    def real_accessor(self, names):
        """A :class:`RealAccessor` for these Real variables."""
        problems = []
        references = []
        for name in names:
            if name not in self.variables:
                problems.append(f"{self.name} has no variable {name!r}")
            elif self.variables[name].type != "Real":
                problems.append(f"{self.name}.{name} is a {self.variables[name].type} variable, not Real")
            else:
                references.append(self.variables[name].valueReference)
        if problems:
            raise UnknownVariableError(problems)
        return RealAccessor(names, references)

    # -- lifecycle -----------------------------------------------------------------------------

    def instantiate(self, logging=True):
        """fmi2Instantiate (logging on: the FMU's reasons for a failure reach :attr:`messages`)."""
        try:
            self._lifecycle("fmi2Instantiate", self._slave.instantiate, callbacks=self._callbacks, loggingOn=logging)
        except Exception as error:  # fmpy raises a bare Exception when fmi2Instantiate returns NULL
            if isinstance(error, CoSimulationError):
                raise
            reason = self.reason()
            raise CoSimulationError(
                f"{self.name}: fmi2Instantiate failed" + (f" ({reason})" if reason else f" ({error})")
            ) from error
        self._component = self._slave.component
        self._handle = ctypes.c_void_p(self._component)
        self.instantiated = True

    def setup_experiment(self, start_time, stop_time=None):
        self._lifecycle("fmi2SetupExperiment", self._slave.setupExperiment, startTime=start_time, stopTime=stop_time)

    def enter_initialization_mode(self):
        self._lifecycle("fmi2EnterInitializationMode", self._slave.enterInitializationMode)

    def exit_initialization_mode(self):
        self._lifecycle("fmi2ExitInitializationMode", self._slave.exitInitializationMode)

    def set_start_value(self, name, value):
        """Set a parameter or start value of any type before initialisation ends."""
        variable = self.variable(name)
        reference = [variable.valueReference]
        if variable.type == "Real":
            if not math.isfinite(float(value)):
                raise InputError(f"{self.name}.{name} must be finite; got {value!r}")
            self._lifecycle(f"fmi2SetReal({name})", self._slave.setReal, reference, [float(value)])
        elif variable.type in ("Integer", "Enumeration"):
            self._lifecycle(f"fmi2SetInteger({name})", self._slave.setInteger, reference, [int(value)])
        elif variable.type == "Boolean":
            self._lifecycle(f"fmi2SetBoolean({name})", self._slave.setBoolean, reference, [bool(value)])
        else:
            self._lifecycle(f"fmi2SetString({name})", self._slave.setString, reference, [str(value)])

    def terminate(self):
        self._lifecycle("fmi2Terminate", self._slave.terminate)

    def free(self):
        """fmi2FreeInstance (skipped after fmi2Fatal), release this instance's reference to the library,
        hand back the extraction (:func:`cosim.fmi.extraction.release`). A second call does nothing."""
        if self._freed:
            return
        self._freed = True
        try:
            # after fmi2Fatal not even the library is unloaded: its code may still hold the instance
            if self.instantiated and self.status != FMI2_FATAL:
                self._slave.freeInstance()  # fmpy's: fmi2FreeInstance, then the library reference
            elif self.status != FMI2_FATAL:
                self._slave.freeLibrary()
        finally:
            self.instantiated = False
            self._component = None
            extraction.release(self._extraction, retire=self.status == FMI2_FATAL)

    # -- the hot calls of a step ---------------------------------------------------------------

    def do_step(self, time, step):
        """fmi2DoStep(time, step, noSetFMUStatePriorToCurrentPoint = true)."""
        status = self._do_step(self._component, time, step, 1)
        if status > FMI2_WARNING:
            self._fail("fmi2DoStep", status, f"(t = {time:.6g} s, h = {step:.3g} s)")

    def get_reals(self, accessor):
        """fmi2GetReal into ``accessor.values``, which it returns."""
        status = self._get_real(self._component, accessor.references, accessor.count, accessor.values)
        if status > FMI2_WARNING:
            self._fail("fmi2GetReal", status, f"({', '.join(accessor.names)})")
        return accessor.values

    def set_reals(self, accessor):
        """fmi2SetReal from ``accessor.values``."""
        status = self._set_real(self._component, accessor.references, accessor.count, accessor.values)
        if status > FMI2_WARNING:
            self._fail("fmi2SetReal", status, f"({', '.join(accessor.names)})")


class RawReader:
    """A prebuilt ``fmi2GetReal`` of fixed variables (the raw function, no argtypes, arguments built
    once), status checked; calling it returns the ctypes value array it fills."""

    __slots__ = ("_function", "_arguments", "_unit", "_names", "values")

    def __init__(self, unit, names):
        accessor = unit.real_accessor(names)
        self.values = accessor.values
        self._function = unit._library["fmi2GetReal"]
        self._arguments = (unit._handle, accessor.references, ctypes.c_size_t(accessor.count), accessor.values)
        self._unit = unit
        self._names = accessor.names

    def __call__(self):
        status = self._function(*self._arguments)
        if status > FMI2_WARNING:
            self._unit._fail("fmi2GetReal", status, f"({', '.join(self._names)})")
        return self.values


#: Where the recording's five arguments (record, reads, n_read, rows, capacity) are in the compiled
#: loop's argument list (``c/jacobi_steps.c``): :meth:`JacobiCalls.recorded_steps` puts its own there.
_RECORDING = slice(14, 19)


class JacobiCalls:
    """The FMI calls of one Jacobi communication step over several instances, prebuilt.

    ``fmi2DoStep`` of every instance, then ``fmi2GetReal`` of every connected source, then
    ``fmi2SetReal`` of every target: the raw functions of each FMU's library without ctypes argtypes,
    called with arguments built once (the instance handle, the value-reference and value arrays, and
    two ``c_double`` that hold t and h) -- fmpy/examples/efficient_loops.py's advice, one C call per
    FMI call and no per-call conversion. A target that takes a source's values in the source's order
    shares its value array, so nothing is copied in Python. Every status is checked as in
    :class:`FmuInstance` (above fmi2Warning: :class:`~cosim.errors.CoSimulationError` with the FMU's
    reason).

    Parameters
    ----------
    units : sequence of FmuInstance
        Instantiated, in the order of their doSteps.
    transfers : sequence of (FmuInstance, list of str, list of (FmuInstance, list of str, list of int))
        Per source: its output names, and per target its input names and, for each, the index of the
        source output it takes.
    compiled : bool, optional
        Step blocks of steps (:meth:`steps`) in the compiled loop where it can be built (default),
        else always in Python.
    """

    def __init__(self, units, transfers, compiled=True):
        self._time = ctypes.c_double(0.0)
        self._step = ctypes.c_double(0.0)
        self._do_steps = [(unit._library["fmi2DoStep"], (unit._handle, self._time, self._step, 1), unit)
                          for unit in units]
        self._gets, self._sets, self._copies = [], [], []
        self.outputs = []  # the value arrays of the sources, in transfer order
        for source, names, targets in transfers:
            accessor = source.real_accessor(names)
            self.outputs.append(accessor.values)
            self._gets.append((source._library["fmi2GetReal"],
                               (source._handle, accessor.references, ctypes.c_size_t(accessor.count), accessor.values),
                               source, accessor.names))
            for target, target_names, indices in targets:
                target_accessor = target.real_accessor(target_names)
                if list(indices) == list(range(accessor.count)):
                    values = accessor.values  # shared: the get fills what the set sends
                else:
                    values = target_accessor.values
                    self._copies.append((values, accessor.values, list(enumerate(indices))))
                self._sets.append((target._library["fmi2SetReal"],
                                   (target._handle, target_accessor.references, ctypes.c_size_t(target_accessor.count),
                                    values), target, target_accessor.names))
        self._loop = self._compiled() if compiled else None

    def _compiled(self):
        """The arguments of the compiled loop (:mod:`cosim.fmi.compiled_loop`) for these calls, or None."""
        function = jacobi_steps_function()
        if function is None:
            return None

        def address(function_object):
            return ctypes.cast(function_object, ctypes.c_void_p).value

        def real_call(kind, entries):
            return (kind * len(entries))(*[kind(address(f), arguments[0].value, ctypes.addressof(arguments[1]),
                                                 arguments[2].value, ctypes.addressof(arguments[3]))
                                           for f, arguments, _, _ in entries])

        width = ctypes.sizeof(ctypes.c_double)
        copies = [Copy(ctypes.addressof(values) + j * width, ctypes.addressof(source) + index * width)
                  for values, source, pairs in self._copies for j, index in pairs]
        do_steps = (DoStepCall * len(self._do_steps))(*[DoStepCall(address(f), arguments[0].value)
                                                        for f, arguments, _ in self._do_steps])
        gets, sets = real_call(GetRealCall, self._gets), real_call(SetRealCall, self._sets)
        self._completed, self._status, self._recorded = ctypes.c_size_t(0), ctypes.c_int(0), ctypes.c_size_t(0)
        no_recording = [ctypes.c_void_p(0), (GetRealCall * 1)(), ctypes.c_size_t(0), ctypes.c_void_p(0),
                        ctypes.c_size_t(0)]
        # every argument built once: the block's first step and count are changed in place, the
        # schedule and the inputs set by take_inputs, what is recorded by take_recorder
        return function, [ctypes.c_size_t(0), ctypes.c_size_t(0), ctypes.c_void_p(0), ctypes.c_void_p(0),
                          (InputCall * 1)(), ctypes.c_size_t(0), do_steps, ctypes.c_size_t(len(do_steps)), gets,
                          ctypes.c_size_t(len(gets)), (Copy * len(copies))(*copies), ctypes.c_size_t(len(copies)),
                          sets, ctypes.c_size_t(len(sets)), *no_recording, ctypes.byref(self._recorded),
                          ctypes.byref(self._completed), ctypes.byref(self._status)]

    def take_inputs(self, inputs, times, sizes):
        """The run's external inputs (:class:`cosim.fmi.master.Input`), set in :meth:`steps` before each
        step they change at, and its schedule: ``times``, ``sizes`` (contiguous float64 arrays)."""
        self._inputs, self._times, self._sizes = inputs, times, sizes
        if self._loop is None:
            return
        address = ctypes.addressof
        entries = [InputCall(ctypes.cast(unit._library["fmi2SetReal"], ctypes.c_void_p).value, unit._handle.value,
                             address(accessor.references), accessor.count, address(accessor.values),
                             table.ctypes.data, changes.ctypes.data)
                   for unit, accessor, table, changes in inputs.groups]
        self._input_units = [(unit, accessor.names) for unit, accessor, _, _ in inputs.groups]
        arguments = self._loop[1]
        arguments[2], arguments[3] = ctypes.c_void_p(times.ctypes.data), ctypes.c_void_p(sizes.ctypes.data)
        arguments[4], arguments[5] = (InputCall * max(1, len(entries)))(*entries), ctypes.c_size_t(len(entries))

    def take_recorder(self, readers, recorded, capacity=64):
        """Record in the compiled loop too (:meth:`recorded_steps`): after the doStep of each step k with
        ``recorded[k]`` (a contiguous uint8 array, one per step of the schedule), the reads of ``readers``
        (:class:`RawReader`, in this order) into a row of a buffer of ``capacity`` rows.

        Returns
        -------
        bool
            False (nothing taken) where the loop is not compiled: then record in Python.
        """
        if self._loop is None:
            return False
        reads = [GetRealCall(ctypes.cast(reader._function, ctypes.c_void_p).value, reader._arguments[0].value,
                             ctypes.addressof(reader._arguments[1]), reader._arguments[2].value, None)
                 for reader in readers]
        self._readers = list(readers)
        self._rows = np.empty((capacity, sum(reader._arguments[2].value for reader in readers)))
        self._recorded_steps = recorded  # kept alive as long as C reads it
        self._recording = [ctypes.c_void_p(recorded.ctypes.data), (GetRealCall * max(1, len(reads)))(*reads),
                           ctypes.c_size_t(len(reads)), ctypes.c_void_p(self._rows.ctypes.data),
                           ctypes.c_size_t(capacity)]
        return True

    def recorded_steps(self, first, stop, take_rows, diverged):
        """Steps ``first .. stop - 1`` in C as :meth:`steps` makes them, and after the doStep of each
        recorded step (:meth:`take_recorder`) its row, until the buffer is full.

        ``take_rows(rows)`` gets the block's rows (a view of the buffer, valid until the next call: one
        row per recorded step, the readers' values one after the other) before anything is raised; a
        recorded value that is not finite stops the block at its step k, before the exchange, and
        ``diverged(k)`` is called (it raises). A failed FMI call raises as in :meth:`steps`.

        Returns
        -------
        int
            The first step not made.
        """
        function, arguments = self._loop
        arguments[0].value, arguments[1].value = first, stop - first
        failed = function(*arguments[:_RECORDING.start], *self._recording, *arguments[_RECORDING.stop:])
        take_rows(self._rows[:self._recorded.value])
        k = first + self._completed.value
        if failed < 0:
            return k
        calls = len(self._do_steps) + len(self._gets) + len(self._sets) + len(self._input_units)
        if failed == calls + len(self._readers):
            diverged(k)
        elif failed >= calls:
            reader = self._readers[failed - calls]
            reader._unit._fail("fmi2GetReal", self._status.value, f"({', '.join(reader._names)})")
        self._raise_failure(failed, k)
        return k  # not reached: every failure raises

    def steps(self, first, stop):
        """Steps ``first .. stop - 1`` of the schedule given to :meth:`take_inputs`: at each, the
        external inputs that change there, :meth:`do_step`, then :meth:`exchange` -- in C where
        :mod:`cosim.fmi.compiled_loop` could be built (the same calls in the same order), else here."""
        if self._loop is None or stop - first < 3:  # a call into C costs about two Python steps
            times, sizes, apply = self._times, self._sizes, self._inputs.apply
            for k in range(first, stop):
                apply(k)
                self.do_step(float(times[k]), float(sizes[k]))
                self.exchange()
            return
        function, arguments = self._loop
        arguments[0].value, arguments[1].value = first, stop - first
        failed = function(*arguments)
        if failed >= 0:
            self._raise_failure(failed, first + self._completed.value)

    def _raise_failure(self, failed, k):
        """Raise for the compiled loop's failed call number ``failed`` (a do-step, get, set or external
        input) at step ``k``, as the Python loop does."""
        if failed < len(self._do_steps):
            self._do_steps[failed][2]._fail("fmi2DoStep", self._status.value,
                                            f"(t = {float(self._times[k]):.6g} s, h = {float(self._sizes[k]):.3g} s)")
        failed -= len(self._do_steps)
        if failed >= len(self._gets) + len(self._sets):  # an external input
            unit, names = self._input_units[failed - len(self._gets) - len(self._sets)]
            unit._fail("fmi2SetReal", self._status.value, f"({', '.join(names)})")
        _, _, unit, names = (self._gets + self._sets)[failed]
        unit._fail("fmi2GetReal" if failed < len(self._gets) else "fmi2SetReal", self._status.value,
                   f"({', '.join(names)})")

    def do_step(self, time, step):
        """fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint = true) of every instance."""
        self._time.value = time
        self._step.value = step
        for function, arguments, unit in self._do_steps:
            status = function(*arguments)
            if status > FMI2_WARNING:
                unit._fail("fmi2DoStep", status, f"(t = {time:.6g} s, h = {step:.3g} s)")

    def exchange(self):
        """Every get, then every set: no output is read after an input was written."""
        for function, arguments, unit, names in self._gets:
            status = function(*arguments)
            if status > FMI2_WARNING:
                unit._fail("fmi2GetReal", status, f"({', '.join(names)})")
        for values, source, pairs in self._copies:
            for j, index in pairs:
                values[j] = source[index]
        for function, arguments, unit, names in self._sets:
            status = function(*arguments)
            if status > FMI2_WARNING:
                unit._fail("fmi2SetReal", status, f"({', '.join(names)})")

"""A small FMI 2.0 co-simulation master over :class:`cosim.fmi.adapter.FmuInstance`.

The coupled system is described declaratively (:class:`~cosim.fmi.system.SystemDescription`:
components, connections, external inputs) -- the same description the container and SSP exports
write. The master follows FMPy's explicit lifecycle (instantiate, set up, initialise, step,
terminate, free) and steps with the scheme every FMI 2.0 master may use (Jacobi): all FMUs
``doStep`` from t to t + h, then one pass over the connections (get every source, set every
target). No ``fmi2GetReal`` follows an ``fmi2SetReal`` without a ``doStep`` in between, except during
initialisation mode, where the controller's direct feedthrough from y is resolved once
(Gauss-Seidel order: plant outputs, then controller outputs).

Results are numpy structured arrays with a ``time`` field, FMPy's result style.
"""
import functools
import math
from typing import NamedTuple

import numpy as np

from cosim.errors import CoSimulationError, InputError, UnknownVariableError

from .adapter import FmuInstance, JacobiCalls, RawReader
from .system import Component, Connection, SystemDescription, field_names, split_address

__all__ = [
    "Component",
    "Connection",
    "SystemDescription",
    "CoSimulationError",
    "Master",
    "Input",
    "Recorder",
    "Schedule",
    "communication_schedule",
    "communication_steps",
    "recording_steps",
    "sampling_problems",
]


class Master:
    """Load, connect, initialise and step the FMUs of a :class:`SystemDescription`.

    Parameters
    ----------
    system : SystemDescription
    logging : bool
        Instantiate the FMUs with logging on; each FMU's messages are kept (:attr:`messages`) and
        give the reason when a call fails.
    compiled_loop : bool
        Make the Jacobi steps and the recorded samples' reads in the compiled loop of
        :mod:`cosim.fmi.compiled_loop` where it can be built (the same FMI calls in the same order:
        the same results, the same rows written); False: always in Python.

    Examples
    --------
    >>> master = Master(system)                                  # doctest: +SKIP
    >>> result = master.simulate(15.0, 5e-4, 1e-2, commands, ["plant.theta1"])   # doctest: +SKIP
    >>> master.free()                                            # doctest: +SKIP
    """

    def __init__(self, system, logging=True, compiled_loop=True):
        self.system = system
        self.compiled_loop = compiled_loop
        self._logging = logging
        self.units = {}
        try:
            for component in system.components:
                self.units[component.name] = FmuInstance(component.name, component.fmu)
            self._check_description()
        except BaseException:
            self.free()
            raise
        self._instantiated = False

    @property
    def messages(self):
        """Everything the FMUs logged: ``(instance name, status, text)``."""
        return [(name, status, text) for name, unit in self.units.items() for status, text in unit.messages]

    def _check_description(self):
        problems = []
        for connection in self.system.connections:
            for address in (connection.source, connection.target):
                component, variable = split_address(address)
                if component not in self.units:
                    problems.append(f"connection {address!r}: no component {component!r}")
                elif variable not in self.units[component].variables:
                    problems.append(f"connection {address!r}: {component} has no variable {variable!r}")
        for name, address in self.system.inputs.items():
            component, variable = split_address(address)
            if component not in self.units or variable not in self.units[component].variables:
                problems.append(f"input {name!r} drives {address!r}, which does not exist")
        for component in self.system.components:
            for variable in component.start_values:
                if variable not in self.units[component.name].variables:
                    problems.append(f"start value for {component.name}.{variable}: no such variable")
        if problems:
            raise UnknownVariableError(problems)

    # -- lifecycle ---------------------------------------------------------------------------

    def instantiate(self):
        for unit in self.units.values():
            unit.instantiate(logging=self._logging)
        self._instantiated = True

    def initialize(self, start_time, stop_time, input_values):
        """Set up, set start values, resolve the initial exchange, leave initialisation mode."""
        for unit in self.units.values():
            unit.setup_experiment(start_time, stop_time)
        for component in self.system.components:
            unit = self.units[component.name]
            for name, value in component.start_values.items():
                unit.set_start_value(name, value)
        for unit in self.units.values():
            unit.enter_initialization_mode()
        self._set_external(input_values)
        # Gauss-Seidel once, in initialisation mode (FMI 2.0 allows get of initial unknowns here):
        # sources in the order of the description's components.
        for component in self.system.components:
            self._exchange_from(component.name)
        for unit in self.units.values():
            unit.exit_initialization_mode()

    def terminate(self):
        for unit in self.units.values():
            unit.terminate()

    def free(self):
        """Free every instance (those that returned fmi2Fatal are left alone, as FMI requires)."""
        for unit in self.units.values():
            unit.free()
        self.units = {}

    # -- exchange ----------------------------------------------------------------------------

    def _prepare_exchange(self):
        """Group the connections by source component for one get per FMU per step."""
        groups = {}
        for connection in self.system.connections:
            source_component, source_variable = split_address(connection.source)
            target_component, target_variable = split_address(connection.target)
            groups.setdefault(source_component, []).append((source_variable, target_component, target_variable))
        self._exchange = {}
        for source_component, entries in groups.items():
            source = self.units[source_component]
            accessor = source.real_accessor([entry[0] for entry in entries])
            targets = {}
            for index, (_, target_component, target_variable) in enumerate(entries):
                targets.setdefault(target_component, []).append((index, target_variable))
            target_accessors = [
                (self.units[target], [i for i, _ in items], self.units[target].real_accessor([v for _, v in items]))
                for target, items in targets.items()
            ]
            self._exchange[source_component] = (source, accessor, target_accessors)
        self._external = {}
        for name, address in self.system.inputs.items():
            component, variable = split_address(address)
            self._external[name] = (self.units[component], self.units[component].real_accessor([variable]))

    def _transfers(self):
        """The exchange as :class:`JacobiCalls` takes it."""
        transfers = []
        for source, accessor, targets in self._exchange.values():
            transfers.append((source, list(accessor.names),
                              [(target, list(target_accessor.names), indices)
                               for target, indices, target_accessor in targets]))
        return transfers

    def _exchange_from(self, source_component):
        if source_component not in self._exchange:
            return
        source, accessor, targets = self._exchange[source_component]
        values = source.get_reals(accessor)
        for target, indices, target_accessor in targets:
            target_values = target_accessor.values
            for k, index in enumerate(indices):
                target_values[k] = values[index]
            target.set_reals(target_accessor)

    def _set_external(self, input_values):
        for name, value in input_values.items():
            unit, accessor = self._external[name]
            if not math.isfinite(value):
                raise InputError(f"external input {name} is not finite at this step: {value!r}")
            accessor.values[0] = value
            unit.set_reals(accessor)

    # -- the run ------------------------------------------------------------------------------

    def simulate(
        self,
        stop_time,
        step_size,
        output_interval,
        commands,
        record,
        start_time=0.0,
        writer=None,
        progress=None,
        initial_step=None,
        growth=2.0,
        breakpoints=(),
        commands_at="start",
        fine_output=None,
    ):
        """Run the coupled system and return the recorded variables.

        Parameters
        ----------
        stop_time : float
            End of the run [s], > start_time.
        step_size : float
            Communication step h [s], > 0; the run takes round((stop - start)/h) steps.
        output_interval : float
            Recording interval [s], a whole multiple of ``step_size``.
        commands : callable
            ``commands(times) -> {input_name: values}`` for the external inputs (SI units), called
            once with the array of all communication points (and once with ``[start_time]``).
        record : sequence of str
            ``component.variable`` names of Real variables to record.
        writer : callable, optional
            Called with each recorded row (a tuple, time first) as it is produced, e.g. a CSV writer.
        progress : callable, optional
            Called with the simulated time from time to time.
        initial_step, growth, breakpoints : optional
            Refine the start of every transient: after ``start_time`` and after each breakpoint (a
            time where the commands jump, on the grid of ``step_size``) the communication steps
            grow geometrically from ``initial_step`` by ``growth`` until they reach ``step_size``,
            then one filler step re-aligns them with the grid. ``initial_step=None``: fixed steps.
        fine_output : (interval, duration), optional
            Also record every ``interval`` seconds during ``duration`` after the start and after
            each breakpoint (fast transients, e.g. the torque peak after a step), on top of
            ``output_interval``.
        commands_at : {"start", "end"}
            Which value of the external inputs an FMU holds over a step [t, t + h]: ``"start"``
            v(t), as any FMI master that samples its inputs (FMPy's container, Ecos); ``"end"``
            v(t + h), for commands known in advance: the compensator's output at t + h then uses
            v(t + h), as in the continuous loop (v enters u = G v + ... without dynamics).

        Returns
        -------
        numpy.ndarray
            Structured array with ``time`` and one field per recorded variable, named by the
            variable when that is unique among ``record``, else ``component_variable``.

        Raises
        ------
        InputError
            (a ValueError) for a non-positive or non-finite step, stop time or interval.
        CoSimulationError
            When an FMU call fails or a recorded variable is not finite.
        """
        problems = []
        if commands_at not in ("start", "end"):
            problems.append(f"commands_at must be 'start' or 'end'; got {commands_at!r}")
        if not (math.isfinite(step_size) and step_size > 0):
            problems.append(f"step_size must be a positive number of seconds; got {step_size!r}")
        if not (math.isfinite(stop_time) and stop_time > start_time):
            problems.append(f"stop_time must be finite and after start_time = {start_time}; got {stop_time!r}")
        if not (math.isfinite(output_interval) and output_interval > 0):
            problems.append(f"output_interval must be a positive number of seconds; got {output_interval!r}")
        if problems:
            raise InputError(problems)
        every = int(round(output_interval / step_size))
        if every < 1 or abs(every * step_size - output_interval) > 1e-9 * output_interval:
            raise InputError(
                f"output_interval ({output_interval} s) must be a whole multiple of step_size ({step_size} s)"
            )
        if initial_step is not None and not (0 < initial_step <= step_size and growth > 1):
            raise InputError(
                f"initial_step must be in (0, step_size] and growth > 1; got {initial_step!r}, {growth!r}"
            )
        schedule = communication_schedule(start_time, stop_time, step_size, initial_step, growth, breakpoints)
        if not self._instantiated:
            self.instantiate()
        self._prepare_exchange()
        inputs = Input(self._external, schedule, commands, commands_at)
        initial = {name: float(np.ravel(v)[0]) for name, v in commands(np.array([start_time])).items()}
        self.initialize(start_time, stop_time, initial)
        recorder = Recorder(self.units, record, writer)
        recorder.sample(start_time)
        output_times = _output_times(start_time, stop_time, output_interval, breakpoints, fine_output)
        self._step(schedule, inputs, recorder, _recording_steps(schedule.ends, output_times, step_size), progress)
        self.terminate()
        return recorder.result()

    def _step(self, schedule, inputs, recorder, recorded, progress=None):
        """Step the schedule: Jacobi steps, and at the steps that need it the external inputs set
        before and the recorder sampled after the doStep (before the exchange)."""
        calls = JacobiCalls(list(self.units.values()), self._transfers(), compiled=self.compiled_loop)
        do_step, exchange = calls.do_step, calls.exchange
        times, sizes, ends = schedule
        calls.take_inputs(inputs, times, sizes)
        events = sorted(recorded)
        marks = np.zeros(len(times), dtype=np.uint8)
        marks[events] = 1
        if calls.take_recorder(recorder.readers, marks):
            self._record_compiled(calls, ends, events, recorder, progress)
            return
        first = 0
        for event in events:
            calls.steps(first, event)  # the hot loop: the inputs that change, Jacobi steps, nothing else
            time, step, end = float(times[event]), float(sizes[event]), float(ends[event])
            inputs.apply(event)
            do_step(time, step)
            # Record before anything is set: an output read after an input was set would reflect
            # the new input (direct feedthrough), and the controller's K(s)u path uses the u read.
            if event in recorded:
                recorder.sample(end)
                if progress is not None and recorder.count % 50 == 0:
                    progress(end)
            # Jacobi: every output is read before any input is set (no get after a set).
            exchange()
            first = event + 1

    @staticmethod
    def _record_compiled(calls, ends, events, recorder, progress):
        """The whole schedule in the compiled loop, the recorded variables read there too (the same calls
        in the same order as the Python loop of :meth:`_step`), the rows handed to the recorder a block at
        a time."""
        done = 0

        def take_rows(rows):
            nonlocal done
            recorder.take(ends[events[done:done + len(rows)]].tolist(), rows, progress)
            done += len(rows)

        first = 0
        while first < len(ends):
            first = calls.recorded_steps(first, len(ends), take_rows, lambda k: recorder.diverged(float(ends[k])))


class Input:
    """The external inputs of a run, as FMPy's ``Input``: the commands at every communication point,
    evaluated once, and set only at the steps where they change, one fmi2SetReal per FMU.

    Parameters
    ----------
    external : mapping of str to (FmuInstance, accessor)
        Each input's FMU and its one-variable accessor (the master's external inputs).
    schedule : Schedule or sequence of (t, h, t + h)
        The communication steps.
    commands : callable
        ``commands(times) -> {input_name: values}``, called once with every communication point (an
        array of its own).
    commands_at : {"start", "end"}
        Whether step k holds the commands at its start or at its end (:meth:`Master.simulate`).

    Raises
    ------
    UnknownVariableError
        A command that drives no input.
    InputError
        A command that is not finite at some communication point.
    """

    def __init__(self, external, schedule, commands, commands_at="start"):
        schedule = _as_schedule(schedule)
        # a copy: the commands may keep or change what they are given, never a shared schedule
        points = np.array(schedule.ends if commands_at == "end" else schedule.times)
        table = {name: np.broadcast_to(np.asarray(values, dtype=float), points.shape)
                 for name, values in commands(points).items()}
        for name, values in table.items():
            if name not in external:
                raise UnknownVariableError(f"command {name!r} drives no input; inputs: {sorted(external)}")
            if not np.all(np.isfinite(values)):
                raise InputError(f"command {name} is not finite at some communication point")
        groups = {}  # one fmi2SetReal per FMU and step
        for name, columns in table.items():
            unit, accessor = external[name]
            groups.setdefault(unit.name, (unit, [], []))
            groups[unit.name][1].append(accessor.names[0])
            groups[unit.name][2].append(columns)
        self._changed = {}
        #: Per FMU: (unit, accessor, table of shape (steps, inputs), changes: uint8 per step).
        self.groups = []
        for unit, names, columns in groups.values():
            values = np.array(columns)
            columns = values.tolist()  # what apply reads: plain floats
            # step k sets the inputs if they differ from what step k - 1 set (step 0 always: it follows
            # the initial values set in initialisation mode, which may differ)
            changes = np.ones(values.shape[1], dtype=bool)
            changes[1:] = np.any(values[:, 1:] != values[:, :-1], axis=0)
            group = (unit.set_reals, unit.real_accessor(names), columns)
            self.groups.append((unit, group[1], np.ascontiguousarray(values.T), changes.astype(np.uint8)))
            for k in np.flatnonzero(changes).tolist():
                self._changed.setdefault(k, []).append(group)

    def apply(self, step):
        """Set the inputs that change at ``step`` (an index of the schedule), before its doStep."""
        for set_reals, accessor, columns in self._changed.get(step, ()):
            values = accessor.values
            for j, column in enumerate(columns):
                values[j] = column[step]
            set_reals(accessor)


class Recorder:
    """The recorded variables of a run, as FMPy's ``Recorder``: one raw fmi2GetReal per FMU and
    sample, rows kept (and passed to ``writer``) as they come, a structured array at the end.

    Parameters
    ----------
    units : mapping of str to FmuInstance
    record : sequence of str
        ``component.variable`` names of Real variables.
    writer : callable, optional
        Called with each row (a tuple, time first).

    Raises
    ------
    UnknownVariableError
        A name whose component is not in ``units``.
    """

    def __init__(self, units, record, writer=None):
        by_component = {}
        for index, address in enumerate(record):
            component, variable = split_address(address)
            if component not in units:
                raise UnknownVariableError(f"cannot record {address!r}: no component {component!r}")
            by_component.setdefault(component, []).append((index, variable))
        self._readers = [(RawReader(units[component], [v for _, v in items]), list(enumerate(i for i, _ in items)))
                         for component, items in by_component.items()]
        self._size = len(record)
        self._names = field_names(record)
        self._writer = writer
        self._rows = []
        # where each recorded variable is in a row of the readers' values one after the other
        offsets = np.cumsum([0] + [len(pairs) for _, pairs in self._readers])
        self._columns = np.empty(self._size, dtype=np.intp)
        for offset, (_, pairs) in zip(offsets.tolist(), self._readers):
            for k, index in pairs:
                self._columns[index] = offset + k

    @property
    def readers(self):
        """The :class:`~cosim.fmi.adapter.RawReader` of each FMU, in the order a row reads them."""
        return [read for read, _ in self._readers]

    @property
    def count(self):
        """Rows recorded so far."""
        return len(self._rows)

    def sample(self, time):
        """Read every recorded variable now and keep the row for ``time``.

        Raises
        ------
        CoSimulationError
            A value that is not finite (the loop diverged).
        """
        row = [0.0] * self._size
        for read, pairs in self._readers:
            values = read()
            for k, index in pairs:
                row[index] = values[k]
        if not all(map(math.isfinite, row)):
            self.diverged(time)
        row = (time, *row)
        self._rows.append(row)
        if self._writer is not None:
            self._writer(row)
        return row

    def take(self, times, rows, progress=None):
        """Keep rows read elsewhere (the compiled loop): ``rows[i]`` the readers' values one after the
        other (:attr:`readers`), for ``times[i]``; each passed to ``writer`` and, every 50 rows,
        ``progress(time)`` called, as :meth:`sample` and :meth:`Master.simulate` do."""
        for time, values in zip(times, rows[:, self._columns].tolist()):
            row = (time, *values)
            self._rows.append(row)
            if self._writer is not None:
                self._writer(row)
            if progress is not None and len(self._rows) % 50 == 0:
                progress(time)

    @staticmethod
    def diverged(time):
        """Raise that a recorded variable is not finite at ``time``.

        Raises
        ------
        CoSimulationError
        """
        raise CoSimulationError(f"a recorded variable is not finite at t = {time:.6g} s: the loop diverged")

    def result(self):
        """The rows as a structured array: ``time`` and one field per recorded variable."""
        dtype = [("time", np.float64)] + [(name, np.float64) for name in self._names]
        return np.array(self._rows, dtype=dtype)


def recording_steps(schedule, output_times, step_size):
    """The indices of the steps after which a run records: the first step ending at or after each
    output time (after the first, which is the start), and the last step.

    Examples
    --------
    >>> sorted(recording_steps(communication_steps(0.0, 0.004, 0.001), [0.0, 0.002, 0.004], 0.001))
    [1, 3]
    """
    return _recording_steps(_as_schedule(schedule).ends, output_times, step_size)


def _recording_steps(ends, output_times, step_size):
    """:func:`recording_steps` from the steps' end times."""
    tolerance = 1e-9 * step_size
    steps = set(np.searchsorted(ends, np.asarray(output_times[1:]) - tolerance, side="left").tolist())
    return {k for k in steps if k < len(ends)} | {len(ends) - 1}


class Schedule(NamedTuple):
    """The communication steps of a run: step k goes from ``times[k]`` by ``sizes[k]`` to ``ends[k]``
    (float64 arrays, read-only: :func:`communication_schedule` shares them between runs)."""

    times: np.ndarray
    sizes: np.ndarray
    ends: np.ndarray


def communication_schedule(start, stop, step, initial_step=None, growth=2.0, breakpoints=()):
    """The steps of :func:`communication_steps` as a :class:`Schedule`, computed once per process for
    each set of arguments (every run of a study with the same stop time, step and breakpoints uses the
    same; its arrays cannot be written).

    Examples
    --------
    >>> schedule = communication_schedule(0.0, 0.004, 0.001, 0.00025)
    >>> [round(h, 6) for h in schedule.sizes.tolist()], schedule.sizes.flags.writeable
    ([0.00025, 0.0005, 0.00025, 0.001, 0.001, 0.001], False)
    """
    initial_step = None if initial_step is None else float(initial_step)
    return _cached_schedule(float(start), float(stop), float(step), initial_step, float(growth),
                            tuple(float(point) for point in breakpoints))


@functools.lru_cache(maxsize=16)
def _cached_schedule(start, stop, step, initial_step, growth, breakpoints):
    return _as_schedule(_communication_points(start, stop, step, initial_step, growth, breakpoints))


def _as_schedule(steps):
    """A read-only :class:`Schedule` of a sequence of (t, h, t + h) (a Schedule as it is)."""
    if isinstance(steps, Schedule):
        return steps
    columns = np.ascontiguousarray(np.array(steps, dtype=np.float64).reshape(-1, 3).T)
    # over an immutable buffer: no view of it can be made writeable again
    frozen = np.frombuffer(columns.tobytes(), dtype=np.float64).reshape(columns.shape)
    return Schedule(*frozen)


def communication_steps(start, stop, step, initial_step=None, growth=2.0, breakpoints=()):
    """The communication points as a list of (t, h, t + h).

    Fixed steps ``step`` on the grid ``start + k step``; with ``initial_step``, the steps after
    ``start`` and after each breakpoint grow geometrically from ``initial_step`` up to ``step`` and a
    filler step returns to the grid (so that recorded times stay on it). A new list from the schedule
    :func:`communication_schedule` keeps.

    Examples
    --------
    >>> [round(h, 6) for _, h, _ in communication_steps(0.0, 0.004, 0.001, 0.00025)]
    [0.00025, 0.0005, 0.00025, 0.001, 0.001, 0.001]
    >>> [round(h, 6) for _, h, _ in communication_steps(0.0, 0.004, 0.001, 0.0001)]
    [0.0001, 0.0002, 0.0004, 0.0008, 0.0005, 0.001, 0.001]
    """
    schedule = communication_schedule(start, stop, step, initial_step, growth, breakpoints)
    return list(zip(schedule.times.tolist(), schedule.sizes.tolist(), schedule.ends.tolist()))


def _communication_points(start, stop, step, initial_step, growth, breakpoints):
    """:func:`communication_steps`, computed."""
    total = int(round((stop - start) / step))
    if initial_step is None:  # fixed steps on the grid (the breakpoints only checked)
        for point in breakpoints:
            k = (point - start) / step
            if abs(k - round(k)) > 1e-6:
                raise InputError(f"breakpoint {point} s is not on the communication grid of {step} s")
        return [(time, step, time + step) for time in [start + k * step for k in range(total)]]
    starts = {0}
    for point in breakpoints:
        k = (point - start) / step
        if abs(k - round(k)) > 1e-6:
            raise InputError(f"breakpoint {point} s is not on the communication grid of {step} s")
        if 0 <= round(k) < total:
            starts.add(int(round(k)))
    steps = []
    k = 0
    while k < total:
        grid_time = start + k * step
        if initial_step is not None and k in starts:
            # refine: initial_step, initial_step * growth, ... up to one grid step, then a filler
            # step (at most one grid step) back onto the grid
            time, h = grid_time, initial_step
            while h < step and time + h < start + total * step:
                steps.append((time, h, time + h))
                time += h
                h *= growth
            k = min(total, int(math.ceil((time - start) / step - 1e-9)))
            if k == int(round((time - start) / step)) and abs(start + k * step - time) < 1e-12:
                continue  # landed on the grid
            steps.append((time, start + k * step - time, start + k * step))
            continue
        steps.append((grid_time, step, grid_time + step))
        k += 1
    return steps


def sampling_problems(steps, sample_period, start=0.0, limit=3):
    """Why a schedule of communication steps does not fit an FMU that samples every ``sample_period``.

    Such an FMU (DigitalPolePlacementController, its native C twin) accepts steps of T or T/k that do
    not cross a sample instant ``start + j T``. This finds, before a run, what it would refuse.

    Parameters
    ----------
    steps : sequence of (t, h, t + h)
        As :func:`communication_steps` gives them.
    sample_period : float
        T [s].
    start : float
    limit : int
        Report at most this many steps.

    Returns
    -------
    list of str
        Empty if every step fits.

    Examples
    --------
    >>> sampling_problems(communication_steps(0.0, 0.004, 0.001), 0.001)
    []
    >>> sampling_problems(communication_steps(0.0, 0.003, 0.0015), 0.001, limit=1)
    ['the communication step 0.0015 s at t = 0 s is not the sample period 0.001 s or a whole fraction of it (T/k)']
    """
    T = float(sample_period)
    problems = []
    for time, step, end in steps:
        k = math.floor(T / step + 0.5)
        tolerance = 1e-9 * max(abs(end), T)
        if not (k >= 1 and abs(k * step - T) <= 1e-9 * T):
            problems.append(f"the communication step {step:.6g} s at t = {time:.6g} s is not the sample period "
                            f"{T:g} s or a whole fraction of it (T/k)")
        else:
            instant = start + (math.floor((time - start) / T + 1e-9) + 1) * T
            if end > instant + tolerance:
                problems.append(f"the communication step from {time:.6g} s to {end:.6g} s crosses the sample "
                                f"instant {instant:.6g} s (sample period {T:g} s)")
        if len(problems) >= limit:
            break
    return problems


def _output_times(start, stop, interval, breakpoints=(), fine_output=None):
    """Recording times: the grid ``start + k interval`` (no accumulated rounding), the stop time,
    and a finer grid after the start and each breakpoint if ``fine_output = (interval, duration)``.

    Examples
    --------
    >>> _output_times(0.0, 0.05, 0.02).tolist()
    [0.0, 0.02, 0.04, 0.05]
    >>> _output_times(0.0, 0.05, 0.02, fine_output=(0.005, 0.01)).tolist()
    [0.0, 0.005, 0.01, 0.02, 0.04, 0.05]
    """
    count = int(math.floor((stop - start) / interval + 1e-9))
    times = [start + k * interval for k in range(count + 1)] + [stop]
    if fine_output is not None:
        fine, duration = fine_output
        for origin in (start, *breakpoints):
            steps = int(math.floor(duration / fine + 1e-9))
            times += [origin + k * fine for k in range(steps + 1) if origin + k * fine <= stop]
    times = np.unique(np.round(np.array(times), 12))
    return times

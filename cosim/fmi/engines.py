"""Run an SSP archive in another co-simulation engine: Ecos (``ecospy``) or libcosim (``libcosimpy``).

Both sit behind one runner interface, :func:`run_ssp`, with the same arguments and the same result:
a numpy structured array (``time`` and one field per recorded variable, named as
:meth:`cosim.fmi.master.Master.simulate` names them). Start values (parameters, and external inputs
by their name in the archive's external-inputs annotation, so commands are held constant) are
merged into the archive's parameter set in a temporary copy, which both engines apply in
initialisation mode.

How the engines step (read from their sources; ``tests/cosim/fmi/test_container.py`` and
``tests/cosim/fmi/test_engines.py`` check it): like our :class:`~cosim.fmi.master.Master`, each takes one
``doStep`` of every FMU from t to t + h and then passes once over the connections; none iterates on
direct feedthrough.

* Ecos reads every connected output right after that FMU's ``doStep``, before any input is written
  (``fixed_step_algorithm::step``: apply_sets, step, apply_gets per instance; then every connection's
  transferData; then apply_sets and apply_gets of every instance again): strictly Jacobi. Its second
  apply_gets re-reads every connected output *after* the inputs were written (for its listeners),
  and what it records (``get_real`` returns that cache) is the output for the new inputs. It
  applies a parameter set only when asked (``sim.init(parameter_set=...)``), and then after
  fmi2EnterInitializationMode; it repeats (apply sets, read, transfer) once per component in
  initialisation, then applies the last transfer before the first step.
* libcosim (the Open Simulation Platform's engine) loads the archive with its fixed-step algorithm
  (time in nanoseconds), applies the parameter set it finds, and exchanges after every step.

PolePlacementController feeds its K(s)u path with the *first* u a master reads after each doStep
(during initialisation, the last): the one a Jacobi master passes to the plant. A second read after
the sets (Ecos always) returns the u for the new y, which reaches no plant and does not enter the
K(s)u path; so the engines give our master's trajectories.
"""
import math
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from cosim.errors import CoSimulationError, ExportError, InputError

from .archive import write_zip
from .ssp import add_start_values, external_inputs, parameter_set_names, read_ssd
from .system import field_names, split_address

__all__ = ["ENGINES", "ECOSPY_VERSION", "LIBCOSIMPY_VERSION", "run_ssp", "run_ssp_in_ecos", "run_ssp_in_libcosim"]

#: The ecospy release whose SSP reader and stepping this module is written against.
ECOSPY_VERSION = "0.7.2"
#: The libcosimpy release likewise.
LIBCOSIMPY_VERSION = "0.0.6"


def _steps(step_size, stop_time, start_time, output_interval):
    """Validate the run's times; return (number of steps, record every n-th step)."""
    problems = []
    if not (math.isfinite(step_size) and step_size > 0):
        problems.append(f"step_size must be a positive number of seconds; got {step_size!r}")
    if not (math.isfinite(stop_time) and stop_time > start_time):
        problems.append(f"stop_time must be finite and after start_time = {start_time}; got {stop_time!r}")
    every = 1
    if output_interval is not None:
        if not (math.isfinite(output_interval) and output_interval > 0):
            problems.append(f"output_interval must be a positive number of seconds; got {output_interval!r}")
        elif step_size > 0:
            every = max(1, int(round(output_interval / step_size)))
            if abs(every * step_size - output_interval) > 1e-9 * output_interval:
                problems.append(f"output_interval ({output_interval} s) must be a whole multiple of "
                                f"step_size ({step_size} s)")
    if problems:
        raise InputError(problems)
    return int(round((stop_time - start_time) / step_size)), every


def _prepare(path, start_values, parameter_set, scratch):
    """The archive to load and the parameter set to apply, start values merged into a copy."""
    source = Path(path)
    if not source.exists():
        raise ExportError(f"no SSP archive at {source}")
    if parameter_set is not None:
        # an engine silently applies nothing for an unknown set name: check it here
        known = parameter_set_names(source)
        if parameter_set not in known:
            raise ExportError(f"{path} has no parameter set {parameter_set!r}; it has {sorted(known)}")
    if not start_values:
        return source, parameter_set
    directory = Path(scratch) / "ssp"
    if source.is_dir():
        shutil.copytree(source, directory)
    else:
        with zipfile.ZipFile(source) as archive:
            archive.extractall(directory)
    inputs = external_inputs(read_ssd(directory))
    resolved = {split_address(inputs.get(key, key)): value for key, value in start_values.items()}
    parameter_set = parameter_set or "start_values"
    add_start_values(directory, parameter_set, resolved)
    return directory, parameter_set


def _result(rows, names, engine, steps, every, initial_row=True):
    if len(rows) != int(initial_row) + math.ceil(steps / every):
        raise CoSimulationError(f"{engine} stopped early: {len(rows) - int(initial_row)} of {math.ceil(steps / every)} samples recorded")
    dtype = [("time", np.float64)] + [(name, np.float64) for name in names]
    result = np.array(rows, dtype=dtype)
    for name in names:
        if not np.all(np.isfinite(result[name])):
            raise CoSimulationError(f"{name} is not finite in the {engine} run: the loop diverged")
    return result


def run_ssp(path, engine, step_size, stop_time, record, start_values=None, parameter_set="closed_loop",
            output_interval=None, start_time=0.0):
    """Run an SSP archive in ``engine`` (``"ecos"`` or ``"libcosim"``) and record Real variables.

    Parameters
    ----------
    path : path-like
        An ``.ssp`` archive (or, for Ecos, a folder holding an extracted one).
    engine : {"ecos", "libcosim"}
    step_size : float
        The engine's fixed step h [s].
    stop_time : float
        End of the run [s]; the run takes round((stop_time - start_time) / h) steps.
    record : sequence of str
        ``"component.variable"`` (or ``"component::variable"``) of Real variables.
    start_values : mapping, optional
        ``{"component.variable" | external input name: value}``, merged into the parameter set.
    parameter_set : str or None
        The parameter set to apply; None applies none (start values then go to ``start_values``).
    output_interval : float, optional
        Recording interval [s], a whole multiple of h (default: every step).
    start_time : float

    Returns
    -------
    numpy.ndarray
        ``time`` (the engine's own clock) and one field per recorded variable.

    Raises
    ------
    InputError
        Bad step, stop time, interval or engine name; ExportError for unknown start-value targets.
    CoSimulationError
        The engine failed to load, initialise or step, or the loop diverged.
    """
    if engine not in ENGINES:
        raise InputError(f"engine must be one of {', '.join(sorted(ENGINES))}; got {engine!r}")
    return ENGINES[engine](path, step_size, stop_time, record, start_values=start_values,
                           parameter_set=parameter_set, output_interval=output_interval, start_time=start_time)


def run_ssp_in_ecos(
    path,
    step_size,
    stop_time,
    record,
    start_values=None,
    parameter_set="closed_loop",
    output_interval=None,
    start_time=0.0,
    log_level="warn",
):
    """Run an SSP archive in Ecos and record Real variables.

    Uses ecospy 0.7.2: ``EcosSimulation(step_size=..., ssp_path=...)``; a
    ``SimulationListener`` whose ``post(info)`` (called after every step, after the connections
    were applied) reads the recorded variables with ``sim.get_real("component::variable")``;
    ``sim.init(start_time, parameter_set)``; ``sim.step(n)``; ``sim.terminate()``; ``sim.free()``.

    Parameters
    ----------
    path : path-like
        An ``.ssp`` archive (or a folder holding an extracted one).
    step_size : float
        Ecos' fixed step h [s].
    stop_time : float
        End of the run [s]; the run takes round((stop_time - start_time) / h) steps.
    record : sequence of str
        ``"component::variable"`` or ``"component.variable"`` of Real variables.
    start_values : mapping, optional
        ``{"component.variable" | "component::variable" | external input name: value}``, merged into
        the parameter set (in a temporary copy of the SSD) so that Ecos sets them in initialisation
        mode, exactly like the set's own entries. External input names are resolved with the
        archive's :data:`EXTERNAL_INPUTS_ANNOTATION`. Commands are therefore held constant.
    parameter_set : str or None
        Parameter set applied at ``init``; None applies none (then start values go to a set
        named ``start_values``).
    output_interval : float, optional
        Recording interval [s], a whole multiple of h (default: every step).
    start_time : float

    Returns
    -------
    numpy.ndarray
        Structured array: ``time`` (Ecos' own clock, which adds h at every step) and one field per
        recorded variable, named as :meth:`cosim.fmi.master.Master.simulate` names them.

    Raises
    ------
    ValueError
        Bad step, stop time or interval.
    ExportError
        Unknown start-value targets.
    RuntimeError
        Ecos failed to load, initialise or step (its last error message included).
    """
    from ecospy import EcosLib, EcosSimulation, SimulationListener  # optional dependency (test extra)

    steps, every = _steps(step_size, stop_time, start_time, output_interval)
    identifiers = ["::".join(split_address(address)) for address in record]
    names = field_names(record)
    EcosLib.set_log_level(log_level)
    with tempfile.TemporaryDirectory(prefix="armcosim_ecos_") as scratch:
        source, parameter_set = _prepare(path, start_values, parameter_set, scratch)
        rows = []
        errors = []  # an exception in a ctypes callback is printed and lost: keep it
        try:
            sim = EcosSimulation(step_size=step_size, ssp_path=str(source))
        except Exception as error:  # ecospy raises a bare Exception with Ecos' message
            raise CoSimulationError(f"Ecos could not load {path}: {error}") from error
        try:

            def sample(time):
                rows.append((time, *(sim.get_real(identifier) for identifier in identifiers)))

            class _Recorder(SimulationListener):
                def post(self, info):
                    if errors:
                        return
                    if info.iterations % every == 0 or info.iterations == steps:
                        try:
                            sample(info.time)
                        except Exception as error:  # ecospy raises bare Exceptions
                            errors.append(error)

            if not sim.init(start_time, parameter_set):
                raise CoSimulationError(f"Ecos could not initialise {path}: {EcosLib.get_last_error()}")
            try:
                sample(sim.get_time())
            except Exception as error:  # ecospy raises bare Exceptions
                raise InputError(f"Ecos cannot read {list(record)}: {error}") from error
            sim.add_listener("armcosim_recorder", _Recorder())
            sim.step(steps)
            sim.terminate()
        finally:
            sim.free()
    if errors:
        raise CoSimulationError(f"reading {list(record)} from Ecos failed: {errors[0]}") from errors[0]
    return _result(rows, names, "Ecos", steps, every)


def run_ssp_in_libcosim(
    path,
    step_size,
    stop_time,
    record,
    start_values=None,
    parameter_set="closed_loop",
    output_interval=None,
    start_time=0.0,
):
    """Run an SSP archive in libcosim (``libcosimpy``) and record Real variables.

    The same arguments and result as :func:`run_ssp`. libcosim counts time in integer nanoseconds,
    so ``step_size`` is rounded to a whole nanosecond (it refuses a step that is not one).
    ``CosimExecution.from_ssp_file`` loads the archive with its fixed-step algorithm and applies
    the parameter set it holds; a last-value observer reads the recorded variables every
    ``output_interval``. libcosim initialises the FMUs within its first step and reports no
    values before it, so the result starts at the first recorded step (t = output_interval), not
    at the start time.
    """
    from libcosimpy.CosimExecution import CosimExecution  # optional dependency (test extra)
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    steps, every = _steps(step_size, stop_time, start_time, output_interval)
    nanoseconds = int(round(step_size * 1e9))
    if abs(nanoseconds - step_size * 1e9) > 1e-6 * step_size * 1e9:
        raise InputError(f"step_size must be a whole number of nanoseconds for libcosim; got {step_size!r} s")
    if start_time != 0.0:
        raise InputError(f"libcosim runs an SSP archive from t = 0 here; got start_time = {start_time!r}")
    names = field_names(record)
    log_output_level(CosimLogLevel.ERROR)
    with tempfile.TemporaryDirectory(prefix="armcosim_libcosim_") as scratch:
        source, _ = _prepare(path, start_values, parameter_set, scratch)
        if source.is_dir():  # libcosim reads archives: zip the merged copy back
            source = write_zip(source, Path(scratch) / "system.ssp")
        try:
            execution = CosimExecution.from_ssp_file(str(source), step_size=nanoseconds)
        except AssertionError as error:  # libcosimpy asserts on a null execution
            raise CoSimulationError(f"libcosim could not load {path}: {error}") from error
        indices = {info.name.decode(): info.index for info in execution.slave_infos()}
        references = []
        problems = []
        for address in record:
            component, variable = split_address(address)
            if component not in indices:
                problems.append(f"record {address!r}: no component {component!r}; have {sorted(indices)}")
                continue
            found = {v.name.decode(): v.reference for v in execution.slave_variables(indices[component])}
            if variable not in found:
                problems.append(f"record {address!r}: {component} has no variable {variable!r}")
                continue
            references.append((indices[component], found[variable]))
        if problems:
            raise InputError(problems)
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)

        def sample(time):
            rows.append((time, *(observer.last_real_values(index, [reference])[0] for index, reference in references)))

        rows = []
        done = 0
        while done < steps:
            count = min(every, steps - done)
            if not execution.step(count):
                raise CoSimulationError(f"libcosim failed to step at t = {done * step_size:.6g} s")
            done += count
            sample(execution.status().current_time * 1e-9)
    return _result(rows, names, "libcosim", steps, every, initial_row=False)


ENGINES = {"ecos": run_ssp_in_ecos, "libcosim": run_ssp_in_libcosim}

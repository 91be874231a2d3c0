"""Export a :class:`~cosim.master.SystemDescription` for other co-simulation engines.

* :func:`write_container_fmu` -- one FMI 2.0 co-simulation FMU holding all components, built with
  FMPy's container FMU (``fmpy.container_fmu``), which steps them with a fixed internal step;
* :func:`write_ssp` -- an SSP 1.0 archive (``SystemStructure.ssd`` + ``resources/<component>.fmu``)
  with a parameter set holding the start values our master uses, as Ecos reads it;
* :func:`run_ssp_in_ecos` -- run such an archive in Ecos (``ecospy``) and record variables.

How the three engines step (measured with ``tests/cosim/test_export.py``)
--------------------------------------------------------------------------
All three take one ``doStep`` of every FMU from t to t + h and then pass once over the connections;
none iterates on direct feedthrough. They differ in *when* outputs are read:

* :class:`~cosim.master.Master` (since commit 714bc27) reads every connected output, then writes
  every input: strict Jacobi. It records right after the doSteps, before the exchange.
* Ecos reads every connected output right after that FMU's ``doStep``, before any input is written
  (``fixed_step_algorithm::step``: apply_sets, step, apply_gets per instance; then every connection's
  transferData; then apply_sets and apply_gets of every instance again): strictly Jacobi. Its second
  apply_gets re-reads every connected output *after* the inputs were written (for its listeners),
  and what it records (``get_real`` returns that cache) is the output for the new inputs.
* The container FMU passes over its connections one by one, each a get of the source and a set of
  the target, in the order written here. :func:`exchange_order` ``"jacobi"`` (the default) orders
  them so that every output with direct feedthrough is read before any input it depends on is
  written -- the controller's u before the plant's theta goes into y -- which makes the pass a strict
  Jacobi exchange. fmpy records the container's outputs after the exchange; a container output
  mapped to a feedthrough output (``controller.u1``) is read again then, one mapped to the input
  that received it (``plant.u1``) is not, and equals what the master records as ``controller.u1``.
* Initialisation: the master resolves the initial exchange once in component order (sources of the
  first component, then of the second, ...: Gauss-Seidel). The container makes one pass in its
  connection order at fmi2ExitInitializationMode. Ecos applies the parameter set *after*
  fmi2EnterInitializationMode, repeats (apply sets, read, transfer) once per component, exits
  initialisation mode and applies the last transfer before the first step -- for a loop with one
  feedthrough FMU the Gauss-Seidel result. The Jacobi pass of the container reads u before y(0) is
  written, so it needs the controller's y to *start* at y(0): ``input_start_from``
  (``controller.y1`` <- ``plant.theta1_0``) does that; without it the first step differs whenever
  the plant starts at theta != 0.
* PolePlacementController feeds its K(s)u path with the *first* u a master reads after each doStep
  (during initialisation, the last): the one a Jacobi master passes to the plant. A second read
  after the sets (Ecos always; a container whose outputs include ``controller.u``) returns the u for
  the new y, which reaches no plant and does not enter the K(s)u path. So the three engines give the
  same trajectories: master = container = Ecos to rounding (tests/cosim/test_export.py, 2e-12 rad
  or better over 2 s on the arm). Before that rule (last read counts), Ecos drifted from the master
  by 5.3e-5 rad in 2 s at 0.5 ms.

Workarounds (fmpy 0.3.32, checked by ``tests/cosim/test_export.py``)
--------------------------------------------------------------------
1. ``fmpy.container_fmu.write_configuration`` writes a connection's ``variableType`` as the FMI 2
   type name (``"Real"``, ``"Integer"``), but the container runtime (Rust, ``conf.rs``) only knows
   FMI 3 names (``"Float64"``, ``"Int32"``) and refuses to instantiate. We rewrite
   ``resources/container.json`` after fmpy has written it (it already maps the *variables* right).
2. The container runtime maps value reference 0 to its own time and value reference k > 0 to the
   (k-1)-th entry of ``variables`` in ``container.json``, while ``create_container_fmu`` numbers the
   model variables 0, 1, ... in order. Unless the first model variable is an independent ``time``
   every getReal returns its neighbour's value. We put ``time`` first.
3. The container steps ``fixedStepSize`` at a time and refuses any other communication step
   ("must be an even multiple of fixedStepSize", fmi2Error): we write the step size as both
   ``fixedInternalStepSize`` and the DefaultExperiment's ``stepSize``, from which fmpy's CLI picks
   a power-of-two multiple as output interval, and the stop time must lie on that grid.
"""
from __future__ import annotations

import hashlib
import json
import math
import shutil
import tempfile
import uuid
import zipfile
from pathlib import Path

import numpy as np

__all__ = [
    "ExportError",
    "FMPY_VERSION",
    "ECOSPY_VERSION",
    "EXTERNAL_INPUTS_ANNOTATION",
    "exchange_order",
    "write_container_fmu",
    "write_ssp",
    "run_ssp_in_ecos",
    "external_inputs",
    "CLOSED_LOOP_OUTPUTS",
    "CLOSED_LOOP_INPUT_START",
    "build_closed_loop_exports",
]

#: The fmpy release whose container FMU the workarounds above are for.
FMPY_VERSION = "0.3.32"
#: The ecospy release whose SSP reader and stepping the module is written against.
ECOSPY_VERSION = "0.7.2"

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
#: Annotation type under which :func:`write_ssp` lists the system's external inputs (SSP 1.0 cannot
#: connect a system connector in Ecos 0.7.2, whose reader requires a startElement).
EXTERNAL_INPUTS_ANNOTATION = "org.planar-arm-cosim.external-inputs"
_ARM_NS = "urn:planar-arm-cosim:ssp"

_FIXED_DATE = (1980, 1, 1, 0, 0, 0)
# FMI 2 type name -> the container runtime's name (workaround 1)
_CONTAINER_TYPES = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Int32"}
_SSC_TYPES = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
              "String": "String"}


class ExportError(ValueError):
    """The system cannot be exported as asked; the message lists every problem found."""


# ---------------------------------------------------------------------------------- helpers

def _split(address):
    component, _, variable = address.partition(".")
    if not component or not variable:
        raise ExportError(f"variables are addressed as component.variable; got {address!r}")
    return component, variable


def _ecos_identifier(address):
    if "::" in address:
        return address
    component, variable = _split(address)
    return f"{component}::{variable}"


def _field_names(record):
    """Field names as :meth:`cosim.master.Master.simulate` makes them (variable, else comp_var)."""
    plain = [address.replace("::", ".").partition(".")[2] for address in record]
    return [
        variable if plain.count(variable) == 1 else address.replace("::", ".").replace(".", "_")
        for address, variable in zip(record, plain)
    ]


def _literal(value, type_name, where):
    """``value`` as the text of an FMI / SSP start value of FMI type ``type_name``."""
    if type_name == "Real":
        number = float(value)
        if not math.isfinite(number):
            raise ExportError(f"{where}: a Real start value must be finite; got {value!r}")
        return repr(number)
    if type_name in ("Integer", "Enumeration"):
        if isinstance(value, bool) or float(value) != int(float(value)):
            raise ExportError(f"{where}: an {type_name} start value must be a whole number; got {value!r}")
        return str(int(float(value)))
    if type_name == "Boolean":
        if isinstance(value, str):
            if value not in ("true", "false"):
                raise ExportError(f"{where}: a Boolean start value must be true or false; got {value!r}")
            return value
        return "true" if value else "false"
    return str(value)


class _Model:
    """A component's FMU with its model description, variables by name."""

    def __init__(self, component):
        from fmpy import read_model_description

        self.component = component
        self.name = component.name
        self.path = Path(component.fmu)
        if not self.path.is_file():
            raise ExportError(f"component {component.name!r}: no FMU at {self.path}")
        self.description = read_model_description(str(self.path))
        if self.description.fmiVersion != "2.0" or self.description.coSimulation is None:
            raise ExportError(f"component {component.name!r}: {self.path.name} is not an FMI 2.0 co-simulation FMU")
        self.variables = {v.name: v for v in self.description.modelVariables}


def _load(system):
    names = [c.name for c in system.components]
    problems = []
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        problems.append(f"component names must be unique; repeated: {duplicates}")
    bad = [n for n in names if not n or "." in n or ":" in n or "/" in n]
    if bad:
        problems.append(f"component names must be non-empty without '.', ':' or '/'; got {bad}")
    if problems:
        raise ExportError("; ".join(problems))
    return {c.name: _Model(c) for c in system.components}


def _check(system, models, outputs=()):
    problems = []

    def variable(address, what):
        try:
            component, name = _split(address)
        except ExportError as error:
            problems.append(f"{what}: {error}")
            return None
        if component not in models:
            problems.append(f"{what} {address!r}: no component {component!r}; have {sorted(models)}")
            return None
        found = models[component].variables.get(name)
        if found is None:
            problems.append(f"{what} {address!r}: {component} has no variable {name!r}")
        return found

    for connection in system.connections:
        source = variable(connection.source, "connection source")
        target = variable(connection.target, "connection target")
        if source is not None and source.causality not in ("output", "calculatedParameter"):
            problems.append(f"connection source {connection.source!r} has causality {source.causality}, not output")
        if target is not None and target.causality != "input":
            problems.append(f"connection target {connection.target!r} has causality {target.causality}, not input")
        if source is not None and target is not None and source.type != target.type:
            problems.append(f"connection {connection.source} -> {connection.target} joins {source.type} and {target.type}")
    for name, address in system.inputs.items():
        target = variable(address, f"external input {name!r} ->")
        if target is not None and target.causality != "input":
            problems.append(f"external input {name!r} drives {address!r}, which is not an input")
    for component in system.components:
        for name, value in component.start_values.items():
            found = models[component.name].variables.get(name)
            if found is None:
                problems.append(f"start value {component.name}.{name}: no such variable")
            elif found.causality in ("output", "calculatedParameter", "independent") or found.variability == "constant":
                problems.append(f"start value {component.name}.{name}: a {found.causality} "
                                f"({found.variability}) variable cannot be given a start value")
            else:
                try:
                    _literal(value, found.type, f"start value {component.name}.{name}")
                except (ExportError, TypeError, ValueError) as error:
                    problems.append(str(error))
    for name, address in outputs:
        variable(address, f"output {name!r} <-")
    return problems


def exchange_order(system, scheme="jacobi", models=None):
    """The order in which the container passes over the connections after each step.

    Parameters
    ----------
    system : cosim.master.SystemDescription
    scheme : {"jacobi", "sequential"}
        ``"sequential"``: the connections grouped by source component in order of first appearance
        in ``system.connections``, then by target component, the variables in connection order -- a
        connection-by-connection pass in that order reads a feedthrough output after its inputs were
        written when their sources come first (Gauss-Seidel). ``"jacobi"``: that order, changed only
        as far as needed so that every output with direct feedthrough (its ModelStructure
        ``Outputs`` dependencies name the input, or are absent) is read before any input it depends
        on is written: a strict Jacobi exchange, as :class:`~cosim.master.Master` and Ecos make it.
    models : dict, optional
        Loaded components (internal).

    Returns
    -------
    list of (source_component, target_component, [(source_variable, target_variable), ...])

    Raises
    ------
    ExportError
        ``"jacobi"`` for a loop closed through direct feedthrough only (no order exists).
    """
    connections = [(_split(c.source), _split(c.target)) for c in system.connections]
    if scheme == "sequential":
        groups = {}
        for (source_component, source_variable), (target_component, target_variable) in connections:
            targets = groups.setdefault(source_component, {})
            targets.setdefault(target_component, []).append((source_variable, target_variable))
        return [
            (source, target, pairs)
            for source, targets in groups.items()
            for target, pairs in targets.items()
        ]
    if scheme != "jacobi":
        raise ExportError(f"scheme must be 'jacobi' or 'sequential'; got {scheme!r}")
    models = _load(system) if models is None else models
    master = [
        ((source, s), (target, t))
        for source, target, pairs in exchange_order(system, "sequential")
        for s, t in pairs
    ]

    def depends(source, target):
        """Whether reading ``source`` must precede writing ``target`` (same component)."""
        (component, output), (target_component, target_input) = source, target
        if component != target_component or models[component].variables[output].causality == "calculatedParameter":
            return False
        for unknown in models[component].description.outputs:
            if unknown.variable.name == output:
                return unknown.dependencies is None or any(v.name == target_input for v in unknown.dependencies)
        return True  # not declared an output: assume the worst

    remaining = list(master)
    ordered = []
    while remaining:
        for index, candidate in enumerate(remaining):
            # candidate writes candidate[1]; it must wait for every remaining read that depends on it
            if not any(depends(other[0], candidate[1]) for other in remaining if other is not candidate):
                ordered.append(remaining.pop(index))
                break
        else:
            loop = ", ".join(f"{s[0]}.{s[1]} -> {t[0]}.{t[1]}" for s, t in remaining)
            raise ExportError(
                "no strict Jacobi order exists: these connections close a loop through direct "
                f"feedthrough (each source depends on an input another one writes): {loop}"
            )
    merged = []
    for (source, s), (target, t) in ordered:
        if merged and merged[-1][0] == source and merged[-1][1] == target:
            merged[-1][2].append((s, t))
        else:
            merged.append((source, target, [(s, t)]))
    return merged


def _write_zip(source_dir, target):
    """Zip ``source_dir`` to ``target`` with sorted entries and fixed timestamps (reproducible)."""
    source_dir = Path(source_dir)
    target = Path(target)
    partial = target.with_name(target.name + ".partial")
    files = sorted(p for p in source_dir.rglob("*") if p.is_file())
    with zipfile.ZipFile(partial, "w") as archive:
        for file in files:
            name = file.relative_to(source_dir).as_posix()
            info = zipfile.ZipInfo(name, date_time=_FIXED_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") or "/binaries/" in name else 0o644) << 16
            info.create_system = 3
            archive.writestr(info, file.read_bytes(), compresslevel=9)
    partial.replace(target)
    return target


# ---------------------------------------------------------------------------------- container FMU

def _copy_variable(source, name, causality, variability=None, start=None, initial=None, description=None):
    from fmpy.model_description import ModelVariable

    return ModelVariable(
        name=name,
        type=source.type,
        causality=causality,
        variability=variability if variability is not None else source.variability,
        initial=initial,
        description=description if description is not None else source.description,
        unit=source.unit,
        displayUnit=source.displayUnit,
        declaredType=None,
        min=source.min,
        max=source.max,
        nominal=source.nominal,
        start=start,
    )


def write_container_fmu(
    system,
    path,
    step_size,
    outputs,
    start_time=0.0,
    stop_time=None,
    scheme="jacobi",
    input_start_from=None,
    model_name="ClosedLoop",
    description=None,
):
    """Write the system as one FMI 2.0 co-simulation FMU (an FMPy container FMU).

    The container steps every component with a fixed ``step_size`` and after each step passes over
    the connections in :func:`exchange_order` (``scheme``), getting each source and setting its
    targets; at fmi2ExitInitializationMode it makes that pass once, in the same order.

    Its variables, value reference 0 first:

    * ``time`` (independent; workaround 2 of the module docstring);
    * one input per entry of ``system.inputs`` (e.g. ``v1`` -> ``controller.v1``), start value from
      the component's start values, else the FMU's;
    * one output per ``(name, "component.variable")`` of ``outputs``;
    * ``component.variable`` for every parameter of every component, start value from the
      component's ``start_values`` (else the FMU's own start), so ``fmpy simulate`` runs the system
      with the master's values and ``--start-values plant.theta1_0 0.1`` changes one;
    * ``component.variable`` as a local with ``initial="exact"`` for any other start value.

    Parameters
    ----------
    system : cosim.master.SystemDescription
    path : path-like
        The ``.fmu`` to write (its folder must exist).
    step_size : float
        The fixed internal step h [s] (``fixedStepSize`` of the container, DefaultExperiment
        ``stepSize``). A caller's communication step must be a whole multiple of it.
    outputs : sequence of (str, str)
        ``(name, "component.variable")`` of the container's outputs.
    start_time, stop_time : float, optional
        DefaultExperiment ``startTime`` (default 0) and ``stopTime`` (omitted if None).
    scheme : {"jacobi", "sequential"}
        ``"jacobi"`` (default): every feedthrough output is read before the inputs it depends on
        are written -- the strict Jacobi exchange of :class:`~cosim.master.Master` and Ecos.
        ``"sequential"``: connection by connection as listed. See :func:`exchange_order`.
    input_start_from : mapping, optional
        ``{"component.input": "component.parameter"}``: the container also writes the parameter's
        value (its start value, or what a user sets with ``--start-values``) to the input at
        instantiation. Use it for a connected input whose source starts at a parameter
        (``controller.y1`` <- ``plant.theta1_0``): the container's one initial pass reads the
        controller's u before it writes y, and u must see the plant's initial output, as in the
        master's and Ecos' initialisation.
    model_name, description : str, optional

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ExportError
        Unknown components or variables, mismatched connection types, bad start values, duplicate
        or empty names, or a step size that is not a positive finite number.
    """
    import fmpy
    from fmpy.container_fmu import Configuration
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Component as ContainerComponent
    from fmpy.container_fmu.config import Connection as ContainerConnection
    from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable, Unknown

    path = Path(path)
    outputs = [tuple(item) for item in outputs]
    problems = []
    if not (isinstance(step_size, (int, float)) and math.isfinite(step_size) and step_size > 0):
        problems.append(f"step_size must be a positive number of seconds; got {step_size!r}")
    if not math.isfinite(start_time):
        problems.append(f"start_time must be finite; got {start_time!r}")
    if stop_time is not None and not (math.isfinite(stop_time) and stop_time > start_time):
        problems.append(f"stop_time must be finite and after start_time = {start_time}; got {stop_time!r}")
    if not outputs:
        problems.append("give at least one output (name, 'component.variable')")
    models = _load(system)
    problems += _check(system, models, outputs)
    names = ["time"] + list(system.inputs) + [name for name, _ in outputs]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        problems.append(f"container variable names must be unique; repeated: {duplicates} "
                        f"('time' is reserved)")
    input_start_from = dict(input_start_from or {})
    for target, source in input_start_from.items():
        try:
            (tc, tv), (sc, sv) = _split(target), _split(source)
        except ExportError as error:
            problems.append(f"input_start_from: {error}")
            continue
        if tc not in models or tv not in models[tc].variables or models[tc].variables[tv].causality != "input":
            problems.append(f"input_start_from: {target!r} is not an input of a component")
        if sc not in models or sv not in models[sc].variables or models[sc].variables[sv].causality != "parameter":
            problems.append(f"input_start_from: {source!r} is not a parameter of a component")
        elif tc in models and tv in models[tc].variables and models[tc].variables[tv].type != models[sc].variables[sv].type:
            problems.append(f"input_start_from: {target!r} and {source!r} have different types")
    if problems:
        raise ExportError("; ".join(problems))
    order = exchange_order(system, scheme, models)

    if fmpy.__version__ != FMPY_VERSION:  # pragma: no cover - caught by the version test
        import warnings

        warnings.warn(
            f"cosim.export works around fmpy {FMPY_VERSION}'s container FMU; this is fmpy {fmpy.__version__}: "
            "check tests/cosim/test_export.py",
            RuntimeWarning,
            stacklevel=2,
        )

    with tempfile.TemporaryDirectory(prefix="armcosim_container_") as tmp:
        tmp = Path(tmp)
        # each component's FMU copied as <component>.fmu: the container extracts it to
        # resources/<file stem>, so the stems must be unique even if two components share an FMU
        components = {}
        for name, model in models.items():
            copy = tmp / "fmus" / f"{name}.fmu"
            copy.parent.mkdir(exist_ok=True)
            shutil.copyfile(model.path, copy)
            components[name] = ContainerComponent(name=name, filename=copy, modelDescription=model.description)

        time = ModelVariable(name="time", type="Real", causality="independent", variability="continuous",
                             description="simulation time")
        variables = [time]
        mappings = {}

        followers = {}
        for target, source in input_start_from.items():
            followers.setdefault(_split(source), []).append(_split(target))

        def add(variable, component, inner):
            variables.append(variable)
            mappings[variable] = [(components[component], models[component].variables[inner])] + [
                (components[c], models[c].variables[v]) for c, v in followers.get((component, inner), [])
            ]

        start_values = {(c.name, k): v for c in system.components for k, v in c.start_values.items()}
        for name, address in system.inputs.items():
            component, inner = _split(address)
            source = models[component].variables[inner]
            value = start_values.get((component, inner))
            start = _literal(value, source.type, address) if value is not None else (
                source.start if source.start is not None else _literal(0, source.type, address))
            add(_copy_variable(source, name, "input", start=start,
                               description=f"{source.description or inner} (drives {address})"),
                component, inner)
        for name, address in outputs:
            component, inner = _split(address)
            source = models[component].variables[inner]
            variability = "discrete" if source.type != "Real" and source.variability == "continuous" else None
            add(_copy_variable(source, name, "output", variability=variability,
                               description=f"{source.description or inner} (from {address})"),
                component, inner)
        driven = set(system.inputs.values())
        for component in system.components:
            model = models[component.name]
            for inner in model.description.modelVariables:
                address = f"{component.name}.{inner.name}"
                value = component.start_values.get(inner.name)
                if inner.causality == "parameter":
                    start = _literal(value, inner.type, address) if value is not None else inner.start
                    add(_copy_variable(inner, address, "parameter", start=start), component.name, inner.name)
                elif value is not None and address not in driven:
                    add(_copy_variable(inner, address, "local", start=_literal(value, inner.type, address),
                                       initial="exact",
                                       description=f"start value of {address} (set at instantiation)"),
                        component.name, inner.name)

        connections = []
        for source, target, pairs in order:
            connections.append(ContainerConnection(
                startElement=components[source],
                startConnectors=[models[source].variables[s] for s, _ in pairs],
                endElement=components[target],
                endConnectors=[models[target].variables[t] for _, t in pairs],
            ))

        digest = hashlib.sha256()
        digest.update(repr(float(step_size)).encode())
        for name, model in models.items():
            digest.update(name.encode() + b"\0" + str(model.description.guid).encode() + b"\0")
        for variable in variables:
            digest.update(f"{variable.name}|{variable.causality}|{variable.start}|".encode())
        for source, target, pairs in order:
            digest.update(f"{source}>{target}:{pairs}".encode())
        digest.update(repr(sorted(input_start_from.items())).encode())
        guid = "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, "urn:planar-arm-cosim:container:" + digest.hexdigest())

        experiment = DefaultExperiment(startTime=repr(float(start_time)),
                                       stopTime=None if stop_time is None else repr(float(stop_time)),
                                       stepSize=repr(float(step_size)))
        model_description = ModelDescription(
            fmiVersion="2.0",
            modelName=model_name,
            description=description or (
                f"{', '.join(models)} coupled by FMPy's container FMU, fixed step {step_size:g} s "
                "(written by cosim.export)"),
            generationTool=f"planar-arm-cosim cosim.export (fmpy {fmpy.__version__} container_fmu)",
            coSimulation=CoSimulation(
                modelIdentifier="container_fmu",
                canHandleVariableCommunicationStepSize=True,
                fixedInternalStepSize=float(step_size),
            ),
            defaultExperiment=experiment,
            modelVariables=variables,
        )
        model_description.guid = guid
        units = {}
        for model in models.values():
            for unit in model.description.unitDefinitions:
                units.setdefault(unit.name, unit)
        for variable in variables:  # a unit an FMU uses without defining it is dropped (FMI 2 needs both)
            if variable.unit is not None and variable.unit not in units:
                variable.unit = variable.displayUnit = None
        used = {v.unit for v in variables if v.unit is not None}
        model_description.unitDefinitions = [units[name] for name in sorted(used)]
        model_description.outputs = [Unknown(variable=v) for v in variables if v.causality == "output"]
        model_description.initialUnknowns = [Unknown(variable=v) for v in variables if v.causality == "output"]

        configuration = Configuration(
            parallelDoStep=False,
            modelDescription=model_description,
            components=list(components.values()),
            connections=connections,
            variableMappings=mappings,
        )
        unzip = tmp / "container"
        unzip.mkdir()
        raw = tmp / "raw.fmu"
        create_container_fmu(configuration, unzip, raw)
        _mend_container_configuration(unzip / "resources" / "container.json")
        (unzip / "Container.zip").unlink(missing_ok=True)
        _write_zip(unzip, path)
    return path


def _mend_container_configuration(config_path):
    """Workaround 1: FMI 3 type names in the connections of ``container.json``."""
    data = json.loads(Path(config_path).read_text(encoding="utf-8"))
    for connection in data["connections"]:
        connection["variableType"] = _CONTAINER_TYPES.get(connection["variableType"], connection["variableType"])
    Path(config_path).write_text(json.dumps(data, ensure_ascii=False, indent=4), encoding="utf-8")


# ---------------------------------------------------------------------------------- SSP

def _ssd(tag):
    return f"{{{SSD_NS}}}{tag}"


def _ssc(tag):
    return f"{{{SSC_NS}}}{tag}"


def _ssv(tag):
    return f"{{{SSV_NS}}}{tag}"


def _units_used(models, kinds):
    units = {}
    for model in models.values():
        defined = {u.name: u for u in model.description.unitDefinitions}
        for variable in model.description.modelVariables:
            if variable.causality in kinds and variable.type == "Real" and variable.unit in defined:
                units.setdefault(variable.unit, defined[variable.unit])
    return units


def _parameter_set_element(parent, name, entries):
    """``ssv:ParameterSet`` named ``name`` with ``entries`` [(variable, type, literal, unit)]."""
    from lxml.etree import SubElement

    parameter_set = SubElement(parent, _ssv("ParameterSet"), version="1.0", name=name)
    parameters = SubElement(parameter_set, _ssv("Parameters"))
    for variable, type_name, literal, unit in entries:
        parameter = SubElement(parameters, _ssv("Parameter"), name=variable)
        value = SubElement(parameter, _ssv(_SSC_TYPES[type_name]), value=literal)
        if unit is not None and type_name == "Real":
            value.set("unit", unit)
    return parameter_set


def write_ssp(system, path, parameter_set_name="closed_loop", start_time=None, stop_time=None,
              name="ClosedLoop"):
    """Write the system as an SSP 1.0 archive that Ecos (ecospy 0.7.2) runs.

    The archive holds ``SystemStructure.ssd`` and ``resources/<component>.fmu``. The SSD uses the
    literal prefixes ``ssd:``, ``ssc:``, ``ssv:`` and ``version="1.0"`` (Ecos matches element names
    literally), gives every component a connector for each input, output, parameter and calculated
    parameter of its FMU, each with a type element (``ssc:Real``, ``ssc:Integer``, ...), lists the
    connections in ``system.connections`` order, and binds to each component an inline
    ``ssv:ParameterSet`` named ``parameter_set_name`` with the component's start values (Ecos applies
    it only when asked: ``sim.init(parameter_set="closed_loop")``, and then after
    fmi2EnterInitializationMode). Units are written where the FMU defines them.

    SSP 1.0 would make the external inputs system connectors, but Ecos 0.7.2 cannot load a connection
    without a startElement; they are listed instead in an annotation of type
    :data:`EXTERNAL_INPUTS_ANNOTATION` on the system (``<arm:Input name="v1" target="controller.v1"/>``),
    which :func:`run_ssp_in_ecos` reads.

    Parameters
    ----------
    system : cosim.master.SystemDescription
    path : path-like
        The ``.ssp`` to write.
    parameter_set_name : str
    start_time, stop_time : float, optional
        Written as the SSD's DefaultExperiment if given.
    name : str
        Name of the SSD and its system.

    Returns
    -------
    pathlib.Path
    """
    from lxml.etree import Element, ElementTree, SubElement

    path = Path(path)
    models = _load(system)
    problems = _check(system, models)
    if not parameter_set_name or not isinstance(parameter_set_name, str):
        problems.append(f"parameter_set_name must be a non-empty string; got {parameter_set_name!r}")
    if start_time is not None and not math.isfinite(start_time):
        problems.append(f"start_time must be finite; got {start_time!r}")
    if stop_time is not None and not (math.isfinite(stop_time) and stop_time > (start_time or 0.0)):
        problems.append(f"stop_time must be finite and after the start; got {stop_time!r}")
    if problems:
        raise ExportError("; ".join(problems))

    kinds = ("input", "output", "parameter", "calculatedParameter")
    root = Element(_ssd("SystemStructureDescription"), nsmap={"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS},
                   name=name, version="1.0", generationTool="planar-arm-cosim cosim.export")
    system_element = SubElement(root, _ssd("System"), name=name)
    elements = SubElement(system_element, _ssd("Elements"))
    units = _units_used(models, kinds)
    for component in system.components:
        model = models[component.name]
        element = SubElement(elements, _ssd("Component"), name=component.name,
                             type="application/x-fmu-sharedlibrary", source=f"resources/{component.name}.fmu")
        connectors = SubElement(element, _ssd("Connectors"))
        for variable in model.description.modelVariables:
            if variable.causality not in kinds or variable.type not in _SSC_TYPES:
                continue
            connector = SubElement(connectors, _ssd("Connector"), name=variable.name, kind=variable.causality)
            if variable.description:
                connector.set("description", variable.description)
            type_element = SubElement(connector, _ssc(_SSC_TYPES[variable.type]))
            if variable.type == "Real" and variable.unit in units:
                type_element.set("unit", variable.unit)
        entries = []
        for variable_name, value in component.start_values.items():
            variable = model.variables[variable_name]
            entries.append((variable_name, variable.type, _literal(value, variable.type, f"{component.name}.{variable_name}"),
                            variable.unit if variable.unit in units else None))
        if entries:
            bindings = SubElement(element, _ssd("ParameterBindings"))
            binding = SubElement(bindings, _ssd("ParameterBinding"))
            values = SubElement(binding, _ssd("ParameterValues"))
            _parameter_set_element(values, parameter_set_name, entries)
    connections = SubElement(system_element, _ssd("Connections"))
    for connection in system.connections:
        start_element, start_connector = _split(connection.source)
        end_element, end_connector = _split(connection.target)
        SubElement(connections, _ssd("Connection"), startElement=start_element, startConnector=start_connector,
                   endElement=end_element, endConnector=end_connector)
    if system.inputs:
        annotations = SubElement(system_element, _ssd("Annotations"))
        annotation = SubElement(annotations, _ssc("Annotation"), type=EXTERNAL_INPUTS_ANNOTATION)
        listing = SubElement(annotation, f"{{{_ARM_NS}}}ExternalInputs", nsmap={"arm": _ARM_NS})
        for input_name, address in system.inputs.items():
            SubElement(listing, f"{{{_ARM_NS}}}Input", name=input_name, target=address)
    if units:
        units_element = SubElement(root, _ssd("Units"))
        for unit_name, unit in sorted(units.items()):
            unit_element = SubElement(units_element, _ssc("Unit"), name=unit_name)
            base = SubElement(unit_element, _ssc("BaseUnit"))
            if unit.baseUnit is not None:
                for attribute in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                    exponent = getattr(unit.baseUnit, attribute)
                    if exponent:
                        base.set(attribute, str(int(exponent)))
                if unit.baseUnit.factor != 1.0:
                    base.set("factor", repr(float(unit.baseUnit.factor)))
                if unit.baseUnit.offset != 0.0:
                    base.set("offset", repr(float(unit.baseUnit.offset)))
    if start_time is not None or stop_time is not None:
        experiment = SubElement(root, _ssd("DefaultExperiment"))
        if start_time is not None:
            experiment.set("startTime", repr(float(start_time)))
        if stop_time is not None:
            experiment.set("stopTime", repr(float(stop_time)))

    with tempfile.TemporaryDirectory(prefix="armcosim_ssp_") as tmp:
        tmp = Path(tmp)
        (tmp / "resources").mkdir()
        for component in system.components:
            shutil.copyfile(models[component.name].path, tmp / "resources" / f"{component.name}.fmu")
        ElementTree(root).write(str(tmp / "SystemStructure.ssd"), encoding="UTF-8", xml_declaration=True,
                                pretty_print=True)
        _write_zip(tmp, path)
    return path


# ---------------------------------------------------------------------------------- Ecos

def _read_ssd(directory):
    from lxml import etree

    return etree.parse(str(Path(directory) / "SystemStructure.ssd"))


def external_inputs(ssd_tree):
    """The ``{name: "component.variable"}`` listed in the SSD's external-inputs annotation."""
    found = {}
    for element in ssd_tree.getroot().iter(f"{{{_ARM_NS}}}Input"):
        found[element.get("name")] = element.get("target")
    return found


def _parameter_set_names(source):
    """Names of the parameter sets bound in an SSP archive or folder (inline or as .ssv files)."""
    from lxml import etree

    source = Path(source)

    def read(name):
        if source.is_dir():
            return (source / name).read_bytes()
        with zipfile.ZipFile(source) as archive:
            return archive.read(name)

    root = etree.fromstring(read("SystemStructure.ssd"))
    names = {element.get("name") for element in root.iter(_ssv("ParameterSet"))}
    for binding in root.iter(_ssd("ParameterBinding")):
        if binding.get("source"):
            names.add(etree.fromstring(read(binding.get("source"))).get("name"))
    return names


def _add_start_values(directory, parameter_set, start_values):
    """Merge ``start_values`` {(component, variable): value} into ``parameter_set`` of the SSD."""
    from fmpy import read_model_description
    from lxml.etree import SubElement

    tree = _read_ssd(directory)
    root = tree.getroot()
    components = {c.get("name"): c for c in root.iter(_ssd("Component"))}
    problems = []
    by_component = {}
    for (component, variable), value in start_values.items():
        if component not in components:
            problems.append(f"start value {component}.{variable}: no component {component!r}; have {sorted(components)}")
            continue
        by_component.setdefault(component, {})[variable] = value
    for component, values in by_component.items():
        element = components[component]
        description = read_model_description(str(Path(directory) / element.get("source")))
        variables = {v.name: v for v in description.modelVariables}
        bindings = element.find(_ssd("ParameterBindings"))
        if bindings is None:
            bindings = SubElement(element, _ssd("ParameterBindings"))
        target = None
        for binding in bindings.iter(_ssv("ParameterSet")):
            if binding.get("name") == parameter_set:
                target = binding
        if target is None:
            binding = SubElement(bindings, _ssd("ParameterBinding"))
            target = _parameter_set_element(SubElement(binding, _ssd("ParameterValues")), parameter_set, [])
        parameters = target.find(_ssv("Parameters"))
        existing = {p.get("name"): p for p in parameters.findall(_ssv("Parameter"))}
        for variable, value in values.items():
            if variable not in variables:
                problems.append(f"start value {component}.{variable}: no such variable")
                continue
            type_name = variables[variable].type
            try:
                literal = _literal(value, type_name, f"{component}.{variable}")
            except (ExportError, TypeError, ValueError) as error:
                problems.append(str(error))
                continue
            if variable in existing:
                parameters.remove(existing[variable])
            parameter = SubElement(parameters, _ssv("Parameter"), name=variable)
            SubElement(parameter, _ssv(_SSC_TYPES[type_name]), value=literal)
    if problems:
        raise ExportError("; ".join(problems))
    tree.write(str(Path(directory) / "SystemStructure.ssd"), encoding="UTF-8", xml_declaration=True,
               pretty_print=True)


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
        recorded variable, named as :meth:`cosim.master.Master.simulate` names them.

    Raises
    ------
    ValueError
        Bad step, stop time or interval.
    ExportError
        Unknown start-value targets.
    RuntimeError
        Ecos failed to load, initialise or step (its last error message included).
    """
    from ecospy import EcosLib, EcosSimulation, SimulationListener

    problems = []
    if not (math.isfinite(step_size) and step_size > 0):
        problems.append(f"step_size must be a positive number of seconds; got {step_size!r}")
    if not (math.isfinite(stop_time) and stop_time > start_time):
        problems.append(f"stop_time must be finite and after start_time = {start_time}; got {stop_time!r}")
    every = 1
    if output_interval is not None:
        if not (math.isfinite(output_interval) and output_interval > 0):
            problems.append(f"output_interval must be a positive number of seconds; got {output_interval!r}")
        else:
            every = max(1, int(round(output_interval / step_size)))
            if abs(every * step_size - output_interval) > 1e-9 * output_interval:
                problems.append(f"output_interval ({output_interval} s) must be a whole multiple of "
                                f"step_size ({step_size} s)")
    if problems:
        raise ValueError("; ".join(problems))
    identifiers = [_ecos_identifier(address) for address in record]
    names = _field_names(record)
    steps = int(round((stop_time - start_time) / step_size))

    EcosLib.set_log_level(log_level)
    with tempfile.TemporaryDirectory(prefix="armcosim_ecos_") as tmp:
        source = Path(path)
        if parameter_set is not None:
            # Ecos silently applies nothing for an unknown set name: check it here
            known = _parameter_set_names(source)
            if parameter_set not in known:
                raise ExportError(f"{path} has no parameter set {parameter_set!r}; it has {sorted(known)}")
        if start_values:
            directory = Path(tmp) / "ssp"
            if source.is_dir():
                shutil.copytree(source, directory)
            else:
                with zipfile.ZipFile(source) as archive:
                    archive.extractall(directory)
            inputs = external_inputs(_read_ssd(directory))
            resolved = {}
            for key, value in start_values.items():
                address = inputs.get(key, key).replace("::", ".")
                resolved[_split(address)] = value
            parameter_set = parameter_set or "start_values"
            _add_start_values(directory, parameter_set, resolved)
            source = directory

        rows = []
        errors = []  # an exception in a ctypes callback is printed and lost: keep it

        try:
            sim = EcosSimulation(step_size=step_size, ssp_path=str(source))
        except Exception as error:  # ecospy raises a bare Exception with Ecos' message
            raise RuntimeError(f"Ecos could not load {path}: {error}") from error
        try:

            def sample(time):
                row = [time]
                for identifier in identifiers:
                    row.append(sim.get_real(identifier))
                rows.append(tuple(row))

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
                raise RuntimeError(f"Ecos could not initialise {path}: {EcosLib.get_last_error()}")
            try:
                sample(sim.get_time())
            except Exception as error:
                raise RuntimeError(f"Ecos cannot read {record}: {error}") from error
            sim.add_listener("armcosim_recorder", _Recorder())
            sim.step(steps)
            sim.terminate()
        finally:
            sim.free()
    if errors:
        raise RuntimeError(f"reading {record} from Ecos failed: {errors[0]}") from errors[0]
    if len(rows) != 1 + math.ceil(steps / every):
        raise RuntimeError(f"Ecos stopped early: {len(rows) - 1} of {math.ceil(steps / every)} samples recorded")
    dtype = [("time", np.float64)] + [(name, np.float64) for name in names]
    result = np.array(rows, dtype=dtype)
    for name in names:
        if not np.all(np.isfinite(result[name])):
            raise RuntimeError(f"{name} is not finite in the Ecos run: the loop diverged")
    return result


# ---------------------------------------------------------------------------------- the arm

#: Outputs of ClosedLoop.fmu: (container name, component.variable).
CLOSED_LOOP_OUTPUTS = (
    ("theta1", "plant.theta1"),
    ("theta2", "plant.theta2"),
    ("omega1", "plant.omega1"),
    ("omega2", "plant.omega2"),
    ("tau1", "plant.tau1"),
    ("tau2", "plant.tau2"),
    ("x_tip", "plant.x_tip"),
    ("y_tip", "plant.y_tip"),
    ("slip", "plant.slip"),
    # the u the plant holds after the exchange: equals what Master records as controller.u1, and
    # reading it does not re-read the controller (see the module docstring)
    ("u1", "plant.u1"),
    ("u2", "plant.u2"),
)
#: The controller's measured angles start at the plant's initial angles (see ``input_start_from``).
CLOSED_LOOP_INPUT_START = {"controller.y1": "plant.theta1_0", "controller.y2": "plant.theta2_0"}


def build_closed_loop_exports(out_dir, paths, theta0=(0.0, 0.0), step_size=None, stop_time=15.0):
    """ClosedLoop.fmu and ClosedLoop.ssp of the arm loop (``armcosim build``).

    The loop is :func:`cosim.experiments.closed_loop_description` of ``paths["PlanarArm"]`` and
    ``paths["PolePlacementController"]`` at ``theta0`` [rad] (default coupling), exported with the
    strict Jacobi exchange of the master, so that ``fmpy simulate ClosedLoop.fmu --start-values
    v1 0.1745 v2 0.1745 --stop-time 15`` runs a 10 deg step as ``Master`` does with fixed steps and
    commands held at v(t) (``commands_at="start"``); ``--start-values plant.theta2_0 0.5236`` starts
    the arm elsewhere (the controller's y2 follows, its design point ``controller.theta2_eq`` is a
    separate parameter).

    Returns
    -------
    dict
        ``{"ClosedLoop": <.fmu>, "ClosedLoop.ssp": <.ssp>}``.
    """
    from .experiments import DEFAULT_COMM_STEP, closed_loop_description

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    system = closed_loop_description(paths["PlanarArm"], paths["PolePlacementController"], tuple(theta0))
    step = DEFAULT_COMM_STEP if step_size is None else step_size
    fmu = write_container_fmu(system, out_dir / "ClosedLoop.fmu", step, CLOSED_LOOP_OUTPUTS, stop_time=stop_time,
                              input_start_from=CLOSED_LOOP_INPUT_START,
                              description="Planar arm (PlanarArm) under pole-placement control "
                                          "(PolePlacementController), Doustmohammadi 1991; commands v1, v2 [rad]")
    ssp = write_ssp(system, out_dir / "ClosedLoop.ssp", start_time=0.0, stop_time=stop_time)
    return {"ClosedLoop": fmu, "ClosedLoop.ssp": ssp}

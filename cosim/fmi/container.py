"""One FMI 2.0 co-simulation FMU from a :class:`~cosim.fmi.system.SystemDescription`.

:func:`write_container_fmu` builds FMPy's container FMU (``fmpy.container_fmu``), which steps every
component with a fixed internal step and, after each step, passes once over its connections, each a
get of the source and a set of the target, in the order written. :func:`exchange_order`
``"jacobi"`` (the default) orders them so that every output with direct feedthrough is read before
any input it depends on is written -- the controller's u before the plant's theta goes into y --
which makes the pass a strict Jacobi exchange, the scheme of :class:`~cosim.fmi.master.Master` and
of the SSP engines (:mod:`cosim.fmi.engines`). fmpy records the container's outputs after the
exchange: a container output mapped to a feedthrough output (``controller.u1``) is read again then,
one mapped to the input that received it (``plant.u1``) is not. At fmi2ExitInitializationMode the
container makes its pass once, in its connection order; that pass reads u before y(0) is written,
so a controller's y must *start* at y(0): ``input_start_from`` (``controller.y1`` <-
``plant.theta1_0``) does that.

Workarounds (fmpy 0.3.32, checked by ``tests/cosim/fmi/test_container.py``)
---------------------------------------------------------------------------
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
4. For FMI 2, ``create_container_fmu`` copies its arm64 and then its x86_64 macOS library to the same
   ``binaries/darwin64/container_fmu.dylib``: the second overwrites the first, and a container would
   not load on Apple silicon. We put a universal binary of both there.
"""
import hashlib
import json
import math
import shutil
import tempfile
import uuid
import warnings
from pathlib import Path

import fmpy
from fmpy.container_fmu import Configuration
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component as ContainerComponent
from fmpy.container_fmu.config import Connection as ContainerConnection
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable, Unknown

from cosim.errors import ExportError, InputError

from .archive import write_zip
from .native_fmu import thin_mach_o_cpu, universal_mach_o
from .system import load_models, split_address, start_value_literal, system_problems

__all__ = ["FMPY_VERSION", "exchange_order", "write_container_fmu"]

#: The fmpy release whose container FMU the workarounds above are for.
FMPY_VERSION = "0.3.32"

# FMI 2 type name -> the container runtime's name (workaround 1)
_CONTAINER_TYPES = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Int32"}


def exchange_order(system, scheme="jacobi", models=None):
    """The order in which the container passes over the connections after each step.

    Parameters
    ----------
    system : cosim.fmi.system.SystemDescription
    scheme : {"jacobi", "sequential"}
        ``"sequential"``: the connections grouped by source component in order of first appearance
        in ``system.connections``, then by target component, the variables in connection order -- a
        connection-by-connection pass in that order reads a feedthrough output after its inputs were
        written when their sources come first (Gauss-Seidel). ``"jacobi"``: that order, changed only
        as far as needed so that every output with direct feedthrough (its ModelStructure
        ``Outputs`` dependencies name the input, or are absent) is read before any input it depends
        on is written: a strict Jacobi exchange, as :class:`~cosim.fmi.master.Master` and Ecos make it.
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
    connections = [(split_address(c.source), split_address(c.target)) for c in system.connections]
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
    models = load_models(system) if models is None else models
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


def _copy_variable(source, name, causality, variability=None, start=None, initial=None, description=None):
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
    system : cosim.fmi.system.SystemDescription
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
        are written -- the strict Jacobi exchange of :class:`~cosim.fmi.master.Master` and Ecos.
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
    models = load_models(system)
    problems += system_problems(system, models, outputs)
    names = ["time"] + list(system.inputs) + [name for name, _ in outputs]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        problems.append(f"container variable names must be unique; repeated: {duplicates} "
                        f"('time' is reserved)")
    input_start_from = dict(input_start_from or {})
    for target, source in input_start_from.items():
        try:
            (tc, tv), (sc, sv) = split_address(target), split_address(source)
        except InputError as error:
            problems.append(f"input_start_from: {error}")
            continue
        if tc not in models or tv not in models[tc].variables or models[tc].variables[tv].causality != "input":
            problems.append(f"input_start_from: {target!r} is not an input of a component")
        if sc not in models or sv not in models[sc].variables or models[sc].variables[sv].causality != "parameter":
            problems.append(f"input_start_from: {source!r} is not a parameter of a component")
        elif tc in models and tv in models[tc].variables and models[tc].variables[tv].type != models[sc].variables[sv].type:
            problems.append(f"input_start_from: {target!r} and {source!r} have different types")
    if problems:
        raise ExportError(problems)
    order = exchange_order(system, scheme, models)

    if fmpy.__version__ != FMPY_VERSION:  # pragma: no cover - caught by the version test
        warnings.warn(
            f"cosim.fmi.container works around fmpy {FMPY_VERSION}'s container FMU; this is fmpy {fmpy.__version__}: "
            "check tests/cosim/fmi/test_container.py",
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
            followers.setdefault(split_address(source), []).append(split_address(target))

        def add(variable, component, inner):
            variables.append(variable)
            mappings[variable] = [(components[component], models[component].variables[inner])] + [
                (components[c], models[c].variables[v]) for c, v in followers.get((component, inner), [])
            ]

        start_values = {(c.name, k): v for c in system.components for k, v in c.start_values.items()}
        for name, address in system.inputs.items():
            component, inner = split_address(address)
            source = models[component].variables[inner]
            value = start_values.get((component, inner))
            start = start_value_literal(value, source.type, address) if value is not None else (
                source.start if source.start is not None else start_value_literal(0, source.type, address))
            add(_copy_variable(source, name, "input", start=start,
                               description=f"{source.description or inner} (drives {address})"),
                component, inner)
        for name, address in outputs:
            component, inner = split_address(address)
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
                    start = start_value_literal(value, inner.type, address) if value is not None else inner.start
                    add(_copy_variable(inner, address, "parameter", start=start), component.name, inner.name)
                elif value is not None and address not in driven:
                    add(_copy_variable(inner, address, "local", start=start_value_literal(value, inner.type, address),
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
                "(written by cosim.fmi.container)"),
            generationTool=f"planar-arm-cosim cosim.fmi.container (fmpy {fmpy.__version__} container_fmu)",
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
        _universal_darwin_library(unzip / "binaries" / "darwin64" / "container_fmu.dylib")
        (unzip / "Container.zip").unlink(missing_ok=True)
        write_zip(unzip, path)
    return path


def _mend_container_configuration(config_path):
    """Workaround 1: FMI 3 type names in the connections of ``container.json``."""
    data = json.loads(Path(config_path).read_text(encoding="utf-8"))
    for connection in data["connections"]:
        connection["variableType"] = _CONTAINER_TYPES.get(connection["variableType"], connection["variableType"])
    Path(config_path).write_text(json.dumps(data, ensure_ascii=False, indent=4), encoding="utf-8")


def _universal_darwin_library(target):
    """Workaround 4: fmpy's arm64 and x86_64 macOS containers as one universal library."""
    shipped = Path(fmpy.__file__).resolve().parent / "container_fmu" / "binaries"
    slices = []
    for folder in ("x86_64-darwin", "aarch64-darwin"):
        data = (shipped / folder / "container_fmu.dylib").read_bytes()
        slices.append((*thin_mach_o_cpu(data), data))
    target.write_bytes(universal_mach_o(slices))

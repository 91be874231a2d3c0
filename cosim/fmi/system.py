"""A coupled system of FMUs, described declaratively: components, connections, external inputs.

The same description drives our master (:mod:`cosim.fmi.master`), the container FMU
(:mod:`cosim.fmi.container`) and the SSP archive (:mod:`cosim.fmi.ssp`) that Ecos and libcosim run.
Variables are addressed ``component.variable`` (``plant.theta1``).
"""
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Tuple

from fmpy import read_model_description

from cosim.errors import ExportError, InputError, UnknownVariableError

__all__ = [
    "Component",
    "Connection",
    "SystemDescription",
    "FmuModel",
    "split_address",
    "field_names",
    "load_models",
    "system_problems",
    "start_value_literal",
]


@dataclass(frozen=True)
class Component:
    """One FMU instance of the system.

    Parameters
    ----------
    name : str
        Instance name, e.g. ``plant``; variables are addressed as ``name.variable``.
    fmu : pathlib.Path
        The ``.fmu`` file.
    start_values : mapping
        Parameter and start values set before initialisation (SI units).
    """

    name: str
    fmu: Path
    start_values: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    """A connection ``source -> target``, each written ``component.variable``."""

    source: str
    target: str


@dataclass(frozen=True)
class SystemDescription:
    """Components, connections and external inputs of a coupled system.

    ``inputs`` maps the name of an external input (a command the master computes, e.g. ``v1``) to
    the ``component.variable`` it drives.
    """

    components: Tuple[Component, ...]
    connections: Tuple[Connection, ...]
    inputs: Mapping[str, str] = field(default_factory=dict)

    def component(self, name):
        """The :class:`Component` called ``name``."""
        for component in self.components:
            if component.name == name:
                return component
        raise UnknownVariableError(f"no component named {name!r}; have {[c.name for c in self.components]}")


def split_address(address):
    """``"component.variable"`` (or Ecos' ``"component::variable"``) as ``(component, variable)``.

    Examples
    --------
    >>> split_address("plant.theta1"), split_address("plant::theta1")
    (('plant', 'theta1'), ('plant', 'theta1'))
    """
    component, _, variable = str(address).replace("::", ".").partition(".")
    if not component or not variable:
        raise InputError(f"variables are addressed as component.variable; got {address!r}")
    return component, variable


def field_names(record):
    """Field names of a recorded result: the variable name where it is unique among ``record``,
    else ``component_variable``.

    Examples
    --------
    >>> field_names(["plant.theta1", "controller.u1", "plant.u1"])
    ['theta1', 'controller_u1', 'plant_u1']
    """
    pairs = [split_address(address) for address in record]
    variables = [variable for _, variable in pairs]
    return [variable if variables.count(variable) == 1 else f"{component}_{variable}" for component, variable in pairs]


def start_value_literal(value, type_name, where):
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


class FmuModel:
    """A component's FMU with its model description, variables by name."""

    def __init__(self, component):
        self.component = component
        self.name = component.name
        self.path = Path(component.fmu)
        if not self.path.is_file():
            raise ExportError(f"component {component.name!r}: no FMU at {self.path}")
        self.description = read_model_description(str(self.path))
        if self.description.fmiVersion != "2.0" or self.description.coSimulation is None:
            raise ExportError(f"component {component.name!r}: {self.path.name} is not an FMI 2.0 co-simulation FMU")
        self.variables = {v.name: v for v in self.description.modelVariables}


def load_models(system):
    """Read every component's model description: ``{name: FmuModel}`` (names checked first)."""
    names = [c.name for c in system.components]
    problems = []
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        problems.append(f"component names must be unique; repeated: {duplicates}")
    bad = [n for n in names if not n or "." in n or ":" in n or "/" in n]
    if bad:
        problems.append(f"component names must be non-empty without '.', ':' or '/'; got {bad}")
    if problems:
        raise ExportError(problems)
    return {c.name: FmuModel(c) for c in system.components}


def system_problems(system, models, outputs=()):
    """Every inconsistency of ``system`` with its FMUs' model descriptions (a list of str): unknown
    components or variables, causalities and types that do not fit, start values that cannot be set.
    ``outputs`` are ``(name, "component.variable")`` pairs an export maps out."""
    problems = []

    def variable(address, what):
        try:
            component, name = split_address(address)
        except InputError as error:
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
                    start_value_literal(value, found.type, f"start value {component.name}.{name}")
                except (TypeError, ValueError) as error:
                    problems.append(str(error))
    for name, address in outputs:
        variable(address, f"output {name!r} <-")
    return problems

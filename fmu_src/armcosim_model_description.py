"""FMI 2.0 model descriptions of every FMU of the project, from one variable table per FMU.

One writer for the pythonfmu FMUs (bundled, identically, as the top-level module
``armcosim_model_description`` into each of them: pythonfmu calls the slave's ``to_xml`` at build time)
and for the native C FMUs (``cosim.fmi.native_fmu``, which also generates the C header of value
references, storage slots, start values and bounds from the same table).

A table is a sequence of :class:`Var`; its order fixes the value references 0, 1, ... The writer adds
what pythonfmu 0.7.0 omits (``fmpy validate`` would complain): units with ``deg`` as display unit of
``rad``, a description for every variable, ModelStructure with the real output dependencies, the state
derivatives of Model Exchange and the InitialUnknowns, DefaultExperiment and the capability flags.

Examples
--------
>>> table = [real_input("u", "V", "drive voltage"), real_output("y", "rad", "angle", initial_depends_on=())]
>>> root = model_description(model_name="Tiny", guid="{0}", description="a tiny model", variables=table,
...                          generation_tool="doctest", co_simulation={"modelIdentifier": "Tiny"})
>>> [v.get("name") for v in root.iter("ScalarVariable")]
['u', 'y']
"""
from __future__ import annotations

import math
from typing import Dict, NamedTuple, Optional, Sequence
from xml.etree.ElementTree import Element, SubElement, indent, tostring

__all__ = [
    "UNITS",
    "Bounds",
    "Var",
    "real_input",
    "real_output",
    "boolean_output",
    "real_parameter",
    "integer_parameter",
    "calculated_parameter",
    "real_constant",
    "real_local",
    "model_description",
    "to_bytes",
    "CO_SIMULATION_CAPABILITIES",
    "MODEL_EXCHANGE_CAPABILITIES",
]

_RAD_TO_DEG = 180.0 / math.pi

#: Unit definitions: name -> (SI base-unit exponents, [(display unit, factor)]);
#: display value = factor * value.
UNITS: Dict[str, tuple] = {
    "rad": ({"rad": 1}, [("deg", _RAD_TO_DEG)]),
    "rad/s": ({"rad": 1, "s": -1}, [("deg/s", _RAD_TO_DEG)]),
    "rad/s2": ({"rad": 1, "s": -2}, [("deg/s2", _RAD_TO_DEG)]),
    "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, []),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, []),
    "m": ({"m": 1}, [("mm", 1000.0)]),
    "kg": ({"kg": 1}, []),
    "kg.m2": ({"kg": 1, "m": 2}, []),
    "s": ({"s": 1}, [("ms", 1000.0)]),
    "1/s": ({"s": -1}, []),
    "Hz": ({"s": -1}, []),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, []),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, []),
    "rad/(V.s)": ({"kg": -1, "m": -2, "s": 2, "A": 1, "rad": 1}, []),
    "V/rad": ({"kg": 1, "m": 2, "s": -3, "A": -1, "rad": -1}, []),
}
_BASE_UNIT_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

#: Capability flags of the project's co-simulation FMUs (``modelIdentifier`` and
#: ``needsExecutionTool`` are added per FMU).
CO_SIMULATION_CAPABILITIES = {
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}
#: Capability flags of the project's model-exchange FMUs.
MODEL_EXCHANGE_CAPABILITIES = {
    "completedIntegratorStepNotNeeded": "true",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}


class Bounds(NamedTuple):
    """The values a native FMU accepts for a variable (``fmi2SetXXX`` refuses others with fmi2Error).

    Not written to the model description (its ``min``/``max`` are inclusive and informative; these
    may be strict): the C layer checks them, naming the variable, its unit and the allowed range.
    """

    lower: Optional[float] = None
    lower_strict: bool = False
    upper: Optional[float] = None
    upper_strict: bool = False


_CAUSALITIES = ("input", "output", "parameter", "calculatedParameter", "local")


class Var:
    """One scalar variable of an FMU's interface, with everything its XML (and C header) needs.

    Parameters
    ----------
    name : str
        FMI name (also the key in a slave's parameter dictionary); ``structured`` naming: ``A[1,2]``,
        ``der(theta1)``.
    type : {"Real", "Integer", "Boolean"}
    causality : {"input", "output", "parameter", "calculatedParameter", "local"}
    description : str
    start : float, int or bool, optional
        Required for inputs, parameters and constants.
    unit, display_unit : str, optional
        Units from :data:`UNITS` (Real only). ``display_unit`` defaults to ``deg`` for ``rad``.
    min, max : optional
        Bounds written to the XML (informative; the FMU's own validation is what counts).
    depends_on : sequence of str, optional
        Outputs: the knowns the output depends on directly (inputs; for Model Exchange also states);
        state derivatives: the states and inputs they depend on. Empty = none.
    initial_depends_on : sequence of str or None, optional
        Outputs, calculated parameters, states and derivatives computed at initialisation: what their
        initial value depends on (``None``: the attribute is omitted, i.e. everything).
    variability : str, optional
        Default: ``fixed`` for parameters, ``continuous`` for Real, ``discrete`` otherwise;
        ``"constant"`` for a value frozen into the FMU (causality ``local`` or ``output``).
    initial : str, optional
        Default from causality and variability (``exact`` for parameters and constants,
        ``calculated`` for outputs, calculated parameters and locals without a start).
    derivative : str, optional
        A state derivative: the name of its state (Model Exchange).
    bounds : Bounds, optional
        What a native FMU accepts (see :class:`Bounds`).
    value : float, optional
        A calculated parameter of a native FMU whose value is known when it is built: the value the C
        header gives it (not written to the XML, which has no start for calculated values).
    """

    def __init__(
        self,
        name,
        type,
        causality,
        description,
        start=None,
        unit=None,
        display_unit=None,
        min=None,
        max=None,
        depends_on=(),
        initial_depends_on=(),
        variability=None,
        initial=None,
        derivative=None,
        bounds=None,
        value=None,
    ):
        if type not in ("Real", "Integer", "Boolean"):
            raise ValueError(f"{name}: unsupported type {type!r}")
        if causality not in _CAUSALITIES:
            raise ValueError(f"{name}: unsupported causality {causality!r}")
        if variability is None:
            if causality in ("parameter", "calculatedParameter"):
                variability = "fixed"
            else:
                variability = "continuous" if type == "Real" else "discrete"
        if (causality in ("input", "parameter") or variability == "constant") and start is None:
            raise ValueError(f"{name}: inputs, parameters and constants need a start value")
        if unit is not None and unit not in UNITS:
            raise ValueError(f"{name}: unit {unit!r} is not in UNITS")
        if display_unit is None:
            display_unit = {"rad": "deg", "rad/s": "deg/s", "rad/s2": "deg/s2"}.get(unit)
        self.name = name
        self.type = type
        self.causality = causality
        self.description = description
        self.start = start
        self.unit = unit
        self.display_unit = display_unit
        self.min = min
        self.max = max
        self.depends_on = tuple(depends_on)
        self.initial_depends_on = None if initial_depends_on is None else tuple(initial_depends_on)
        self.variability = variability
        self._initial = initial
        self.derivative = derivative
        self.bounds = bounds
        self.value = value

    @property
    def initial(self):
        if self._initial is not None:
            return self._initial
        if self.variability == "constant" or self.causality == "input":
            return None  # constants: exact, the default; inputs: no initial attribute
        if self.causality == "parameter":
            return "exact"
        if self.causality in ("output", "calculatedParameter") or self.start is None:
            return "calculated"
        return None

    @property
    def settable(self):
        """Whether fmi2SetXXX may change it (inputs, and parameters before initialisation ends)."""
        return self.variability != "constant" and self.causality in ("input", "parameter")


def real_input(name, unit, description, start=0.0):
    return Var(name, "Real", "input", description, start=start, unit=unit)


def real_output(name, unit, description, depends_on=(), initial_depends_on=()):
    return Var(name, "Real", "output", description, unit=unit, depends_on=depends_on,
               initial_depends_on=initial_depends_on)


def boolean_output(name, description, depends_on=(), initial_depends_on=()):
    return Var(name, "Boolean", "output", description, depends_on=depends_on,
               initial_depends_on=initial_depends_on)


def real_parameter(name, start, unit, description, min=None, max=None, bounds=None):
    return Var(name, "Real", "parameter", description, start=float(start), unit=unit, min=min, max=max,
               bounds=bounds)


def integer_parameter(name, start, description, min=None, max=None):
    bounds = Bounds(lower=min, upper=max)
    return Var(name, "Integer", "parameter", description, start=int(start), min=min, max=max, bounds=bounds)


def calculated_parameter(name, unit, description, initial_depends_on=(), value=None):
    return Var(name, "Real", "calculatedParameter", description, unit=unit,
               initial_depends_on=initial_depends_on, value=value)


def real_constant(name, value, unit, description):
    """A value frozen into the FMU: readable, never settable (causality local, variability constant)."""
    return Var(name, "Real", "local", description, start=float(value), unit=unit, variability="constant")


def real_local(name, unit, description, derivative=None, depends_on=(), initial_depends_on=None):
    """A computed local variable, e.g. a state that is not an output or a state derivative."""
    return Var(name, "Real", "local", description, unit=unit, derivative=derivative, depends_on=depends_on,
               initial_depends_on=initial_depends_on)


def _format_number(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def model_description(
    *,
    model_name,
    guid,
    description,
    variables: Sequence[Var],
    generation_tool,
    co_simulation=None,
    model_exchange=None,
    log_categories=(),
    default_experiment=(0.0, None, None),
    author="planar-arm-cosim",
    version="unknown",
    number_of_event_indicators=0,
):
    """The complete ``fmiModelDescription`` element of an FMU.

    Parameters
    ----------
    model_name, guid, description, generation_tool, author, version : str
    variables : sequence of Var
        Value references follow the order.
    co_simulation, model_exchange : mapping, optional
        Attributes of the ``CoSimulation`` / ``ModelExchange`` element (``modelIdentifier`` first),
        and optionally ``"SourceFiles"``: a sequence of file names under ``sources/``.
    log_categories : sequence of (name, description)
    default_experiment : (start, stop, step)
        ``None`` leaves an attribute out.
    number_of_event_indicators : int

    Returns
    -------
    xml.etree.ElementTree.Element

    Raises
    ------
    ValueError
        A dependency or derivative names no variable of the table, or no interface is given.
    """
    if co_simulation is None and model_exchange is None:
        raise ValueError("give co_simulation or model_exchange (or both)")
    index = {spec.name: vr + 1 for vr, spec in enumerate(variables)}
    unknown = sorted({n for s in variables for n in (s.depends_on + (s.initial_depends_on or ())
                                                     + ((s.derivative,) if s.derivative else ())) if n not in index})
    if unknown:
        raise ValueError(f"dependencies or derivatives name variables that are not in the table: {unknown}")
    root = Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": model_name,
            "guid": guid,
            "description": description,
            "author": author,
            "version": version,
            "generationTool": generation_tool,
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": str(int(number_of_event_indicators)),
        },
    )
    for tag, interface in (("ModelExchange", model_exchange), ("CoSimulation", co_simulation)):
        if interface is None:
            continue
        attributes = {k: v for k, v in interface.items() if k != "SourceFiles"}
        node = SubElement(root, tag, attributes)
        if interface.get("SourceFiles"):
            files = SubElement(node, "SourceFiles")
            for name in interface["SourceFiles"]:
                SubElement(files, "File", {"name": name})
    used_units = sorted({spec.unit for spec in variables if spec.unit is not None})
    if used_units:
        units = SubElement(root, "UnitDefinitions")
        for unit_name in used_units:
            exponents, display_units = UNITS[unit_name]
            unit = SubElement(units, "Unit", {"name": unit_name})
            SubElement(unit, "BaseUnit", {b: str(exponents[b]) for b in _BASE_UNIT_ORDER if b in exponents})
            for display_name, factor in display_units:
                SubElement(unit, "DisplayUnit", {"name": display_name, "factor": repr(factor)})
    if log_categories:
        categories = SubElement(root, "LogCategories")
        for category, text in log_categories:
            SubElement(categories, "Category", {"name": category, "description": text})
    start, stop, step = default_experiment
    experiment = {}
    for key, value in (("startTime", start), ("stopTime", stop), ("stepSize", step)):
        if value is not None:
            experiment[key] = repr(float(value))
    SubElement(root, "DefaultExperiment", experiment)
    model_variables = SubElement(root, "ModelVariables")
    for vr, spec in enumerate(variables):
        attrib = {"name": spec.name, "valueReference": str(vr), "description": spec.description}
        if spec.causality != "local":
            attrib["causality"] = spec.causality
        attrib["variability"] = spec.variability
        if spec.initial is not None:
            attrib["initial"] = spec.initial
        variable = SubElement(model_variables, "ScalarVariable", attrib)
        type_attrib = {}
        if spec.unit is not None:
            type_attrib["unit"] = spec.unit
            if spec.display_unit is not None:
                type_attrib["displayUnit"] = spec.display_unit
        if spec.min is not None:
            type_attrib["min"] = _format_number(spec.min)
        if spec.max is not None:
            type_attrib["max"] = _format_number(spec.max)
        if spec.start is not None:
            type_attrib["start"] = _format_number(spec.start)
        if spec.derivative is not None:
            type_attrib["derivative"] = str(index[spec.derivative])
        SubElement(variable, spec.type, type_attrib)
    structure = SubElement(root, "ModelStructure")

    def unknown_element(node, vr, names):
        attributes = {"index": str(vr + 1)}
        if names is not None:
            attributes["dependencies"] = " ".join(str(i) for i in sorted(index[n] for n in names))
        SubElement(node, "Unknown", attributes)

    outputs = [(vr, s) for vr, s in enumerate(variables) if s.causality == "output"]
    if outputs:
        node = SubElement(structure, "Outputs")
        for vr, spec in outputs:
            unknown_element(node, vr, spec.depends_on)
    derivatives = [(vr, s) for vr, s in enumerate(variables) if s.derivative is not None]
    if derivatives:
        node = SubElement(structure, "Derivatives")
        for vr, spec in derivatives:
            unknown_element(node, vr, spec.depends_on)
    # FMI 2.0, 2.2.8: outputs and calculated parameters, states and state derivatives that are
    # computed at initialisation (initial approx or calculated), in the order of their indices
    continuous = {s.derivative for _, s in derivatives} | {s.name for _, s in derivatives}
    initial = [(vr, s) for vr, s in enumerate(variables)
               if s.initial in ("approx", "calculated")
               and (s.causality in ("output", "calculatedParameter") or s.name in continuous)]
    if initial:
        node = SubElement(structure, "InitialUnknowns")
        for vr, spec in initial:
            unknown_element(node, vr, spec.initial_depends_on)
    return root


def to_bytes(root):
    """The model description as UTF-8 bytes with an XML declaration, indented (deterministic)."""
    indent(root, "  ")
    return tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"

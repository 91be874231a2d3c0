"""SSP 1.0 archives of a :class:`~cosim.fmi.system.SystemDescription` (``SystemStructure.ssd`` +
``resources/<component>.fmu``), written so that Ecos (ecospy 0.7.2) and libcosim (libcosimpy 0.0.6)
load them unchanged, and read back: external inputs, parameter sets, start values merged in.
"""
import math
import shutil
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description
from lxml import etree
from lxml.etree import Element, ElementTree, SubElement

from cosim.errors import ExportError

from .archive import write_zip
from .system import load_models, split_address, start_value_literal, system_problems

__all__ = [
    "SSD_NS",
    "SSC_NS",
    "SSV_NS",
    "EXTERNAL_INPUTS_ANNOTATION",
    "write_ssp",
    "read_ssd",
    "external_inputs",
    "parameter_set_names",
    "add_start_values",
]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
#: Annotation type under which :func:`write_ssp` lists the system's external inputs (SSP 1.0 cannot
#: connect a system connector in Ecos 0.7.2, whose reader requires a startElement).
EXTERNAL_INPUTS_ANNOTATION = "org.planar-arm-cosim.external-inputs"
ARM_NS = "urn:planar-arm-cosim:ssp"

_SSC_TYPES = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
              "String": "String"}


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
    which :func:`external_inputs` reads.

    Parameters
    ----------
    system : cosim.fmi.system.SystemDescription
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
    path = Path(path)
    models = load_models(system)
    problems = system_problems(system, models)
    if not parameter_set_name or not isinstance(parameter_set_name, str):
        problems.append(f"parameter_set_name must be a non-empty string; got {parameter_set_name!r}")
    if start_time is not None and not math.isfinite(start_time):
        problems.append(f"start_time must be finite; got {start_time!r}")
    if stop_time is not None and not (math.isfinite(stop_time) and stop_time > (start_time or 0.0)):
        problems.append(f"stop_time must be finite and after the start; got {stop_time!r}")
    if problems:
        raise ExportError(problems)

    kinds = ("input", "output", "parameter", "calculatedParameter")
    root = Element(_ssd("SystemStructureDescription"), nsmap={"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS},
                   name=name, version="1.0", generationTool="planar-arm-cosim cosim.fmi.ssp")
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
            entries.append((variable_name, variable.type, start_value_literal(value, variable.type, f"{component.name}.{variable_name}"),
                            variable.unit if variable.unit in units else None))
        if entries:
            bindings = SubElement(element, _ssd("ParameterBindings"))
            binding = SubElement(bindings, _ssd("ParameterBinding"))
            values = SubElement(binding, _ssd("ParameterValues"))
            _parameter_set_element(values, parameter_set_name, entries)
    connections = SubElement(system_element, _ssd("Connections"))
    for connection in system.connections:
        start_element, start_connector = split_address(connection.source)
        end_element, end_connector = split_address(connection.target)
        SubElement(connections, _ssd("Connection"), startElement=start_element, startConnector=start_connector,
                   endElement=end_element, endConnector=end_connector)
    if system.inputs:
        annotations = SubElement(system_element, _ssd("Annotations"))
        annotation = SubElement(annotations, _ssc("Annotation"), type=EXTERNAL_INPUTS_ANNOTATION)
        listing = SubElement(annotation, f"{{{ARM_NS}}}ExternalInputs", nsmap={"arm": ARM_NS})
        for input_name, address in system.inputs.items():
            SubElement(listing, f"{{{ARM_NS}}}Input", name=input_name, target=address)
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
        write_zip(tmp, path)
    return path


def read_ssd(directory):
    """The parsed SystemStructure.ssd of an extracted archive."""
    return etree.parse(str(Path(directory) / "SystemStructure.ssd"))


def external_inputs(ssd_tree):
    """The ``{name: "component.variable"}`` listed in the SSD's external-inputs annotation."""
    found = {}
    for element in ssd_tree.getroot().iter(f"{{{ARM_NS}}}Input"):
        found[element.get("name")] = element.get("target")
    return found


def parameter_set_names(source):
    """Names of the parameter sets bound in an SSP archive or folder (inline or as .ssv files)."""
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


def add_start_values(directory, parameter_set, start_values):
    """Merge ``start_values`` {(component, variable): value} into ``parameter_set`` of the SSD."""
    tree = read_ssd(directory)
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
                literal = start_value_literal(value, type_name, f"{component}.{variable}")
            except (TypeError, ValueError) as error:
                problems.append(str(error))
                continue
            if variable in existing:
                parameters.remove(existing[variable])
            parameter = SubElement(parameters, _ssv("Parameter"), name=variable)
            SubElement(parameter, _ssv(_SSC_TYPES[type_name]), value=literal)
    if problems:
        raise ExportError(problems)
    tree.write(str(Path(directory) / "SystemStructure.ssd"), encoding="UTF-8", xml_declaration=True,
               pretty_print=True)

"""cosim.export: the container FMU (fmpy) and the SSP (Ecos) against our Master.

Two tiny pythonfmu FMUs, built once per session, make a loop of the arm's shape:

* plant: x' = -a x + b u, y = x (u held over a step, integrated exactly; y does not depend on u at
  the same instant, declared in its ModelStructure);
* controller: u = sign (kp (v - y) + ki z), z' = v - y when ``integrate`` (y held over a step); u is
  computed whenever it is read, from the inputs set at that moment (direct feedthrough, like the
  PolePlacementController).

What is measured (h = 1 ms, 1 s, x0 = 0.5, v = 1): with the same exchange scheme the three engines
give the same trajectory bit for bit (max |difference| = 0.0, asserted <= 1e-12). The master is
strict Jacobi; the container is made so by ordering its connections (``scheme="jacobi"``) and by
starting the controller's y at the plant's x0 (``input_start_from``); Ecos is so by construction.

Recording differs: the master records right after the doSteps, before the exchange; fmpy and Ecos
after it. So the container's ``u`` output is mapped to ``plant.u`` (what the plant got, which is
what the master records as ``controller.u``), and ``controller.u`` is compared only between the
container and Ecos, which both read it after the exchange.

The real FMUs (theta20 = 30 deg, 10 deg step, 0.25 ms, 0.2 s): Master and the container agree bit
for bit (0.0). Ecos agrees with a container that re-reads ``controller.u`` after the exchange to
3e-15 rad, and differs from the master by 4.5e-7 rad (2 s: 4.3e-6 rad; linear extrapolation 1.7e-2
rad): the PolePlacementController feeds its K(s)u path with the last u read, and Ecos always reads
u once more after setting y (see cosim/export.py).
"""
import importlib.metadata
import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import fmpy
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

from cosim import export
from cosim.export import (
    ExportError,
    exchange_order,
    run_ssp_in_ecos,
    write_container_fmu,
    write_ssp,
)
from cosim.master import Component, Connection, Master, SystemDescription

try:  # ecospy loads its C++ library (and Debian's libtbb12) at import
    import ecospy  # noqa: F401

    ECOS_ERROR = None
except (ImportError, OSError) as error:  # pragma: no cover - CI installs ecospy
    ECOS_ERROR = f"{type(error).__name__}: {error}"

needs_ecos = pytest.mark.skipif(ECOS_ERROR is not None, reason=f"ecospy cannot be imported ({ECOS_ERROR})")

H = 1e-3
STOP = 1.0
V = 1.0
X0 = 0.5
PLANT = {"a": 1.0, "b": 2.0, "x0": X0}
CONTROLLER = {"kp": 3.0, "ki": 1.5, "sign": 1, "integrate": True}
RECORD = ["plant.y", "controller.u"]
# the container's u: what the plant got (read from its input, so the controller is not read again)
OUTPUTS = [("y", "plant.y"), ("u", "plant.u"), ("u_after", "controller.u")]
LINK = {"controller.y": "plant.x0"}
EXACT = 1e-12

PLANT_SOURCE = '''
import math
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real


class armcosim_export_test_plant(Fmi2Slave):
    """x' = -a x + b u, y = x; u held over a step, integrated exactly."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a = 1.0
        self.b = 1.0
        self.x0 = 0.0
        self.u = 0.0
        self._x = None
        for name in ("a", "b", "x0"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: self.x0 if self._x is None else self._x))

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        for unknown in root.iter("Unknown"):
            unknown.set("dependencies", "")  # y does not depend on u at the same instant
        return root

    def exit_initialization_mode(self):
        self._x = self.x0

    def do_step(self, current_time, step_size):
        e = math.exp(-self.a * step_size)
        self._x = e * self._x + (1.0 - e) * self.b / self.a * self.u
        return True
'''

CONTROLLER_SOURCE = '''
from pythonfmu import Boolean, Fmi2Slave, Fmi2Causality, Fmi2Variability, Integer, Real


class armcosim_export_test_controller(Fmi2Slave):
    """u = sign (kp (v - y) + ki z), z' = v - y; u computed when read (direct feedthrough)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.kp = 1.0
        self.ki = 0.0
        self.sign = 1
        self.integrate = True
        self.v = 0.0
        self.y = 0.0
        self.z = 0.0
        for name in ("kp", "ki"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Integer("sign", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Boolean("integrate", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Real("v", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.input))
        self.register_variable(Real("u", causality=Fmi2Causality.output,
                                    getter=lambda: self.sign * (self.kp * (self.v - self.y) + self.ki * self.z)))

    def exit_initialization_mode(self):
        self.z = 0.0

    def do_step(self, current_time, step_size):
        if self.integrate:
            self.z += step_size * (self.v - self.y)
        return True
'''


@pytest.fixture(scope="session")
def tiny_fmus(tmp_path_factory):
    """{"plant": path, "controller": path}: the two tiny FMUs, built once per session."""
    from pythonfmu import FmuBuilder

    folder = tmp_path_factory.mktemp("export_tiny_fmus")
    built = {}
    saved_path = list(sys.path)
    try:
        for role, module, source in (
            ("plant", "armcosim_export_test_plant", PLANT_SOURCE),
            ("controller", "armcosim_export_test_controller", CONTROLLER_SOURCE),
        ):
            script = folder / f"{module}.py"
            script.write_text(source)
            built[role] = folder / FmuBuilder.build_FMU(script, dest=folder).name
            sys.modules.pop(module, None)  # FMUs instantiated later import their bundled copy
    finally:
        sys.path[:] = saved_path
    return built


def tiny_system(fmus, order="plant_first", x0=X0):
    connections = [Connection("plant.y", "controller.y"), Connection("controller.u", "plant.u")]
    if order == "controller_first":
        connections.reverse()
    return SystemDescription(
        components=(
            Component("plant", fmus["plant"], dict(PLANT, x0=x0)),
            Component("controller", fmus["controller"], dict(CONTROLLER)),
        ),
        connections=tuple(connections),
        inputs={"v": "controller.v"},
    )


def run_master(system, stop=STOP, step=H):
    master = Master(system)
    try:
        return master.simulate(stop, step, step, lambda t: {"v": V}, RECORD)
    finally:
        master.free()


def run_container(system, path, step=H, stop=STOP, outputs=OUTPUTS, **options):
    options.setdefault("input_start_from", LINK)
    write_container_fmu(system, path, step, outputs, stop_time=stop, **options)
    return simulate_fmu(str(path), start_values={"v": V}, stop_time=stop, output_interval=step)


def run_ecos(system, path, step=H, stop=STOP, record=RECORD, **options):
    write_ssp(system, path)
    return run_ssp_in_ecos(path, step, stop, record, start_values={"v": V}, **options)


def on_common_times(a, b, step):
    """Rows of a and b at the same communication points (k = t / step)."""
    index_a = {int(round(t / step)): i for i, t in enumerate(a["time"])}
    rows_b = [i for i, t in enumerate(b["time"]) if int(round(t / step)) in index_a]
    rows_a = [index_a[int(round(b["time"][i] / step))] for i in rows_b]
    assert len(rows_b) >= 0.9 * min(len(a), len(b)), "the runs share too few communication points"
    return a[rows_a], b[rows_b]


def max_difference(a, b, names=("y",), step=H):
    a, b = on_common_times(a, b, step)
    return max(float(np.max(np.abs(a[name] - b[name]))) for name in names)


# ------------------------------------------------------------------------------------------ pins

def test_pinned_versions():
    assert fmpy.__version__ == export.FMPY_VERSION == "0.3.32", (
        "cosim.export works around fmpy 0.3.32's container FMU; re-check every workaround test below "
        "before changing the pin")


@needs_ecos
def test_pinned_ecospy_version():
    assert importlib.metadata.version("ecospy") == export.ECOSPY_VERSION == "0.7.2", (
        "cosim.export follows ecospy 0.7.2's SSP reader and stepping (see its module docstring); re-measure")


# ----------------------------------------------------------------------- fmpy container workarounds

def unzip(path, folder):
    with zipfile.ZipFile(path) as archive:
        archive.extractall(folder)
    return folder


def test_workaround_1_fmpy_still_writes_fmi2_type_names_in_connections(tiny_fmus, tmp_path):
    """fmpy's write_configuration writes "Real"; the runtime rejects it. Fails once either changes."""
    from fmpy.container_fmu import Configuration, write_configuration
    from fmpy.container_fmu.config import Component as ContainerComponent
    from fmpy.container_fmu.config import Connection as ContainerConnection
    from fmpy.model_description import CoSimulation, ModelDescription

    plant = read_model_description(str(tiny_fmus["plant"]))
    controller = read_model_description(str(tiny_fmus["controller"]))
    components = [ContainerComponent("plant", tiny_fmus["plant"], plant),
                  ContainerComponent("controller", tiny_fmus["controller"], controller)]
    by_name = {v.name: v for v in controller.modelVariables}
    configuration = Configuration(
        parallelDoStep=False,
        modelDescription=ModelDescription(fmiVersion="2.0", modelName="c", instantiationToken="{x}",
                                          coSimulation=CoSimulation(modelIdentifier="container_fmu",
                                                                    fixedInternalStepSize=H)),
        components=components,
        connections=[ContainerConnection(components[1], [by_name["u"]], components[0],
                                         [{v.name: v for v in plant.modelVariables}["u"]])],
        variableMappings={},
    )
    write_configuration(configuration, tmp_path / "container.json")
    written = json.loads((tmp_path / "container.json").read_text())
    assert [c["variableType"] for c in written["connections"]] == ["Real"], (
        "fmpy now writes the container runtime's type names itself: drop workaround 1 "
        "(cosim.export._mend_container_configuration)")

    # ... and the runtime still refuses "Real": put it back into a good container and instantiate
    good = write_container_fmu(tiny_system(tiny_fmus), tmp_path / "c.fmu", H, OUTPUTS)
    folder = unzip(good, tmp_path / "unmended")
    config_path = folder / "resources" / "container.json"
    config = json.loads(config_path.read_text())
    for connection in config["connections"]:
        connection["variableType"] = "Real"
    config_path.write_text(json.dumps(config))
    description = read_model_description(str(folder))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(folder),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="unmended")
    try:
        with pytest.raises(Exception, match="[Ii]nstantiate"):
            slave.instantiate()
    finally:
        slave.freeLibrary()


def test_workaround_2_value_reference_0_is_the_containers_time(tiny_fmus, tmp_path):
    """The runtime answers vr 0 with its time and vr k with config variable k - 1."""
    path = write_container_fmu(tiny_system(tiny_fmus), tmp_path / "c.fmu", H, OUTPUTS, input_start_from=LINK)
    folder = unzip(path, tmp_path / "c")
    description = read_model_description(str(folder))
    first = description.modelVariables[0]
    assert (first.name, first.valueReference, first.causality) == ("time", 0, "independent")
    references = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(folder),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="c")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.setReal([references["v"]], [V])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(0.0, 3 * H)
        names = ["y", "u", "u_after", "plant.x0"]
        time, *values = slave.getReal([0] + [references[n] for n in names])
        got = dict(zip(names, values))
        # strict Jacobi by hand: u_(k+1) is read before y_(k+1) reaches the controller
        kp, ki = CONTROLLER["kp"], CONTROLLER["ki"]
        e = math.exp(-PLANT["a"] * H)
        y, z = X0, 0.0
        u = kp * (V - y)  # the initial pass, with y starting at x0 (input_start_from)
        for _ in range(3):
            y_next = e * y + (1 - e) * PLANT["b"] / PLANT["a"] * u
            z += H * (V - y)
            u = kp * (V - y) + ki * z  # read right after the step, y not yet written
            y = y_next
        assert time == pytest.approx(3 * H, abs=1e-15), (
            "vr 0 no longer reads the container's time: the runtime changed its mapping; revisit workaround 2")
        assert got["plant.x0"] == X0
        assert got["y"] == pytest.approx(y, abs=1e-14)
        assert got["u"] == pytest.approx(u, abs=1e-14)
        assert got["u_after"] == pytest.approx(kp * (V - y) + ki * z, abs=1e-14)  # read after y was written
        slave.terminate()
    finally:
        slave.freeInstance()
        slave.freeLibrary()


def test_workaround_3_communication_steps_must_be_whole_multiples(tiny_fmus, tmp_path, capfd):
    """The runtime refuses a communication step that is not a whole multiple of fixedStepSize."""
    path = write_container_fmu(tiny_system(tiny_fmus), tmp_path / "c.fmu", H, OUTPUTS)
    folder = unzip(path, tmp_path / "c")
    description = read_model_description(str(folder))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(folder),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="c")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        with pytest.raises(Exception, match="fmi2DoStep"):
            slave.doStep(0.0, 1.5 * H)
        assert "must be an even multiple of fixedStepSize" in capfd.readouterr().out
        slave.doStep(0.0, 4 * H)  # a multiple runs
        assert slave.getReal([0])[0] == pytest.approx(4 * H, abs=1e-15)
    finally:
        slave.freeInstance()
        slave.freeLibrary()


# --------------------------------------------------------------------------- the generated files

def test_container_model_description_and_configuration(tiny_fmus, tmp_path):
    path = write_container_fmu(tiny_system(tiny_fmus), tmp_path / "ClosedLoop.fmu", H, OUTPUTS, stop_time=15.0,
                               input_start_from=LINK)
    assert fmpy.validation.validate_fmu(str(path)) == []
    description = read_model_description(str(path))
    variables = description.modelVariables
    assert [v.valueReference for v in variables] == list(range(len(variables)))
    causality = {v.name: v.causality for v in variables}
    assert causality["time"] == "independent" and causality["v"] == "input"
    assert causality["y"] == causality["u"] == "output"
    assert causality["plant.x0"] == causality["controller.sign"] == "parameter"
    starts = {v.name: v.start for v in variables}
    assert float(starts["plant.x0"]) == X0 and starts["controller.sign"] == "1"
    assert starts["controller.integrate"] in ("true", "1")
    experiment = description.defaultExperiment
    assert (float(experiment.startTime), float(experiment.stopTime), float(experiment.stepSize)) == (0.0, 15.0, H)
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
        config = json.loads(archive.read("resources/container.json"))
    assert "resources/plant/modelDescription.xml" in names and "resources/controller/modelDescription.xml" in names
    assert config["fixedStepSize"] == H
    assert [c["name"] for c in config["components"]] == ["plant", "controller"]
    assert {c["variableType"] for c in config["connections"]} == {"Float64"}
    # config variable k - 1 is model variable k (vr 0 = time is the runtime's own)
    assert len(config["variables"]) == len(variables) - 1
    inner = {name: {v.name: v.valueReference for v in read_model_description(str(tiny_fmus[name])).modelVariables}
             for name in ("plant", "controller")}
    expected = {"v": [[1, inner["controller"]["v"]]], "y": [[0, inner["plant"]["y"]]], "u": [[0, inner["plant"]["u"]]],
                "u_after": [[1, inner["controller"]["u"]]],
                # input_start_from: setting plant.x0 also sets the controller's y
                "plant.x0": [[0, inner["plant"]["x0"]], [1, inner["controller"]["y"]]]}
    mapped = {variable.name: entry["mappings"] for variable, entry in zip(variables[1:], config["variables"])}
    assert {name: mapped[name] for name in expected} == expected
    types = {v.name: e["variableType"] for v, e in zip(variables[1:], config["variables"])}
    assert (types["plant.x0"], types["controller.sign"], types["controller.integrate"]) == ("Float64", "Int32", "Boolean")
    # strict Jacobi: the controller's u is read (and passed on) before the plant's y is written into it
    assert [(c["srcComponent"], c["dstComponent"]) for c in config["connections"]] == [(1, 0), (0, 1)]


def test_container_is_reproducible(tiny_fmus, tmp_path):
    system = tiny_system(tiny_fmus)
    first = write_container_fmu(system, tmp_path / "a.fmu", H, OUTPUTS).read_bytes()
    assert write_container_fmu(system, tmp_path / "b.fmu", H, OUTPUTS).read_bytes() == first


def test_exchange_orders(tiny_fmus):
    system = tiny_system(tiny_fmus)
    # strict Jacobi: read the feedthrough output u before y is written into the controller
    assert exchange_order(system) == [("controller", "plant", [("u", "u")]), ("plant", "controller", [("y", "y")])]
    assert exchange_order(system, "sequential") == [("plant", "controller", [("y", "y")]),
                                                    ("controller", "plant", [("u", "u")])]
    # the plant's y does not depend on u: listed controller first, nothing moves
    assert exchange_order(tiny_system(tiny_fmus, "controller_first")) == exchange_order(system)


def ssd_of(path):
    from lxml import etree

    with zipfile.ZipFile(path) as archive:
        raw = archive.read("SystemStructure.ssd")
        names = archive.namelist()
    return raw, etree.fromstring(raw), names


def test_ssd_xml(tiny_fmus, tmp_path):
    from lxml import etree

    path = write_ssp(tiny_system(tiny_fmus), tmp_path / "s.ssp")
    raw, root, names = ssd_of(path)
    assert sorted(names) == ["SystemStructure.ssd", "resources/controller.fmu", "resources/plant.fmu"]
    # Ecos 0.7.2 matches the element names literally, prefixes included, and wants version 1.0
    assert b"<ssd:SystemStructureDescription" in raw and b'version="1.0"' in raw
    assert root.nsmap == {"ssd": export.SSD_NS, "ssc": export.SSC_NS, "ssv": export.SSV_NS}
    schema_dir = Path(fmpy.__file__).parent / "ssp" / "schema"
    etree.XMLSchema(etree.parse(str(schema_dir / "SystemStructureDescription.xsd"))).assertValid(root)
    ssv_schema = etree.XMLSchema(etree.parse(str(schema_dir / "SystemStructureParameterValues.xsd")))
    ns = {"ssd": export.SSD_NS, "ssc": export.SSC_NS, "ssv": export.SSV_NS}
    components = root.findall(".//ssd:Component", ns)
    assert [(c.get("name"), c.get("source")) for c in components] == [
        ("plant", "resources/plant.fmu"), ("controller", "resources/controller.fmu")]
    for connector in root.iterfind(".//ssd:Connector", ns):
        children = [etree.QName(child).localname for child in connector]
        assert len(children) == 1 and children[0] in ("Real", "Integer", "Boolean", "String"), connector.get("name")
        assert etree.QName(connector[0]).namespace == export.SSC_NS
    kinds = {(c.getparent().getparent().get("name"), c.get("name")): c.get("kind")
             for c in root.iterfind(".//ssd:Connector", ns)}
    assert kinds[("plant", "u")] == "input" and kinds[("plant", "y")] == "output"
    assert kinds[("controller", "sign")] == "parameter"
    assert [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
            for c in root.iterfind(".//ssd:Connection", ns)] == [
        ("plant", "y", "controller", "y"), ("controller", "u", "plant", "u")]
    values = {}
    for component in components:
        sets = component.findall(".//ssv:ParameterSet", ns)
        assert [s.get("name") for s in sets] == ["closed_loop"]
        ssv_schema.assertValid(sets[0])
        for parameter in sets[0].iterfind(".//ssv:Parameter", ns):
            (typed,) = list(parameter)
            values[(component.get("name"), parameter.get("name"))] = (etree.QName(typed).localname, typed.get("value"))
    assert values == {
        ("plant", "a"): ("Real", "1.0"), ("plant", "b"): ("Real", "2.0"), ("plant", "x0"): ("Real", "0.5"),
        ("controller", "kp"): ("Real", "3.0"), ("controller", "ki"): ("Real", "1.5"),
        ("controller", "sign"): ("Integer", "1"), ("controller", "integrate"): ("Boolean", "true"),
    }
    (listed,) = root.iterfind(f".//{{{export._ARM_NS}}}Input")
    assert (listed.get("name"), listed.get("target")) == ("v", "controller.v")


def test_export_reports_every_problem(tiny_fmus, tmp_path):
    bad = SystemDescription(
        components=(Component("plant", tiny_fmus["plant"], {"nope": 1.0}),
                    Component("controller", tiny_fmus["controller"], {"sign": 1.5})),
        connections=(Connection("plant.y", "controller.w"), Connection("controller.u", "plant.y")),
        inputs={"v": "controller.v"},
    )
    with pytest.raises(ExportError) as raised:
        write_container_fmu(bad, tmp_path / "c.fmu", -1.0, OUTPUTS)
    message = str(raised.value)
    for fragment in ("step_size", "controller has no variable 'w'", "not input", "plant.nope", "whole number"):
        assert fragment in message
    with pytest.raises(ExportError, match="no component 'arm'"):
        write_ssp(SystemDescription(components=tiny_system(tiny_fmus).components,
                                    connections=(Connection("arm.y", "controller.y"),)), tmp_path / "s.ssp")


def test_jacobi_order_refuses_a_loop_through_feedthrough_only(tiny_fmus, tmp_path):
    loop = SystemDescription(
        components=(Component("c1", tiny_fmus["controller"]), Component("c2", tiny_fmus["controller"])),
        connections=(Connection("c1.u", "c2.y"), Connection("c2.u", "c1.y")),
    )
    with pytest.raises(ExportError, match="no strict Jacobi order"):
        exchange_order(loop, "jacobi")
    assert len(exchange_order(loop, "sequential")) == 2  # the listed order is always defined


# ----------------------------------------------------------------------------- the three engines

def test_master_and_container_agree_bit_for_bit(tiny_fmus, tmp_path):
    system = tiny_system(tiny_fmus)
    master = run_master(system)
    container = run_container(system, tmp_path / "c.fmu")
    assert len(container) == len(master) == round(STOP / H) + 1
    assert max_difference(master, container, ("y", "u")) <= EXACT  # measured 0.0


def test_container_scheme_and_start_matter(tiny_fmus, tmp_path):
    system = tiny_system(tiny_fmus)
    master = run_master(system)
    # connection by connection as listed (plant first): the controller reads the new y, Gauss-Seidel
    sequential = run_container(system, tmp_path / "s.fmu", scheme="sequential")
    assert max_difference(master, sequential) > 1e-4
    # without the link, the one initial pass reads u with the controller's start value y = 0
    # instead of y(0) = x0: the first step differs, exactly as predicted
    unlinked = run_container(system, tmp_path / "u.fmu", input_start_from=None)
    e = math.exp(-PLANT["a"] * H)
    gain = (1 - e) * PLANT["b"] / PLANT["a"] * CONTROLLER["kp"]
    assert unlinked["y"][1] == pytest.approx(e * X0 + gain * V, abs=1e-15)
    assert master["y"][1] == pytest.approx(e * X0 + gain * (V - X0), abs=1e-15)


def test_fmpy_cli_runs_the_container_with_no_further_arguments(tiny_fmus, tmp_path):
    """``fmpy simulate ClosedLoop.fmu --start-values v 1 --stop-time 2``: DefaultExperiment only."""
    system = tiny_system(tiny_fmus)
    path = write_container_fmu(system, tmp_path / "ClosedLoop.fmu", H, OUTPUTS, input_start_from=LINK)
    out = tmp_path / "out.csv"
    subprocess.run(
        [sys.executable, "-c", "import sys; from fmpy.cli import main; sys.argv[0] = 'fmpy'; main()",
         "simulate", str(path), "--start-values", "v", str(V), "--stop-time", "2", "--output-file", str(out)],
        check=True, capture_output=True, timeout=120,
    )
    cli = fmpy.util.read_csv(str(out))
    assert cli["time"][-1] == pytest.approx(2.0)
    assert np.all(np.diff(cli["time"]) == pytest.approx(2 * H))  # fmpy picks 2 h (<= 1000 outputs)
    master = run_master(system, stop=2.0)
    assert max_difference(master, cli, ("y", "u")) <= EXACT


@needs_ecos
def test_ecos_is_strict_jacobi_whatever_the_connection_order(tiny_fmus, tmp_path):
    """Ecos reads every output right after that FMU's doStep, before any input is written."""
    plant_first = run_ecos(tiny_system(tiny_fmus), tmp_path / "a.ssp")
    controller_first = run_ecos(tiny_system(tiny_fmus, "controller_first"), tmp_path / "b.ssp")
    assert len(plant_first) == round(STOP / H) + 1
    assert max_difference(plant_first, controller_first, ("y", "u")) <= EXACT
    assert max_difference(run_master(tiny_system(tiny_fmus)), plant_first) <= EXACT  # measured 0.0
    assert max_difference(run_master(tiny_system(tiny_fmus, "controller_first")), plant_first) <= EXACT


@needs_ecos
def test_container_and_ecos_agree_on_what_they_record(tiny_fmus, tmp_path):
    system = tiny_system(tiny_fmus)
    ecos = run_ecos(system, tmp_path / "s.ssp", record=["plant.y", "controller.u", "plant.u"])
    container = run_container(system, tmp_path / "c.fmu")
    ecos = ecos.astype([("time", float), ("y", float), ("u_after", float), ("u", float)])
    assert max_difference(ecos, container, ("y", "u", "u_after")) <= EXACT  # measured 0.0


@needs_ecos
def test_all_three_agree_for_a_consistent_start_without_links(tiny_fmus, tmp_path):
    system = tiny_system(tiny_fmus, "controller_first", x0=0.0)
    master = run_master(system)
    container = run_container(system, tmp_path / "c.fmu", input_start_from=None)
    ecos = run_ecos(system, tmp_path / "s.ssp")
    assert max_difference(master, container, ("y", "u")) <= EXACT
    assert max_difference(master, ecos) <= EXACT
    assert np.allclose(ecos["time"], master["time"], rtol=0, atol=1e-12)


@needs_ecos
def test_ecos_applies_the_parameter_set_only_when_asked(tiny_fmus, tmp_path):
    path = write_ssp(tiny_system(tiny_fmus), tmp_path / "s.ssp")
    asked = run_ssp_in_ecos(path, H, 10 * H, RECORD, start_values={"v": V})
    not_asked = run_ssp_in_ecos(path, H, 10 * H, RECORD, parameter_set=None, start_values={"v": V})
    assert asked["y"][0] == X0
    assert not_asked["y"][0] == 0.0  # the FMU's own x0


@needs_ecos
def test_run_ssp_in_ecos_records_at_an_interval_with_the_masters_field_names(tiny_fmus, tmp_path):
    path = write_ssp(tiny_system(tiny_fmus), tmp_path / "s.ssp")
    every_step = run_ssp_in_ecos(path, H, 0.1, ["plant::y", "controller.u", "controller.y"], start_values={"v": V})
    sparse = run_ssp_in_ecos(path, H, 0.1, ["plant::y", "controller.u", "controller.y"], start_values={"v": V},
                             output_interval=10 * H)
    assert sparse.dtype.names == every_step.dtype.names == ("time", "plant_y", "u", "controller_y")
    assert len(sparse) == 11 and sparse["time"][-1] == pytest.approx(0.1)
    assert np.array_equal(sparse["plant_y"], every_step["plant_y"][::10])
    with pytest.raises(ValueError, match="whole multiple"):
        run_ssp_in_ecos(path, H, 0.1, ["plant::y"], output_interval=1.5 * H)
    with pytest.raises(ExportError, match="nope"):
        run_ssp_in_ecos(path, H, 0.1, ["plant::y"], start_values={"plant.nope": 1.0})
    with pytest.raises(ExportError, match="no parameter set 'closed_lop'"):
        run_ssp_in_ecos(path, H, 0.1, ["plant::y"], parameter_set="closed_lop")


# ------------------------------------------------------------------------------ the real FMUs

@needs_ecos
def test_the_arm_loop_in_the_three_engines(fmu_paths, tmp_path):
    """Real FMUs, 10 deg step at theta20 = 30 deg, h = 0.25 ms, 0.2 s (default coupling)."""
    from cosim.experiments import closed_loop_description

    h, stop = 2.5e-4, 0.2
    theta0 = (0.0, math.radians(30.0))
    system = closed_loop_description(fmu_paths["PlanarArm"], fmu_paths["PolePlacementController"], theta0)
    commands = {"v1": theta0[0] + math.radians(10.0), "v2": theta0[1] + math.radians(10.0)}
    names = ("theta1", "theta2", "u1", "u2")
    master = Master(system)
    try:
        by_master = master.simulate(stop, h, h, lambda t: commands,
                                    ["plant.theta1", "plant.theta2", "controller.u1", "controller.u2"])
    finally:
        master.free()

    def container(path, outputs):
        write_container_fmu(system, path, h, outputs, input_start_from=export.CLOSED_LOOP_INPUT_START)
        return simulate_fmu(str(path), start_values=commands, stop_time=stop, output_interval=h)

    thetas = [("theta1", "plant.theta1"), ("theta2", "plant.theta2")]
    by_container = container(tmp_path / "c.fmu", thetas + [("u1", "plant.u1"), ("u2", "plant.u2")])
    assert max_difference(by_master, by_container, names, h) <= EXACT  # measured 0.0
    write_ssp(system, tmp_path / "s.ssp")
    by_ecos = run_ssp_in_ecos(tmp_path / "s.ssp", h, stop, ["plant.theta1", "plant.theta2", "controller.u1",
                                                            "controller.u2"], start_values=commands)
    rereading = container(tmp_path / "r.fmu", thetas + [("u1", "controller.u1"), ("u2", "controller.u2")])
    assert max_difference(rereading, by_ecos, names, h) <= EXACT
    # The controller feeds its K(s)u path with the first u read at a communication point, so the
    # u Ecos re-reads after setting y does not disturb it: Ecos reproduces our master.
    assert max_difference(by_master, by_ecos, ("theta1", "theta2"), h) <= 1e-12

"""cosim.fmi.container: FMPy's container FMU of a system, against our Master.

The tiny loop (tests/cosim/fmi/tiny_loop.py; h = 1 ms, 1 s, x0 = 0.5, v = 1): with the same exchange
scheme the container gives the master's trajectory bit for bit (max |difference| = 0.0, asserted
<= 1e-12). The master is strict Jacobi; the container is made so by ordering its connections
(``scheme="jacobi"``) and by starting the controller's y at the plant's x0 (``input_start_from``).
The master records right after the doSteps, before the exchange; fmpy after it, so the container's
``u`` output is mapped to ``plant.u`` (what the plant got, which is what the master records as
``controller.u``).
"""
import math
import json
import subprocess
import sys
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.errors import ExportError
from cosim.fmi import container as container_module
from cosim.fmi.container import exchange_order, write_container_fmu
from cosim.fmi.ssp import write_ssp
from cosim.fmi.system import Component, Connection, SystemDescription

from .tiny_loop import (
    CONTROLLER, EXACT, H, LINK, OUTPUTS, PLANT, STOP, V, X0, max_difference, run_container, run_master, tiny_system,
)

# ------------------------------------------------------------------------------------------ pins

def test_pinned_versions():
    assert fmpy.__version__ == container_module.FMPY_VERSION == "0.3.32", (
        "cosim.fmi.container works around fmpy 0.3.32's container FMU; re-check every workaround test below "
        "before changing the pin")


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
        "(cosim.fmi.container._mend_container_configuration)")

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

# ------------------------------------------------------------------------- against the master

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

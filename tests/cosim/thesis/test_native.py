"""DigitalPolePlacementControllerC.fmu (``armcosim export-c``): valid, the Python twin's outputs to
1e-12, and the same loop, with PlanarArm and with PlanarArmC, in our master, fmpy's container, Ecos,
libcosim and fmucontainer; ClosedLoopC.fmu (the native pair in fmpy's container) under ``fmpy simulate``."""
import math
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from cosim.fmi.adapter import FmuInstance
from cosim.fmi.container import write_container_fmu
from cosim.fmi.engines import run_ssp
from cosim.fmi.ssp import write_ssp
from cosim.thesis.experiments import closed_loop_description, controller_kind, simulate_closed_loop
from cosim.thesis.native import export_c_controller
from cosim.thesis.signals import StepCommand

from .test_other_tools import deviation_deg, fmucontainer

T = 1e-3
THETA_EQ = (0.0, math.radians(30.0))
STEP = math.radians(10.0)


@pytest.fixture(scope="module")
def c_controller(tmp_path_factory):
    out = tmp_path_factory.mktemp("native")
    completed = subprocess.run(
        [sys.executable, "-m", "cosim", "export-c", "--theta1", "0", "--theta2", "30", "--sample-period", str(T),
         "--out", str(out)], capture_output=True, text=True, check=False)
    assert completed.returncode == 0, completed.stderr
    return out / "DigitalPolePlacementControllerC.fmu"


def test_fmpy_and_fmutool_find_nothing(c_controller):
    completed = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(c_controller)],
                               capture_output=True, text=True, check=False)
    assert completed.returncode == 0 and "No problems found" in completed.stdout, completed.stdout + completed.stderr
    completed = subprocess.run(
        [sys.executable, "-c", "import sys; from fmu_manipulation_toolbox.cli.fmutool import fmutool; sys.exit(fmutool())",
         "-input", str(c_controller), "-check"], capture_output=True, text=True, check=False)
    report = completed.stdout + completed.stderr
    assert completed.returncode == 0, report
    assert "ERROR" not in report and "WARNING" not in report, report
    assert "No semantic error" in report, report


def test_the_description_names_the_design(c_controller):
    md = read_model_description(str(c_controller))
    assert md.coSimulation.modelIdentifier == "DigitalPolePlacementControllerC"
    assert "T = 0.001 s" in md.description and "-900" in md.description
    # the delta redesign places 2 m = 4 delay observer poles (deadbeat by default), beside the s-plane ones
    assert "and 4 delay observer poles at z = 0, 0, 0, 0." in md.description
    assert float(md.defaultExperiment.stepSize) == T
    assert controller_kind(c_controller) == "fixed"


@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_an_emulations_description_claims_no_delay_observer_poles(method, tmp_path):
    # an emulation discretises the continuous compensator: its poles are e^(sT) of the s-plane design, no more
    path = export_c_controller(tmp_path, THETA_EQ, T, method=method, platforms=["linux64"])
    description = read_model_description(str(path)).description
    assert f"the {method} design" in description and "roots of |Q| -0.5, -1, -1.1, -1.5." in description
    assert "delay observer" not in description


def _drive(path, start_values, inputs, steps):
    """Outputs u after every step of an FMU driven with the same input sequence."""
    unit = FmuInstance("controller", path)
    try:
        unit.instantiate()
        unit.setup_experiment(0.0, None)
        for name, value in start_values.items():
            unit.set_start_value(name, value)
        unit.enter_initialization_mode()
        given = unit.real_accessor(["v1", "v2", "y1", "y2"])
        outputs = unit.real_accessor(["u1", "u2"])
        given.values[:] = list(inputs[0])
        unit.set_reals(given)
        out = [tuple(unit.get_reals(outputs))]
        unit.exit_initialization_mode()
        time = 0.0
        for row, h in zip(inputs[1:], steps):
            given.values[:] = list(row)
            unit.set_reals(given)
            unit.do_step(time, h)
            time += h
            out.append(tuple(unit.get_reals(outputs)))
        unit.terminate()
    finally:
        unit.free()
    return np.array(out)


@pytest.mark.parametrize("substeps", [1, 4])
def test_outputs_equal_the_python_fmus(fmu_paths, c_controller, substeps):
    rng = np.random.default_rng(substeps)
    count = 400 * substeps
    inputs = np.column_stack([
        THETA_EQ[0] + STEP + 0.01 * rng.standard_normal(count + 1), THETA_EQ[1] + STEP + 0.01 * rng.standard_normal(count + 1),
        THETA_EQ[0] + 0.1 * rng.standard_normal(count + 1), THETA_EQ[1] + 0.1 * rng.standard_normal(count + 1),
    ])
    steps = [T / substeps] * count
    native = _drive(c_controller, {}, inputs, steps)
    python = _drive(fmu_paths["DigitalPolePlacementController"],
                    {"theta1_eq": THETA_EQ[0], "theta2_eq": THETA_EQ[1], "sample_period": T}, inputs, steps)
    assert np.max(np.abs(python)) > 0.01  # the inputs move the controller
    np.testing.assert_allclose(native, python, rtol=1e-12, atol=1e-12 * np.max(np.abs(python)))


@pytest.fixture(scope="module", params=["PlanarArm", "PlanarArmC"])
def loop(request, fmu_paths, native_fmu_paths, c_controller):
    """The native controller's loop with the pythonfmu arm and with the native one (PlanarArmC)."""
    plant = {**fmu_paths, **native_fmu_paths}[request.param]
    system = closed_loop_description(plant, c_controller, THETA_EQ)
    command = StepCommand(THETA_EQ, (STEP, STEP))
    ours = simulate_closed_loop(system, command, 2.0, comm_step=T, output_interval=1e-2, commands_at="start")
    return system, ours


def test_in_our_master_it_is_the_python_twins_loop(fmu_paths, loop):
    """Both arms (PlanarArmC does PlanarArm's arithmetic) with the native controller: the loop of the
    pythonfmu pair, to 1e-9 deg (the controllers agree to 1e-12 relative)."""
    system, ours = loop
    twin = closed_loop_description(fmu_paths["PlanarArm"], fmu_paths["DigitalPolePlacementController"], THETA_EQ,
                                   sample_period=T)
    python = simulate_closed_loop(twin, StepCommand(THETA_EQ, (STEP, STEP)), 2.0, comm_step=T, output_interval=1e-2,
                                  commands_at="start")
    assert deviation_deg(ours, python) < 1e-9


def test_the_cli_runs_any_controller_fmu(fmu_paths, c_controller, loop, tmp_path):
    out = tmp_path / "run.csv"
    completed = subprocess.run(
        [sys.executable, "-m", "cosim", "simulate", "--controller", str(c_controller), "--theta2", "30", "--step", "10",
         "--stop-time", "1", "--out", str(out), "--fmu-dir", str(fmu_paths["PlanarArm"].parent),
         "--plant", str(loop[0].component("plant").fmu)],
        capture_output=True, text=True, check=False)
    assert completed.returncode == 0, completed.stderr
    assert "sampled every 0.001 s" in completed.stdout
    result = np.genfromtxt(out, delimiter=",", names=True)
    assert result["time"][-1] == pytest.approx(1.0)
    assert deviation_deg(result, loop[1]) < 1e-9  # the loop of our master, a constant command


def test_in_fmpys_container(loop, tmp_path):
    system, ours = loop
    path = write_container_fmu(system, tmp_path / "c.fmu", T, [("theta1", "plant.theta1"), ("theta2", "plant.theta2")],
                               input_start_from={"controller.y1": "plant.theta1_0", "controller.y2": "plant.theta2_0"})
    result = simulate_fmu(str(path), start_values={"v1": THETA_EQ[0] + STEP, "v2": THETA_EQ[1] + STEP}, stop_time=2.0,
                          output_interval=1e-2)
    assert deviation_deg(result, ours) < 1e-9


@pytest.mark.parametrize("engine", ["ecos", "libcosim"])
def test_in_the_ssp_engines(loop, tmp_path, engine):
    pytest.importorskip({"ecos": "ecospy", "libcosim": "libcosimpy"}[engine])
    system, ours = loop
    path = write_ssp(system, tmp_path / "native.ssp")
    result = run_ssp(path, engine, T, 2.0, ["plant.theta1", "plant.theta2"],
                     start_values={"v1": THETA_EQ[0] + STEP, "v2": THETA_EQ[1] + STEP}, output_interval=1e-2)
    assert deviation_deg(result, ours) < 1e-9


def test_in_another_tools_container(loop, tmp_path):
    """fmu_manipulation_toolbox's fmucontainer (Jacobi, held inputs) at the sample period."""
    system, ours = loop
    plant = system.component("plant")
    plant_values = tuple((plant.fmu.name, name, value) for name, value in plant.start_values.items())
    loop_fmu = fmucontainer((plant.fmu, system.component("controller").fmu), tmp_path, T, plant_values)
    result = simulate_fmu(str(loop_fmu), start_values={"v1": THETA_EQ[0] + STEP, "v2": THETA_EQ[1] + STEP},
                          stop_time=2.0, output_interval=1e-2)
    assert deviation_deg(result, ours) < 1e-9


# ------------------------------------------------------------------------------ ClosedLoopC.fmu

V10 = math.radians(10.0)


def _binaries(archive):
    return [name for name in archive.namelist() if name.endswith((".so", ".dll", ".dylib"))]


def test_closed_loop_c_has_nothing_of_python_and_every_platform(native_fmu_paths):
    with zipfile.ZipFile(native_fmu_paths["ClosedLoopC"]) as archive:
        names = archive.namelist()
        assert not [n for n in names if n.endswith((".py", ".pyc", ".pyd")) or "__pycache__" in n]
        for library in _binaries(archive):
            data = archive.read(library)
            assert b"libpython" not in data and b"Py_Initialize" not in data and b"PyInit_" not in data, library
    for folder in ("", "resources/plant/", "resources/controller/"):
        platforms = {n.split("/")[-2] for n in names if n.startswith(folder + "binaries/")}
        assert platforms == {"linux64", "win64", "darwin64"}, folder
    md = read_model_description(str(native_fmu_paths["ClosedLoopC"]))
    assert [v.name for v in md.modelVariables if v.causality == "input"] == ["v1", "v2"]
    assert float(md.defaultExperiment.stepSize) == 1e-3  # the container's fixed step: T


@pytest.fixture(scope="module")
def closed_loop_c_run(native_fmu_paths, tmp_path_factory):
    """``fmpy simulate ClosedLoopC.fmu`` with a 10 deg step of both joints, 15 s, as a user types it."""
    out = tmp_path_factory.mktemp("closed_loop_c") / "run.csv"
    completed = subprocess.run(
        [sys.executable, "-m", "fmpy", "simulate", str(native_fmu_paths["ClosedLoopC"]), "--start-values", "v1",
         repr(V10), "v2", repr(V10), "--output-interval", "0.01", "--output-file", str(out)],
        capture_output=True, text=True, check=False)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    return np.genfromtxt(out, delimiter=",", names=True)


def test_closed_loop_c_follows_the_continuous_design(closed_loop_c_run):
    """Within 0.1 deg of the continuous thesis design's monolithic loop (the digital design's aim)."""
    from cosim.analysis.reference import simulate_reference

    reference = simulate_reference((0.0, 0.0), StepCommand((0.0, 0.0), (V10, V10)), 15.0, 1e-2, plant="nonlinear")
    assert closed_loop_c_run["time"][-1] == pytest.approx(15.0)
    assert deviation_deg(closed_loop_c_run, reference) < 0.1


def test_closed_loop_c_is_armcosim_simulates_digital_loop(closed_loop_c_run, fmu_paths, tmp_path):
    """``armcosim simulate --controller digital --sample-period 0.001`` (the pythonfmu pair in our
    master) and ClosedLoopC (the native pair in fmpy's container): the same loop, to 1e-6 deg."""
    out = tmp_path / "run.csv"
    completed = subprocess.run(
        [sys.executable, "-m", "cosim", "simulate", "--controller", "digital", "--sample-period", "0.001", "--step",
         "10", "--out", str(out), "--fmu-dir", str(fmu_paths["PlanarArm"].parent)],
        capture_output=True, text=True, check=False)
    assert completed.returncode == 0, completed.stderr
    ours = np.genfromtxt(out, delimiter=",", names=True)
    assert deviation_deg(closed_loop_c_run, ours) < 1e-6

"""ClosedLoop.fmu (fmpy's container) and ClosedLoop.ssp (ecospy): the 10 deg step of Figure V.1
against the monolithic loop, and against our master at the same communication step."""
import math
import subprocess
import sys

import numpy as np
import pytest

from cosim.experiments import CLOSED_LOOP_STEP, closed_loop_description, simulate_closed_loop
from cosim.reference import simulate_reference
from cosim.signals import StepCommand

V = 0.1745  # rad, as on the command line of the issue (10.0 deg is 0.17453)
STOP = 15.0


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("build")
    completed = subprocess.run([sys.executable, "-m", "cosim", "build", "--out", str(out)],
                               capture_output=True, text=True, check=False)
    assert completed.returncode == 0, completed.stderr
    for name in ("PlanarArm.fmu", "PlanarArmLinear.fmu", "PolePlacementController.fmu", "ClosedLoop.fmu", "ClosedLoop.ssp"):
        assert (out / name).is_file(), name
    return out


@pytest.fixture(scope="module")
def reference():
    command = StepCommand((0.0, 0.0), (V, V))
    return simulate_reference((0.0, 0.0), command, STOP, 1e-2, plant="nonlinear")


@pytest.fixture(scope="module")
def master_result(built):
    def run(step):
        system = closed_loop_description(built / "PlanarArm.fmu", built / "PolePlacementController.fmu", (0.0, 0.0))
        return simulate_closed_loop(system, StepCommand((0.0, 0.0), (V, V)), STOP, comm_step=step,
                                    output_interval=1e-2, commands_at="start")
    return run


def _deviation_deg(result, reference):
    worst = 0.0
    for joint in ("theta1", "theta2"):
        values = np.interp(reference["time"], result["time"], result[joint])
        worst = max(worst, float(np.max(np.abs(values - reference[joint]))))
    return math.degrees(worst)


def test_fmpy_simulate_of_the_closed_loop_fmu(built, reference, master_result, tmp_path):
    out = tmp_path / "closed_loop.csv"
    completed = subprocess.run(
        [sys.executable, "-m", "fmpy", "simulate", str(built / "ClosedLoop.fmu"), "--start-values", "v1", str(V),
         "v2", str(V), "--stop-time", str(STOP), "--output-interval", "0.01", "--output-file", str(out)],
        capture_output=True, text=True, check=False,
    )
    assert completed.returncode == 0, completed.stderr
    result = np.genfromtxt(out, delimiter=",", names=True, deletechars="")
    for name in ("theta1", "theta2", "tau1", "tau2", "u1", "u2"):
        assert name in result.dtype.names
    assert _deviation_deg(result, reference) < 2e-3
    ours = master_result(CLOSED_LOOP_STEP)
    assert _deviation_deg(result, ours) < 1e-6


def test_ecos_runs_the_ssp_as_our_master_does(built, reference, master_result):
    pytest.importorskip("ecospy", reason="ecospy (the second FMI engine) is not installed")
    from cosim.export import run_ssp_in_ecos

    step = 1e-4
    result = run_ssp_in_ecos(built / "ClosedLoop.ssp", step, STOP, ["plant.theta1", "plant.theta2"],
                             start_values={"v1": V, "v2": V}, output_interval=1e-2)
    assert _deviation_deg(result, reference) < 5e-3
    assert _deviation_deg(result, master_result(step)) < 1e-6

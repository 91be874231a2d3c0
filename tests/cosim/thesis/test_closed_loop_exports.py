"""ClosedLoop.fmu (fmpy's container) and ClosedLoop.ssp (Ecos, libcosim): the 10 deg step of
Figure V.1 and the ramp of Figure V.15 against the monolithic loop, and against our master at the same
communication step."""
import math
import subprocess
import sys

import numpy as np
import pytest

from cosim.analysis.reference import simulate_reference
from cosim.fmi.engines import run_ssp
from cosim.thesis.experiments import CLOSED_LOOP_STEP, closed_loop_description, simulate_closed_loop
from cosim.thesis.signals import THESIS_RAMP_TIME, RampCommand, StepCommand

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
    """Largest |theta difference| [deg] at the reference's times within the result's time span."""
    inside = (reference["time"] >= result["time"][0] - 1e-12) & (reference["time"] <= result["time"][-1] + 1e-12)
    worst = 0.0
    for joint in ("theta1", "theta2"):
        values = np.interp(reference["time"][inside], result["time"], result[joint])
        worst = max(worst, float(np.max(np.abs(values - reference[joint][inside]))))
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


ENGINE_STOP = 4.0  # s: the transient is over by 3 s; Ecos' listener costs ~2 s per simulated second


@pytest.mark.parametrize("engine, step", [("ecos", 1e-4), ("libcosim", 2.5e-4)])
def test_the_ssp_engines_run_the_ssp_as_our_master_does(built, reference, master_result, engine, step):
    result = run_ssp(built / "ClosedLoop.ssp", engine, step, ENGINE_STOP, ["plant.theta1", "plant.theta2"],
                     start_values={"v1": V, "v2": V}, output_interval=1e-2)
    window = reference[reference["time"] <= ENGINE_STOP]
    assert _deviation_deg(result, window) < 5e-3  # measured 5.3e-5 (Ecos, 0.1 ms), 8e-5 (libcosim, 0.25 ms)
    ours = master_result(step)
    assert _deviation_deg(result, ours[ours["time"] <= ENGINE_STOP]) < 1e-6


def test_time_varying_commands_through_fmpy_simulate(built, tmp_path):
    """The documented way (README, ClosedLoop.fmu's description): --input-file with the commands and
    --output-interval equal to the container's step, so that fmpy sets them at every step (its
    default output interval for 5 s is 8 ms, and it holds the inputs that long: 0.24 deg off)."""
    ramp = RampCommand((0.0, 0.0), (math.radians(50.0),) * 2, THESIS_RAMP_TIME)
    stop = 5.0
    commands = tmp_path / "ramp.csv"
    times = np.array([0.0, THESIS_RAMP_TIME, stop])
    values = ramp(times)
    rows = zip(times.tolist(), values[0].tolist(), values[1].tolist())
    commands.write_text("time,v1,v2\n" + "".join(f"{t!r},{a!r},{b!r}\n" for t, a, b in rows))
    out = tmp_path / "ramp_out.csv"
    completed = subprocess.run(
        [sys.executable, "-m", "fmpy", "simulate", str(built / "ClosedLoop.fmu"), "--input-file", str(commands),
         "--output-interval", str(CLOSED_LOOP_STEP), "--stop-time", str(stop), "--output-file", str(out)],
        capture_output=True, text=True, check=False,
    )
    assert completed.returncode == 0, completed.stderr
    result = np.genfromtxt(out, delimiter=",", names=True, deletechars="")
    assert np.allclose(np.diff(result["time"]), CLOSED_LOOP_STEP)
    expected = simulate_reference((0.0, 0.0), ramp, stop, 1e-2, plant="nonlinear")
    assert _deviation_deg(result, expected) < 0.03  # measured 0.016 deg: commands sampled every 0.25 ms

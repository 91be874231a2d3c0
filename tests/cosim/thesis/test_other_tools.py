"""Our FMUs wired together by another tool: fmu_manipulation_toolbox's ``fmucontainer`` (a container
FMU of its own, Jacobi with held inputs), run by ``fmpy.simulate_fmu``, against the monolithic loop.

What a user of another tool gets with the FMUs' default parameters, and with the settings their
model descriptions and the README recommend.
"""
import math
import subprocess
import sys

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.analysis.reference import simulate_reference
from cosim.thesis.signals import StepCommand

STEP = 2.5e-4
STOP = 5.0
V = math.radians(10.0)


def fmucontainer(fmus, folder, step, start_values=()):
    """Build ``loop.fmu`` from the plant and controller FMUs with fmucontainer's CSV rules.

    ``start_values``: ``(fmu file name, variable, value)`` (START rules). Returns the FMU's path.
    """
    plant, controller = (path.name for path in fmus)
    for path in fmus:
        (folder / path.name).write_bytes(path.read_bytes())
    rules = ["rule;from_fmu;from_port;to_fmu;to_port", f"FMU;{plant};;;", f"FMU;{controller};;;"]
    rules += [f"INPUT;;v{i};{controller};v{i}" for i in (1, 2)]
    rules += [f"LINK;{plant};theta{i};{controller};y{i}" for i in (1, 2)]
    rules += [f"LINK;{controller};u{i};{plant};u{i}" for i in (1, 2)]
    rules += [f"OUTPUT;{plant};theta{i};;theta{i}" for i in (1, 2)]
    rules += [f"START;{fmu};{name};{value};" for fmu, name, value in start_values]
    (folder / "loop.csv").write_text("\n".join(rules) + "\n")
    command = [sys.executable, "-c", "import sys; from fmu_manipulation_toolbox.cli.fmucontainer import "
               "fmucontainer; sys.exit(fmucontainer())", "-container", f"loop.csv:{step}", "-fmu-directory", "."]
    completed = subprocess.run(command, cwd=folder, capture_output=True, text=True, timeout=120, check=False)
    assert completed.returncode == 0 and (folder / "loop.fmu").is_file(), completed.stdout + completed.stderr
    return folder / "loop.fmu"


@pytest.fixture(scope="module")
def reference():
    command = StepCommand((0.0, 0.0), (V, V))
    return simulate_reference((0.0, 0.0), command, STOP, STEP, plant="nonlinear")


def deviation_deg(result, reference):
    """Largest |theta difference| [deg] at the result's times (the reference interpolated)."""
    return math.degrees(max(
        float(np.max(np.abs(result[joint] - np.interp(result["time"], reference["time"], reference[joint]))))
        for joint in ("theta1", "theta2")
    ))


@pytest.mark.parametrize("settings, bound_deg, floor_deg", [
    # the defaults hold every input: the K(s)u path and the plant see different u
    ((), 5.0, 1.0),
    # what PlanarArm's and PolePlacementController's descriptions recommend
    ((("PlanarArm.fmu", "input_extrapolation_order", 2),
      ("PolePlacementController.fmu", "input_extrapolation_order", 2),
      ("PolePlacementController.fmu", "u_path_extrapolation_order", 2)), 1e-3, 0.0),
])
def test_the_continuous_pair_in_fmucontainer(fmu_paths, tmp_path, reference, settings, bound_deg, floor_deg):
    """10 deg step, 0.25 ms, 5 s: measured 2.7 deg with the defaults, 3.2e-4 deg as recommended."""
    loop = fmucontainer((fmu_paths["PlanarArm"], fmu_paths["PolePlacementController"]), tmp_path, STEP, settings)
    result = simulate_fmu(str(loop), start_values={"v1": V, "v2": V}, stop_time=STOP, output_interval=STEP)
    assert floor_deg <= deviation_deg(result, reference) < bound_deg

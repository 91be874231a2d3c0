"""The FMUs under fmpy's own simulate command, and the two FMUs coupled in FMI 2.0's Jacobi order."""
import csv
import math
import subprocess
import sys

import numpy as np
import scipy.linalg

from controller_fmu import manipulator_design
from plant_fmu.linearization import linearize
from plant_fmu.parameters import ArmParameters


def test_fmpy_simulate_with_input_file(fmu_paths, tmp_path):
    inputs = tmp_path / "x.csv"
    with inputs.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["time", "u1", "u2"])
        for k in range(21):
            t = 0.01 * k
            writer.writerow([t, 0.05 * math.sin(10 * t), -0.02])
    result_file = tmp_path / "out.csv"
    result = subprocess.run(
        [sys.executable, "-m", "fmpy", "simulate", str(fmu_paths["PlanarArm"]), "--input-file", str(inputs),
         "--stop-time", "0.2", "--output-interval", "0.001", "--output-file", str(result_file)],
        capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    data = np.genfromtxt(result_file, delimiter=",", names=True)
    assert data["time"][-1] == 0.2
    assert abs(data["theta2"][-1]) > 1e-4  # the input moved the arm
    assert np.all(np.isfinite(data["theta1"]))


def test_jacobi_coupling_follows_the_continuous_loop(new_instance):
    """Linear arm + controller, both extrapolating their inputs linearly, strict Jacobi exchange
    (every FMU steps, then the master copies outputs to inputs), 10 deg step on joint 1."""
    h = 2.5e-4
    steps = 8000  # 2 s
    arm = new_instance("PlanarArmLinear").initialize(input_extrapolation_order=1)
    v = (math.radians(10.0), 0.0)
    ctrl = new_instance("PolePlacementController").initialize(
        v1=v[0], v2=v[1], input_extrapolation_order=1, u_path_extrapolation_order=1
    )
    u_vr, y_vr = ctrl.vr(["u1", "u2"]), arm.vr(["theta1", "theta2"])
    arm_u, ctrl_y = arm.vr(["u1", "u2"]), ctrl.vr(["y1", "y2"])
    fa, fc = arm.fmu, ctrl.fmu
    ys = []
    for k in range(steps):
        t = k * h
        u = fc.getReal(u_vr)
        y = fa.getReal(y_vr)
        ys.append(y)
        fa.setReal(arm_u, u)
        fc.setReal(ctrl_y, y)
        fa.doStep(t, h)
        fc.doStep(t, h)
    ys = np.array(ys)

    design = manipulator_design(0.0)
    A, B, C, D = linearize(0.0, 0.0, ArmParameters())
    A_loop, B_loop, C_loop, D_loop = design.compensator.closed_loop_system(A, B, C, D)
    n = A_loop.shape[0]
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n:] = A_loop, B_loop
    E = scipy.linalg.expm(M * h)
    x = np.zeros(n)
    reference = []
    for k in range(steps):
        reference.append(C_loop @ x + D_loop @ np.array(v))
        x = E[:n, :n] @ x + E[:n, n:] @ np.array(v)
    reference = np.array(reference)
    deviation = math.degrees(np.max(np.abs(ys - reference)))
    assert deviation < 5e-3  # deg (~1e-3 deg at h = 0.25 ms: cosim.thesis.experiments' docstring)
    assert abs(math.degrees(ys[-1, 0]) - 10.0) < 0.2

"""ClosedLoop.fmu (fmpy simulate) and ClosedLoop.ssp (ecospy) against the monolithic loop and our
master at the same communication step: 10 deg (0.1745 rad) step of both joints, 15 s.

Run: python benchmarks/bench_exports.py
"""
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cosim.fmi.build import build_fmus
from cosim.thesis.experiments import CLOSED_LOOP_STEP, build_closed_loop_exports, closed_loop_description, simulate_closed_loop
from cosim.fmi.engines import run_ssp_in_ecos
from cosim.analysis.reference import simulate_reference
from cosim.thesis.signals import StepCommand

V = 0.1745
STOP = 15.0


def deviation_deg(result, reference):
    return math.degrees(max(
        float(np.max(np.abs(np.interp(reference["time"], result["time"], result[joint]) - reference[joint])))
        for joint in ("theta1", "theta2")
    ))


def main():
    command = StepCommand((0.0, 0.0), (V, V))
    reference = simulate_reference((0.0, 0.0), command, STOP, 1e-2, plant="nonlinear")
    with tempfile.TemporaryDirectory() as directory:
        out = Path(directory)
        build_closed_loop_exports(out, build_fmus(out))
        system = closed_loop_description(out / "PlanarArm.fmu", out / "PolePlacementController.fmu", (0.0, 0.0))
        started = time.perf_counter()
        csv = out / "closed_loop.csv"
        subprocess.run([sys.executable, "-m", "fmpy", "simulate", str(out / "ClosedLoop.fmu"), "--start-values", "v1", str(V),
                        "v2", str(V), "--stop-time", str(STOP), "--output-interval", "0.01", "--output-file", str(csv)], check=True)
        container_wall = time.perf_counter() - started
        container = np.genfromtxt(csv, delimiter=",", names=True)
        master = simulate_closed_loop(system, command, STOP, comm_step=CLOSED_LOOP_STEP, output_interval=1e-2, commands_at="start")
        print(f"ClosedLoop.fmu (fmpy simulate, h = {CLOSED_LOOP_STEP:g} s, {container_wall:.1f} s wall): "
              f"{deviation_deg(container, reference):.2e} deg from the monolithic loop, "
              f"{deviation_deg(container, master):.2e} deg from our master")
        started = time.perf_counter()
        ecos = run_ssp_in_ecos(out / "ClosedLoop.ssp", 1e-4, STOP, ["plant.theta1", "plant.theta2"],
                               start_values={"v1": V, "v2": V}, output_interval=1e-2)
        ecos_wall = time.perf_counter() - started
        master = simulate_closed_loop(system, command, STOP, comm_step=1e-4, output_interval=1e-2, commands_at="start")
        print(f"ClosedLoop.ssp (ecospy, h = 1e-4 s, {ecos_wall:.1f} s wall): "
              f"{deviation_deg(ecos, reference):.2e} deg from the monolithic loop, "
              f"{deviation_deg(ecos, master):.2e} deg from our master")


if __name__ == "__main__":
    main()

"""Wall time per simulated second of the co-simulated loop at the default settings, and its ratio
to the monolithic reference loop (target: <= 0.1 s per simulated second, start-up excluded).

Run: python benchmarks/bench_cosim.py [--repeat 3]
"""
import argparse
import math
import tempfile
import time
from pathlib import Path

from cosim.fmi.build import build_fmus
from cosim.thesis.experiments import DEFAULT_COMM_STEP, closed_loop_description
from cosim.fmi.master import Master
from cosim.analysis.reference import simulate_reference
from cosim.thesis.signals import StepCommand

STOP = 15.0


def time_cosim(plant_fmu, controller_fmu, step_deg, repeat):
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (math.radians(step_deg),) * 2)
    system = closed_loop_description(plant_fmu, controller_fmu, theta0)
    best = math.inf
    for _ in range(repeat):
        master = Master(system)  # start-up (extract, load) excluded from the timing
        master.instantiate()
        def commands(times):
            v = command(times)
            return {"v1": v[0], "v2": v[1]}

        started = time.perf_counter()
        master.simulate(STOP, DEFAULT_COMM_STEP, 1e-2, commands, ["plant.theta1", "plant.theta2", "controller.u1", "controller.u2", "plant.tau1", "plant.tau2"],
                        initial_step=1e-5, breakpoints=command.breakpoints)
        best = min(best, time.perf_counter() - started)
        master.free()
    return best


def time_reference(plant, step_deg, repeat):
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (math.radians(step_deg),) * 2)
    best = math.inf
    for _ in range(repeat):
        started = time.perf_counter()
        simulate_reference(theta0, command, STOP, 1e-2, plant=plant)
        best = min(best, time.perf_counter() - started)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    arguments = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        fmus = build_fmus(Path(directory))
        print(f"15 s step of both joints, communication step {DEFAULT_COMM_STEP:g} s, best of {arguments.repeat}")
        print(f"{'plant':10s} {'step':>5s} {'co-sim s/sim-s':>15s} {'monolithic s/sim-s':>19s} {'ratio':>7s}")
        for plant, name in (("nonlinear", "PlanarArm"), ("linear", "PlanarArmLinear")):
            for step in (10.0, 50.0):
                cosim = time_cosim(fmus[name], fmus["PolePlacementController"], step, arguments.repeat) / STOP
                reference = time_reference(plant, step, arguments.repeat) / STOP
                print(f"{plant:10s} {step:5.0f} {cosim:15.4f} {reference:19.4f} {cosim / reference:7.1f}")


if __name__ == "__main__":
    main()

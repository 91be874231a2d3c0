"""Cost of the digital controller: one doStep of DigitalPolePlacementController.fmu (pythonfmu) and of
DigitalPolePlacementControllerC.fmu (native C), and wall time per simulated second of the 15 s
nonlinear loop (PlanarArm, 10 deg step) at 1 kHz with each, beside the continuous controller's default
coupling. Goal for the native controller: at least 50 times faster than real time (<= 0.02 s per
simulated second). Start-up (extracting, loading, designing) is excluded.

Run: python benchmarks/bench_digital.py [--repeat 3] [--steps 20000]
"""
import argparse
import math
import tempfile
import time
from pathlib import Path

from cosim.fmi.adapter import FmuInstance
from cosim.fmi.build import build_fmus
from cosim.fmi.master import Master
from cosim.thesis.experiments import DEFAULT_COMM_STEP, closed_loop_description
from cosim.thesis.native import export_c_controller
from cosim.thesis.signals import StepCommand

T = 1e-3
STOP = 15.0


def step_cost(path, steps, repeat, start_values):
    """Best time of one fmi2DoStep (inputs set every step), microseconds."""
    best = math.inf
    for _ in range(repeat):
        unit = FmuInstance("controller", path)
        unit.instantiate()
        unit.setup_experiment(0.0, None)
        for name, value in start_values.items():
            unit.set_start_value(name, value)
        unit.enter_initialization_mode()
        unit.exit_initialization_mode()
        inputs = unit.real_accessor(["v1", "v2", "y1", "y2"])
        inputs.values[:] = [0.1, 0.1, 0.0, 0.0]
        started = time.perf_counter()
        t = 0.0
        for _ in range(steps):
            unit.set_reals(inputs)
            unit.do_step(t, T)
            t += T
        best = min(best, (time.perf_counter() - started) / steps * 1e6)
        unit.terminate()
        unit.free()
    return best


def loop_cost(system, comm_step, repeat, initial_step=None):
    """Best wall time per simulated second of the 15 s loop (start-up excluded)."""
    command = StepCommand((0.0, 0.0), (math.radians(10.0),) * 2)
    record = ["plant.theta1", "plant.theta2", "controller.u1", "controller.u2", "plant.tau1", "plant.tau2"]
    best = math.inf
    for _ in range(repeat):
        master = Master(system)
        master.instantiate()

        def commands(times):
            values = command(times)
            return {"v1": values[0], "v2": values[1]}

        started = time.perf_counter()
        master.simulate(STOP, comm_step, 1e-2, commands, record, initial_step=initial_step,
                        breakpoints=command.breakpoints, commands_at="end")
        best = min(best, (time.perf_counter() - started) / STOP)
        master.free()
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--steps", type=int, default=20000)
    arguments = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        fmus = build_fmus(Path(directory))
        native = export_c_controller(Path(directory) / "native", (0.0, 0.0), T)
        print(f"one doStep at T = {T:g} s, best of {arguments.repeat} x {arguments.steps}:")
        python_step = step_cost(fmus["DigitalPolePlacementController"], arguments.steps, arguments.repeat, {})
        native_step = step_cost(native, arguments.steps, arguments.repeat, {})
        print(f"  DigitalPolePlacementController (pythonfmu) {python_step:8.2f} us")
        print(f"  DigitalPolePlacementControllerC (native C) {native_step:8.2f} us   ({python_step / native_step:.0f} x)")
        print(f"15 s nonlinear loop (PlanarArm), 10 deg step, wall s per simulated s, best of {arguments.repeat}:")
        rows = (
            ("continuous, default coupling (0.5 ms, quadratic)",
             closed_loop_description(fmus["PlanarArm"], fmus["PolePlacementController"], (0.0, 0.0)), DEFAULT_COMM_STEP, 1e-5),
            ("digital pythonfmu at 1 kHz",
             closed_loop_description(fmus["PlanarArm"], fmus["DigitalPolePlacementController"], (0.0, 0.0)), T, None),
            ("digital native C at 1 kHz",
             closed_loop_description(fmus["PlanarArm"], native, (0.0, 0.0)), T, None),
        )
        for name, system, comm_step, initial_step in rows:
            cost = loop_cost(system, comm_step, arguments.repeat, initial_step)
            print(f"  {name:50s} {cost:7.4f}  ({1 / cost:5.0f} x real time)")


if __name__ == "__main__":
    main()

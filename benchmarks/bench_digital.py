"""Cost of the digital controller and of the native loop.

* one doStep of DigitalPolePlacementController.fmu (pythonfmu) and of DigitalPolePlacementControllerC.fmu
  (native C);
* wall time per simulated second of the 15 s nonlinear loop (10 deg step) at 1 kHz in our master:
  PlanarArm or PlanarArmC with each controller, beside the continuous controller's default coupling;
* ClosedLoopC.fmu (the native pair in fmpy's container) under ``fmpy.simulate_fmu`` at a 10 ms output
  interval (extracted once; instantiation included, as ``fmpy simulate`` does it);
* the monolithic reference loop (cosim.analysis.reference, LSODA) of the same 15 s, in the same run:
  the ratios are to it. Goals: PlanarArmC with the native controller at most 0.3 times the reference,
  ClosedLoopC at most 0.2 times.

Start-up (building, extracting, loading, designing) is excluded from the master's loops.

Run: python benchmarks/bench_digital.py [--repeat 3] [--steps 20000] [--profile]
"""
import argparse
import cProfile
import math
import pstats
import tempfile
import time
from pathlib import Path

from fmpy import extract, simulate_fmu

from cosim.analysis.reference import simulate_reference
from cosim.fmi.adapter import FmuInstance
from cosim.fmi.build import build_fmus, build_native_fmus
from cosim.fmi.master import Master
from cosim.thesis.experiments import DEFAULT_COMM_STEP, build_closed_loop_c, closed_loop_description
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


COMMAND = StepCommand((0.0, 0.0), (math.radians(10.0),) * 2)


def loop_cost(system, comm_step, repeat, initial_step=None, profile=False):
    """Best wall time per simulated second of the 15 s loop (start-up excluded)."""
    record = ["plant.theta1", "plant.theta2", "controller.u1", "controller.u2", "plant.tau1", "plant.tau2"]
    best = math.inf
    for _ in range(repeat):
        master = Master(system)
        master.instantiate()

        def commands(times):
            values = COMMAND(times)
            return {"v1": values[0], "v2": values[1]}

        profiler = cProfile.Profile() if profile else None
        started = time.perf_counter()
        if profiler:
            profiler.enable()
        master.simulate(STOP, comm_step, 1e-2, commands, record, initial_step=initial_step,
                        breakpoints=COMMAND.breakpoints, commands_at="end")
        if profiler:
            profiler.disable()
        best = min(best, (time.perf_counter() - started) / STOP)
        master.free()
        if profiler:
            pstats.Stats(profiler).sort_stats("tottime").print_stats(8)
            profile = False
    return best


def reference_cost(repeat):
    """Best wall time per simulated second of the monolithic loop (LSODA), the same 15 s."""
    best = math.inf
    for _ in range(repeat):
        started = time.perf_counter()
        simulate_reference((0.0, 0.0), COMMAND, STOP, 1e-2, plant="nonlinear")
        best = min(best, (time.perf_counter() - started) / STOP)
    return best


def container_cost(fmu, repeat, profile=False):
    """Best wall time per simulated second of ``simulate_fmu`` on the extracted ClosedLoopC.fmu."""
    directory = extract(str(fmu))
    best = math.inf
    start = {"v1": math.radians(10.0), "v2": math.radians(10.0)}
    for _ in range(repeat):
        profiler = cProfile.Profile() if profile else None
        started = time.perf_counter()
        if profiler:
            profiler.enable()
        simulate_fmu(directory, start_values=start, stop_time=STOP, output_interval=1e-2)
        if profiler:
            profiler.disable()
            pstats.Stats(profiler).sort_stats("tottime").print_stats(8)
            profile = False
        best = min(best, (time.perf_counter() - started) / STOP)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--profile", action="store_true", help="cProfile of the native loops (their first run)")
    arguments = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        fmus = build_fmus(Path(directory))
        native = export_c_controller(Path(directory) / "native", (0.0, 0.0), T, platforms=["linux64"])
        arm_c = build_native_fmus(Path(directory) / "native", platforms=["linux64"])["PlanarArmC"]
        closed_loop_c = build_closed_loop_c(Path(directory) / "native", arm_c, native)
        print(f"one doStep at T = {T:g} s, best of {arguments.repeat} x {arguments.steps}:")
        python_step = step_cost(fmus["DigitalPolePlacementController"], arguments.steps, arguments.repeat, {})
        native_step = step_cost(native, arguments.steps, arguments.repeat, {})
        print(f"  DigitalPolePlacementController (pythonfmu) {python_step:8.2f} us")
        print(f"  DigitalPolePlacementControllerC (native C) {native_step:8.2f} us   ({python_step / native_step:.0f} x)")
        # the reference between the loops too: on a shared machine its time moves with the load, and
        # the ratios are of the best times of one period
        reference = reference_cost(arguments.repeat)
        print(f"15 s nonlinear loop, 10 deg step, wall s per simulated s, best of {arguments.repeat}; ratio to the "
              f"monolithic reference loop of this run:")
        rows = (
            ("PlanarArm + continuous, default coupling (0.5 ms, quadratic)",
             closed_loop_description(fmus["PlanarArm"], fmus["PolePlacementController"], (0.0, 0.0)), DEFAULT_COMM_STEP,
             1e-5, False),
            ("PlanarArm + digital pythonfmu at 1 kHz",
             closed_loop_description(fmus["PlanarArm"], fmus["DigitalPolePlacementController"], (0.0, 0.0)), T, None,
             False),
            ("PlanarArm + digital native C at 1 kHz",
             closed_loop_description(fmus["PlanarArm"], native, (0.0, 0.0)), T, None, False),
            ("PlanarArmC + digital native C at 1 kHz (goal <= 0.3)",
             closed_loop_description(arm_c, native, (0.0, 0.0)), T, None, arguments.profile),
        )
        costs = []
        for name, system, comm_step, initial_step, profile in rows:
            costs.append((name, loop_cost(system, comm_step, arguments.repeat, initial_step, profile)))
            reference = min(reference, reference_cost(1))
        costs.append(("ClosedLoopC.fmu, fmpy simulate_fmu, 10 ms output (goal <= 0.2)",
                      container_cost(closed_loop_c, arguments.repeat, arguments.profile)))
        reference = min(reference, reference_cost(arguments.repeat))
        print(f"  {'monolithic reference loop (LSODA)':60s} {reference:7.4f}  ({1 / reference:5.0f} x real time)")
        for name, cost in costs:
            print(f"  {name:60s} {cost:7.4f}  ({1 / cost:5.0f} x real time, {cost / reference:5.2f} x reference)")


if __name__ == "__main__":
    main()

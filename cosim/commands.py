"""The ``build``, ``simulate`` and ``reproduce`` sub-commands of ``armcosim``.

Angles on the command line are in degrees; files are SI (rad, rad/s, V, N.m, s).
"""
import math
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["register"]

PLANT_FMUS = {"nonlinear": "PlanarArm", "linear": "PlanarArmLinear"}


def _command_build(arguments):
    from .build import build_fmus

    paths = build_fmus(Path(arguments.out))
    from .experiments import build_closed_loop_exports

    paths.update(build_closed_loop_exports(Path(arguments.out), paths))
    for name, path in paths.items():
        print(f"{name}: {path}")
    return 0


def _fmus(directory):
    """The project's FMUs in ``directory``, building them if missing."""
    from .build import FMU_NAMES, build_fmus

    directory = Path(directory)
    paths = {name: directory / f"{name}.fmu" for name in FMU_NAMES}
    if not all(path.exists() for path in paths.values()):
        paths = build_fmus(directory)
    return paths


def _command_signal(arguments, theta0):
    from .signals import RampCommand, StepCommand, StraightLineCommand, TabulatedCommand

    given = [name for name, value in (("--step", arguments.step), ("--line", arguments.line),
                                      ("--command-file", arguments.command_file)) if value is not None]
    if len(given) != 1:
        raise ValueError(f"give exactly one of --step, --line, --command-file; got {', '.join(given) or 'none'}")
    if arguments.command_file is not None:
        return TabulatedCommand.from_csv(arguments.command_file)
    if arguments.line is not None:
        if not arguments.line > 0:
            raise ValueError(f"--line must be a duration > 0 s; got {arguments.line}")
        from plant_fmu.kinematics import THESIS_LINE

        return StraightLineCommand(theta0, THESIS_LINE[1], arguments.line)
    delta1 = math.radians(arguments.step)
    delta2 = math.radians(arguments.step if arguments.step2 is None else arguments.step2)
    if arguments.ramp is not None:
        return RampCommand(theta0, (delta1, delta2), arguments.ramp)
    return StepCommand(theta0, (delta1, delta2))


def _command_simulate(arguments):
    from .experiments import (
        DEFAULT_COMM_STEP,
        RESULT_COLUMNS,
        CsvWriter,
        check_coupling,
        closed_loop_description,
        coupling_setting,
        plant_offers_extrapolation,
        simulate_closed_loop,
    )

    problems = []
    if not arguments.stop_time > 0:
        problems.append(f"--stop-time must be > 0 s; got {arguments.stop_time}")
    if arguments.comm_step is not None and not arguments.comm_step > 0:
        problems.append(f"--comm-step must be > 0 s; got {arguments.comm_step}")
    if arguments.ramp is not None and not arguments.ramp > 0:
        problems.append(f"--ramp must be > 0 s; got {arguments.ramp}")
    if arguments.extrapolation not in (0, 1, 2):
        problems.append(f"--extrapolation must be 0, 1 or 2; got {arguments.extrapolation}")
    if problems:
        raise ValueError("; ".join(problems))
    theta0 = (math.radians(arguments.theta1), math.radians(arguments.theta2))
    command = _command_signal(arguments, theta0)
    with tempfile.TemporaryDirectory(prefix="armcosim-fmus-") as scratch:
        fmus = _fmus(arguments.fmu_dir or scratch)
        controller = fmus["PolePlacementController"]
        if arguments.plant in PLANT_FMUS:
            plant = fmus[PLANT_FMUS[arguments.plant]]
        else:
            plant = Path(arguments.plant)
            if not plant.is_file():
                raise ValueError(f"--plant must be nonlinear, linear or an existing .fmu file; got {arguments.plant!r}")
        extrapolates = plant_offers_extrapolation(plant)
        setting = coupling_setting(arguments.extrapolation, extrapolates)
        comm_step = DEFAULT_COMM_STEP if arguments.comm_step is None else arguments.comm_step
        limit = check_coupling(theta0, comm_step, setting, action="warn" if arguments.force else "error")
        output_interval = _output_interval(arguments.output_interval, comm_step)
        refine = None if arguments.fixed_step else min(1e-5, comm_step)
        print(
            f"coupling: Jacobi, communication step {comm_step:g} s (start of the transient refined from "
            f"{refine if refine else comm_step:g} s), extrapolation plant u {setting.plant}, controller y "
            f"{setting.y}, K(s)u path {setting.u_path}; predicted stable up to {limit:.3g} s"
        )
        writer = CsvWriter(arguments.out, RESULT_COLUMNS) if arguments.out else None
        started = time.perf_counter()
        try:
            result = simulate_closed_loop(
                closed_loop_description(plant, controller, theta0, setting=setting),
                command,
                arguments.stop_time,
                comm_step=comm_step,
                output_interval=output_interval,
                writer=writer,
                initial_step=refine,
            )
        finally:
            if writer is not None:
                writer.close()
        wall = time.perf_counter() - started
        print(f"simulated {arguments.stop_time:g} s in {wall:.2f} s wall ({wall / arguments.stop_time:.3f} s per simulated s)")
        if arguments.out:
            print(f"wrote {arguments.out} (columns {', '.join(RESULT_COLUMNS)}; SI units)")
        if arguments.plot:
            linear = result
            if arguments.plant != "linear":
                linear_setting = coupling_setting(arguments.extrapolation, True)
                linear = simulate_closed_loop(
                    closed_loop_description(fmus["PlanarArmLinear"], controller, theta0, setting=linear_setting),
                    command,
                    arguments.stop_time,
                    comm_step=comm_step,
                    output_interval=output_interval,
                    initial_step=refine,
                )
            from .figures import four_panel_figure

            times = result["time"]
            values = command(times)
            four_panel_figure(
                linear,
                result,
                arguments.plot,
                f"theta10 = {arguments.theta1:g} deg, theta20 = {arguments.theta2:g} deg, "
                f"{_describe(arguments)} ({arguments.plant} plant)",
                command=(times, values[0], values[1]),
                labels=("linear model", "nonlinear model" if arguments.plant == "nonlinear" else str(arguments.plant)),
            )
            print(f"wrote {arguments.plot}")
    final = result[-1]
    print(
        f"final angles: theta1 = {math.degrees(final['theta1']):.4f} deg, theta2 = {math.degrees(final['theta2']):.4f} deg; "
        f"max |tau| = {max(np.max(np.abs(result['tau1'])), np.max(np.abs(result['tau2']))):.3f} N.m"
    )
    return 0


def _describe(arguments):
    if arguments.step is not None:
        return f"dv = {arguments.step:g}/{arguments.step if arguments.step2 is None else arguments.step2:g} deg"
    if arguments.line is not None:
        return f"straight line in {arguments.line:g} s"
    return f"command file {arguments.command_file}"


def _output_interval(requested, comm_step):
    """The output interval: requested (or 10 ms), rounded to a whole multiple of the step."""
    interval = 1e-2 if requested is None else requested
    if not interval > 0:
        raise ValueError(f"--output-interval must be > 0 s; got {interval}")
    return max(1, round(interval / comm_step)) * comm_step


def _command_reproduce(arguments):
    from .reproduce import reproduce

    return reproduce(Path(arguments.out), workers=arguments.workers, quick=arguments.quick, fmu_dir=arguments.fmu_dir)


def register(commands, finite_float):
    """Add the sub-commands to the ``armcosim`` parser's sub-parser collection."""
    build = commands.add_parser("build", help="build the FMUs (and the closed-loop FMU and SSP) into a directory")
    build.add_argument("--out", required=True, help="output directory")
    build.set_defaults(handler=_command_build)

    simulate = commands.add_parser("simulate", help="co-simulate the loop for a step or ramp command")
    simulate.add_argument("--theta1", type=finite_float("--theta1"), default=0.0, help="theta10 [deg]")
    simulate.add_argument("--theta2", type=finite_float("--theta2"), default=0.0, help="theta20 [deg]")
    simulate.add_argument("--step", type=finite_float("--step"), help="command step dv1 [deg] (and dv2 unless --step2)")
    simulate.add_argument("--line", type=finite_float("--line"),
                          help="instead: the tip along the thesis' straight line to x = 0.70 m in this many seconds "
                               "(start at --theta1 133.95 --theta2 32.61 for Figs. V.16-V.17)")
    simulate.add_argument("--command-file", help="instead: a CSV with columns time [s], v1, v2 [rad]")
    simulate.add_argument("--step2", type=finite_float("--step2"), help="command step dv2 of joint 2 [deg]")
    simulate.add_argument("--ramp", type=finite_float("--ramp"), help="reach the step by a ramp of this duration [s]")
    simulate.add_argument("--plant", default="nonlinear", help="nonlinear, linear, or the path of a plant FMU")
    simulate.add_argument("--stop-time", type=finite_float("--stop-time"), default=15.0, help="[s]")
    simulate.add_argument("--comm-step", type=finite_float("--comm-step"), help="communication step [s]")
    simulate.add_argument("--extrapolation", type=int, default=2, help="input extrapolation order 0, 1 or 2")
    simulate.add_argument("--fixed-step", action="store_true", help="do not refine the start of the transient")
    simulate.add_argument("--force", action="store_true", help="run a coupling predicted to diverge (warns)")
    simulate.add_argument("--output-interval", type=finite_float("--output-interval"), help="recording interval [s]")
    simulate.add_argument("--out", help="CSV file of the run (SI units)")
    simulate.add_argument("--plot", help="PNG of the thesis' four panels")
    simulate.add_argument("--fmu-dir", help="use (or build into) this directory of FMUs")
    simulate.set_defaults(handler=_command_simulate)

    reproduce = commands.add_parser("reproduce", help="all of Chapter V: tables, figures, report")
    reproduce.add_argument("--out", required=True, help="output directory")
    reproduce.add_argument("--workers", type=int, default=2, help="parallel processes (Dask)")
    reproduce.add_argument("--quick", action="store_true", help="a reduced case set (for tests)")
    reproduce.add_argument("--fmu-dir", help="use (or build into) this directory of FMUs")
    reproduce.set_defaults(handler=_command_reproduce)

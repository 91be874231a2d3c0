"""Command line interface ``armcosim`` (also ``python -m cosim``).

Sub-commands: ``design`` (Tables V.1-V.7), ``build`` (the FMUs), ``simulate`` (one co-simulated
experiment), ``export-c`` (the digital controller as a native C FMU), ``sweep``, ``envelope`` and
``payload`` (studies on Dask), ``reproduce`` (all of Chapter V) and ``conclusions`` (Chapter VI's
open questions). Angles on the command line are in degrees; all files are SI. Bad input ends with a one-line message and exit status 2, never a traceback.
"""
import argparse
import json
import math
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from controller_fmu import THESIS_OBSERVER_POLES, THESIS_POLES, manipulator_design
from controller_fmu.digital import ARM_SAMPLE_PERIODS
from cosim.errors import CoSimulationError, InputError
from cosim.fmi.build import FMU_NAMES, build_fmus, build_native_fmus
from cosim.fmi.identity import FmuFileError, check_fmu_file
from cosim.fmi.native_fmu import (
    PLATFORMS,
    CompilationError,
    CompilerNotFoundError,
    UnsupportedPlatformError,
    check_platforms,
)
from cosim.fmi.results import CsvWriter
from cosim.thesis.conclusions import QUICK_POLE_PAIRS, QUICK_ROWS, REAL_POLE_PAIRS, conclusions
from cosim.thesis.cases import TABLE_V8_CASES
from cosim.thesis.experiments import (
    DESIGN_METHODS,
    RESULT_COLUMNS,
    build_closed_loop_exports,
    closed_loop_description,
    coupling_policy,
    simulate_closed_loop,
)
from cosim.thesis.figures import four_panel_figure
from cosim.thesis.native import export_c_controller
from cosim.thesis.reproduce import reproduce
from cosim.thesis.signals import RampCommand, StepCommand, StraightLineCommand, TabulatedCommand
from cosim.thesis.studies import (
    ENVELOPE_STEPS,
    ENVELOPE_THETA2,
    PAYLOAD_THETA2,
    PAYLOADS,
    envelope_study,
    payload_study,
)
from cosim.thesis.sweep import MIN_COMM_STEP, parse_values, run_sweep, sweep_cases
from plant_fmu.kinematics import THESIS_LINE

__all__ = ["main", "parse_complex_list", "build_parser", "CommandLineError"]


class CommandLineError(InputError):
    """A flag's value is not what the command accepts."""


def parse_complex_list(text, flag):
    """Parse ``"-3.2-0.2j,-3.2+0.2j,-900"`` into a list of complex numbers.

    Raises
    ------
    CommandLineError
        Naming the flag and the token that is not a Python complex literal.
    """
    values = []
    for token in text.split(","):
        token = token.strip().replace(" ", "")
        try:
            values.append(complex(token))
        except ValueError as error:
            raise CommandLineError(
                f"{flag}: {token!r} is not a complex number (write e.g. -3.2-0.2j or -900)"
            ) from error
    return values


def _finite_float(flag):
    def parse(text):
        try:
            value = float(text)
        except ValueError as error:
            raise argparse.ArgumentTypeError(f"{flag} needs a number, got {text!r}") from error
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{flag} needs a finite number, got {text!r}")
        return value

    return parse


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors in one line and exits with status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _format_pole(pole):
    return f"({pole.real:9.2f}, {pole.imag:6.2f})"


def format_design_table(design, theta1_deg, theta2_deg):
    """The parameter table in the layout of Tables V.1-V.7 (g, q, sigma, poles)."""
    g, q, sigma, poles = design.G, design.q, design.sigma, design.poles
    lines = [
        "When the arms are initially at:",
        f"  theta10 = {theta1_deg:8.2f} (deg.)    theta20 = {theta2_deg:8.2f} (deg.)",
        f"If the following parameters are selected to compensate the system (kv = {design.kv:g} rad/(V.s)):",
    ]
    for (i, j), qi in zip(((0, 0), (0, 1), (1, 0), (1, 1)), (3, 2, 1, 0)):
        lines.append(f"  g{i + 1}{j + 1} = {g[i, j]:12.4f}        q{qi} = {q[qi]:10.4f}")
    # The thesis prints the sigmas in four blocks, two columns each, highest index first.
    blocks = [((3, 0), (7, 4)), ((12, 8), (17, 13)), ((21, 18), (25, 22)), ((30, 26), (35, 31))]
    for left, right in blocks:
        lines.append("")
        left_range = list(range(left[0], left[1] - 1, -1))
        right_range = list(range(right[0], right[1] - 1, -1))
        for row in range(max(len(left_range), len(right_range))):
            cells = []
            for indices in (left_range, right_range):
                if row < len(indices):
                    k = indices[row]
                    cells.append(f"sigma{k:<2d} = {sigma[k]:14.3f}")
                else:
                    cells.append(" " * 25)
            lines.append("  " + "      ".join(cells))
    lines.append("")
    lines.append("then the closed loop poles of the linearized system are:")
    for k in range(3):
        lines.append(
            f"  p_d{k + 1} = {_format_pole(poles[k])}      p_d{k + 4} = {_format_pole(poles[k + 3])}"
        )
    return "\n".join(lines)


def _command_design(arguments):
    poles = (
        parse_complex_list(arguments.poles, "--poles") if arguments.poles else list(THESIS_POLES)
    )
    observer = (
        parse_complex_list(arguments.observer_poles, "--observer-poles")
        if arguments.observer_poles
        else list(THESIS_OBSERVER_POLES)
    )
    if arguments.kv is not None and not arguments.kv > 0:
        raise CommandLineError(f"--kv must be positive (rad/(V.s)); got {arguments.kv}")
    design = manipulator_design(
        math.radians(arguments.theta2), poles=poles, observer_poles=observer, kv=arguments.kv
    )
    if arguments.json:
        summary = design.as_dict()
        summary["theta1_deg"] = arguments.theta1
        summary["theta2_deg"] = arguments.theta2
        print(json.dumps(summary, indent=2))
    else:
        print(format_design_table(design, arguments.theta1, arguments.theta2))
    return 0


def _command_build(arguments):
    platforms = _platforms(arguments.platforms)
    out = Path(arguments.out)
    paths = build_fmus(out)
    paths.update(build_native_fmus(out, platforms=platforms))
    # the native controller of ClosedLoopC: the default design (theta20 = 0, T = 1 ms)
    paths["DigitalPolePlacementControllerC"] = export_c_controller(out, (0.0, 0.0), 1e-3, platforms=platforms)
    paths.update(build_closed_loop_exports(out, paths))
    for name, path in paths.items():
        print(f"{name}: {path}")
    return 0


def _platforms(value):
    try:
        return check_platforms(value)
    except UnsupportedPlatformError as error:
        raise CommandLineError(f"--platforms: {error}") from None


def _fmus(directory):
    """The project's FMUs in ``directory``, building them if missing; a file there that is not a
    readable FMU is refused (naming --fmu-dir and the file) before anything runs."""
    directory = Path(directory)
    paths = {name: directory / f"{name}.fmu" for name in FMU_NAMES}
    if not all(path.exists() for path in paths.values()):
        paths = build_fmus(directory)
    problems = []
    for path in paths.values():
        try:
            check_fmu_file(path)
        except FmuFileError as error:
            problems.append(f"--fmu-dir: {error} (delete it to have it built again)")
    if problems:
        raise CommandLineError(problems)
    return paths


def _command_signal(arguments, theta0):
    given = [name for name, value in (("--step", arguments.step), ("--line", arguments.line),
                                      ("--command-file", arguments.command_file)) if value is not None]
    if len(given) != 1:
        raise CommandLineError(f"give exactly one of --step, --line, --command-file; got {', '.join(given) or 'none'}")
    if arguments.command_file is not None:
        return TabulatedCommand.from_csv(arguments.command_file)
    if arguments.line is not None:
        if not arguments.line > 0:
            raise CommandLineError(f"--line must be a duration > 0 s; got {arguments.line}")
        return StraightLineCommand(theta0, THESIS_LINE[1], arguments.line)
    delta1 = math.radians(arguments.step)
    delta2 = math.radians(arguments.step if arguments.step2 is None else arguments.step2)
    if arguments.ramp is not None:
        return RampCommand(theta0, (delta1, delta2), arguments.ramp)
    return StepCommand(theta0, (delta1, delta2))


PLANT_FMUS = {"nonlinear": "PlanarArm", "linear": "PlanarArmLinear"}
CONTROLLER_FMUS = {"continuous": "PolePlacementController", "digital": "DigitalPolePlacementController"}


def _fmu_choice(value, choices, fmus, flag):
    """The FMU a --plant / --controller value names: one of ours, or an existing .fmu file."""
    if value in choices:
        return fmus[choices[value]]
    path = Path(value)
    if not (path.suffix.lower() == ".fmu" and path.is_file()):
        raise CommandLineError(f"{flag} must be {', '.join(choices)} or an existing .fmu file; got {value!r}")
    try:
        check_fmu_file(path)
    except FmuFileError as error:
        raise CommandLineError(f"{flag}: {error}") from None
    return path


def _sample_period_problem(flag, value):
    """A problem of a digital controller's sample period (None if it is in the design's range)."""
    low, high = ARM_SAMPLE_PERIODS
    if value is not None and not low <= value <= high:
        return f"{flag} must lie in [{low:g}, {high:g}] s (the range of the arm's digital design); got {value:g}"
    return None


def _simulation_problems(arguments):
    problems = []
    if not arguments.stop_time > 0:
        problems.append(f"--stop-time must be > 0 s; got {arguments.stop_time}")
    if arguments.comm_step is not None and not arguments.comm_step >= MIN_COMM_STEP:
        problems.append(f"--comm-step must be >= {MIN_COMM_STEP:g} s; got {arguments.comm_step}")
    if arguments.output_interval is not None and not arguments.output_interval > 0:
        problems.append(f"--output-interval must be > 0 s; got {arguments.output_interval}")
    if arguments.ramp is not None and not arguments.ramp > 0:
        problems.append(f"--ramp must be > 0 s; got {arguments.ramp}")
    if arguments.extrapolation not in (0, 1, 2):
        problems.append(f"--extrapolation must be 0, 1 or 2; got {arguments.extrapolation}")
    period_problem = _sample_period_problem("--sample-period", arguments.sample_period)
    if period_problem:
        problems.append(period_problem)
    # (for a controller given by path, closed_loop_description checks this against the FMU itself)
    if arguments.controller == "continuous" and (arguments.sample_period is not None or arguments.design_method is not None):
        problems.append("--sample-period and --design-method go with --controller digital")
    return problems


def _command_simulate(arguments):
    problems = _simulation_problems(arguments)
    if problems:
        raise CommandLineError(problems)
    theta0 = (math.radians(arguments.theta1), math.radians(arguments.theta2))
    command = _command_signal(arguments, theta0)
    with tempfile.TemporaryDirectory(prefix="armcosim-fmus-") as scratch:
        fmus = _fmus(arguments.fmu_dir or scratch)
        plant = _fmu_choice(arguments.plant, PLANT_FMUS, fmus, "--plant")
        controller = _fmu_choice(arguments.controller, CONTROLLER_FMUS, fmus, "--controller")
        policy = coupling_policy(plant, controller, theta0, comm_step=arguments.comm_step,
                                 extrapolation=arguments.extrapolation, refine=not arguments.fixed_step,
                                 sample_period=arguments.sample_period, design_method=arguments.design_method,
                                 check="warn" if arguments.force else "error")
        kind, comm_step, refine, options = policy.kind, policy.comm_step, policy.initial_step, policy.options
        print(policy.describe(Path(controller).name))
        output_interval = _output_interval(arguments.output_interval, comm_step)
        system = closed_loop_description(plant, controller, theta0, **options)
        writer = CsvWriter(arguments.out, RESULT_COLUMNS) if arguments.out else None
        started = time.perf_counter()
        try:
            result = simulate_closed_loop(system, command, arguments.stop_time, comm_step=comm_step,
                                          output_interval=output_interval, writer=writer, initial_step=refine)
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
                if kind == "continuous":  # our linear arm extrapolates, whatever the plant given
                    options = coupling_policy(fmus["PlanarArmLinear"], controller, theta0, comm_step=comm_step,
                                              extrapolation=arguments.extrapolation).options
                linear = simulate_closed_loop(
                    closed_loop_description(fmus["PlanarArmLinear"], controller, theta0, **options),
                    command, arguments.stop_time, comm_step=comm_step, output_interval=output_interval,
                    initial_step=refine,
                )
            times = result["time"]
            values = command(times)
            four_panel_figure(
                linear,
                result,
                arguments.plot,
                f"theta10 = {arguments.theta1:g} deg, theta20 = {arguments.theta2:g} deg, "
                f"{_describe(arguments)} ({arguments.plant} plant, {arguments.controller} controller)",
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
        raise CommandLineError(f"--output-interval must be > 0 s; got {interval}")
    return max(1, round(interval / comm_step)) * comm_step


def _command_export_c(arguments):
    theta_eq = (math.radians(arguments.theta1), math.radians(arguments.theta2))
    poles = parse_complex_list(arguments.poles, "--poles") if arguments.poles else list(THESIS_POLES)
    observer = (parse_complex_list(arguments.observer_poles, "--observer-poles") if arguments.observer_poles
                else list(THESIS_OBSERVER_POLES))
    period_problem = _sample_period_problem("--sample-period", arguments.sample_period)
    if period_problem:
        raise CommandLineError(period_problem)
    path = export_c_controller(Path(arguments.out), theta_eq, arguments.sample_period, poles=poles,
                               observer_poles=observer, method=arguments.design_method,
                               platforms=_platforms(arguments.platforms))
    print(f"DigitalPolePlacementControllerC: {path} ({arguments.design_method} design, T = {arguments.sample_period:g} s, "
          f"theta_eq = {arguments.theta1:g}, {arguments.theta2:g} deg)")
    return 0


def _sweep_grid(arguments):
    """The value lists of the sweep flags (degrees and SI as given) and the names of those swept.

    Raises
    ------
    CommandLineError
        Every flag whose value does not parse, at once.
    """
    problems = []

    def values(text, flag, kind=float):
        try:
            return parse_values(text, flag, kind=kind)
        except InputError as error:
            problems.extend(error.problems)
            return [None]

    grid = {
        "theta1": values(arguments.theta1, "--theta1"),
        "theta2": values(arguments.theta2, "--theta2"),
        "payload": values(arguments.payload, "--payload"),
        "controller": values(arguments.controller, "--controller", kind=str),
    }
    if arguments.step is not None and (arguments.step1 is not None or arguments.step2 is not None):
        problems.append("give --step (both joints) or --step1/--step2, not both")
    if arguments.step1 is not None or arguments.step2 is not None:
        grid["step1"] = values(arguments.step1 or "0", "--step1")
        grid["step2"] = values(arguments.step2 or "0", "--step2")
    else:
        grid["step1"] = values(arguments.step or "10", "--step")
        grid["step2"] = None
    grid["comm_step"] = values(arguments.comm_step, "--comm-step") if arguments.comm_step else [None]
    grid["sample_period"] = values(arguments.sample_period, "--sample-period") if arguments.sample_period else [1e-3]
    try:
        grid["poles"] = ([parse_complex_list(text, "--poles") for text in arguments.poles.split(";")]
                         if arguments.poles else [list(THESIS_POLES)])
    except InputError as error:
        problems.extend(error.problems)
    if problems:
        raise CommandLineError(problems)
    swept = {name for name, values in grid.items() if values is not None and len(values) > 1}
    if grid["step2"] is not None:
        swept |= {"step1", "step2"}
    return grid, swept


def _study_problems(arguments):
    """Problems of the options sweep, envelope and payload share."""
    problems = []
    if not arguments.stop_time > 0:
        problems.append(f"--stop-time must be > 0 s; got {arguments.stop_time:g}")
    if arguments.workers is not None and not arguments.workers >= 1:
        problems.append(f"--workers must be a whole number >= 1; got {arguments.workers}")
    return problems


def _command_sweep(arguments):
    problems = _study_problems(arguments)
    try:
        grid, swept = _sweep_grid(arguments)
        cases = sweep_cases(**grid)
    except InputError as error:
        problems += error.problems
    if problems:
        raise CommandLineError(problems)
    out = Path(arguments.out)
    fmus = _fmus(arguments.fmu_dir or out / "fmus")
    print(f"sweep: {len(cases)} cases ({', '.join(sorted(swept)) or 'one point'}) into {out}; "
          f"{'scheduler ' + arguments.scheduler if arguments.scheduler else 'a local Dask cluster'}")
    rows = run_sweep(cases, out, Path(fmus["PlanarArm"]).parent, swept=swept, scheduler=arguments.scheduler,
                     workers=arguments.workers, stop_time=arguments.stop_time, retry_failed=arguments.retry_failed)
    failed = [row for row in rows if row["stable"] != "Y"]
    print(f"wrote {out / 'sweep.csv'}: {len(rows)} rows, {len(failed)} unstable or failed")
    return 0


def _study_grid(arguments, parsers):
    """The value lists of a study's flags (``name -> (flag, default)``); every problem raised at once."""
    problems = _study_problems(arguments)
    values = {}
    for name, (flag, default) in parsers.items():
        try:
            values[name] = parse_values(getattr(arguments, name), flag) if getattr(arguments, name) else default
        except InputError as error:
            problems += error.problems
    if problems:
        raise CommandLineError(problems)
    return values


def _command_envelope(arguments):
    out = Path(arguments.out)
    grid = _study_grid(arguments, {"theta2": ("--theta2", ENVELOPE_THETA2), "step": ("--step", ENVELOPE_STEPS)})
    sweep_cases(theta2=tuple(grid["theta2"]), step1=tuple(grid["step"]))  # refuses a bad grid before any build
    fmus = _fmus(arguments.fmu_dir or out / "fmus")
    envelope_study(out, Path(fmus["PlanarArm"]).parent, theta2=grid["theta2"], steps=grid["step"],
                   scheduler=arguments.scheduler, workers=arguments.workers, stop_time=arguments.stop_time,
                   retry_failed=arguments.retry_failed)
    print(f"wrote {out / 'envelope.md'} and {out / 'sweep.csv'}")
    return 0


def _command_payload(arguments):
    out = Path(arguments.out)
    grid = _study_grid(arguments, {"payload": ("--payload", PAYLOADS), "theta2": ("--theta2", PAYLOAD_THETA2)})
    sweep_cases(theta2=tuple(grid["theta2"]), step1=(arguments.step,), payload=tuple(grid["payload"]))
    fmus = _fmus(arguments.fmu_dir or out / "fmus")
    payload_study(out, Path(fmus["PlanarArm"]).parent, payloads=grid["payload"], theta2=grid["theta2"],
                  step=arguments.step, scheduler=arguments.scheduler, workers=arguments.workers,
                  stop_time=arguments.stop_time, retry_failed=arguments.retry_failed)
    print(f"wrote {out / 'payload.md'} and {out / 'sweep.csv'}")
    return 0


def _command_conclusions(arguments):
    problems = _study_problems(arguments)
    if problems:
        raise CommandLineError(problems)
    out = Path(arguments.out)
    fmus = _fmus(arguments.fmu_dir or out / "fmus")
    rows, pairs = (QUICK_ROWS, QUICK_POLE_PAIRS) if arguments.quick else (TABLE_V8_CASES, REAL_POLE_PAIRS)
    print(f"conclusions: {len(rows)} rows of Table V.8, {len(pairs)} pairs of real poles, into {out}; "
          f"{'scheduler ' + arguments.scheduler if arguments.scheduler else 'a local Dask cluster'}")
    started = time.perf_counter()
    conclusions(out, Path(fmus["PlanarArm"]).parent, scheduler=arguments.scheduler, workers=arguments.workers,
                rows=rows, pole_pairs=pairs, stop_time=arguments.stop_time, retry_failed=arguments.retry_failed)
    print(f"wrote {out / 'conclusions.md'}, {out / 'reduced_order.csv'}, {out / 'slip_remedies.csv'} and "
          f"{out / 'figures'} in {time.perf_counter() - started:.0f} s")
    return 0


def _command_reproduce(arguments):
    if not arguments.workers >= 1:
        raise CommandLineError(f"--workers must be a whole number >= 1; got {arguments.workers}")
    return reproduce(Path(arguments.out), workers=arguments.workers, quick=arguments.quick, fmu_dir=arguments.fmu_dir)


def _add_sweep_run_options(parser, stop_time_help, out_help):
    """The options of every command that runs a sweep on Dask: its length, cluster, folder and FMUs."""
    parser.add_argument("--stop-time", type=_finite_float("--stop-time"), default=15.0, help=stop_time_help)
    parser.add_argument("--scheduler", help="address of a running Dask scheduler, tcp://HOST:PORT")
    parser.add_argument("--workers", type=int, help="local cluster: worker processes (default: one per core)")
    parser.add_argument("--out", required=True, help=out_help)
    parser.add_argument("--retry-failed", action="store_true",
                        help="run the cases stored as failed (a run that did not reach the end) again")
    parser.add_argument("--fmu-dir", help="use (or build into) this directory of FMUs (default OUT/fmus)")


def build_parser():
    parser = _Parser(prog="armcosim", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    design = commands.add_parser("design", help="compensator parameters (Tables V.1-V.7)")
    design.add_argument("--theta1", type=_finite_float("--theta1"), default=0.0, help="theta10 [deg]")
    design.add_argument("--theta2", type=_finite_float("--theta2"), default=0.0, help="theta20 [deg]")
    design.add_argument("--poles", help="six closed-loop poles, comma-separated complex literals")
    design.add_argument("--observer-poles", help="four roots of |Q(s)|, comma-separated")
    design.add_argument("--kv", type=_finite_float("--kv"), help="drive constant kv [rad/(V.s)]")
    design.add_argument("--json", action="store_true", help="print a JSON object instead")
    design.set_defaults(handler=_command_design)

    build = commands.add_parser("build", help="build the FMUs (and the closed-loop FMU and SSP) into a directory")
    build.add_argument("--out", required=True, help="output directory")
    build.add_argument("--platforms", default=",".join(PLATFORMS),
                       help=f"binaries of the native FMUs, comma-separated from {', '.join(PLATFORMS)} (default all)")
    build.set_defaults(handler=_command_build)

    simulate = commands.add_parser("simulate", help="co-simulate the loop for a step or ramp command")
    simulate.add_argument("--theta1", type=_finite_float("--theta1"), default=0.0, help="theta10 [deg]")
    simulate.add_argument("--theta2", type=_finite_float("--theta2"), default=0.0, help="theta20 [deg]")
    simulate.add_argument("--step", type=_finite_float("--step"), help="command step dv1 [deg] (and dv2 unless --step2)")
    simulate.add_argument("--line", type=_finite_float("--line"),
                          help="instead: the tip along the thesis' straight line to x = 0.70 m in this many seconds "
                               "(start at --theta1 133.95 --theta2 32.61 for Figs. V.16-V.17)")
    simulate.add_argument("--command-file", help="instead: a CSV with columns time [s], v1, v2 [rad]")
    simulate.add_argument("--step2", type=_finite_float("--step2"), help="command step dv2 of joint 2 [deg]")
    simulate.add_argument("--ramp", type=_finite_float("--ramp"), help="reach the step by a ramp of this duration [s]")
    simulate.add_argument("--plant", default="nonlinear", help="nonlinear, linear, or the path of a plant FMU")
    simulate.add_argument("--controller", default="continuous",
                          help="continuous (PolePlacementController), digital (DigitalPolePlacementController), "
                               "or the path of a controller FMU with inputs v1, v2, y1, y2 and outputs u1, u2")
    simulate.add_argument("--sample-period", type=_finite_float("--sample-period"),
                          help="digital controller: sample period T [s] (default 0.001); the communication "
                               "step defaults to it")
    simulate.add_argument("--design-method", choices=DESIGN_METHODS,
                          help="digital controller: delta (the redesign, default), zoh or tustin (emulations)")
    simulate.add_argument("--stop-time", type=_finite_float("--stop-time"), default=15.0, help="[s]")
    simulate.add_argument("--comm-step", type=_finite_float("--comm-step"), help="communication step [s]")
    simulate.add_argument("--extrapolation", type=int, default=2, help="input extrapolation order 0, 1 or 2")
    simulate.add_argument("--fixed-step", action="store_true", help="do not refine the start of the transient")
    simulate.add_argument("--force", action="store_true", help="run a coupling predicted to diverge (warns)")
    simulate.add_argument("--output-interval", type=_finite_float("--output-interval"), help="recording interval [s]")
    simulate.add_argument("--out", help="CSV file of the run (SI units)")
    simulate.add_argument("--plot", help="PNG of the thesis' four panels")
    simulate.add_argument("--fmu-dir", help="use (or build into) this directory of FMUs")
    simulate.set_defaults(handler=_command_simulate)

    export = commands.add_parser("export-c", help="the digital controller as a native C FMU (no Python at run time)")
    export.add_argument("--theta1", type=_finite_float("--theta1"), default=0.0, help="theta1_eq [deg]")
    export.add_argument("--theta2", type=_finite_float("--theta2"), default=0.0, help="theta2_eq [deg]")
    export.add_argument("--sample-period", type=_finite_float("--sample-period"), required=True, help="T [s]")
    export.add_argument("--poles", help="six closed-loop poles (s-plane), comma-separated complex literals")
    export.add_argument("--observer-poles", help="four roots of |Q(s)| (s-plane), comma-separated")
    export.add_argument("--design-method", choices=DESIGN_METHODS, default="delta",
                        help="delta (the redesign, default), zoh or tustin (emulations)")
    export.add_argument("--out", required=True, help="output directory")
    export.add_argument("--platforms", default=",".join(PLATFORMS),
                        help=f"binaries to build, comma-separated from {', '.join(PLATFORMS)} (default all)")
    export.set_defaults(handler=_command_export_c)

    sweep = commands.add_parser(
        "sweep", help="Table V.8 rows over a grid of cases, on Dask (write --name=value for values starting with -)")
    sweep.add_argument("--theta1", default="0", help="theta10 [deg]: a,b,c or start:stop:step")
    sweep.add_argument("--theta2", default="0", help="theta20 [deg]: a,b,c or start:stop:step")
    sweep.add_argument("--step", help="step of both joint commands [deg] (default 10)")
    sweep.add_argument("--step1", help="step of joint 1 [deg] (with --step2: their product)")
    sweep.add_argument("--step2", help="step of joint 2 [deg]")
    sweep.add_argument("--payload", default="0", help="point mass at the tip [kg] (the design does not know it)")
    sweep.add_argument("--poles", help="pole sets separated by ';', each six complex literals separated by ','")
    sweep.add_argument("--comm-step", help="communication step [s] (default: the controller's default)")
    sweep.add_argument("--controller", default="continuous", help="continuous, digital, or both: continuous,digital")
    sweep.add_argument("--sample-period", help="digital controller: T [s] (default 0.001)")
    _add_sweep_run_options(sweep, stop_time_help="[s] (Table V.8: 15)",
                           out_help="output directory (sweep.csv, cases/); a rerun resumes")
    sweep.set_defaults(handler=_command_sweep)

    for name, handler, text in (("envelope", _command_envelope, "the operating envelope: theta20 x step maps"),
                                ("payload", _command_payload, "payload robustness: stability and overshoot")):
        command = commands.add_parser(name, help=text + " (a sweep on Dask, with a report)")
        command.add_argument("--theta2", help="theta20 [deg]: a,b,c or start:stop:step (write --theta2=...)")
        if name == "envelope":
            command.add_argument("--step", help="steps of both joints [deg] (default 5:60:5)")
        else:
            command.add_argument("--payload", help="payloads [kg] (default 0,0.25,0.5,1,1.5,2,3)")
            command.add_argument("--step", type=_finite_float("--step"), default=10.0, help="step of both joints [deg]")
        _add_sweep_run_options(command, stop_time_help="[s]", out_help="output directory; a rerun resumes")
        command.set_defaults(handler=handler)

    answers = commands.add_parser(
        "conclusions", help="Chapter VI's open questions: the fourth-order approximation, torque and ramp against slip")
    answers.add_argument("--out", required=True, help="output directory (conclusions.md, reduced_order.csv, "
                                                      "slip_remedies.csv, figures/); a rerun resumes")
    answers.add_argument("--stop-time", type=_finite_float("--stop-time"), default=15.0,
                         help="[s] of each Table V.8 case (Table V.8: 15)")
    answers.add_argument("--quick", action="store_true",
                         help="a smoke test: rows 0/0/10 and 0/0/30, real poles -90, -80 only")
    answers.add_argument("--retry-failed", action="store_true", help="run the cases stored as failed again")
    answers.add_argument("--scheduler", help="address of a running Dask scheduler, tcp://HOST:PORT")
    answers.add_argument("--workers", type=int, help="local cluster: worker processes (default: one per core)")
    answers.add_argument("--fmu-dir", help="use (or build into) this directory of FMUs (default OUT/fmus)")
    answers.set_defaults(handler=_command_conclusions)

    study = commands.add_parser("reproduce", help="all of Chapter V: tables, figures, report")
    study.add_argument("--out", required=True, help="output directory")
    study.add_argument("--workers", type=int, default=2, help="parallel processes (Dask)")
    study.add_argument("--quick", action="store_true", help="a reduced case set (for tests)")
    study.add_argument("--fmu-dir", help="use (or build into) this directory of FMUs")
    study.set_defaults(handler=_command_reproduce)
    return parser


#: Commands whose work survives an interruption: a rerun on the same --out does only what is missing.
RESUMABLE = ("sweep", "envelope", "payload", "reproduce", "conclusions")


def _one_line_warning(message, category, filename, lineno, line=None):
    return f"armcosim: warning: {message}\n"


def main(argv=None):
    """Entry point of ``armcosim``; returns the exit status (130 after Ctrl-C)."""
    parser = build_parser()
    arguments = parser.parse_args(argv)
    shown = warnings.formatwarning
    warnings.formatwarning = _one_line_warning  # one line per warning, as the errors
    try:
        return arguments.handler(arguments)
    except KeyboardInterrupt:
        resume = "; rerun to resume" if arguments.command in RESUMABLE else ""
        print(f"armcosim {arguments.command}: interrupted{resume}", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.
        return 0
    except (ValueError, CoSimulationError, OSError, CompilerNotFoundError, CompilationError) as error:
        # Bad input is a ValueError subclass with a readable message; a failing FMU call or a
        # diverging loop a CoSimulationError; a missing file an OSError; no C compiler, or one that
        # failed, for the native FMUs.
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        print(f"armcosim {arguments.command}: error: {message}", file=sys.stderr)
        return 2
    finally:
        warnings.formatwarning = shown


if __name__ == "__main__":
    sys.exit(main())

"""Command line interface ``armcosim`` (also ``python -m cosim``).

Sub-commands: ``design`` (Tables V.1-V.7), ``build`` (the FMUs), ``simulate`` (one co-simulated
experiment) and ``reproduce`` (all of Chapter V). Angles on the command line are in degrees; all
files are SI. Bad input ends with a one-line message and exit status 2, never a traceback.
"""
import argparse
import json
import math
import sys

__all__ = ["main", "parse_complex_list"]


class CommandLineError(ValueError):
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
    from controller_fmu import THESIS_OBSERVER_POLES, THESIS_POLES, manipulator_design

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

    from . import commands as extra_commands

    extra_commands.register(commands, _finite_float)
    return parser


def main(argv=None):
    """Entry point of ``armcosim``; returns the exit status."""
    from .master import CoSimulationError

    parser = build_parser()
    arguments = parser.parse_args(argv)
    try:
        return arguments.handler(arguments)
    except BrokenPipeError:  # output piped into head & co.
        return 0
    except (ValueError, CoSimulationError, OSError) as error:
        # Bad input is a ValueError subclass with a readable message; a failing FMU call or a
        # diverging loop a CoSimulationError; a missing file an OSError.
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        print(f"armcosim {arguments.command}: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

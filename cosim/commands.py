"""The ``build``, ``simulate`` and ``reproduce`` sub-commands of ``armcosim``."""
from pathlib import Path

__all__ = ["register"]


def _command_build(arguments):
    from .build import build_fmus

    paths = build_fmus(Path(arguments.out))
    for name, path in paths.items():
        print(f"{name}: {path}")
    return 0


def register(commands, finite_float):
    """Add the sub-commands to the ``armcosim`` parser's sub-parser collection."""
    build = commands.add_parser("build", help="build the FMUs into a directory")
    build.add_argument("--out", required=True, help="output directory")
    build.set_defaults(handler=_command_build)

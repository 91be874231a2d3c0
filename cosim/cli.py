"""Command line interface `armcosim` (filled in by the design, build and simulate commands)."""
import sys


def main(argv=None):
    print("armcosim: no commands yet", file=sys.stderr)
    return 2

"""Wall time of ``armcosim conclusions`` (Chapter VI's questions) from nothing, and of a rerun that resumes.

Run: python benchmarks/bench_conclusions.py [--workers 2]

The first run builds the FMUs and co-simulates every case; the rerun on the same folder finds every
case written and computes none (the linear analysis and the report only).
"""
import argparse
import tempfile
import time
from pathlib import Path

from cosim.fmi.build import build_fmus
from cosim.thesis.conclusions import conclusions


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    arguments = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        out = Path(directory)
        started = time.perf_counter()
        build_fmus(out / "fmus")
        built = time.perf_counter() - started
        first = conclusions(out, out / "fmus", workers=arguments.workers, progress=False)
        wall = time.perf_counter() - started
        again = conclusions(out, out / "fmus", workers=arguments.workers, progress=False)
        cases = len(list((out / "sweep" / "cases").glob("*.json")))
    print(f"armcosim conclusions: {wall:.0f} s wall on {arguments.workers} workers ({built:.0f} s of it the FMU build), "
          f"{cases} cases; a rerun that resumes: {again['elapsed']:.0f} s")
    saved = sum(1 for row in first["remedies"] if row["slip"] == "Y" and row["ramp_needed"] != float("inf"))
    print(f"rows that slip saved by a ramp: {saved} of {sum(row['slip'] == 'Y' for row in first['remedies'])}")


if __name__ == "__main__":
    main()

"""Where the time of one Chapter V case goes: cProfile of ``simulate_case`` (Table V.8's first row,
nonlinear arm, 15 s), on the pythonfmu or the native units.

Run: python benchmarks/profile_case.py [--units native|python] [--case V8_0_0_10_nonlinear] [--top 12]
"""
import argparse
import cProfile
import dataclasses
import pstats
import tempfile
import time
from pathlib import Path

from cosim.fmi.build import build_fmus
from cosim.thesis.cases import chapter_v_cases
from cosim.thesis.experiments import simulate_case


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--units", default="native", choices=("native", "python"))
    parser.add_argument("--case", default="V8_0_0_10_nonlinear")
    parser.add_argument("--top", type=int, default=12)
    arguments = parser.parse_args()
    case = next(c for c in chapter_v_cases() if c.name == arguments.case)
    with tempfile.TemporaryDirectory() as directory:
        fmu_dir = Path(directory)
        build_fmus(fmu_dir)
        if arguments.units == "native":
            from cosim.thesis.native import build_study_units

            why_not = build_study_units(fmu_dir)
            if why_not:
                raise SystemExit(f"the native units cannot be built here: {why_not}")
            case = dataclasses.replace(case, units="native")
            simulate_case(dataclasses.replace(case, stop_time=0.1), fmu_dir)  # builds the design's controller
        profile = cProfile.Profile()
        started = time.perf_counter()
        profile.enable()
        simulate_case(case, fmu_dir)
        profile.disable()
        wall = time.perf_counter() - started
    print(f"{case.name} on the {arguments.units} units: {wall:.2f} s wall under the profiler "
          f"({case.stop_time:g} s simulated)")
    stats = pstats.Stats(profile)
    stats.sort_stats("tottime").print_stats(arguments.top)


if __name__ == "__main__":
    main()

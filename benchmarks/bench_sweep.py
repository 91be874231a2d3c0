"""Throughput of ``armcosim sweep``: cases per minute with 1 and 2 Dask workers on this machine
(goal: 2 workers at least 1.8 times one). Each case is a Table V.8 row: the linear and the nonlinear
co-simulation, 15 s each, on the native units (``--units python``: the pythonfmu units). The local
cluster is the one ``armcosim sweep`` starts (``cosim.thesis.sweep.local_cluster``: its Dask settings
included); it is started and the FMUs are built before the clock runs -- with the native units also the
controller of each design of the grid, unless ``--cold`` (then the first sweep builds them, in its time).
The workers import the sweep's modules as they start (they run this script's imports, as a user's run
them for ``armcosim``), so the clock holds what a sweep does once its cluster is up.

Run: python benchmarks/bench_sweep.py [--cases 12] [--workers 1,2] [--units native|python] [--cold]
"""
import argparse
import tempfile
import time
from pathlib import Path

from cosim.fmi.build import build_fmus
from cosim.thesis.experiments import case_fmus
from cosim.thesis.native import build_study_units
from cosim.thesis.sweep import local_cluster, run_sweep, sweep_cases


def throughput(cases, fmu_dir, workers, folder, units):
    """Cases per minute of one sweep on a fresh local cluster of ``workers`` processes."""
    with local_cluster(workers) as cluster:
        started = time.perf_counter()
        run_sweep(cases, folder, fmu_dir, swept={"theta2", "step1"}, scheduler=cluster.scheduler_address,
                  progress=False, units=units)
        return len(cases) / (time.perf_counter() - started) * 60.0


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=12, help="cases in the grid (a multiple of 2 and 3 is fair)")
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--units", default="native", choices=("native", "python"))
    parser.add_argument("--cold", action="store_true", help="native units: the designs' controllers built in the clock")
    arguments = parser.parse_args()
    counts = [int(w) for w in arguments.workers.split(",")]
    theta2 = [float(a) for a in range(-150, 180, 30)]
    grid = sweep_cases(theta2=tuple(theta2), step1=(10.0, 30.0))[: arguments.cases]
    with tempfile.TemporaryDirectory() as directory:
        fmus = build_fmus(Path(directory) / "fmus")
        fmu_dir = Path(fmus["PlanarArm"]).parent
        if arguments.units == "native":
            why_not = build_study_units(fmu_dir)
            if why_not:
                raise SystemExit(f"the native units cannot be built here: {why_not}")
            if not arguments.cold:
                for case in grid:
                    case_fmus(case.thesis_cases(units="native")[0], fmu_dir)
        results = {}
        for workers in counts:
            results[workers] = throughput(grid, fmu_dir, workers, Path(directory) / f"sweep_{workers}", arguments.units)
            print(f"{workers} worker(s): {results[workers]:6.1f} cases per minute ({len(grid)} cases, "
                  f"{arguments.units} units)")
        if 1 in results:
            for workers, rate in results.items():
                if workers != 1:
                    print(f"speed-up with {workers} workers: {rate / results[1]:.2f} x")


if __name__ == "__main__":
    main()

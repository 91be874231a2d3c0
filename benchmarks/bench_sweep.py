"""Throughput of ``armcosim sweep``: cases per minute with 1 and with 2 Dask workers on this machine
(goal: 2 workers at least 1.8 times one). Each case is a Table V.8 row: the linear and the nonlinear
co-simulation, 15 s each. The local cluster is started before the clock runs.

Run: python benchmarks/bench_sweep.py [--cases 12] [--workers 1,2]
"""
import argparse
import tempfile
import time
from pathlib import Path

from dask.distributed import LocalCluster

from cosim.fmi.build import build_fmus
from cosim.thesis.sweep import run_sweep, sweep_cases


def throughput(cases, fmu_dir, workers, folder):
    """Cases per minute of one sweep on a fresh local cluster of ``workers`` processes."""
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        started = time.perf_counter()
        run_sweep(cases, folder, fmu_dir, swept={"theta2", "step1"}, scheduler=cluster.scheduler_address,
                  progress=False)
        return len(cases) / (time.perf_counter() - started) * 60.0


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=12, help="cases in the grid (a multiple of 2 and 3 is fair)")
    parser.add_argument("--workers", default="1,2")
    arguments = parser.parse_args()
    counts = [int(w) for w in arguments.workers.split(",")]
    theta2 = [float(a) for a in range(-150, 180, 30)]
    grid = sweep_cases(theta2=tuple(theta2), step1=(10.0, 30.0))[: arguments.cases]
    with tempfile.TemporaryDirectory() as directory:
        fmus = build_fmus(Path(directory) / "fmus")
        fmu_dir = Path(fmus["PlanarArm"]).parent
        results = {}
        for workers in counts:
            results[workers] = throughput(grid, fmu_dir, workers, Path(directory) / f"sweep_{workers}")
            print(f"{workers} worker(s): {results[workers]:6.1f} cases per minute ({len(grid)} cases)")
        if 1 in results:
            for workers, rate in results.items():
                if workers != 1:
                    print(f"speed-up with {workers} workers: {rate / results[1]:.2f} x")


if __name__ == "__main__":
    main()

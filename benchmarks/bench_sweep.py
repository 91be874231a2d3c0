"""Throughput of ``armcosim sweep``: cases per minute with 1 and 2 Dask workers on this machine
(goal: 2 workers at least 1.8 times one). Each case is a Table V.8 row: the linear and the nonlinear
co-simulation, 15 s each, on the native units (``--units python``: the pythonfmu units). The local
cluster is the one ``armcosim sweep`` starts (``cosim.thesis.cluster.local_cluster``: its Dask settings
included); it is started and the FMUs are built before the clock runs -- with the native units also the
controller of each design of the grid, unless ``--cold`` (then the first sweep builds them, in its time).
The workers import the sweep's modules as they start (they run this script's imports, as a user's run
them for ``armcosim``), so the clock holds what a sweep does once its cluster is up.

Beside it, how this machine scales independent work: the speed-up that two processes of the same
pure-Python loop get over one (alone, then two at once), after each round of sweeps. On a 2-core VM
whose cores the host shares with others it varies from minute to minute (1.15-2.5 x, median 1.45,
in eight rounds on an idle guest: the loop alone is as unsteady as the pair), and a sweep's speed-up
varies with it. Every measurement is repeated (``--repeat``), interleaved, and given as best-of and
median.

Run: python benchmarks/bench_sweep.py [--cases 12] [--workers 1,2] [--repeat 3] [--units native|python] [--cold]
"""
import argparse
import multiprocessing
import statistics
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


def _spin(iterations, results):
    """Fixed pure-Python work; its wall time into ``results``."""
    started = time.perf_counter()
    total = 0.0
    for k in range(iterations):
        total += k * 0.5
    results.put(time.perf_counter() - started)


def ceiling(iterations=20_000_000):
    """The speed-up two processes of independent work get on this machine now: 2 t1 / t2, with t1 the
    wall of the loop alone and t2 that of the slower of two copies run at once."""
    context = multiprocessing.get_context("spawn")
    walls = {}
    for count in (1, 2):
        results = context.Queue()
        processes = [context.Process(target=_spin, args=(iterations, results)) for _ in range(count)]
        for process in processes:
            process.start()
        for process in processes:
            process.join()
        walls[count] = max(results.get() for _ in processes)
    return 2.0 * walls[1] / walls[2]


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=12, help="cases in the grid (a multiple of 2 and 3 is fair)")
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--units", default="native", choices=("native", "python"))
    parser.add_argument("--cold", action="store_true", help="native units: the designs' controllers built in the clock")
    parser.add_argument("--repeat", type=int, help="sweeps per worker count, interleaved (best-of, median); default 3, "
                        "with --cold 1")
    arguments = parser.parse_args()
    if arguments.repeat is None:
        arguments.repeat = 1 if arguments.cold else 3
    if arguments.repeat < 1:
        raise SystemExit(f"--repeat must be a whole number >= 1; got {arguments.repeat}")
    if arguments.cold and arguments.repeat != 1:
        raise SystemExit("--cold: the first sweep builds the designs, the others find them; use --repeat 1")
    counts = [int(w) for w in arguments.workers.split(",")]
    theta2 = tuple(float(a) for a in range(-150, 180, 30))
    # 22 cases with steps of 10 and 30 deg, then (for --cases above 22) steps of 20 deg
    grid = sweep_cases(theta2=theta2, step1=(10.0, 30.0)) + sweep_cases(theta2=theta2, step1=(20.0,))
    grid = grid[: arguments.cases]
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
        results = {workers: [] for workers in counts}
        ceilings = []
        for run in range(arguments.repeat):
            for workers in counts:
                results[workers].append(throughput(grid, fmu_dir, workers, Path(directory) / f"sweep_{workers}_{run}",
                                                   arguments.units))
            if 1 in counts and len(counts) > 1:
                ceilings.append(ceiling())
        for workers, rates in results.items():
            print(f"{workers} worker(s): {max(rates):6.1f} cases per minute best of {len(rates)}, median "
                  f"{statistics.median(rates):6.1f} ({len(grid)} cases, {arguments.units} units)")
        if 1 in results:
            for workers, rates in results.items():
                if workers != 1:
                    best = max(rates) / max(results[1])
                    median = statistics.median(rates) / statistics.median(results[1])
                    print(f"speed-up with {workers} workers: {best:.2f} x best of {len(rates)} over best, {median:.2f} x "
                          "median over median")
            if ceilings:
                print(f"this machine, two processes of independent work against one: best "
                      f"{max(ceilings):.2f} x, median {statistics.median(ceilings):.2f} x")


if __name__ == "__main__":
    main()

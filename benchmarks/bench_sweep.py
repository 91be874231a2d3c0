"""Throughput of ``armcosim sweep``: cases per minute with 1 and 2 Dask workers on this machine
(goal: 2 workers at least 1.8 times one). Each case is a Table V.8 row: the linear and the nonlinear
co-simulation, 15 s each, on the native units (``--units python``: the pythonfmu units). The grid is
theta10 = 0 and 90 deg x theta20 = -150..150 deg by 30 x steps of 10, 30 and 20 deg: 66 cases, 22 designs
(``--cases N``: its first N; the first 12 are the grid of this benchmark's first versions). A native
case takes some 50 ms now, so that a sweep of 12 lasts about half a second on one worker, of which
the start of the sweep on a running cluster (its client, the first tasks) is a tenth: 66 cases
measure the rate at which a sweep does its cases rather than its start. The local
cluster is the one ``armcosim sweep`` starts (``cosim.thesis.cluster.local_cluster``: its Dask settings
included); it is started and the FMUs are built before the clock runs -- with the native units also the
controller of each design of the grid, unless ``--cold`` (then the first sweep builds them, in its time).
The workers import the sweep's modules as they start (they run this script's imports, as a user's run
them for ``armcosim``), so the clock holds what a sweep does once its cluster is up.

The speed-up is measured in pairs: each round runs the grid on 1 worker and on 2 workers back to back
(in the order 1, 2, then 2, 1 in the next round, so that a drift of the machine's speed favours
neither), and the speed-up of a round is the ratio of its two rates; the summary gives the median
of the rounds' ratios and their range, beside the best and median rates. On a 2-core VM whose cores
the host shares with others, the speed of each sweep varies by +-25 % from one minute to the next,
and a ratio of two unpaired measurements by more than the speed-up itself.

Beside it, after each round, what this machine gives the same work now without any scheduler: the
grid run by one plain process, then split in two halves run by two processes at once (a design's
cases together, each process importing first and all starting at a barrier); the ratio of the two
walls is the speed-up a perfect scheduler would get in that minute, and the sweep's speed-up is also
given as a share of it. On Linux each sweep's line also gives the share of the machine's CPU time
the host took from this guest meanwhile ("steal", /proc/stat).

Run: python benchmarks/bench_sweep.py [--cases 66] [--workers 1,2] [--repeat 6] [--units native|python] [--cold]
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


def cpu_times():
    """This machine's CPU time so far as /proc/stat counts it: (all, stolen by the host) in ticks;
    None where there is no /proc/stat."""
    try:
        with open("/proc/stat") as handle:
            fields = [int(value) for value in handle.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    # user nice system idle iowait irq softirq steal (guest time is already in user)
    return sum(fields[:8]), (fields[7] if len(fields) > 7 else 0)


def throughput(cases, fmu_dir, workers, folder, units):
    """Cases per minute of one sweep on a fresh local cluster of ``workers`` processes, and the share
    of the machine's CPU time the host stole meanwhile (None where unknown)."""
    with local_cluster(workers) as cluster:
        before = cpu_times()
        started = time.perf_counter()
        run_sweep(cases, folder, fmu_dir, swept={"theta1", "theta2", "step1"}, scheduler=cluster.scheduler_address,
                  progress=False, units=units)
        rate = len(cases) / (time.perf_counter() - started) * 60.0
        after = cpu_times()
    stolen = None
    if before is not None and after is not None and after[0] > before[0]:
        stolen = (after[1] - before[1]) / (after[0] - before[0])
    return rate, stolen


def _run_share(cases, fmu_dir, units, barrier, results):
    """(In a process of its own.) The same work as a sweep's tasks for ``cases`` (each case's loops and
    FMU identities, nothing written), started with the others at ``barrier``; its wall into ``results``."""
    from cosim.thesis.cases import STOP_TIME
    from cosim.thesis.sweep import _sweep_rows  # what a sweep's task runs (its cases in order)

    barrier.wait()
    started = time.perf_counter()
    _sweep_rows(cases, str(fmu_dir), STOP_TIME, units)
    results.put(time.perf_counter() - started)


def without_dask(cases, fmu_dir, units, processes):
    """The wall of the grid split in ``processes`` equal parts (a design's cases together), each run by a
    plain process of its own at the same time, without Dask: the slowest part's. Its ratio for 1 and
    2 processes is the speed-up this machine gives this work now, with no scheduler at all."""
    context = multiprocessing.get_context("spawn")
    barrier = context.Barrier(processes)
    results = context.Queue()
    size = -(-len(cases) // processes)
    workers = [context.Process(target=_run_share, args=(cases[k * size:(k + 1) * size], fmu_dir, units, barrier,
                                                        results)) for k in range(processes)]
    for worker in workers:
        worker.start()
    walls = [results.get() for _ in workers]
    for worker in workers:
        worker.join()
    return max(walls)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=66, help="cases of the grid, from its start (at most 66; a "
                        "multiple of 2 and 3 is fair)")
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--units", default="native", choices=("native", "python"))
    parser.add_argument("--cold", action="store_true", help="native units: the designs' controllers built in the clock")
    parser.add_argument("--repeat", type=int, help="rounds: sweeps per worker count, interleaved and paired; default 6, "
                        "with --cold 1")
    arguments = parser.parse_args()
    if arguments.repeat is None:
        arguments.repeat = 1 if arguments.cold else 6
    if arguments.repeat < 1:
        raise SystemExit(f"--repeat must be a whole number >= 1; got {arguments.repeat}")
    if arguments.cold and arguments.repeat != 1:
        raise SystemExit("--cold: the first sweep builds the designs, the others find them; use --repeat 1")
    counts = [int(w) for w in arguments.workers.split(",")]
    theta2 = tuple(float(a) for a in range(-150, 180, 30))
    # at theta10 = 0, then 90 deg: 22 cases with steps of 10 and 30 deg, then 11 with steps of 20 deg
    grid = [case for theta1 in (0.0, 90.0) for steps in ((10.0, 30.0), (20.0,))
            for case in sweep_cases(theta1=(theta1,), theta2=theta2, step1=steps)]
    if not 1 <= arguments.cases <= len(grid):
        raise SystemExit(f"--cases must be a whole number in [1, {len(grid)}]; got {arguments.cases}")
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
        rates = {workers: [] for workers in counts}
        steals = {workers: [] for workers in counts}
        ceilings = []
        for run in range(arguments.repeat):
            line = []
            for workers in (counts if run % 2 == 0 else counts[::-1]):
                rate, stolen = throughput(grid, fmu_dir, workers, Path(directory) / f"sweep_{workers}_{run}",
                                          arguments.units)
                rates[workers].append(rate)
                steals[workers].append(stolen)
                line.append(f"{workers} worker(s) {rate:6.1f}/min" + ("" if stolen is None else
                                                                      f" (steal {100 * stolen:4.1f} %)"))
            if counts == [1, 2] and not arguments.cold:
                alone, pair = (without_dask(grid, fmu_dir, arguments.units, n) for n in (1, 2))
                ceilings.append(alone / pair)
                line.append(f"without Dask: 2 processes {ceilings[-1]:.2f} x 1")
            print(f"round {run + 1}: " + ", ".join(line), flush=True)
        for workers, values in rates.items():
            known = [value for value in steals[workers] if value is not None]
            print(f"{workers} worker(s): {max(values):6.1f} cases per minute best of {len(values)}, median "
                  f"{statistics.median(values):6.1f} ({len(grid)} cases, {arguments.units} units)"
                  + (f"; host steal median {100 * statistics.median(known):.1f} %" if known else ""))
        if 1 in rates:
            for workers, values in rates.items():
                if workers == 1:
                    continue
                paired = [value / alone for value, alone in zip(values, rates[1])]
                print(f"speed-up with {workers} workers, paired by round: median {statistics.median(paired):.2f} x "
                      f"(range {min(paired):.2f}-{max(paired):.2f} x over {len(paired)} rounds); best over best "
                      f"{max(values) / max(rates[1]):.2f} x")
            if ceilings:
                paired = [value / alone / ceiling for value, alone, ceiling in zip(rates[2], rates[1], ceilings)]
                print(f"this machine now, the same cases in 2 plain processes against 1 (no Dask): median "
                      f"{statistics.median(ceilings):.2f} x (range {min(ceilings):.2f}-{max(ceilings):.2f} x); "
                      f"the sweep's speed-up as a share of it: median {statistics.median(paired):.2f} "
                      f"(range {min(paired):.2f}-{max(paired):.2f})")


if __name__ == "__main__":
    main()

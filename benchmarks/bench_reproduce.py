"""Wall time of the whole Chapter V reproduction (goal 45 s, two processes), and with ``--breakdown``
where it goes: the wall of every Dask task, summed by the task's function (and the longest tasks).

Run: python benchmarks/bench_reproduce.py [--workers 2] [--breakdown]
"""
import argparse
import re
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from dask.callbacks import Callback

from cosim.thesis.reproduce import reproduce


class TaskTimes(Callback):
    """Wall of each task from its start to its end, as the scheduler of this process sees them."""

    def __init__(self):
        super().__init__()
        self.started = {}
        self.walls = []

    def _pretask(self, key, dsk, state):
        self.started[key] = time.perf_counter()

    def _posttask(self, key, result, dsk, state, worker_id):
        name = key[0] if isinstance(key, tuple) else key
        self.walls.append((time.perf_counter() - self.started.pop(key, time.perf_counter()), str(name)))


def print_breakdown(walls, top=8):
    by_function = defaultdict(lambda: [0, 0.0])
    for wall, name in walls:
        function = name.split("-", 1)[0]  # a delayed call's key: <function>-<uuid>
        by_function[function][0] += 1
        by_function[function][1] += wall
    print(f"task walls (sum {sum(w for w, _ in walls):.1f} s over {len(walls)} tasks):")
    for function, (count, total) in sorted(by_function.items(), key=lambda item: -item[1][1]):
        print(f"  {function:28s} {count:4d} tasks {total:8.1f} s")
    print("longest tasks: " + ", ".join(f"{name.split('-', 1)[0]} {wall:.1f} s" for wall, name in
                                        sorted(walls, reverse=True)[:top]))


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--breakdown", action="store_true", help="the wall of every Dask task, by function")
    arguments = parser.parse_args()
    times = TaskTimes()
    with tempfile.TemporaryDirectory() as directory:
        started = time.perf_counter()
        if arguments.breakdown:
            with times:
                reproduce(Path(directory), workers=arguments.workers)
        else:
            reproduce(Path(directory), workers=arguments.workers)
        wall = time.perf_counter() - started
        report = (Path(directory) / "report.md").read_text()
    summary = re.search(r"Slip column equal.*?rows\.", report, re.S)
    print(f"armcosim reproduce: {wall:.1f} s wall on {arguments.workers} processes")
    if summary:
        print(" ".join(summary.group(0).split()))
    if arguments.breakdown:
        print_breakdown(times.walls)


if __name__ == "__main__":
    main()

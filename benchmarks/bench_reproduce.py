"""Wall time of the whole Chapter V reproduction (target <= 120 s, goal 60 s, two processes).

Run: python benchmarks/bench_reproduce.py [--workers 2]
"""
import argparse
import re
import tempfile
import time
from pathlib import Path

from cosim.thesis.reproduce import reproduce


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--workers", type=int, default=2)
    arguments = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        started = time.perf_counter()
        reproduce(Path(directory), workers=arguments.workers)
        wall = time.perf_counter() - started
        report = (Path(directory) / "report.md").read_text()
    summary = re.search(r"Slip column equal.*?rows\.", report, re.S)
    print(f"armcosim reproduce: {wall:.1f} s wall on {arguments.workers} processes")
    if summary:
        print(" ".join(summary.group(0).split()))


if __name__ == "__main__":
    main()

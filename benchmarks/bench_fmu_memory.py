"""Memory kept per pythonfmu instance created and freed, for each of our FMUs.

    python benchmarks/bench_fmu_memory.py [--cycles 300] [--fmu-dir DIR] [--fmu NAME ...]

Each FMU is measured in a fresh Python process (one pythonfmu interpreter each): the FMU is extracted
once, instantiated, initialised and freed ``--warmup`` times, then ``--cycles`` times more; after
``gc.collect()`` the growth of the Python heap (tracemalloc, what Python code allocates and keeps) and
of the resident set (RSS, everything: also pythonfmu's C++ side) over those cycles is divided by the
cycle count. Without ``--fmu-dir`` the FMUs are built into a temporary folder first (cosim.fmi.build).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from cosim.fmi.build import FMU_NAMES, build_fmus

_CHILD = r"""
import gc, json, sys, tracemalloc
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

path, warmup, cycles = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
directory = extract(path)
md = read_model_description(directory)

def rss_kib():
    with open("/proc/self/status") as handle:
        for line in handle:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0

def cycle(k):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=f"i{k}")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    fmu.terminate()
    fmu.freeInstance()

tracemalloc.start()
for k in range(warmup):
    cycle(k)
gc.collect()
heap0, rss0 = tracemalloc.get_traced_memory()[0], rss_kib()
for k in range(cycles):
    cycle(warmup + k)
gc.collect()
heap1, rss1 = tracemalloc.get_traced_memory()[0], rss_kib()
print(json.dumps({"heap_per_cycle_kB": (heap1 - heap0) / cycles / 1000.0,
                  "rss_per_cycle_kB": (rss1 - rss0) * 1.024 / cycles}))
"""


def measure(path, warmup, cycles):
    """{"heap_per_cycle_kB", "rss_per_cycle_kB"} of one FMU, measured in a fresh process."""
    result = subprocess.run([sys.executable, "-c", _CHILD, str(path), str(warmup), str(cycles)],
                            capture_output=True, text=True, check=True)
    return json.loads(result.stdout.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=300)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--fmu-dir", help="the built FMUs (default: build them into a temporary folder)")
    parser.add_argument("--fmu", nargs="*", default=list(FMU_NAMES), help="which FMUs (default: all)")
    arguments = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="armcosim-bench-") as scratch:
        fmu_dir = Path(arguments.fmu_dir) if arguments.fmu_dir else Path(build_fmus(Path(scratch))["PlanarArm"]).parent
        print(f"{'FMU':34s} {'Python heap kB/cycle':>22s} {'RSS kB/cycle':>14s}   ({arguments.cycles} cycles "
              f"after {arguments.warmup})")
        for name in arguments.fmu:
            numbers = measure(fmu_dir / f"{name}.fmu", arguments.warmup, arguments.cycles)
            print(f"{name:34s} {numbers['heap_per_cycle_kB']:22.2f} {numbers['rss_per_cycle_kB']:14.2f}")


if __name__ == "__main__":
    main()

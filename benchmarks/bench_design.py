"""Time of one manipulator_design (target: well under 10 ms) and of place() on the arm.

Run: python benchmarks/bench_design.py
"""
import math
import statistics
import time

from controller_fmu import manipulator_design, place
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1


def time_call(function, repeats=200):
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples), min(samples)


def main():
    theta2 = math.radians(30.0)
    plant = linearize(0.0, theta2, TABLE_II_1)
    poles = [-3.2 - 0.2j, -3.2 + 0.2j, -900, -3 - 1j, -3 + 1j, -800]
    rows = [
        ("manipulator_design(theta2 = 30 deg)", lambda: manipulator_design(theta2)),
        ("place(linearised arm, thesis poles)", lambda: place(*plant, poles, [-0.5, -1, -1.1, -1.5])),
    ]
    print(f"{'call':42s} {'median [ms]':>12s} {'min [ms]':>10s}")
    for name, function in rows:
        median, fastest = time_call(function)
        print(f"{name:42s} {median * 1e3:12.3f} {fastest * 1e3:10.3f}")


if __name__ == "__main__":
    main()

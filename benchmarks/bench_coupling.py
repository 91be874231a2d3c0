"""Predicted stability limits of the Jacobi coupling (cosim.analysis.coupling) per extrapolation scheme,
for the thesis design (poles -900/-800) and Table V.7's (-90/-80), plant linearised at the design point.

Run: python benchmarks/bench_coupling.py
"""
import math

from controller_fmu import manipulator_design
from cosim.analysis.coupling import CouplingSetting, stability_limit
from cosim.thesis.cases import THESIS_V7_POLES
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

SCHEMES = (
    ("held inputs (FMI default)", CouplingSetting(0, 0, 0)),
    ("third-party plant: u held, y linear", CouplingSetting(0, 1, 0)),
    ("linear extrapolation, consistent u path", CouplingSetting(1, 1, 1)),
    ("quadratic extrapolation (default)", CouplingSetting(2, 2, 2)),
    ("inconsistent: plant u linear, u path held", CouplingSetting(1, 1, 0)),
)


def main():
    designs = (("Table V.1 design (-900, -800)", None), ("Table V.7 design (-90, -80)", THESIS_V7_POLES))
    print(f"{'scheme':45s} " + " ".join(f"{name:>30s}" for name, _ in designs))
    plant = linearize(0.0, 0.0, TABLE_II_1)
    realisations = []
    for _, poles in designs:
        design = manipulator_design(0.0) if poles is None else manipulator_design(0.0, poles=poles)
        realisations.append(design.compensator.state_space())
    for name, setting in SCHEMES:
        limits = [stability_limit(plant, realisation, setting) for realisation in realisations]
        print(f"{name:45s} " + " ".join(f"{1e3 * limit:27.3f} ms" for limit in limits))
    print("theta20 of the design point:", ", ".join(
        f"{angle} deg: {1e3 * stability_limit(linearize(0.0, math.radians(angle), TABLE_II_1), manipulator_design(math.radians(angle)).compensator.state_space(), CouplingSetting(2, 2, 2)):.3f} ms"
        for angle in (0, 30, 90, 135, -45)))


if __name__ == "__main__":
    main()

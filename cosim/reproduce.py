"""``armcosim reproduce``: all of Chapter V, linear and nonlinear, with our FMUs and master.

Every experiment is a :class:`Case`: a command on a plant FMU (PlanarArm or PlanarArmLinear) coupled
to PolePlacementController by :mod:`cosim.master`, plus, where a number is compared, the monolithic
reference loop of :mod:`cosim.reference`. The cases run in parallel processes through Dask (each
process has its own pythonfmu interpreter state); each writes its CSV as it goes
(``runs/<case>.csv.partial``, renamed when complete), and a rerun loads the completed ones instead of
simulating them again, so an interrupted reproduction resumes where it stopped.
"""
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Tuple

import numpy as np

__all__ = ["Case", "chapter_v_cases", "run_case", "reproduce"]

THESIS_V7_POLES = (-3.2 - 0.2j, -3.2 + 0.2j, -90.0, -3.0 - 1.0j, -3.0 + 1.0j, -80.0)
TABLE_V8_CASES = (
    (0, 0, 10), (0, 0, 30), (0, 0, 50),
    (0, 30, 10), (0, 30, 30), (0, 30, 50),
    (0, 90, 10), (0, 90, 30), (0, 90, 50),
    (0, 135, 10), (0, 135, 30), (0, 135, 50),
    (0, -45, 10), (0, -45, 30),
)
#: Figure numbers of the Table V.8 rows (Figs. V.1-V.14 in order).
TABLE_V8_FIGURES = tuple(f"V.{k}" for k in range(1, 15))
STOP_TIME = 15.0
OUTPUT_INTERVAL = 1e-2
#: The torque peaks ~6 ms after a step: record every 0.5 ms for the first 0.2 s after each
#: breakpoint, so that the slip criterion sees the peak (the reference samples at 1 ms throughout).
FINE_OUTPUT = (5e-4, 0.2)
REFERENCE_INTERVAL = 1e-3


@dataclass(frozen=True)
class Case:
    """One co-simulated experiment.

    Attributes
    ----------
    name : str
        File stem, e.g. ``V8_0_30_10_nonlinear``.
    theta0_deg : (float, float)
        Initial angles = design equilibrium [deg].
    kind : str
        ``step``, ``ramp`` or ``line``.
    delta_deg : (float, float)
        Step (or ramp) of each joint command [deg]; unused for ``line``.
    plant : str
        ``nonlinear`` or ``linear``.
    stop_time : float
        [s].
    poles : tuple of complex
        Closed-loop poles of the design.
    duration : float
        Ramp time or line duration [s].
    comm_step : float, optional
        Communication step [s]; default the coupling's default.
    reference : bool
        Also compute the monolithic reference loop.
    """

    name: str
    theta0_deg: Tuple[float, float]
    kind: str
    delta_deg: Tuple[float, float]
    plant: str
    stop_time: float = STOP_TIME
    poles: Tuple[complex, ...] = (-3.2 - 0.2j, -3.2 + 0.2j, -900.0, -3.0 - 1.0j, -3.0 + 1.0j, -800.0)
    duration: float = 0.0
    comm_step: Optional[float] = None
    reference: bool = True
    extrapolation: int = 2
    refine: bool = True
    torque_model: int = 0  # PlanarArm's torque_model: 0 the thesis' linear spring, 1 saturating

    def command(self):
        from .signals import RampCommand, StepCommand, StraightLineCommand
        from plant_fmu.kinematics import THESIS_LINE

        theta0 = tuple(math.radians(a) for a in self.theta0_deg)
        delta = tuple(math.radians(a) for a in self.delta_deg)
        if self.kind == "step":
            return StepCommand(theta0, delta)
        if self.kind == "ramp":
            return RampCommand(theta0, delta, self.duration)
        if self.kind == "line":
            return StraightLineCommand(theta0, THESIS_LINE[1], self.duration)
        raise ValueError(f"kind must be step, ramp or line; got {self.kind!r}")


def chapter_v_cases(quick=False):
    """The experiments of Chapter V (Figures V.1-V.20, Table V.8)."""
    cases = []
    rows = TABLE_V8_CASES if not quick else ((0, 0, 10), (0, 0, 30), (0, 135, 30))
    for theta1, theta2, dv in rows:
        for plant in ("linear", "nonlinear"):
            cases.append(Case(f"V8_{theta1}_{theta2}_{dv}_{plant}", (theta1, theta2), "step", (dv, dv), plant))
    if quick:
        return cases
    for plant in ("linear", "nonlinear"):
        cases.append(Case(f"V15_ramp_{plant}", (0, 0), "ramp", (50, 50), plant, duration=0.625))
        cases.append(Case(f"V18_joint1_{plant}", (0, 0), "step", (50, 0), plant))
        cases.append(Case(f"V19_joint2_{plant}", (0, 0), "step", (0, 50), plant))
        cases.append(Case(f"V20_shifted_{plant}", (0, 0), "step", (10, 10), plant, poles=THESIS_V7_POLES))
    for dv in (30, 50):  # what slip does: the saturating torque-angle characteristic (not in the thesis)
        cases.append(Case(f"slip_{dv}_saturated", (0, 0), "step", (dv, dv), "nonlinear", torque_model=1))
    for plant in ("linear", "nonlinear"):
        for duration in (20.0, 60.0):
            cases.append(
                Case(f"V{16 if duration == 20 else 17}_line_{int(duration)}s_{plant}", (133.95, 32.61), "line", (0, 0),
                     plant, stop_time=duration + 5.0, duration=duration, reference=False)
            )
    return cases


def _read_csv(path):
    data = np.genfromtxt(path, delimiter=",", names=True)
    return data


def run_case(case, fmu_dir, runs_dir):
    """Run one case (co-simulation and, if asked, the monolithic reference); resume if done.

    Returns
    -------
    dict
        ``cosim`` and ``reference`` structured arrays, ``wall`` seconds of the co-simulation.
    """
    from .experiments import (
        DEFAULT_COMM_STEP,
        RECORDED_COLUMNS,
        CsvWriter,
        closed_loop_description,
        coupling_setting,
        simulate_closed_loop,
        write_csv,
    )
    from .reference import simulate_reference

    runs_dir = Path(runs_dir)
    cosim_path = runs_dir / f"{case.name}.csv"
    reference_path = runs_dir / f"{case.name}.reference.csv"
    theta0 = tuple(math.radians(a) for a in case.theta0_deg)
    command = case.command()
    wall = None
    if cosim_path.exists():
        cosim = _read_csv(cosim_path)
    else:
        fmu_dir = Path(fmu_dir)
        plant = fmu_dir / ("PlanarArm.fmu" if case.plant == "nonlinear" else "PlanarArmLinear.fmu")
        system = closed_loop_description(
            plant, fmu_dir / "PolePlacementController.fmu", theta0, poles=case.poles,
            setting=coupling_setting(case.extrapolation, True),
            plant_start_values={"torque_model": case.torque_model} if case.plant == "nonlinear" else None,
        )
        comm_step = case.comm_step or DEFAULT_COMM_STEP
        partial = cosim_path.with_suffix(".csv.partial")
        writer = CsvWriter(partial, RECORDED_COLUMNS)
        started = time.perf_counter()
        try:
            cosim = simulate_closed_loop(
                system, command, case.stop_time, comm_step=comm_step, output_interval=OUTPUT_INTERVAL,
                writer=writer, initial_step=min(1e-5, comm_step) if case.refine else None,
                fine_output=(max(FINE_OUTPUT[0], comm_step), FINE_OUTPUT[1]),
            )
        finally:
            writer.close()
        wall = time.perf_counter() - started
        os.replace(partial, cosim_path)
    reference = None
    if case.reference:
        if reference_path.exists():
            reference = _read_csv(reference_path)
        else:
            from controller_fmu import manipulator_design

            design = manipulator_design(theta0[1], poles=case.poles)
            reference = simulate_reference(theta0, command, case.stop_time, REFERENCE_INTERVAL, plant=case.plant,
                                           design=design, torque_model=("linear", "saturated")[case.torque_model])
            write_csv(reference, reference_path.with_suffix(".partial"))
            os.replace(reference_path.with_suffix(".partial"), reference_path)
    return {"name": case.name, "cosim": cosim, "reference": reference, "wall": wall}


COUPLING_SCHEMES = (
    ("held inputs (FMI default)", (0, 0, 0), False),
    ("linear extrapolation", (1, 1, 1), False),
    ("quadratic extrapolation", (2, 2, 2), False),
    ("quadratic + refined start (default)", (2, 2, 2), True),
)
COUPLING_STEPS = (1e-4, 2.5e-4, 5e-4, 1e-3)


def coupling_study(scheme, fmu_dir):
    """Max deviation [deg] from the monolithic loop against the communication step for one scheme
    (10 deg step of both joints, linear arm, 6 s); ``inf`` where the coupled loop diverges."""
    from .coupling import CouplingSetting
    from .experiments import closed_loop_description, simulate_closed_loop
    from .master import CoSimulationError
    from .reference import simulate_reference
    from .signals import StepCommand
    from controller_fmu import manipulator_design

    name, orders, refine = scheme
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (math.radians(10.0), math.radians(10.0)))
    stop = 6.0
    reference = simulate_reference(theta0, command, stop, 1e-2, plant="linear", design=manipulator_design(0.0))
    fmu_dir = Path(fmu_dir)
    rows = []
    for h in COUPLING_STEPS:
        system = closed_loop_description(
            fmu_dir / "PlanarArmLinear.fmu", fmu_dir / "PolePlacementController.fmu", theta0,
            setting=CouplingSetting(*orders),
        )
        try:
            result = simulate_closed_loop(system, command, stop, comm_step=h, output_interval=1e-2,
                                          initial_step=min(1e-5, h) if refine else None)
            error = math.degrees(max(np.max(np.abs(result["theta1"] - reference["theta1"])),
                                     np.max(np.abs(result["theta2"] - reference["theta2"]))))
            if not math.isfinite(error) or error > 90:
                error = math.inf
        except CoSimulationError:  # a diverging run ends in a non-finite value or an FMU error
            error = math.inf
        rows.append((name, h, error))
    return rows


def reproduce(out_dir, workers=2, quick=False, fmu_dir=None):
    """Run all of Chapter V into ``out_dir``: runs/, table_V8.csv, figures, report.md."""
    import dask
    from dask.diagnostics import ProgressBar

    from .build import build_fmus
    from .report import write_report

    out_dir = Path(out_dir)
    runs_dir = out_dir / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    fmu_dir = Path(fmu_dir) if fmu_dir else out_dir / "fmus"
    started = time.perf_counter()
    build_fmus(fmu_dir)
    cases = chapter_v_cases(quick)
    # longest first, so that two processes finish together
    cases = sorted(cases, key=lambda case: -case.stop_time * (2 if case.plant == "nonlinear" else 1))
    tasks = [dask.delayed(run_case)(case, fmu_dir, runs_dir) for case in cases]
    schemes = () if quick else COUPLING_SCHEMES
    tasks += [dask.delayed(coupling_study)(scheme, fmu_dir) for scheme in schemes]
    print(f"running {len(tasks)} tasks on {workers} processes ...")
    with ProgressBar(dt=1.0):
        outcomes = dask.compute(*tasks, scheduler="processes", num_workers=workers)
    coupling_rows = [row for rows in outcomes[len(cases):] for row in rows] or None
    results = {outcome["name"]: outcome for outcome in outcomes[: len(cases)]}
    elapsed = time.perf_counter() - started
    write_report(out_dir, cases, results, coupling_rows, elapsed, workers)
    print(
        f"wrote {out_dir / 'report.md'}, {out_dir / 'table_V8.csv'} and {out_dir / 'figures'}: "
        f"simulations {elapsed:.1f} s, in all {time.perf_counter() - started:.1f} s"
    )
    return 0

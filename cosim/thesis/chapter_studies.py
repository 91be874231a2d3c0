"""The studies of ``armcosim reproduce`` beyond the thesis' own cases: the coupling error against the
communication step, and the digital controller against its sample period.

Each is a function of one scheme (or one method, plant and step) that :mod:`cosim.thesis.reproduce`
runs as a task. The loops that other tasks already run are not run again: the coupling study takes
the default scheme at the default step from Table V.8's first linear run, the digital study takes its
continuous references from Table V.8's runs at theta20 = 0 and its delta runs at 1 kHz from the second
Table V.8 (both are the same loops, recorded longer; the sampled and the refined schedules are the
same up to the shorter stop time, so the values are the same).

Outcomes are named for what was measured: a run that ends further than :data:`UNSETTLED_DEG` from its
command is ``not settled in 5 s``; one whose values stop being finite (or that an FMU refuses)
``diverged: non-finite``; the sampled linear loop's spectral radius says ``unstable: rho >= 1``.
"""
import math
from pathlib import Path

import numpy as np

from controller_fmu import digital_design, manipulator_design
from controller_fmu.digital import METHODS
from cosim.analysis.coupling import CouplingSetting
from cosim.analysis.reference import simulate_reference
from cosim.analysis.sampled_loop import sampled_loop_radius
from cosim.errors import CoSimulationError

from .experiments import (
    DEFAULT_COMM_STEP,
    DESIGNS_FOLDER,
    OUTPUT_INTERVAL,
    UNIT_PLANTS,
    closed_loop_description,
    coupling_policy,
    simulate_closed_loop,
)
from .native import continuous_controller_fmu, digital_controller_fmu
from .signals import StepCommand

__all__ = ["COUPLING_SCHEMES", "COUPLING_STEPS", "COUPLING_STOP", "DIGITAL_PERIODS", "DIGITAL_METHODS",
           "DIGITAL_CASES", "DIGITAL_STOP", "UNSETTLED_DEG", "NOT_SETTLED", "DIVERGED", "UNSTABLE",
           "coupling_reference", "coupling_study", "digital_radii", "digital_study", "digital_designs", "on_grid"]

COUPLING_SCHEMES = (
    ("held inputs (FMI default)", (0, 0, 0), False),
    ("linear extrapolation", (1, 1, 1), False),
    ("quadratic extrapolation", (2, 2, 2), False),
    ("quadratic + refined start (default)", (2, 2, 2), True),
)
COUPLING_STEPS = (1e-4, 2.5e-4, 5e-4, 1e-3)
COUPLING_STOP = 6.0
#: A coupled run further than this from the monolithic loop has diverged [deg].
COUPLING_DIVERGED_DEG = 90.0

#: The digital study: sample periods [s], methods, and the cases (plant, step [deg]) at theta20 = 0.
DIGITAL_PERIODS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
DIGITAL_METHODS = METHODS
DIGITAL_CASES = (("linear", 10.0), ("nonlinear", 10.0), ("linear", 50.0), ("nonlinear", 50.0))
DIGITAL_STOP = 5.0
#: A run that ends further than this from its command has not settled [deg].
UNSETTLED_DEG = 1.0
NOT_SETTLED = f"not settled in {DIGITAL_STOP:g} s"
DIVERGED = "diverged: non-finite"
UNSTABLE = "unstable: rho >= 1"


def on_grid(result, interval, stop):
    """The rows of a recorded run at the times ``k interval`` up to ``stop`` (a run recorded finely too,
    or longer, seen as one recorded every ``interval``)."""
    times = result["time"]
    k = np.round(times / interval)
    keep = (np.abs(times - k * interval) <= 1e-9 * interval) & (times <= stop * (1 + 1e-12))
    return result[keep]


def _deviation_deg(result, reference):
    """Largest |theta - theta_reference| [deg] over both joints, same times."""
    return math.degrees(max(float(np.max(np.abs(result[j] - reference[j]))) for j in ("theta1", "theta2")))


def coupling_reference():
    """The monolithic linear loop the coupling study compares with (10 deg step, 6 s, every 10 ms)."""
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (math.radians(10.0), math.radians(10.0)))
    return simulate_reference(theta0, command, COUPLING_STOP, 1e-2, plant="linear", design=manipulator_design(0.0))


def coupling_study(scheme, fmu_dir, reference=None, default_run=None, units="python"):
    """Max deviation [deg] from the monolithic loop against the communication step for one scheme
    (10 deg step of both joints, linear arm, 6 s); ``inf`` where the coupled loop diverged (a value
    not finite, an FMU refusing its inputs, or more than 90 deg off).

    ``reference``: :func:`coupling_reference` (computed if not given). ``default_run``: the recorded
    run of the same loop at the default step with the default scheme (Table V.8's first linear
    case), used for that point instead of running it again. ``units``: "native" (PlanarArmLinearC and
    PolePlacementControllerC) or "python".

    Returns
    -------
    list of (str, float, float)
        (scheme, h [s], deviation [deg]).
    """
    # the study compares coupling schemes, so it sets each one itself instead of coupling_policy's default
    name, orders, refine = scheme
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (math.radians(10.0), math.radians(10.0)))
    reference = coupling_reference() if reference is None else reference
    fmu_dir = Path(fmu_dir)
    plant = fmu_dir / f"{UNIT_PLANTS[(units, 'linear')]}.fmu"
    controller = (continuous_controller_fmu(fmu_dir / DESIGNS_FOLDER, theta0) if units == "native"
                  else fmu_dir / "PolePlacementController.fmu")
    rows = []
    for h in COUPLING_STEPS:
        try:
            if refine and h == DEFAULT_COMM_STEP and orders == (2, 2, 2) and default_run is not None:
                result = on_grid(default_run, 1e-2, COUPLING_STOP)
            else:
                system = closed_loop_description(plant, controller, theta0, setting=CouplingSetting(*orders))
                result = simulate_closed_loop(system, command, COUPLING_STOP, comm_step=h, output_interval=1e-2,
                                              initial_step=min(1e-5, h) if refine else None)
            error = _deviation_deg(result, reference)
            if not math.isfinite(error) or error > COUPLING_DIVERGED_DEG:
                error = math.inf
        except CoSimulationError:  # a diverging run ends in a non-finite value or an FMU error
            error = math.inf
        rows.append((name, h, error))
    return rows


def digital_designs():
    """The (theta_eq, T, method) of every native controller the digital study runs."""
    return [((0.0, 0.0), T, method) for method in DIGITAL_METHODS for T in DIGITAL_PERIODS]


def digital_radii(method):
    """The spectral radius of the sampled linear loop at theta20 = 0 for every sample period of the
    study, T -> radius: the same for every plant and step of the study, so computed once per method."""
    return {T: sampled_loop_radius(digital_design(0.0, T, method=method), (0.0, 0.0)) for T in DIGITAL_PERIODS}


def digital_study(method, plant, step_deg, fmu_dir, reference=None, runs_at=None, units="python", radii=None):
    """The digital controller against the continuous thesis design, for every sample period.

    One method, one plant, one step of both joints at theta20 = 0, 5 s: the max deviation [deg] of
    the co-simulated loop (the digital controller with held inputs at its sample period) from the
    monolithic continuous loop, and the spectral radius of the sampled linear loop.

    Parameters
    ----------
    reference : numpy.ndarray, optional
        The monolithic continuous loop of this plant and step (recorded at least every 10 ms for 5 s,
        e.g. Table V.8's reference run); computed if not given.
    runs_at : mapping of float to numpy.ndarray, optional
        Recorded runs of this loop at some sample periods (the second Table V.8's delta runs at
        1 kHz), used instead of running those again.
    units : {"python", "native"}
        DigitalPolePlacementController, or the native controller built for each design.
    radii : mapping of float to float, optional
        :func:`digital_radii` of the method (computed if not given).

    Returns
    -------
    list of dict
        ``method, plant, step_deg, T, radius, deviation_deg, outcome``: ``deviation_deg`` is ``inf``
        and ``outcome`` :data:`NOT_SETTLED` or :data:`DIVERGED` where the run did not settle within
        UNSETTLED_DEG of the command or diverged, else ``outcome`` is None.
    """
    theta0 = (0.0, 0.0)
    step = math.radians(step_deg)
    command = StepCommand(theta0, (step, step))
    if reference is None:
        reference = simulate_reference(theta0, command, DIGITAL_STOP, OUTPUT_INTERVAL, plant=plant)
    reference = on_grid(reference, OUTPUT_INTERVAL, DIGITAL_STOP)
    fmu_dir = Path(fmu_dir)
    plant_fmu = fmu_dir / f"{UNIT_PLANTS[(units, plant)]}.fmu"
    radii = digital_radii(method) if radii is None else radii
    rows = []
    for T in DIGITAL_PERIODS:
        radius = radii[T]
        outcome = None
        try:
            if runs_at and T in runs_at:
                result = on_grid(runs_at[T], OUTPUT_INTERVAL, DIGITAL_STOP)
            else:
                if units == "native":  # the design's own controller: T and the method are frozen in it
                    controller = digital_controller_fmu(fmu_dir / DESIGNS_FOLDER, theta0, T, method)
                    policy = coupling_policy(plant_fmu, controller, theta0)
                else:
                    controller = fmu_dir / "DigitalPolePlacementController.fmu"
                    policy = coupling_policy(plant_fmu, controller, theta0, sample_period=T, design_method=method)
                system = closed_loop_description(plant_fmu, controller, theta0, **policy.options)
                result = simulate_closed_loop(system, command, DIGITAL_STOP, comm_step=policy.comm_step,
                                              output_interval=OUTPUT_INTERVAL)
            deviation = _deviation_deg(result, reference)
            final = math.degrees(max(abs(result[j][-1] - reference[j][-1]) for j in ("theta1", "theta2")))
            if not math.isfinite(deviation):
                outcome = DIVERGED
            elif final > UNSETTLED_DEG:
                outcome = NOT_SETTLED
        except CoSimulationError:  # a non-finite value, or the controller's state overflowed
            outcome = DIVERGED
        rows.append({"method": method, "plant": plant, "step_deg": step_deg, "T": T, "radius": radius,
                     "deviation_deg": math.inf if outcome else deviation, "outcome": outcome})
    return rows

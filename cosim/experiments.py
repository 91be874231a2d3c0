"""The coupled arm: system descriptions, coupling choices and single co-simulated runs.

The default coupling is FMI 2.0's Jacobi scheme with input extrapolation inside both FMUs
(NOTES.md): quadratic extrapolation of u in the plant, of y in the controller, and the controller's
K(s)u path fed with the same quadratic polynomial of u that the plant applies. A plant FMU that
does not offer our extrapolation (any third-party FMU) holds its inputs; then the controller assumes
held u on its K(s)u path and extrapolates y linearly.
"""
import csv
import warnings
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from controller_fmu import THESIS_OBSERVER_POLES, THESIS_POLES, manipulator_design
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

from .coupling import CouplingSetting, stability_limit
from .master import Component, Connection, Master, SystemDescription

__all__ = [
    "DEFAULT_COMM_STEP",
    "DEFAULT_EXTRAPOLATION_ORDER",
    "RESULT_COLUMNS",
    "CouplingError",
    "controller_start_values",
    "closed_loop_description",
    "coupling_setting",
    "check_coupling",
    "simulate_closed_loop",
    "write_csv",
]

#: Communication step of the default coupling [s]. The quadratic scheme is stable up to 0.60 ms on
#: the linearised loop (cosim.coupling, benchmarks/bench_coupling.py); at 0.5 ms it stays within
#: 2.5e-4 deg of the continuous loop (the coupling-error table of `armcosim reproduce`).
DEFAULT_COMM_STEP = 5e-4
DEFAULT_EXTRAPOLATION_ORDER = 2
#: Fixed communication step of ClosedLoop.fmu and ClosedLoop.ssp [s].
CLOSED_LOOP_STEP = 2.5e-4
#: Fraction of the predicted stability limit above which a communication step is refused.
STABILITY_MARGIN = 0.9

_RECORD = (
    "plant.theta1",
    "plant.theta2",
    "controller.u1",
    "controller.u2",
    "plant.tau1",
    "plant.tau2",
    "plant.omega1",
    "plant.omega2",
    "plant.x_tip",
    "plant.y_tip",
)
#: Columns of a run as recorded: time, then the variables of _RECORD in that order.
RECORDED_COLUMNS = ("time",) + tuple(address.partition(".")[2] for address in _RECORD)
#: The columns of ``armcosim simulate --out``: the first ones recorded.
RESULT_COLUMNS = RECORDED_COLUMNS[:7]
assert RESULT_COLUMNS == ("time", "theta1", "theta2", "u1", "u2", "tau1", "tau2")
UNITS = {
    "time": "s",
    "theta1": "rad",
    "theta2": "rad",
    "u1": "V",
    "u2": "V",
    "tau1": "N.m",
    "tau2": "N.m",
    "omega1": "rad/s",
    "omega2": "rad/s",
    "x_tip": "m",
    "y_tip": "m",
}


class CouplingError(ValueError):
    """A communication step or extrapolation setting that is known to make the loop diverge."""


def controller_start_values(theta_eq, poles=THESIS_POLES, observer_poles=THESIS_OBSERVER_POLES, kv=None):
    """Parameter values of PolePlacementController for a design at ``theta_eq`` [rad]."""
    values = {"theta1_eq": float(theta_eq[0]), "theta2_eq": float(theta_eq[1])}
    for index, pole in enumerate(poles, start=1):
        pole = complex(pole)
        values[f"p{index}_re"] = pole.real
        values[f"p{index}_im"] = pole.imag
    roots = np.asarray(observer_poles, dtype=complex)
    if np.any(roots.imag != 0):
        raise CouplingError(
            f"observer_poles: PolePlacementController takes real roots of |Q(s)| (obs1..obs4); got {roots.tolist()}"
        )
    for index, root in enumerate(roots.real, start=1):
        values[f"obs{index}"] = float(root)
    if kv is not None:
        values["kv"] = float(kv)
    return values


def plant_offers_extrapolation(plant_fmu):
    """Whether a plant FMU has our ``input_extrapolation_order`` parameter."""
    names = {v.name for v in read_model_description(str(plant_fmu)).modelVariables}
    return "input_extrapolation_order" in names


def coupling_setting(extrapolation_order, plant_extrapolates):
    """The consistent extrapolation orders for plant u, controller y and the K(s)u path."""
    if plant_extrapolates:
        return CouplingSetting(extrapolation_order, extrapolation_order, extrapolation_order)
    # NOTES.md: with a holding plant, extrapolate y linearly and assume held u on the u path.
    return CouplingSetting(0, min(extrapolation_order, 1), 0)


def check_coupling(theta_eq, comm_step, setting, design=None, params=TABLE_II_1, action="error"):
    """Refuse (or warn about) a communication step beyond the predicted stability limit.

    Returns
    -------
    float
        The predicted limit h_max [s] for the linearised loop.

    Raises
    ------
    CouplingError
        If ``comm_step >= STABILITY_MARGIN * h_max`` and ``action == "error"``.
    """
    design = manipulator_design(theta_eq[1], params=params) if design is None else design
    plant = linearize(theta_eq[0], theta_eq[1], params)
    limit = stability_limit(plant, design.compensator.state_space(), setting)
    if comm_step >= STABILITY_MARGIN * limit:
        message = (
            f"--comm-step {comm_step:g} s is beyond the stable range of this coupling ({setting}): "
            f"the linearised loop diverges from h = {limit:.3g} s; use at most {STABILITY_MARGIN * limit:.3g} s"
        )
        if action == "error":
            raise CouplingError(message)
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    return limit


def closed_loop_description(
    plant_fmu,
    controller_fmu,
    theta0,
    theta_eq=None,
    poles=THESIS_POLES,
    observer_poles=THESIS_OBSERVER_POLES,
    kv=None,
    setting=None,
    plant_start_values=None,
):
    """The plant-controller loop of Figure IV.1 as a :class:`SystemDescription`.

    Parameters
    ----------
    plant_fmu, controller_fmu : path-like
    theta0 : pair of float
        Initial joint angles [rad] (the plant's ``theta1_0``, ``theta2_0``).
    theta_eq : pair of float, optional
        Design equilibrium [rad]; default ``theta0``.
    setting : CouplingSetting, optional
        Default: the quadratic scheme if the plant offers extrapolation, else held u / linear y.
    """
    theta_eq = tuple(theta0) if theta_eq is None else tuple(theta_eq)
    extrapolates = plant_offers_extrapolation(plant_fmu)
    if setting is None:
        setting = coupling_setting(DEFAULT_EXTRAPOLATION_ORDER, extrapolates)
    plant_values = {"theta1_0": float(theta0[0]), "theta2_0": float(theta0[1])}
    if extrapolates:
        plant_values["input_extrapolation_order"] = setting.plant
    elif setting.plant != 0:
        raise CouplingError(f"{plant_fmu} offers no input extrapolation; the plant holds u (order 0)")
    plant_values.update(plant_start_values or {})
    controller_values = controller_start_values(theta_eq, poles, observer_poles, kv)
    controller_values["input_extrapolation_order"] = setting.y
    controller_values["u_path_extrapolation_order"] = setting.u_path
    return SystemDescription(
        components=(
            Component("plant", Path(plant_fmu), plant_values),
            Component("controller", Path(controller_fmu), controller_values),
        ),
        connections=(
            Connection("plant.theta1", "controller.y1"),
            Connection("plant.theta2", "controller.y2"),
            Connection("controller.u1", "plant.u1"),
            Connection("controller.u2", "plant.u2"),
        ),
        inputs={"v1": "controller.v1", "v2": "controller.v2"},
    )


def simulate_closed_loop(
    system,
    command,
    stop_time,
    comm_step=DEFAULT_COMM_STEP,
    output_interval=1e-2,
    writer=None,
    progress=None,
    initial_step=None,
    growth=2.0,
    commands_at="end",
    fine_output=None,
):
    """Co-simulate a :func:`closed_loop_description` with a command signal v(t) [rad].

    The command is known in advance, so by default the controller holds v(t + h) over each step
    (``commands_at="end"``, see :meth:`cosim.master.Master.simulate`); ``"start"`` is the sampled
    scheme of FMPy's container and Ecos. Constant commands give the same result either way.

    Returns
    -------
    numpy.ndarray
        Structured array with RESULT_COLUMNS plus omega1, omega2, x_tip, y_tip (SI units).
    """
    master = Master(system)
    try:
        def commands(times):
            values = command(np.asarray(times, dtype=float))
            return {"v1": values[0], "v2": values[1]}

        breakpoints = tuple(getattr(command, "breakpoints", ()) or ())
        return master.simulate(
            stop_time, comm_step, output_interval, commands, _RECORD, writer=writer, progress=progress,
            initial_step=initial_step, growth=growth, breakpoints=breakpoints, commands_at=commands_at,
            fine_output=fine_output,
        )
    finally:
        master.free()


class CsvWriter:
    """Writes rows as they come (flushing every ``flush_every`` rows): a long run loses nothing.

    ``columns`` name the first values of each row (a row may carry more, which are dropped): for a
    run of :func:`simulate_closed_loop`, a prefix of RECORDED_COLUMNS. SI units (see UNITS).
    """

    def __init__(self, path, columns, flush_every=100):
        self.path = Path(path)
        self.columns = list(columns)
        self._file = open(self.path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(self.columns)
        self._count = 0
        self._flush_every = flush_every

    def __call__(self, row):
        self._writer.writerow([repr(float(value)) for value in row[: len(self.columns)]])
        self._count += 1
        if self._count % self._flush_every == 0:
            self._file.flush()

    def close(self):
        self._file.close()


def write_csv(result, path, columns=None):
    """Write a structured result array as CSV, a header of field names, SI units."""
    columns = list(result.dtype.names) if columns is None else list(columns)
    writer = CsvWriter(path, columns)
    try:
        for row in result[columns].tolist():
            writer(row)
    finally:
        writer.close()
    return Path(path)


def build_closed_loop_exports(out_dir, paths):
    """ClosedLoop.fmu and ClosedLoop.ssp from built FMUs, at CLOSED_LOOP_STEP."""
    from . import export

    # fixed steps in the container and in Ecos (no start refinement): 0.25 ms keeps a 10 deg step
    # within ~3e-4 deg of the continuous loop (the report's coupling-error table)
    return export.build_closed_loop_exports(out_dir, paths, step_size=CLOSED_LOOP_STEP)

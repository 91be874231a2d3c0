"""The coupled arm: system descriptions, coupling choices, single co-simulated runs, exports.

The default coupling is FMI 2.0's Jacobi scheme with input extrapolation inside both FMUs:
quadratic extrapolation of u in the plant, of y in the controller, and the controller's K(s)u path
fed with the same quadratic polynomial of u that the plant applies. The compensator is unstable on
its own (a pole at +9.3 1/s for Table V.1's design), so the loop is stable only if what the K(s)u
path assumes about u matches what the plant applies: with inputs held by both FMUs the loop is
2.7 deg off at 0.25 ms and diverges above 0.47 ms, with the quadratic scheme it stays within
2.5e-4 deg at 0.5 ms (the coupling-error table of ``armcosim reproduce``;
``python benchmarks/bench_coupling.py`` gives the predicted limits). A plant FMU that does not offer
our extrapolation (any third-party FMU) holds its inputs; then the controller assumes held u on its
K(s)u path and extrapolates y linearly (7.3e-4 deg at 0.1 ms, 4.3e-3 deg at 0.5 ms on the linear arm).
"""
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from controller_fmu import THESIS_OBSERVER_POLES, THESIS_POLES, manipulator_design
from controller_fmu.digital import METHODS
from cosim.analysis.coupling import CouplingSetting, stability_limit
from cosim.errors import InputError
from cosim.fmi.adapter import model_description
from cosim.fmi.container import write_container_fmu
from cosim.fmi.master import Master, communication_steps, sampling_problems
from cosim.fmi.ssp import write_ssp
from cosim.fmi.system import Component, Connection, SystemDescription
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

from .native import continuous_controller_fmu, digital_controller_fmu

__all__ = [
    "DEFAULT_COMM_STEP",
    "model_description",
    "DEFAULT_EXTRAPOLATION_ORDER",
    "RESULT_COLUMNS",
    "CouplingError",
    "controller_start_values",
    "closed_loop_description",
    "coupling_setting",
    "check_coupling",
    "simulate_closed_loop",
    "build_closed_loop_exports",
    "build_closed_loop_c",
    "CLOSED_LOOP_OUTPUTS",
    "CLOSED_LOOP_INPUT_START",
    "DESIGN_METHODS",
    "controller_kind",
    "sample_period_of",
    "plant_offers_extrapolation",
    "frozen_design",
    "CouplingPolicy",
    "coupling_policy",
    "runs_natively",
    "case_fmus",
    "UNIT_PLANTS",
    "DESIGNS_FOLDER",
    "simulate_case",
]

#: Communication step of the default coupling [s]. The quadratic scheme is stable up to 0.60 ms on
#: the linearised loop (cosim.analysis.coupling, benchmarks/bench_coupling.py); at 0.5 ms it stays within
#: 2.5e-4 deg of the continuous loop (the coupling-error table of `armcosim reproduce`).
DEFAULT_COMM_STEP = 5e-4
DEFAULT_EXTRAPOLATION_ORDER = 2
#: The coupling of a sampled controller: every input held (plain FMI), nothing extrapolated.
HELD = CouplingSetting(0, 0, 0)
#: DigitalPolePlacementController's design_method values, in order (0, 1, 2): digital_design's methods.
DESIGN_METHODS = METHODS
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
#: Recorded too where the plant FMU has them (ours do; a third-party plant may not).
_RECORD_IF_PRESENT = ("plant.dtheta_e1", "plant.dtheta_e2")
#: Columns of a run of our plants as recorded: time, then the variables recorded, in that order.
RECORDED_COLUMNS = ("time",) + tuple(address.partition(".")[2] for address in _RECORD + _RECORD_IF_PRESENT)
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
    "dtheta_e1": "rad",
    "dtheta_e2": "rad",
}


class CouplingError(InputError):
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
    names = {v.name for v in model_description(plant_fmu).modelVariables}
    return "input_extrapolation_order" in names


def coupling_setting(extrapolation_order, plant_extrapolates):
    """The consistent extrapolation orders for plant u, controller y and the K(s)u path."""
    if plant_extrapolates:
        return CouplingSetting(extrapolation_order, extrapolation_order, extrapolation_order)
    # A holding plant: extrapolate y linearly and assume held u on the K(s)u path (module docstring).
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


def controller_kind(controller_fmu):
    """How a controller FMU couples, from its model description.

    Returns
    -------
    str
        ``"continuous"`` (PolePlacementController: extrapolation settings on both sides),
        ``"digital"`` (DigitalPolePlacementController: a design made at initialisation for its
        ``sample_period``, with held inputs), or ``"fixed"`` (any other FMU with the interface v1, v2,
        y1, y2 -> u1, u2, e.g. DigitalPolePlacementControllerC: its design is its own; the plant holds u).

    Raises
    ------
    CouplingError
        If the FMU lacks the interface.
    """
    variables = {v.name: v for v in model_description(controller_fmu).modelVariables}
    missing = [name for name in ("v1", "v2", "y1", "y2") if variables.get(name) is None or variables[name].causality != "input"]
    missing += [name for name in ("u1", "u2") if variables.get(name) is None or variables[name].causality != "output"]
    if missing:
        raise CouplingError(
            f"{controller_fmu}: a controller FMU needs the inputs v1, v2, y1, y2 and the outputs u1, u2 "
            f"[rad, V]; missing or of another causality: {', '.join(missing)}"
        )
    if "u_path_extrapolation_order" in variables:
        return "continuous"
    if "design_method" in variables and "p1_re" in variables:
        return "digital"
    return "fixed"


def frozen_design(controller_fmu):
    """The design values frozen into a controller FMU (its constants among the design's parameters:
    PolePlacementControllerC), name -> value; empty for an FMU whose design is made from its parameters."""
    names = set(controller_start_values((0.0, 0.0), kv=1.0))
    return {v.name: float(v.start) for v in model_description(controller_fmu).modelVariables
            if v.name in names and v.variability == "constant" and v.start is not None}


def sample_period_of(controller_fmu, start_values=None):
    """The sample period [s] of a sampled controller FMU (its ``sample_period``), or None."""
    if start_values and "sample_period" in start_values:
        return float(start_values["sample_period"])
    for variable in model_description(controller_fmu).modelVariables:
        if variable.name == "sample_period" and variable.start is not None:
            return float(variable.start)
    return None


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
    sample_period=None,
    design_method=None,
    controller_parameters=None,
):
    """The plant-controller loop of Figure IV.1 as a :class:`SystemDescription`.

    Parameters
    ----------
    plant_fmu, controller_fmu : path-like
    theta0 : pair of float
        Initial joint angles [rad] (the plant's ``theta1_0``, ``theta2_0``).
    theta_eq : pair of float, optional
        Design equilibrium [rad]; default ``theta0``.
    poles, observer_poles, kv : optional
        The design (a controller of kind "continuous" or "digital", see :func:`controller_kind`).
    setting : CouplingSetting, optional
        Continuous controller only. Default: the quadratic scheme if the plant offers
        extrapolation, else held u / linear y. A sampled controller couples with held inputs.
    sample_period : float, optional
        Digital controller: T [s] (default: the FMU's, 1 ms).
    design_method : {"delta", "zoh", "tustin"}, optional
        Digital controller: the design (default the FMU's, delta).
    plant_start_values, controller_parameters : dict, optional
        More start values of the plant's and the controller's parameters (the arm constants
        ``ktau``, ``tau_max``, the controller's ``design_order``, ...), applied last.

    Raises
    ------
    CouplingError
        An inconsistent choice (extrapolation the plant cannot do, digital options for a
        continuous controller, ...).
    """
    theta_eq = tuple(theta0) if theta_eq is None else tuple(theta_eq)
    kind = controller_kind(controller_fmu)
    extrapolates = plant_offers_extrapolation(plant_fmu)
    problems = []
    if kind != "digital" and (sample_period is not None or design_method is not None):
        problems.append(f"sample_period and design_method are for DigitalPolePlacementController; "
                        f"{Path(controller_fmu).name} is a {kind} controller")
    if kind != "continuous" and setting is not None and (setting.plant, setting.y, setting.u_path) != (0, 0, 0):
        problems.append(f"a sampled controller couples with held inputs; got {setting}")
    if design_method is not None and design_method not in DESIGN_METHODS:
        problems.append(f"design_method must be one of {', '.join(DESIGN_METHODS)}; got {design_method!r}")
    if problems:
        raise CouplingError(problems)
    if setting is None:
        setting = coupling_setting(DEFAULT_EXTRAPOLATION_ORDER, extrapolates) if kind == "continuous" else HELD
    plant_values = {"theta1_0": float(theta0[0]), "theta2_0": float(theta0[1])}
    if extrapolates:
        plant_values["input_extrapolation_order"] = setting.plant
    elif setting.plant != 0:
        raise CouplingError(f"{plant_fmu} offers no input extrapolation; the plant holds u (order 0)")
    plant_values.update(plant_start_values or {})
    if kind == "fixed":
        controller_values = {}  # the FMU's design is frozen into it
    else:
        controller_values = controller_start_values(theta_eq, poles, observer_poles, kv)
        frozen = frozen_design(controller_fmu)
        if frozen:  # a native controller made for one design: it must be the design asked for
            wrong = [f"{name} = {frozen[name]!r} (asked for {value!r})" for name, value in controller_values.items()
                     if name in frozen and not math.isclose(frozen[name], value, rel_tol=1e-12, abs_tol=1e-15)]
            if wrong:
                raise CouplingError(f"{Path(controller_fmu).name} was built for another design: " + "; ".join(wrong))
            controller_values = {name: value for name, value in controller_values.items() if name not in frozen}
    if kind == "continuous":
        controller_values["input_extrapolation_order"] = setting.y
        controller_values["u_path_extrapolation_order"] = setting.u_path
    elif kind == "digital":
        if sample_period is not None:
            controller_values["sample_period"] = float(sample_period)
        if design_method is not None:
            controller_values["design_method"] = DESIGN_METHODS.index(design_method)
    controller_values.update(controller_parameters or {})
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


#: Recording of the cases of Chapter V: every 10 ms, and every 0.5 ms for the first 0.2 s after each
#: breakpoint: the torque peaks ~6 ms after a step, and the slip criterion must see the peak.
OUTPUT_INTERVAL = 1e-2
FINE_OUTPUT = (5e-4, 0.2)


@dataclass(frozen=True)
class CouplingPolicy:
    """How a plant and a controller FMU are coupled (:func:`coupling_policy`).

    Attributes
    ----------
    kind : str
        The controller's kind (:func:`controller_kind`).
    comm_step : float
        Communication step [s].
    initial_step : float or None
        First step of the refined start of each transient (None: fixed steps).
    setting : CouplingSetting
        Extrapolation orders (plant u, controller y, K(s)u path); all 0 for a sampled controller.
    sample_period : float or None
        A sampled controller's T [s].
    options : dict
        The keywords :func:`closed_loop_description` takes for it.
    limit : float or None
        The continuous coupling's predicted stability limit [s], where it was checked.
    """

    kind: str
    comm_step: float
    initial_step: Optional[float]
    setting: CouplingSetting
    sample_period: Optional[float] = None
    options: dict = field(default_factory=dict)
    limit: Optional[float] = None

    def describe(self, controller_name):
        """One line: the scheme, the step, what each side extrapolates."""
        if self.kind == "continuous":
            refine = self.initial_step if self.initial_step else self.comm_step
            limit = f"; predicted stable up to {self.limit:.3g} s" if self.limit is not None else ""
            return (f"coupling: Jacobi, communication step {self.comm_step:g} s (start of the transient refined from "
                    f"{refine:g} s), extrapolation plant u {self.setting.plant}, controller y {self.setting.y}, K(s)u "
                    f"path {self.setting.u_path}{limit}")
        method = self.options.get("design_method") or "delta" if self.kind == "digital" else "frozen in the FMU"
        return (f"coupling: Jacobi with held inputs, communication step {self.comm_step:g} s; controller "
                f"{controller_name} sampled every {self.sample_period:g} s (design {method})")


def coupling_policy(plant_fmu, controller_fmu, theta_eq, comm_step=None, extrapolation=DEFAULT_EXTRAPOLATION_ORDER,
                    refine=True, sample_period=None, design_method=None, check=None):
    """The coupling of a plant and a controller FMU, decided by the controller's kind: the one place
    the CLI, ``armcosim reproduce`` and the sweeps take it from.

    * A continuous controller (PolePlacementController, PolePlacementControllerC): Jacobi with input
      extrapolation of order ``extrapolation`` in both FMUs where the plant offers it (else held u, y
      linear: :func:`coupling_setting`), at ``comm_step`` (default :data:`DEFAULT_COMM_STEP`), the start of
      each transient refined from min(1e-5 s, h) unless ``refine`` is false; ``check`` = "error" or
      "warn" compares the step with the predicted stability limit (:func:`check_coupling`).
    * A sampled controller: every input held, steps of its sample period (``sample_period``, else the
      FMU's own, else 1 ms) or ``comm_step``, no refinement.

    Returns
    -------
    CouplingPolicy

    Raises
    ------
    CouplingError
        With ``check="error"``, a step beyond 90 % of the predicted stability limit.
    """
    kind = controller_kind(controller_fmu)
    if kind == "continuous":
        setting = coupling_setting(extrapolation, plant_offers_extrapolation(plant_fmu))
        step = DEFAULT_COMM_STEP if comm_step is None else comm_step
        limit = check_coupling(theta_eq, step, setting, action=check) if check else None
        return CouplingPolicy(kind, step, min(1e-5, step) if refine else None, setting, options={"setting": setting},
                              limit=limit)
    period = sample_period or sample_period_of(controller_fmu) or DEFAULT_COMM_STEP
    options = {"sample_period": sample_period, "design_method": design_method} if kind == "digital" else {}
    return CouplingPolicy(kind, period if comm_step is None else comm_step, None, HELD, sample_period=period,
                          options=options)


#: The controller of a digital case without a sample period (DigitalPolePlacementController's default) [s].
DEFAULT_SAMPLE_PERIOD = 1e-3
#: Where the native controllers of the study's designs are built (a folder of the run's FMU folder).
DESIGNS_FOLDER = "designs"
#: The plant FMU of each kind of unit and plant: (units, plant) -> FMU name.
UNIT_PLANTS = {("native", "nonlinear"): "PlanarArmC", ("native", "linear"): "PlanarArmLinearC",
               ("python", "nonlinear"): "PlanarArm", ("python", "linear"): "PlanarArmLinear"}


def runs_natively(case):
    """Whether a case asked to run on the native units can: their controllers are Ch. IV's design of
    Table II.1's arm (``design_order`` 6, the laboratory's steppers: ``tau_max`` None); any other case
    runs on the pythonfmu units, which design for it."""
    return case.units == "native" and case.tau_max is None and case.design_order == 6


def case_fmus(case, fmu_dir):
    """The (plant, controller) FMUs of a :class:`cosim.thesis.cases.Case` in ``fmu_dir``.

    Native units: PlanarArmC or PlanarArmLinearC, and the native controller built for the case's
    design (:func:`cosim.thesis.native.continuous_controller_fmu`, :func:`~cosim.thesis.native.digital_controller_fmu`;
    built into ``fmu_dir/designs`` on first use, then found there). pythonfmu units: PlanarArm or
    PlanarArmLinear, and PolePlacementController or DigitalPolePlacementController.
    """
    fmu_dir = Path(fmu_dir)
    units = "native" if runs_natively(case) else "python"
    plant = fmu_dir / f"{UNIT_PLANTS[(units, case.plant)]}.fmu"
    if units == "python":
        name = "DigitalPolePlacementController" if case.controller == "digital" else "PolePlacementController"
        return plant, fmu_dir / f"{name}.fmu"
    theta0 = tuple(math.radians(a) for a in case.theta0_deg)
    if case.controller == "digital":
        return plant, digital_controller_fmu(fmu_dir / DESIGNS_FOLDER, theta0, case.sample_period or DEFAULT_SAMPLE_PERIOD,
                                             case.design_method, poles=case.poles)
    return plant, continuous_controller_fmu(fmu_dir / DESIGNS_FOLDER, theta0, poles=case.poles)


def simulate_case(case, fmu_dir, writer=None):
    """Co-simulate one :class:`cosim.thesis.cases.Case` with the FMUs in ``fmu_dir`` (:func:`case_fmus`).

    The plant has the case's ``payload`` (and ``torque_model``, nonlinear arm; with ``case.tau_max``,
    steppers of that torque and a proportional stiffness, the controller designed for them); the
    coupling is :func:`coupling_policy`'s for the controller (continuous: the default, the start of each
    transient refined if ``case.refine``, ``case.design_order`` its design_order; digital: held inputs at
    the case's sample period).

    Returns
    -------
    numpy.ndarray
        As :func:`simulate_closed_loop`, recorded every OUTPUT_INTERVAL and finely after breakpoints.

    Raises
    ------
    CoSimulationError
        If the loop diverges (a non-finite value, or an FMU refuses its inputs).
    """
    theta0 = tuple(math.radians(a) for a in case.theta0_deg)
    plant, controller = case_fmus(case, fmu_dir)
    plant_values = {"torque_model": case.torque_model} if case.plant == "nonlinear" else {}
    if case.payload:
        plant_values["payload"] = case.payload
    controller_values = {}
    if case.tau_max is not None:  # another stepper of the same step angle: ktau scales with its torque
        stiffness = TABLE_II_1.ktau * case.tau_max / TABLE_II_1.tau_max
        plant_values.update(tau_max=float(case.tau_max), ktau=stiffness)
        controller_values["ktau"] = stiffness  # the design recomputed for it
    if case.design_order != 6:
        if case.controller == "digital" or case.design_order != 4:
            raise InputError(f"design_order must be 6, or 4 with the continuous controller; got {case.design_order!r} "
                             f"with the {case.controller} controller")
        controller_values["design_order"] = int(case.design_order)
    frozen = runs_natively(case)  # a native controller carries its design (and a digital one its T and method)
    policy = coupling_policy(plant, controller, theta0, comm_step=case.comm_step, extrapolation=case.extrapolation,
                             refine=case.refine, sample_period=None if frozen else case.sample_period,
                             design_method=None if frozen else case.design_method)
    system = closed_loop_description(plant, controller, theta0, poles=case.poles, plant_start_values=plant_values,
                                     controller_parameters=controller_values, **policy.options)
    return simulate_closed_loop(
        system, case.command(), case.stop_time, comm_step=policy.comm_step, output_interval=OUTPUT_INTERVAL,
        writer=writer, initial_step=policy.initial_step,
        fine_output=(max(FINE_OUTPUT[0], policy.comm_step), FINE_OUTPUT[1]),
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
    (``commands_at="end"``, see :meth:`cosim.fmi.master.Master.simulate`); ``"start"`` is the sampled
    scheme of FMPy's container and Ecos. Constant commands give the same result either way.

    A sampled controller (one with a ``sample_period``) takes steps of T or T/k only, the refined
    start of a transient included: a schedule that does not fit is refused before the run.

    Returns
    -------
    numpy.ndarray
        Structured array with RESULT_COLUMNS plus omega1, omega2, x_tip, y_tip and, where the plant
        has them, the steppers' torque angles dtheta_e1, dtheta_e2 (SI units, see UNITS).

    Raises
    ------
    CouplingError
        A communication step (or a step of the refined start) that the sampled controller refuses.
    """
    controller = system.component("controller")
    period = sample_period_of(controller.fmu, controller.start_values)
    if period is not None:
        breakpoints = tuple(getattr(command, "breakpoints", ()) or ())
        schedule = communication_steps(0.0, stop_time, comm_step, initial_step, growth, breakpoints)
        problems = sampling_problems(schedule, period, limit=1)
        if problems:
            raise CouplingError(problems + [f"use --comm-step {period:g} (the sample period) or {period:g}/k"])
    master = Master(system)
    try:
        plant = master.units["plant"].variables
        record = _RECORD + tuple(a for a in _RECORD_IF_PRESENT if a.partition(".")[2] in plant)
        def commands(times):
            values = command(np.asarray(times, dtype=float))
            return {"v1": values[0], "v2": values[1]}

        breakpoints = tuple(getattr(command, "breakpoints", ()) or ())
        return master.simulate(
            stop_time, comm_step, output_interval, commands, record, writer=writer, progress=progress,
            initial_step=initial_step, growth=growth, breakpoints=breakpoints, commands_at=commands_at,
            fine_output=fine_output,
        )
    finally:
        master.free()


#: Outputs of ClosedLoop.fmu: (container name, component.variable).
CLOSED_LOOP_OUTPUTS = (
    ("theta1", "plant.theta1"),
    ("theta2", "plant.theta2"),
    ("omega1", "plant.omega1"),
    ("omega2", "plant.omega2"),
    ("tau1", "plant.tau1"),
    ("tau2", "plant.tau2"),
    ("x_tip", "plant.x_tip"),
    ("y_tip", "plant.y_tip"),
    ("slip", "plant.slip"),
    # the u the plant holds after the exchange: equals what Master records as controller.u1, and
    # reading it does not re-read the controller (see the module docstring)
    ("u1", "plant.u1"),
    ("u2", "plant.u2"),
)
#: The controller's measured angles start at the plant's initial angles (see ``input_start_from``).
CLOSED_LOOP_INPUT_START = {"controller.y1": "plant.theta1_0", "controller.y2": "plant.theta2_0"}


#: The native loop's description (ClosedLoopC.fmu).
CLOSED_LOOP_C_DESCRIPTION = (
    "Planar arm (PlanarArmC) under the digital pole-placement controller (DigitalPolePlacementControllerC: "
    "the delta design at theta_eq = (0, 0) for T = {T:g} s), Doustmohammadi 1991, native C only (no Python "
    "inside: binaries for linux64, win64, darwin64); commands v1, v2 [rad], every input held over the sample "
    "period (plain FMI Jacobi), fixed step {T:g} s. Give time-varying commands with fmpy simulate --input-file "
    "FILE --output-interval {T:g}."
)


def build_closed_loop_c(out_dir, plant_fmu, controller_fmu, stop_time=15.0):
    """ClosedLoopC.fmu: fmpy's container of PlanarArmC and DigitalPolePlacementControllerC, nothing else.

    The loop of :func:`closed_loop_description` for a controller of kind "fixed" (every input held),
    stepped at the controller's sample period with the strict Jacobi exchange of our master: ``fmpy
    simulate ClosedLoopC.fmu --start-values v1 0.1745 v2 0.1745`` runs a 10 deg step as ``Master``
    does with commands held at v(t).

    Returns
    -------
    pathlib.Path
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    system = closed_loop_description(plant_fmu, controller_fmu, (0.0, 0.0))
    period = sample_period_of(controller_fmu)
    return write_container_fmu(system, out_dir / "ClosedLoopC.fmu", period, CLOSED_LOOP_OUTPUTS, stop_time=stop_time,
                               input_start_from=CLOSED_LOOP_INPUT_START, model_name="ClosedLoopC",
                               description=CLOSED_LOOP_C_DESCRIPTION.format(T=period))


def build_closed_loop_exports(out_dir, paths, theta0=(0.0, 0.0), step_size=None, stop_time=15.0):
    """ClosedLoop.fmu and ClosedLoop.ssp of the arm loop (``armcosim build``), at CLOSED_LOOP_STEP; and
    ClosedLoopC.fmu (:func:`build_closed_loop_c`) if ``paths`` has PlanarArmC and DigitalPolePlacementControllerC.

    The loop is :func:`closed_loop_description` of ``paths["PlanarArm"]`` and
    ``paths["PolePlacementController"]`` at ``theta0`` [rad] (default coupling), exported with the
    strict Jacobi exchange of the master, so that ``fmpy simulate ClosedLoop.fmu --start-values
    v1 0.1745 v2 0.1745 --stop-time 15`` runs a 10 deg step as ``Master`` does with fixed steps and
    commands held at v(t) (``commands_at="start"``); ``--start-values plant.theta2_0 0.5236`` starts
    the arm elsewhere (the controller's y2 follows, its design point ``controller.theta2_eq`` is a
    separate parameter).

    Returns
    -------
    dict
        ``{"ClosedLoop": <.fmu>, "ClosedLoop.ssp": <.ssp>}``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    system = closed_loop_description(paths["PlanarArm"], paths["PolePlacementController"], tuple(theta0))
    # fixed steps in the container and the SSP engines (no start refinement): 0.25 ms keeps a 10 deg
    # step within ~3e-4 deg of the continuous loop (the coupling-error table of armcosim reproduce)
    step = CLOSED_LOOP_STEP if step_size is None else step_size
    fmu = write_container_fmu(system, out_dir / "ClosedLoop.fmu", step, CLOSED_LOOP_OUTPUTS, stop_time=stop_time,
                              input_start_from=CLOSED_LOOP_INPUT_START,
                              description="Planar arm (PlanarArm) under pole-placement control "
                                          "(PolePlacementController), Doustmohammadi 1991; commands v1, v2 [rad]. "
                                          f"The container steps {step:g} s: give time-varying commands with "
                                          f"fmpy simulate --input-file FILE --output-interval {step:g} (by "
                                          "default fmpy sets inputs only every output interval, which it "
                                          "makes coarser for long runs)")
    ssp = write_ssp(system, out_dir / "ClosedLoop.ssp", start_time=0.0, stop_time=stop_time)
    built = {"ClosedLoop": fmu, "ClosedLoop.ssp": ssp}
    if "PlanarArmC" in paths and "DigitalPolePlacementControllerC" in paths:
        built["ClosedLoopC"] = build_closed_loop_c(out_dir, paths["PlanarArmC"], paths["DigitalPolePlacementControllerC"],
                                                   stop_time=stop_time)
    return built

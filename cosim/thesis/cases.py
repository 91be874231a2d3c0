"""The experiments of Chapter V: the cases of Table V.8 and of Figures V.1-V.20, as data.

Every experiment is a :class:`Case`: a command on a plant FMU (PlanarArm or PlanarArmLinear) coupled
to PolePlacementController (or, for the digital study, DigitalPolePlacementController), plus, where a number is compared, the monolithic reference loop.
"""
import math
from dataclasses import KW_ONLY, dataclass
from typing import Optional, Tuple

from controller_fmu import THESIS_POLES
from plant_fmu.kinematics import THESIS_LINE

from cosim.errors import InputError

from .signals import RampCommand, StepCommand, StraightLineCommand

__all__ = [
    "THESIS_V7_POLES",
    "TABLE_V8_CASES",
    "TABLE_V8_FIGURES",
    "STOP_TIME",
    "DIGITAL_V8_PERIOD",
    "Case",
    "UNITS",
    "UNIT_CHECK_ROWS",
    "unit_check_cases",
    "chapter_v_cases",
]

THESIS_V7_POLES = (-3.2 - 0.2j, -3.2 + 0.2j, -90.0, -3.0 - 1.0j, -3.0 + 1.0j, -80.0)
TABLE_V8_CASES = (
    (0, 0, 10), (0, 0, 30), (0, 0, 50),
    (0, 30, 10), (0, 30, 30), (0, 30, 50),
    (0, 90, 10), (0, 90, 30), (0, 90, 50),
    (0, 135, 10), (0, 135, 30), (0, 135, 50),
    (0, -45, 10), (0, -45, 30),
)
#: The digital controller's sample period in the second Table V.8 [s] (1 kHz).
DIGITAL_V8_PERIOD = 1e-3
#: Figure numbers of the Table V.8 rows (Figs. V.1-V.14 in order).
TABLE_V8_FIGURES = tuple(f"V.{k}" for k in range(1, 15))
STOP_TIME = 15.0


@dataclass(frozen=True)
class Case:
    """One co-simulated experiment: its name, then every attribute as a keyword.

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
        Communication step [s]; default the coupling's default (a digital controller: its T).
    reference : bool
        Also compute the monolithic reference loop.
    controller : {"continuous", "digital"}
        PolePlacementController, or DigitalPolePlacementController at ``sample_period`` with
        ``design_method`` (held inputs).
    units : {"native", "python"}
        Which FMUs run it: the native C units (PlanarArmC, PlanarArmLinearC and the controller built
        for the case's design) or the pythonfmu units (PlanarArm, PlanarArmLinear, PolePlacementController,
        DigitalPolePlacementController); :data:`UNITS`.
    """

    name: str
    _: KW_ONLY
    theta0_deg: Tuple[float, float]
    kind: str
    delta_deg: Tuple[float, float]
    plant: str
    stop_time: float = STOP_TIME
    poles: Tuple[complex, ...] = THESIS_POLES
    duration: float = 0.0
    comm_step: Optional[float] = None
    reference: bool = True
    extrapolation: int = 2
    refine: bool = True
    torque_model: int = 0  # PlanarArm's torque_model: 0 the thesis' linear spring, 1 saturating
    payload: float = 0.0  # [kg] at the tip of link 2, in the plant only (the design is made without it)
    controller: str = "continuous"  # or "digital": DigitalPolePlacementController at sample_period
    sample_period: Optional[float] = None
    design_method: str = "delta"
    #: Holding torque of the steppers [N.m] at the joint (the end of their linear range, Table II.1's
    #: tau_max), None for the laboratory's 4.3 N.m. A stepper of the same step angle: its stiffness
    #: ktau scales with it, in the plant and in the design.
    tau_max: Optional[float] = None
    #: PolePlacementController's design_order: 6 (Ch. IV's design) or 4 (designed on the arm without its
    #: fast elastic mode, controller_fmu.reduced_order; the real poles of ``poles`` are not used).
    design_order: int = 6
    units: str = "python"

    def command(self):
        theta0 = tuple(math.radians(a) for a in self.theta0_deg)
        delta = tuple(math.radians(a) for a in self.delta_deg)
        if self.kind == "step":
            return StepCommand(theta0, delta)
        if self.kind == "ramp":
            return RampCommand(theta0, delta, self.duration)
        if self.kind == "line":
            return StraightLineCommand(theta0, THESIS_LINE[1], self.duration)
        raise InputError(f"kind must be step, ramp or line; got {self.kind!r}")


#: The kinds of FMU a case can run on (:attr:`Case.units`).
UNITS = ("native", "python")
#: The Table V.8 rows (theta10, theta20, dv) run on both kinds of unit, to show that they agree: the
#: loop nearest to linear and the most nonlinear one.
UNIT_CHECK_ROWS = ((0, 0, 10), (0, 135, 50))


def unit_check_cases():
    """The cases the report runs on the pythonfmu units as well (``U8_...``, ``UD8_...``): the
    :data:`UNIT_CHECK_ROWS` with the continuous compensator and the first with the digital one at
    1 kHz, each with both plants; their native twins are the ``V8_`` and ``D8_`` cases of the same row."""
    cases = []
    for index, (theta1, theta2, dv) in enumerate(UNIT_CHECK_ROWS):
        for plant in ("linear", "nonlinear"):
            common = dict(theta0_deg=(theta1, theta2), kind="step", delta_deg=(dv, dv), plant=plant, reference=False,
                          units="python")
            cases.append(Case(f"U8_{theta1}_{theta2}_{dv}_{plant}", **common))
            if index == 0:
                cases.append(Case(f"UD8_{theta1}_{theta2}_{dv}_{plant}", controller="digital",
                                  sample_period=DIGITAL_V8_PERIOD, **common))
    return cases


def chapter_v_cases(quick=False):
    """The experiments of Chapter V (Figures V.1-V.20, Table V.8)."""
    cases = []
    rows = TABLE_V8_CASES if not quick else ((0, 0, 10), (0, 0, 30), (0, 135, 30))
    for theta1, theta2, dv in rows:
        for plant in ("linear", "nonlinear"):
            cases.append(Case(f"V8_{theta1}_{theta2}_{dv}_{plant}", theta0_deg=(theta1, theta2), kind="step",
                              delta_deg=(dv, dv), plant=plant))
    if quick:
        return cases
    for theta1, theta2, dv in rows:  # Table V.8 once more, the delta redesign at 1 kHz
        for plant in ("linear", "nonlinear"):
            cases.append(Case(f"D8_{theta1}_{theta2}_{dv}_{plant}", theta0_deg=(theta1, theta2), kind="step",
                              delta_deg=(dv, dv), plant=plant, reference=False, controller="digital", sample_period=DIGITAL_V8_PERIOD))
    for plant in ("linear", "nonlinear"):
        cases.append(Case(f"V15_ramp_{plant}", theta0_deg=(0, 0), kind="ramp", delta_deg=(50, 50), plant=plant,
                          duration=0.625))
        cases.append(Case(f"V18_joint1_{plant}", theta0_deg=(0, 0), kind="step", delta_deg=(50, 0), plant=plant))
        cases.append(Case(f"V19_joint2_{plant}", theta0_deg=(0, 0), kind="step", delta_deg=(0, 50), plant=plant))
        cases.append(Case(f"V20_shifted_{plant}", theta0_deg=(0, 0), kind="step", delta_deg=(10, 10), plant=plant,
                          poles=THESIS_V7_POLES))
    for dv in (30, 50):  # what slip does: the saturating torque-angle characteristic (not in the thesis)
        cases.append(Case(f"slip_{dv}_saturated", theta0_deg=(0, 0), kind="step", delta_deg=(dv, dv),
                          plant="nonlinear", torque_model=1))
    for plant in ("linear", "nonlinear"):
        for duration in (20.0, 60.0):
            cases.append(
                Case(f"V{16 if duration == 20 else 17}_line_{int(duration)}s_{plant}", theta0_deg=(133.95, 32.61),
                     kind="line", delta_deg=(0, 0), plant=plant, stop_time=duration + 5.0, duration=duration,
                     reference=False)
            )
    return cases

"""The linear closed loop of Figure I.2 as a python-control system, and its exact step metrics.

The arm linearised at an equilibrium (``plant_fmu.linearization.linearize``) and the compensator
``u = G (v - theta_eq) + w, w = Q^-1(s)[K(s) u + H(s) y]`` (its realisation
``Compensator.state_space()``) are connected by :func:`control.interconnect` by signal name: no hand
assembly of the loop matrices. From the loop, :func:`control.step_info` gives the overshoot and
settling time of the linear model's step response exactly (the thesis' L.M.R. columns of Table V.8),
with the settling band of :data:`cosim.thesis.metrics.SETTLING_BAND` passed as its threshold.

python-control is imported where it is used: it takes about a second to import (it loads
matplotlib), and every ``armcosim`` command imports this module.
"""
import numpy as np

from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

__all__ = ["linear_closed_loop", "linear_step_info"]


def linear_closed_loop(theta_eq, design, params=TABLE_II_1):
    """The linearised arm under the compensator, from the command deviation to angles and inputs.

    Parameters
    ----------
    theta_eq : pair of float
        The equilibrium [rad] (the plant is linearised there; the design's own theta2_eq is used
        by the compensator).
    design : controller_fmu.ManipulatorDesign or controller_fmu.Compensator
        Anything with ``G`` and ``state_space()`` (or a ``compensator`` that has them).
    params : plant_fmu.parameters.ArmParameters, optional

    Returns
    -------
    control.StateSpace
        Inputs ``dv1, dv2`` (command deviations [rad]); outputs ``dtheta1, dtheta2`` (angle
        deviations [rad]) and ``u1, u2`` [V]. Its poles are the design's poles and the roots of |Q(s)|.

    Examples
    --------
    >>> from controller_fmu import manipulator_design
    >>> loop = linear_closed_loop((0.0, 0.0), manipulator_design(0.0))
    >>> sorted(np.round(loop.poles().real, 3).tolist())[:2]
    [-900.0, -800.0]
    """
    import control

    compensator = getattr(design, "compensator", design)
    A, B, C, D = linearize(theta_eq[0], theta_eq[1], params)
    plant = control.ss(A, B, C, D, inputs=["u1", "u2"], outputs=["y1", "y2"], name="plant")
    Ac, Bc, Cc, Dc = (np.asarray(m, dtype=float) for m in compensator.state_space())
    G = np.asarray(compensator.G, dtype=float)
    # Fig. I.2: u = G dv + w, w = Q^-1 [K u + H y]; the compensator reads its own u (the K(s)u path)
    controller = control.ss(
        Ac, np.hstack([np.zeros((Ac.shape[0], 2)), Bc]), Cc, np.hstack([G, Dc]),
        inputs=["dv1", "dv2", "u1", "u2", "y1", "y2"], outputs=["u1", "u2"], name="compensator",
    )
    return control.interconnect(
        [plant, controller],
        inplist=["dv1", "dv2"],
        outlist=["y1", "y2", "u1", "u2"],
        outputs=["dtheta1", "dtheta2", "u1", "u2"],
        name="closed_loop",
    )


def linear_step_info(loop, step, settling_band, duration=30.0, resolution=1e-3):
    """Overshoot and settling time of the linear loop's response to a command step [deg, s].

    Parameters
    ----------
    loop : control.StateSpace
        From :func:`linear_closed_loop`.
    step : pair of float
        The step of each joint command [rad] (applied together, as in Table V.8).
    settling_band : float
        Half-width of the settling band as a fraction of the step (``SETTLING_BAND.relative``).
    duration, resolution : float, optional
        The response is evaluated exactly (matrix exponential) on the grid ``0, resolution, ...,
        duration`` [s]; the settling time is one of its points (python-control does not interpolate).

    Returns
    -------
    dict
        ``overshoot_deg`` (the larger of the two joints, ``max(0, peak - target)`` in deg) and
        ``settling_time_s`` (the later of the two joints), as Table V.8's L.M.R. columns.
    """
    import control

    step = np.asarray(step, dtype=float)
    response = control.ss(loop.A, loop.B @ step.reshape(2, 1), loop.C[:2], loop.D[:2] @ step.reshape(2, 1))
    times = np.linspace(0.0, duration, int(round(duration / resolution)) + 1)
    info = control.step_info(response, timepts=times, SettlingTimeThreshold=settling_band)
    overshoot = []
    settling = []
    for joint in range(2):
        if step[joint] == 0.0:
            continue
        entry = info[joint][0]
        overshoot.append(entry["Overshoot"] / 100.0 * abs(step[joint]))  # percent of the final value
        settling.append(entry["SettlingTime"])
    return {"overshoot_deg": float(np.degrees(max(overshoot))), "settling_time_s": float(max(settling))}

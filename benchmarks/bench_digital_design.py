"""Why the arm's digital design has Q of row degree nu + 1: both candidates on the nonlinear arm.

For the arm at theta = (0, 0) and each sample period, two delta designs with the thesis' poles:

* ``row degree nu``: Q = Z1 Q_o, the compensator of Theorem III.2.1 for that Q (as
  ``controller_fmu.digital_place`` builds it, with Chapter IV's decoupled P_F and G);
* ``row degree nu + 1``: ``controller_fmu.digital_design``, Q = Z2 Z1 Q_o with M fitted to the
  continuous design's disturbance rejection.

Both give the linear sampled loop exactly the same poles. Each runs the nonlinear arm (plant_fmu's RK4
stepper, u held over each sample, one sample of computation delay) for steps of 10, 30 and 50 deg on
both joints; printed is the largest deviation of the joint angles from the continuous thesis design's
nonlinear loop (cosim.analysis.reference, LSODA) over 5 s, at the 10 ms output samples ("unstable"
when the loop's state left the finite numbers). Then the size of the stored coefficients: H and K
normalised with Gamma_r[Q] = I, and the balanced difference equation's A and B.

Run: python benchmarks/bench_digital_design.py [--periods 1e-3 2e-3]
"""
import argparse
import math

import numpy as np

from controller_fmu import polynomial_matrix as pm
from controller_fmu.delta_design import (
    delay_factor,
    delta_from_s,
    delta_from_z,
    delta_sampling,
    design_from_delta_compensator,
)
from controller_fmu.design import compensator_from_denominator, decoupled_denominator, observer_denominator
from controller_fmu.digital_manipulator import digital_design
from controller_fmu.eliminant_matrix import require_relatively_right_prime
from controller_fmu.manipulator import THESIS_OBSERVER_POLES, THESIS_POLES
from controller_fmu.poles import exact_conjugates
from controller_fmu.structure_theorem import structure_theorem
from cosim.analysis.reference import simulate_reference
from cosim.thesis.signals import StepCommand
from plant_fmu.dynamics import DEFAULT_MAX_SUBSTEP, make_rk4_stepper
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

STOP = 5.0
OUTPUT_INTERVAL = 1e-2
STEPS_DEG = (10.0, 30.0, 50.0)


def row_degree_nu_design(T):
    """The arm's delta design with Q = Z1 Q_o (one delay factor, deadbeat), no M."""
    A, B, C, D = linearize(0.0, 0.0, TABLE_II_1)
    A_d, B_d = delta_sampling(A, B, T)
    R, P, _ = structure_theorem(A_d, B_d, C, D)
    nu = require_relatively_right_prime(R, P).nu
    m = B.shape[1]
    poles = np.asarray(THESIS_POLES, dtype=complex)
    w = [pm.polynomial_from_roots(delta_from_s(triple, T)) for triple in (poles[:3], poles[3:])]
    P_F, G = decoupled_denominator(R, P, w)
    Q_o = observer_denominator(delta_from_s(exact_conjugates(THESIS_OBSERVER_POLES), T), m, nu)[0]
    Q = pm.multiply(delay_factor(delta_from_z(np.zeros(m), T)), Q_o)
    compensator = compensator_from_denominator(R, P, P_F, G, None, poles=delta_from_s(poles, T), Q=Q)
    discrete_poles = np.concatenate([np.exp(poles * T), np.exp(np.asarray(THESIS_OBSERVER_POLES) * T),
                                     np.zeros(m), np.zeros(m)])
    return design_from_delta_compensator(compensator, sample_period=T, plant=(A_d, B_d, C, D),
                                         discrete_poles=discrete_poles, theta2_eq=0.0)


def nonlinear_sampled_step(design, step_deg):
    """theta [rad] at the 10 ms samples of the nonlinear arm under the digital design, or None if it diverged."""
    T = design.sample_period
    advance = make_rk4_stepper(TABLE_II_1)
    v = np.radians([step_deg, step_deg])  # known in advance: v(t_(k+1)) is the target from t_0 on
    state = (0.0,) * 6
    s = design.initial_state(np.concatenate([np.zeros(2), v]))
    samples = round(STOP / T)
    every = round(OUTPUT_INTERVAL / T)
    out = [state[:2]]
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(samples):
            u = design.output(s)
            e = np.concatenate([np.asarray(state[:2]), v])
            s = design.update(s, e)
            try:
                state = advance(state, (float(u[0]),), (float(u[1]),), T, DEFAULT_MAX_SUBSTEP)
            except (ValueError, OverflowError):
                return None
            if not all(map(math.isfinite, state)):
                return None
            if (k + 1) % every == 0:
                out.append(state[:2])
    return np.array(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--periods", type=float, nargs="+", default=[1e-3, 2e-3])
    arguments = parser.parse_args()
    references = {}
    for step in STEPS_DEG:
        result = simulate_reference((0.0, 0.0), StepCommand((0.0, 0.0), np.radians([step, step])), STOP,
                                    OUTPUT_INTERVAL, plant="nonlinear")
        references[step] = np.column_stack([result["theta1"], result["theta2"]])
    print(f"nonlinear arm at theta = (0, 0), steps on both joints, {STOP:g} s: max |theta - theta_continuous| [deg]")
    print(f"{'T [ms]':>7s} {'Q':>17s} " + " ".join(f"{f'{s:g} deg':>10s}" for s in STEPS_DEG))
    for T in arguments.periods:
        for name, design in (("row degree nu", row_degree_nu_design(T)), ("row degree nu + 1", digital_design(0.0, T))):
            cells = []
            for step in STEPS_DEG:
                theta = nonlinear_sampled_step(design, step)
                reference = references[step]
                if theta is None:
                    cells.append("unstable")
                else:
                    n = min(len(theta), len(reference))
                    cells.append(f"{math.degrees(np.max(np.abs(theta[:n] - reference[:n]))):.2e}")
            print(f"{T * 1e3:7.2f} {name:>17s} " + " ".join(f"{c:>10s}" for c in cells))
    print("\nstored coefficients, largest magnitude (arm's design, theta2_eq = 0)")
    for T in arguments.periods:
        design = digital_design(0.0, T)
        H, K = design.compensator.H, design.compensator.K
        print(f"  T = {T * 1e3:g} ms: H {np.max(np.abs(H)):.1e}, K {np.max(np.abs(K)):.1e}; balanced A "
              f"{np.max(np.abs(design.A)):.1e}, B {np.max(np.abs(design.B)):.1e}")


if __name__ == "__main__":
    main()

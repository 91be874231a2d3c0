"""The variable table of DigitalPolePlacementControllerC, the digital controller as a native C FMU.

The design (equilibrium theta_eq, sample period T and the matrices of the difference equation
``s(k+1) = s(k) + T (A s(k) + B e(k))``, ``u = C s``, ``s(0) = S0 e(0)``) is frozen into the FMU: every
number is a *constant* (causality local, variability constant), readable by any tool and refused by
``fmi2SetReal`` with fmi2Error naming its value, because the C equations run the design they were built
with. The caller's information values (the design's poles, ...) are calculated parameters.
``cosim.fmi.native_fmu.write_discrete_controller_fmu`` writes the FMU from this table and
``fmu_src/c/discrete_controller.c``.

Examples
--------
>>> [v.name for v in discrete_controller_variables(1, (0.0, 0.0), [0.0, 0.0, 1e-3, 1, 2, 3, 4, 5, 6, 7, 8, 9,
...                                                                 10, 11, 12, 13])][:9]
['v1', 'v2', 'y1', 'y2', 'u1', 'u2', 'theta1_eq', 'theta2_eq', 'sample_period']
"""
from __future__ import annotations

from typing import NamedTuple

from . import armcosim_model_description as md

__all__ = ["INPUT_NAMES", "OUTPUT_NAMES", "E_LABELS", "ReadOnlyValue", "parameter_names",
           "discrete_controller_variables", "LOG_CATEGORIES"]

INPUT_NAMES = ("v1", "v2", "y1", "y2")
OUTPUT_NAMES = ("u1", "u2")
#: Entries of e, in the order of the columns of B and S0.
E_LABELS = ("y1 - theta1_eq", "y2 - theta2_eq", "v1 - theta1_eq", "v2 - theta2_eq")
#: The log categories of the native FMUs' C layer, with what logEvents reports for this model.
LOG_CATEGORIES = (
    ("logStatusError", "fmi2Error: a refused call (bad value, bad step, call in the wrong state); always on"),
    ("logStatusDiscard", "fmi2Discard: status information that is not available"),
    ("logEvents", "sampling of e and updates of s and u at the sample instants"),
)


class ReadOnlyValue(NamedTuple):
    """An extra read-only value in the FMU (a ``calculatedParameter`` that tools can read)."""

    value: float
    unit: str | None = None
    description: str = ""


def parameter_names(ns):
    """Names of the design's constants in value-reference order (from 6): theta_eq, T, A, B, C, S0 entries.

    Parameters
    ----------
    ns : int
        Number of controller states.

    Returns
    -------
    list of str
        ``["theta1_eq", "theta2_eq", "sample_period", "A[1,1]", ..., "S0[ns,4]"]``.

    Examples
    --------
    >>> parameter_names(1)[-4:]
    ['S0[1,1]', 'S0[1,2]', 'S0[1,3]', 'S0[1,4]']
    """
    names = ["theta1_eq", "theta2_eq", "sample_period"]
    for matrix, rows, cols in (("A", ns, ns), ("B", ns, 4), ("C", 2, ns), ("S0", ns, 4)):
        names += [f"{matrix}[{i + 1},{j + 1}]" for i in range(rows) for j in range(cols)]
    return names


def discrete_controller_variables(ns, theta_eq, values, information=()):
    """The FMU's variables, value references 0, 1, ... in this order.

    ``v1, v2, y1, y2`` (inputs, starting at theta_eq so that e starts at 0), ``u1, u2`` (outputs),
    the design's constants (:func:`parameter_names`, values ``values`` in that order), then the
    ``information`` values ``(name, ReadOnlyValue)``.
    """
    theta1, theta2 = theta_eq
    table = []
    for name, start, text in (
        ("v1", theta1, "commanded angle of joint 1"),
        ("v2", theta2, "commanded angle of joint 2"),
        ("y1", theta1, "measured angle of joint 1"),
        ("y2", theta2, "measured angle of joint 2"),
    ):
        table.append(md.real_input(name, "rad", f"{text} (absolute; sampled at the sample instants)", start=start))
    for name in OUTPUT_NAMES:
        table.append(md.Var(name, "Real", "output", f"drive voltage {name[1]}: u = C s, held between sample instants",
                            unit="V", variability="discrete",
                            # in initialisation u = C S0 e(inputs), the design's numbers constant
                            initial_depends_on=INPUT_NAMES))
    names = parameter_names(ns)
    texts = {
        "A": lambda i, j: f"A[{i},{j}] of s(k+1) = s(k) + T (A s(k) + B e(k)) [1/s]",
        "B": lambda i, j: f"B[{i},{j}]: s{i} per second and unit of e{j} = {E_LABELS[j - 1]}",
        "C": lambda i, j: f"C[{i},{j}] of u = C s: u{i} per unit of s{j} [V]",
        "S0": lambda i, j: f"S0[{i},{j}] of s(0) = S0 e(0): s{i} per unit of e{j} = {E_LABELS[j - 1]}",
    }
    fixed = {
        "theta1_eq": ("rad", "design equilibrium of joint 1 (subtracted from v1, y1), frozen into the design"),
        "theta2_eq": ("rad", "design equilibrium of joint 2 (subtracted from v2, y2), frozen into the design"),
        "sample_period": ("s", "sample period T of the design; communication steps T or T/k"),
    }
    for name, value in zip(names, values):
        if name in fixed:
            unit, text = fixed[name]
        else:
            matrix, _, index = name.partition("[")
            i, j = (int(k) for k in index.rstrip("]").split(","))
            unit, text = None, texts[matrix](i, j)
        table.append(md.real_constant(name, value, unit, text))
    for name, entry in information:
        table.append(md.calculated_parameter(name, entry.unit, entry.description or f"{name} (read-only)",
                                               value=entry.value))
    return table

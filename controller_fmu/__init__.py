"""Wolovich's frequency-domain pole placement (Ch. III, App. C-E) and the arm's decoupled design (Ch. IV).

Pure numpy/scipy; nothing here knows about FMI. Public entry points:

- :func:`place` — the general design for a controllable, observable (A, B, C, D), B of full rank;
- :func:`manipulator_design` — the decoupled design of Chapter IV for the arm (Tables V.1-V.7);
- :func:`digital_design` — the arm's digital controller: the same design redone in the delta
  operator for the ZOH-sampled arm with one sample of computation delay, or the emulation of the
  continuous one; :func:`digital_place` is the delta redesign of :func:`place`.

The compensator follows the thesis' convention ``u = G v + Q^-1(s)[K(s) u + H(s) y]``; polynomial
matrices are arrays (degree+1, rows, cols) with s^k at index k (CONVENTIONS.md).
"""
from .companion_form import controllability_indices, controllable_companion_form
from .design import (
    Compensator,
    closed_loop_denominator,
    compensator_from_denominator,
    decoupled_denominator,
    observer_denominator,
    place,
)
from .delta_design import DigitalDesign, digital_place
from .digital_manipulator import digital_design
from .eliminant_matrix import eliminant_matrix, is_relatively_right_prime
from .errors import (
    DesignError,
    InvalidPoleSetError,
    InvalidSamplingError,
    InvalidSystemError,
    NotControllableError,
    NotCoprimeError,
)
from .manipulator import (
    THESIS_OBSERVER_POLES,
    THESIS_POLES,
    ManipulatorDesign,
    manipulator_design,
)
from .structure_theorem import structure_theorem

__all__ = [
    "Compensator",
    "DesignError",
    "DigitalDesign",
    "InvalidPoleSetError",
    "InvalidSamplingError",
    "InvalidSystemError",
    "ManipulatorDesign",
    "NotControllableError",
    "NotCoprimeError",
    "THESIS_OBSERVER_POLES",
    "THESIS_POLES",
    "closed_loop_denominator",
    "compensator_from_denominator",
    "controllability_indices",
    "controllable_companion_form",
    "decoupled_denominator",
    "digital_design",
    "digital_place",
    "eliminant_matrix",
    "is_relatively_right_prime",
    "manipulator_design",
    "observer_denominator",
    "place",
    "structure_theorem",
]

"""The digital pole-placement controller: every public name of its two modules, in one place.

* :mod:`controller_fmu.delta_design` -- for any plant: the sampled plant in the delta operator
  (:func:`delta_sampling`, :func:`delta_from_s`, :func:`delta_from_z`), the delta redesign of
  :func:`controller_fmu.place` (:func:`digital_place`), its parts (:func:`delay_factor`,
  :func:`left_coprime_factors`, :func:`fold_held_output`, :func:`design_from_delta_compensator`) and
  the difference equation an FMU runs (:class:`DigitalDesign`);
* :mod:`controller_fmu.digital_manipulator` -- for the arm: Chapter IV's design for a sample period
  (:func:`digital_design`, its :data:`METHODS` and :data:`ARM_SAMPLE_PERIODS`) and the disturbance
  response its fit uses (:func:`disturbance_response`).

Why a digital design: the thesis' compensator ``u = G v + Q^-1(s)[K(s) u + H(s) y]`` (Figure I.2)
is unstable by itself, so sampled and held it is stable only at fast rates. A design made for the
sampled loop, with its sample of computation delay, gives that loop exactly the poles asked for.

Examples
--------
>>> d = digital_design(0.0, 1e-3)
>>> d.method, d.state_size, bool(abs(d.discrete_poles).max() < 1)
('delta', 10, True)
"""
from .delta_design import (
    DigitalDesign,
    delay_factor,
    delta_from_s,
    delta_from_z,
    delta_sampling,
    design_from_delta_compensator,
    digital_place,
    fold_held_output,
    left_coprime_factors,
)
from .digital_manipulator import ARM_SAMPLE_PERIODS, DISTURBANCE_BAND, METHODS, digital_design, disturbance_response

__all__ = [
    "ARM_SAMPLE_PERIODS",
    "DISTURBANCE_BAND",
    "METHODS",
    "DigitalDesign",
    "delay_factor",
    "delta_from_s",
    "delta_from_z",
    "delta_sampling",
    "design_from_delta_compensator",
    "digital_design",
    "digital_place",
    "disturbance_response",
    "fold_held_output",
    "left_coprime_factors",
]

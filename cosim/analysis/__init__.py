"""Linear analysis and the reference loop of arm and compensator, no FMI.

* :mod:`~cosim.analysis.coupling` -- whether a Jacobi coupling of plant and compensator FMUs is
  stable (one communication step as a linear map, its spectral radius);
* :mod:`~cosim.analysis.reference` -- the monolithic closed loop, integrated tightly: the yardstick
  of every co-simulation;
* :mod:`~cosim.analysis.model_reduction` -- the loop from command to angle made minimal, its Hankel
  singular values and its balanced residualisation (Ch. VI's fourth-order question).

Imports point down only: to ``plant_fmu``, ``controller_fmu`` and ``cosim.errors``.
"""

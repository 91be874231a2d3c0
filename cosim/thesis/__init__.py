"""The thesis' study (Chapter V): commands, metrics, cases, co-simulated experiments, report.

* :mod:`~cosim.thesis.signals` -- the commands v(t): steps, the ramp, the straight line, tables;
* :mod:`~cosim.thesis.metrics` -- Table V.8's columns (overshoot, settling time, error, slip);
* :mod:`~cosim.thesis.cases` -- the experiments of Table V.8 and Figures V.1-V.20;
* :mod:`~cosim.thesis.experiments` -- the coupled arm as a system of FMUs, single runs, exports;
* :mod:`~cosim.thesis.reproduce`, :mod:`~cosim.thesis.report`, :mod:`~cosim.thesis.figures` --
  ``armcosim reproduce`` and what it writes;
* :mod:`~cosim.thesis.printed` -- the printed tables, shipped as package data;
* :mod:`~cosim.thesis.sweep`, :mod:`~cosim.thesis.studies` -- sweeps on Dask, the envelope and payload
  studies;
* :mod:`~cosim.thesis.conclusions` -- ``armcosim conclusions``: Chapter VI's open questions (the
  fourth-order approximation, the holding torque and the ramp that stop the slip), with
  :mod:`~cosim.thesis.conclusions_tables` (what each answer is computed from),
  :mod:`~cosim.thesis.threshold_search` (the bisections, batched on the sweep engine) and
  :mod:`~cosim.thesis.conclusions_report` (``conclusions.md`` from the tables);
* :mod:`~cosim.thesis.native` -- the digital controller exported as a native C FMU.

Imports point down: to ``cosim.analysis``, ``cosim.fmi``, ``plant_fmu``, ``controller_fmu``.
"""

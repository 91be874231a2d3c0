"""FMI tooling that knows nothing of the arm.

* :mod:`~cosim.fmi.system` -- a coupled system described declaratively (components, connections,
  external inputs) and checked against the FMUs' model descriptions;
* :mod:`~cosim.fmi.adapter` -- one status-checked FMU instance that owns every raw FMI call;
* :mod:`~cosim.fmi.master` -- our Jacobi co-simulation master;
* :mod:`~cosim.fmi.container` -- the system as one FMU (FMPy's container FMU);
* :mod:`~cosim.fmi.ssp` -- the system as an SSP 1.0 archive;
* :mod:`~cosim.fmi.engines` -- the SSP archive run in Ecos or libcosim behind one runner interface;
* :mod:`~cosim.fmi.results` -- results as numpy structured arrays, CSV with SI units;
* :mod:`~cosim.fmi.build` -- building this project's FMUs: the pythonfmu units, PlanarArmC and the
  native digital controller;
* :mod:`~cosim.fmi.archive` -- reproducible zip archives;
* :mod:`~cosim.fmi.native_fmu` -- native C FMUs (Co-Simulation, Model Exchange) for linux64, win64
  and darwin64 from a variable table, a model file and the one C layer of ``fmu_src/c``.

Imports point down only: to ``plant_fmu``, ``controller_fmu``, ``fmu_src`` and ``cosim.errors``, never to
``cosim.analysis``, ``cosim.thesis`` or ``cosim.cli``.
"""

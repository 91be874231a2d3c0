"""Co-simulation of the planar arm and its pole-placement compensator (Doustmohammadi 1991).

Layers, whose imports point one way (``tests/cosim/test_layers.py`` checks it):

* :mod:`cosim.cli` -- the ``armcosim`` command: parses and calls;
* :mod:`cosim.thesis` -- the thesis' study: commands, metrics, cases, experiments, report;
* :mod:`cosim.analysis` -- coupling stability and the monolithic reference loop;
* :mod:`cosim.fmi` -- FMI tooling that knows nothing of the arm;

all over the FMI-free packages ``plant_fmu`` and ``controller_fmu``; :mod:`cosim.errors` holds the
exceptions every layer raises.
"""

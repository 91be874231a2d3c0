"""What goes into the FMUs.

The pythonfmu slave scripts (``planar_arm``, ``planar_arm_linear``, ``pole_placement_controller``,
``digital_pole_placement_controller``) and the modules they share, bundled into each FMU as
top-level modules (pythonfmu imports them by name, and all FMUs of a process share one interpreter:
hence the ``armcosim_`` prefix): the slaves' FMI lifecycle (``armcosim_fmi_support``), the FMU-state
checks (``armcosim_fmu_state``), the workarounds for pythonfmu 0.7.0
(``armcosim_pythonfmu_workarounds``), the bundled sources and their check (``armcosim_bundle``), the
one modelDescription writer (``armcosim_model_description``, which the native FMUs share) and the
FMUs' variable tables (``armcosim_arm_variables``, ``discrete_controller_variables``). Under ``c/``
the native FMUs' C layer (``fmi2_functions.c``, ``model.h``) and each model's equations
(``discrete_controller.c``, ``planar_arm.c``).
"""

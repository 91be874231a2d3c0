"""What goes into the FMUs: the pythonfmu slave scripts and their support modules (bundled into each FMU
as top-level modules, hence the ``armcosim_`` prefix), the one modelDescription writer
(``armcosim_model_description``), the FMUs' variable tables (``armcosim_arm_variables``,
``discrete_controller_variables``), and under ``c/`` the native FMUs' C layer (``fmi2_functions.c``,
``model.h``) and each model's equations (``discrete_controller.c``, ``planar_arm.c``).
"""

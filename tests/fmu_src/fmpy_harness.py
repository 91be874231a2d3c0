"""A thin fmpy harness for the FMU tests: instantiate with a capturing logger, set/get by name."""

from __future__ import annotations

import itertools

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

__all__ = ["FMICallException", "Extracted", "Instance"]

_names = itertools.count()


class Extracted:
    """An FMU extracted once; :meth:`instance` creates independent instances of it."""

    def __init__(self, path):
        self.path = path
        self.directory = extract(str(path))
        self.model_description = read_model_description(self.directory)
        self.variables = {v.name: v for v in self.model_description.modelVariables}

    def instance(self, name=None):
        return Instance(self, name or f"{self.model_description.modelName}_{next(_names)}")


class Instance:
    """One FMU instance with logging on; ``messages`` collects (status, text) of every log call."""

    def __init__(self, extracted, name):
        md = extracted.model_description
        self.extracted = extracted
        self.variables = extracted.variables
        self.messages = []
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extracted.directory,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.freed = False

    def _log(self, environment, instance_name, status, category, message):
        self.messages.append((status, message.decode("utf-8", "replace")))

    def log_text(self):
        return "\n".join(text for _, text in self.messages)

    def vr(self, names):
        return [self.variables[n].valueReference for n in names]

    # -- lifecycle
    def initialize(self, start_time=0.0, **values):
        """setupExperiment, enter initialization, set parameters/inputs by name, exit initialization."""
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()
        return self

    def set(self, **values):
        by_type = {}
        for name, value in values.items():
            variable = self.variables[name]
            by_type.setdefault(variable.type, []).append((variable.valueReference, value))
        for type_name, pairs in by_type.items():
            vrs = [vr for vr, _ in pairs]
            vals = [v for _, v in pairs]
            if type_name == "Real":
                self.fmu.setReal(vrs, [float(v) for v in vals])
            elif type_name == "Integer":
                self.fmu.setInteger(vrs, [int(v) for v in vals])
            elif type_name == "Boolean":
                self.fmu.setBoolean(vrs, [bool(v) for v in vals])
            else:  # pragma: no cover
                raise TypeError(type_name)

    def get(self, *names):
        values = []
        for name in names:
            variable = self.variables[name]
            if variable.type == "Real":
                values.append(self.fmu.getReal([variable.valueReference])[0])
            elif variable.type == "Integer":
                values.append(self.fmu.getInteger([variable.valueReference])[0])
            else:
                values.append(bool(self.fmu.getBoolean([variable.valueReference])[0]))
        return values if len(names) != 1 else values[0]

    def get_reals(self, names):
        return self.fmu.getReal(self.vr(names))

    def step(self, t, h):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def free(self):
        if not self.freed:
            self.fmu.freeInstance()
            self.freed = True

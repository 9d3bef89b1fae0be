"""The hpfc FMU as one Python object (fmpy's FMU2Slave underneath).

`HpfcFmu` checks every value it sets against the FMU's modelDescription.xml (declared
min/max, the variable's type) and turns a refused set (fmi2Discard) or a failed step into
`ParameterRangeError` or `FmuError` quoting the FMU's own log message.
"""

import atexit
import itertools
import math
import weakref
import shutil
from ctypes import byref
from functools import lru_cache
from pathlib import Path

from .errors import FmuError, ParameterRangeError

S_BASE_MVA = 100.0  # the FMU's power base (MODEL.md section 1)
FMU_Z_FACTOR = 1.5  # FMU per-unit impedance / power-flow per-unit impedance (P = 1.5 v.i)
VOLTAGE_INPUTS = ("Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle")
REFERENCE_INPUTS = ("P_ref", "Q_ref", "Qsh1_ref")
# What the couplers read after each step: the port powers first (in this order), then the
# DC link and the plant currents (for loss and health checks).
OUTPUTS = ("P_s", "Q_s", "P_r", "Q_r", "v_dc", "i_d", "i_q", "i_sh1d", "i_sh1q", "i_sh2d",
           "i_sh2q")


def _default_path():
    from . import fmu_path

    return fmu_path()


@lru_cache(maxsize=None)
def _model(path):
    """(modelDescription, variables by name, unzip directory) of an FMU, once per process."""
    from fmpy import extract, read_model_description

    md = read_model_description(path)
    directory = extract(path)
    atexit.register(shutil.rmtree, directory, ignore_errors=True)
    return md, {v.name: v for v in md.modelVariables}, directory


def variable_range(fmu, name):
    """(min, max) that the FMU's modelDescription.xml declares for a variable (None where it
    declares none)."""
    _, variables, _ = _model(str(Path(fmu or _default_path()).resolve()))
    try:
        var = variables[name]
    except KeyError:
        raise ParameterRangeError(f"the FMU has no variable named {name!r}") from None
    conv = float if var.type == "Real" else int
    lo = conv(var.min) if var.min is not None else None
    hi = conv(var.max) if var.max is not None else None
    return lo, hi


_LOGS = weakref.WeakValueDictionary()  # componentEnvironment id -> HpfcFmu
_IDS = itertools.count(1)
_LOGGER = None


def _dispatch(env, _instance, status, _category, message):
    label = ["ok", "warning", "discard", "error", "fatal", "pending"][status] \
        if 0 <= status < 6 else str(status)
    text = message.decode("utf-8", "replace")
    owner = _LOGS.get(env or 0)
    if owner is None:  # an FMU of another master in this process: print, as fmpy does
        print(f"[{label.upper()}] {text}")
    else:
        owner.log.append(f"[{label}] {text}")


def _callbacks(fmu):
    """fmi2CallbackFunctions whose logger files the FMU's messages under `fmu`.

    fmpy's addLoggerProxy (it formats the printf-style messages, which ctypes cannot) keeps
    one target for the whole process, the last one given. So every instance gets the same,
    never freed, Python logger, and tells it apart by componentEnvironment; a logger per
    instance would leave fmpy's other users calling a freed callback."""
    global _LOGGER
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy

    if _LOGGER is None:
        _LOGGER = (fmi2CallbackLoggerTYPE(_dispatch), fmi2CallbackAllocateMemoryTYPE(calloc),
                   fmi2CallbackFreeMemoryTYPE(free))
    key = next(_IDS)
    _LOGS[key] = fmu
    cb = fmi2CallbackFunctions()
    cb.logger, cb.allocateMemory, cb.freeMemory = _LOGGER
    cb.componentEnvironment = key
    addLoggerProxy(byref(cb))
    return cb


# For other fmpy wrappers in the process (examples/scenario2/master.py): `owner.log` is a
# list that receives the owner's lines.
fmi2_callbacks = _callbacks


class HpfcFmu:
    """One instance of the hpfc FMU in Co-Simulation, from instantiation to
    `exit_initialization()`, then `step()`; `close()` (or a with block) frees it."""

    def __init__(self, fmu_path=None, start_values=None, name="hpfc"):
        from fmpy.fmi2 import FMU2Slave

        self.path = str(Path(fmu_path or _default_path()).resolve())
        self.name = name
        self.md, self.vars, directory = _model(self.path)
        self.log = []
        self._failed = False
        self._closed = False
        self._running = False  # after exitInitializationMode: fmi2Terminate is allowed

        self._callbacks = _callbacks(self)  # kept alive as long as the instance
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=directory,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=name)
        self._call("fmi2Instantiate", self.slave.instantiate, callbacks=self._callbacks)
        try:
            self._call("fmi2SetupExperiment", self.slave.setupExperiment, startTime=0.0)
            self._call("fmi2EnterInitializationMode", self.slave.enterInitializationMode)
            self.set(start_values or {})
        except BaseException:
            self.close()
            raise
        self._vin = [self.vars[n].valueReference for n in VOLTAGE_INPUTS]
        self._vref = [self.vars[n].valueReference for n in REFERENCE_INPUTS]
        self._vout = [self.vars[n].valueReference for n in OUTPUTS]

    # -- errors ---------------------------------------------------------------------------
    def _call(self, what, fn, *args, **kwargs):
        mark = len(self.log)
        try:
            return fn(*args, **kwargs)
        except Exception as exc:
            status = getattr(exc, "status", None)
            if status is None or status >= 3:  # error, fatal: only freeInstance is allowed
                self._failed = True
            label = ["ok", "warning", "discard", "error", "fatal", "pending"][status] \
                if status in range(6) else None
            detail = f"with status {label}" if label else f"({exc})"
            raise FmuError(f"{self.name}: {what} failed {detail}", self.log[mark:]) from None

    # -- values ---------------------------------------------------------------------------
    def check(self, name, value):
        """Raise ParameterRangeError unless `value` fits variable `name`'s declared type
        and range; returns the value converted to that type."""
        var = self.vars.get(name)
        if var is None:
            raise ParameterRangeError(f"{self.name}: the FMU has no variable {name!r}")
        if var.type == "Boolean":
            return bool(value)
        conv = float if var.type == "Real" else int
        try:
            v = conv(value)
        except (TypeError, ValueError):
            raise ParameterRangeError(f"{self.name}: {name} = {value!r} is not a "
                                      f"{var.type}") from None
        if var.type == "Integer" and v != value:
            raise ParameterRangeError(f"{self.name}: {name} = {value!r} is not an integer")
        if not math.isfinite(v):
            raise ParameterRangeError(f"{self.name}: {name} = {value!r} is not finite")
        lo, hi = variable_range(self.path, name)
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise ParameterRangeError(
                f"{self.name}: {name} = {value!r} is outside the range [{lo}, {hi}] that "
                f"the FMU's modelDescription.xml declares")
        return v

    def set(self, values):
        for name, value in values.items():
            v = self.check(name, value)
            var = self.vars[name]
            setter = {"Real": self.slave.setReal, "Integer": self.slave.setInteger,
                      "Boolean": self.slave.setBoolean}.get(var.type)
            if setter is None:
                raise ParameterRangeError(f"{self.name}: {name} is a {var.type} variable")
            mark = len(self.log)
            try:
                setter([var.valueReference], [v])
            except Exception as exc:
                if getattr(exc, "status", 3) >= 3:
                    self._failed = True
                msg = "; ".join(self.log[mark:]) or str(exc)
                raise ParameterRangeError(f"{self.name}: the FMU refused {name} = {value!r}: "
                                          f"{msg}") from None

    def get(self, name):
        var = self.vars[name]
        getter = {"Real": self.slave.getReal, "Integer": self.slave.getInteger,
                  "Boolean": self.slave.getBoolean}[var.type]
        return getter([var.valueReference])[0]

    def set_voltages(self, vs_mag, vs_angle, vr_mag, vr_angle):
        """Bus phasors (pu, rad; angles in the dq frame, bus s's angle is its reference)."""
        values = (vs_mag, vs_angle, vr_mag, vr_angle)
        if not all(math.isfinite(v) for v in values):
            raise FmuError(f"{self.name}: non-finite bus voltage {values}")
        self._call("fmi2SetReal", self.slave.setReal, self._vin, list(map(float, values)))

    def set_references(self, P_ref, Q_ref, Qsh1_ref):
        for name, value in zip(REFERENCE_INPUTS, (P_ref, Q_ref, Qsh1_ref)):
            self.check(name, value)
        mark = len(self.log)
        try:
            self.slave.setReal(self._vref, [float(P_ref), float(Q_ref), float(Qsh1_ref)])
        except Exception:
            raise ParameterRangeError(f"{self.name}: the FMU refused the references "
                                      f"P_ref={P_ref}, Q_ref={Q_ref}, Qsh1_ref={Qsh1_ref}: "
                                      + "; ".join(self.log[mark:])) from None

    def exit_initialization(self):
        self._call("fmi2ExitInitializationMode", self.slave.exitInitializationMode)
        self._running = True

    def step(self, t, h):
        self._call(f"fmi2DoStep(t = {t:.9g} s, h = {h:.9g} s)", self.slave.doStep,
                   currentCommunicationPoint=t, communicationStepSize=h)

    def outputs(self):
        """The OUTPUTS as a tuple (P_s, Q_s, P_r, Q_r, v_dc, currents)."""
        return tuple(self._call("fmi2GetReal", self.slave.getReal, self._vout))

    # -- lifetime -------------------------------------------------------------------------
    def close(self):
        if self._closed:
            return
        self._closed = True
        try:
            if self._running and not self._failed:
                try:
                    self.slave.terminate()
                except Exception:
                    pass
        finally:
            if getattr(self.slave, "component", None) is not None:
                self.slave.freeInstance()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

"""OpenModelica's OMSimulator through its C API (libOMSimulator.so, by ctypes).

At the commit this project checks (v3.0.0.post114, acb56d9d) the Python package has no
importFile, and the Lua scripting that still works there is removed on OMSimulator's master
(2940ef11), so the C library is the interface used to import an SSP: `oms_importFile`,
`oms_instantiate`, `oms_initialize`, `oms_stepUntil`, `oms_getReal`.

Where the build is: `$OMSIMULATOR_HOME` (its install prefix, with lib/libOMSimulator.so),
else `scripts/omsimulator-check`'s cache, ~/.cache/hpfc-fmu/omsimulator/install
(`$XDG_CACHE_HOME` if set). `find_home()` returns None when neither has the library.
"""

import ctypes
import os
from pathlib import Path

# oms_status_enu_t
OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS = {OK: "ok", WARNING: "warning", DISCARD: "discard", ERROR: "error", FATAL: "fatal",
          PENDING: "pending"}
# oms_system_enu_t
SYSTEM_WC, SYSTEM_SC = 1, 2
# oms_message_type_enu_t
MESSAGE = {0: "info", 1: "warning", 2: "error", 3: "debug", 4: "trace"}

# Where an install prefix has the library (Debian's multiarch layout: lib/<triplet>/).
LIB_NAMES = ("lib/libOMSimulator.so", "lib/*/libOMSimulator.so", "lib64/libOMSimulator.so")


class OmsError(Exception):
    pass


def cache_dir():
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "hpfc-fmu" / "omsimulator"


def library_in(home):
    for name in LIB_NAMES:
        for p in sorted(Path(home).glob(name)):
            if p.is_file():
                return p
    return None


def find_home():
    """The OMSimulator install prefix to use, or None (see the module's docstring)."""
    env = os.environ.get("OMSIMULATOR_HOME")
    if env:
        return Path(env) if library_in(env) else None
    home = cache_dir() / "install"
    return home if library_in(home) else None


def where_looked():
    env = os.environ.get("OMSIMULATOR_HOME")
    if env:
        return f"OMSIMULATOR_HOME={env} (no {' or '.join(LIB_NAMES)} there)"
    return f"{cache_dir() / 'install'} (no build; OMSIMULATOR_HOME is not set)"


_CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_int, ctypes.c_char_p)


class Oms:
    """One loaded libOMSimulator.so. Every call that does not return oms_status_ok, or
    after which the library has logged an error, raises OmsError with the call, the status
    and the library's messages since the last call; `messages` keeps all (type, text) the
    library logged. (OMSimulator goes on after some refused FMU calls: a start value the
    FMU refuses at oms_instantiate is logged as an error, and the call returns ok.)"""

    def __init__(self, home):
        lib = library_in(home)
        if lib is None:
            raise OmsError(f"no {' or '.join(LIB_NAMES)} under {home}")
        self.lib = ctypes.CDLL(str(lib))
        self.messages = []
        self._mark = 0
        self._models = []
        self._cb = _CALLBACK(self._log)  # kept alive as long as the library may call it
        self.lib.oms_setLoggingCallback(self._cb)
        self.lib.oms_getVersion.restype = ctypes.c_char_p
        for name in ("oms_getReal", "oms_getInteger", "oms_getBoolean", "oms_getTime",
                     "oms_getFixedStepSize", "oms_getStopTime"):
            getattr(self.lib, name).restype = ctypes.c_int
        self.lib.oms_setReal.argtypes = [ctypes.c_char_p, ctypes.c_double]
        self.lib.oms_setInteger.argtypes = [ctypes.c_char_p, ctypes.c_int]
        self.lib.oms_setBoolean.argtypes = [ctypes.c_char_p, ctypes.c_bool]
        self.lib.oms_stepUntil.argtypes = [ctypes.c_char_p, ctypes.c_double]
        self.lib.oms_setStopTime.argtypes = [ctypes.c_char_p, ctypes.c_double]
        self.lib.oms_setStartTime.argtypes = [ctypes.c_char_p, ctypes.c_double]
        self.lib.oms_setFixedStepSize.argtypes = [ctypes.c_char_p, ctypes.c_double]
        self.lib.oms_setResultFile.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_int]
        self.lib.oms_addSystem.argtypes = [ctypes.c_char_p, ctypes.c_int]
        self.lib.oms_setLoggingCallback.argtypes = [_CALLBACK]

    def close(self):
        """Deletes the models still in OMSimulator's scope (which terminates and frees their
        FMUs) and drops the logging callback. Without it OMSimulator does that in its
        static destructors after Python has shut down, calling the callback then
        (a segmentation fault)."""
        for model in reversed(self._models):
            self.lib.oms_delete(model.encode())
        self._models.clear()
        self.lib.oms_setLoggingCallback(_CALLBACK())  # a NULL function pointer

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _log(self, kind, text):
        self.messages.append((MESSAGE.get(kind, str(kind)), (text or b"").decode("utf-8", "replace")))

    def messages_since_mark(self):
        new = self.messages[self._mark:]
        self._mark = len(self.messages)
        return new

    def call(self, name, *args):
        status = getattr(self.lib, name)(*args)
        new = self.messages_since_mark()
        said = [f"{k}: {t}" for k, t in new if k in ("error", "warning")]
        if status != OK or any(k == "error" for k, _ in new):
            shown = ", ".join(repr(a.decode()) if isinstance(a, bytes) else repr(a)
                              for a in args if isinstance(a, (bytes, int, float)))
            what = (f"returned oms_status_{STATUS.get(status, status)}" if status != OK
                    else "returned oms_status_ok but logged an error")
            raise OmsError(f"{name}({shown}) {what}"
                           + (": " + " | ".join(said) if said else " (no message)"))
        return status

    def version(self):
        return self.lib.oms_getVersion().decode()

    def option(self, text):
        self.call("oms_setCommandLineOption", text.encode())

    def temp_directory(self, path):
        self.call("oms_setTempDirectory", str(path).encode())

    def working_directory(self, path):
        self.call("oms_setWorkingDirectory", str(path).encode())

    def import_file(self, path):
        cref = ctypes.c_char_p()
        self.call("oms_importFile", str(path).encode(), ctypes.byref(cref))
        self._models.append(cref.value.decode())
        return self._models[-1]

    def get_real(self, cref):
        v = ctypes.c_double()
        self.call("oms_getReal", cref.encode(), ctypes.byref(v))
        return v.value

    def get_integer(self, cref):
        v = ctypes.c_int()
        self.call("oms_getInteger", cref.encode(), ctypes.byref(v))
        return v.value

    def get_boolean(self, cref):
        v = ctypes.c_bool()
        self.call("oms_getBoolean", cref.encode(), ctypes.byref(v))
        return v.value

    def set_value(self, cref, kind, value):
        setter = {"Real": "oms_setReal", "Integer": "oms_setInteger",
                  "Boolean": "oms_setBoolean"}.get(kind)
        if setter is None:
            raise OmsError(f"{cref}: setting a {kind} is not supported here")
        self.call(setter, cref.encode(), value)

    def get_value(self, cref, kind):
        getter = {"Real": self.get_real, "Integer": self.get_integer,
                  "Boolean": self.get_boolean}.get(kind)
        if getter is None:
            raise OmsError(f"{cref}: reading a {kind} is not supported here")
        return getter(cref)

    def time(self, model):
        v = ctypes.c_double()
        self.call("oms_getTime", model.encode(), ctypes.byref(v))
        return v.value

    def fixed_step_size(self, system):
        v = ctypes.c_double()
        self.call("oms_getFixedStepSize", system.encode(), ctypes.byref(v))
        return v.value

    def stop_time(self, model):
        v = ctypes.c_double()
        self.call("oms_getStopTime", model.encode(), ctypes.byref(v))
        return v.value

    def no_result_file(self, model):
        self.call("oms_setResultFile", model.encode(), b"", 1)

    def new_model(self, name):
        self.call("oms_newModel", name.encode())
        self._models.append(name)

    def add_system(self, cref, kind=SYSTEM_WC):
        self.call("oms_addSystem", cref.encode(), kind)

    def add_sub_model(self, cref, path):
        self.call("oms_addSubModel", cref.encode(), str(path).encode())

    def set_fixed_step_size(self, system, h):
        self.call("oms_setFixedStepSize", system.encode(), h)

    def set_variable_step_size(self, system, initial, minimum, maximum):
        self.call("oms_setVariableStepSize", system.encode(), ctypes.c_double(initial),
                  ctypes.c_double(minimum), ctypes.c_double(maximum))

    def set_stop_time(self, model, t):
        self.call("oms_setStopTime", model.encode(), t)

    def instantiate(self, model):
        self.call("oms_instantiate", model.encode())

    def initialize(self, model):
        self.call("oms_initialize", model.encode())

    def step_until(self, model, t):
        self.call("oms_stepUntil", model.encode(), t)

    def terminate(self, model):
        self.call("oms_terminate", model.encode())

    def delete(self, model):
        self._models.remove(model)
        self.call("oms_delete", model.encode())


def step_once(oms, model, t_k, h, k):
    """One communication step of OMSimulator's fixed-step master from t_k = k h.
    `oms_stepUntil(T)` steps while its time < T, each step a full h from its accumulated
    time, so asking for the middle of the step makes exactly one step whatever rounding
    the accumulated time carries; the time reached is then checked."""
    oms.step_until(model, t_k + 0.5 * h)
    t = oms.time(model)
    if abs(t - (k + 1) * h) > 1e-6 * h:
        raise OmsError(f"OMSimulator is at t = {t!r} after step {k + 1}, expected {(k + 1) * h!r}")
    return t

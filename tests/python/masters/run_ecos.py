#!/usr/bin/env python3
"""Run one FMI 2.0 co-simulation FMU with Ecos (ecospy) and record variables.

    python run_ecos.py FMU --step H --stop T --out OUT.csv
        [--set NAME=VALUE ...] [--input-csv CSV] --record NAME [--record NAME ...]

- --set NAME=VALUE  start value (Real, Integer, Boolean or String; the type comes from
  modelDescription.xml). Ecos applies it as a parameter set in initialization mode
  (after fmi2EnterInitializationMode).
- --input-csv CSV   fmpy-style table: first column "time", other columns named after input
  variables. Piecewise constant: at communication point t the value of the last row with
  time <= t is used (so two rows with the same time are a step change at that time).
  The value at t=0 is also part of the initial parameter set (seen during initialization).
- OUT.csv gets "time,NAME1,..." with one row per communication point 0, H, ..., T
  (t=0 is the state after fmi2ExitInitializationMode).

ecospy's native library needs libtbb.so.12. This script preloads it from the venv's
lib directory (the `tbb` wheel puts it in sys.prefix/lib); if that does not help it
re-executes itself with LD_LIBRARY_PATH=sys.prefix/lib.

Exit status 0 on success; otherwise 1 with a message on stderr.
"""

import ctypes
import math
import os
import re
import sys
import tempfile

PROG = "run_ecos"
INSTANCE = "fmu"
_REEXEC_FLAG = "RUN_ECOS_REEXECED"


from runner_common import (  # noqa: E402  (shared with the other runner)
    Failure, InputTable, comm_grid, fmt_time, parse_sets,
    read_model_variables, write_csv,
)
from runner_common import parse_args as common_parse_args  # noqa: E402


def parse_args(argv):
    return common_parse_args(argv, PROG, __doc__, ["trace", "debug", "info", "warn", "err", "critical", "off"],
                             "warn", "ecos")




# ----------------------------------------------------------------------------- ecos

def import_ecospy():
    """Import ecospy, making libtbb.so.12 findable first."""
    libdir = os.path.join(sys.prefix, "lib")
    tbb = os.path.join(libdir, "libtbb.so.12")
    if os.path.exists(tbb):
        try:
            # A library already loaded under its SONAME satisfies later DT_NEEDED lookups.
            ctypes.CDLL(tbb, mode=ctypes.RTLD_GLOBAL)
        except OSError:
            pass
    try:
        from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
        from ecospy.EcosParameterSet import EcosParameterSet
        return EcosLib, EcosSimulation, EcosSimulationStructure, EcosParameterSet
    except OSError as e:
        ld = os.environ.get("LD_LIBRARY_PATH", "")
        if os.environ.get(_REEXEC_FLAG) or libdir in ld.split(os.pathsep):
            raise Failure(f"cannot load ecospy's native library ({e}); "
                          "install the 'tbb' wheel or Debian's libtbb12")
        env = dict(os.environ)
        env["LD_LIBRARY_PATH"] = libdir + (os.pathsep + ld if ld else "")
        env[_REEXEC_FLAG] = "1"
        sys.stdout.flush()
        sys.stderr.flush()
        os.execve(sys.executable, [sys.executable, os.path.abspath(__file__)] + sys.argv[1:], env)


ECOS_LEVELS = ["trace", "debug", "info", "warn", "err", "critical", "off"]
# spdlog's names as printed in "[ecos] [LEVEL] ..." lines
_PRINTED_LEVEL = {"trace": 0, "debug": 1, "info": 2, "warning": 3, "error": 4, "critical": 5}
_LINE = re.compile(r"^\[[^\]]*\] \[ecos\] \[(\w+)\] (.*)$")
_FMU_MSG = re.compile(r"^\[(.*?)\] (fmi2(?:OK|Warning|Discard|Error|Fatal|Pending)) ?(.*)$", re.S)


class EcosLog:
    """Capture what ecos prints on the process's stdout (fd 1).

    Ecos ignores the fmi2Status of every FMI call (fmi2DoStep, fmi2ExitInitializationMode,
    ...). The only trace of an FMU failure is the message the FMU passes to its logger
    callback, which ecos prints at debug level as "[instance] fmi2Error message". So the
    ecos log level is lowered to debug, fd 1 is redirected to a file, and every new line
    is checked after each FMI-calling operation.
    """

    def __init__(self, ecos_lib, level):
        self.show = ECOS_LEVELS.index(level)
        ecos_lib.set_log_level(level if self.show <= 1 else "debug")
        self._libc = ctypes.CDLL(None)
        sys.stdout.flush()
        self._file = tempfile.TemporaryFile()
        self._saved = os.dup(1)
        os.dup2(self._file.fileno(), 1)
        self._pos = 0
        self._partial = b""
        self.errors = []

    def _emit(self, line):
        m = _LINE.match(line)
        if not m:
            if line.strip() and self.show <= 1:
                print(line, file=sys.stderr)
            return
        lvl, text = m.group(1), m.group(2)
        f = _FMU_MSG.match(text)
        if f:
            status = f.group(2)
            if status in ("fmi2Error", "fmi2Fatal"):
                self.errors.append(f"{status}: {f.group(3).strip()}")
            important = status not in ("fmi2OK", "fmi2Pending")
            if important or self.show <= 1:
                print(f"[FMU {status}] {f.group(3).strip()}", file=sys.stderr)
            return
        if _PRINTED_LEVEL.get(lvl, 5) >= self.show:
            print(line, file=sys.stderr)

    def poll(self):
        """Process new output; return the FMU error messages seen so far."""
        self._libc.fflush(None)
        self._file.seek(self._pos)
        data = self._file.read()
        self._pos += len(data)
        data = self._partial + data
        lines = data.split(b"\n")
        self._partial = lines.pop()
        for raw in lines:
            self._emit(raw.decode("utf-8", "replace").rstrip("\r"))
        return self.errors

    def close(self):
        self.poll()
        if self._partial:
            self._emit(self._partial.decode("utf-8", "replace"))
            self._partial = b""
        self._libc.fflush(None)
        os.dup2(self._saved, 1)
        os.close(self._saved)
        self._file.close()


def run(args):
    fmu_path = os.path.abspath(args.fmu)
    if not os.path.isfile(fmu_path):
        raise Failure(f"no such FMU: {args.fmu}")
    md_vars = read_model_variables(fmu_path)
    n_steps = comm_grid(args.step, args.stop)
    sets = parse_sets(args.set, md_vars)
    table = InputTable(args.input_csv, md_vars) if args.input_csv else None
    rec = []
    for n in args.record:
        if n not in md_vars:
            raise Failure(f"--record: no variable {n!r} in the FMU")
        kind = md_vars[n]["type"]
        if kind not in ("Real", "Integer", "Boolean"):
            raise Failure(f"--record {n}: {kind} variables are not supported")
        rec.append((n, kind))
    # ecos (fmi4c) does not expose Enumeration variables at all
    for name, kind, _v in sets:
        if kind == "Enumeration":
            raise Failure(f"--set {name}: ecos does not support Enumeration variables")

    EcosLib, EcosSimulation, EcosSimulationStructure, EcosParameterSet = import_ecospy()
    log = EcosLog(EcosLib, args.log_level)
    try:
        rows = simulate(args, fmu_path, md_vars, n_steps, sets, table, rec, log,
                        EcosLib, EcosSimulation, EcosSimulationStructure, EcosParameterSet)
    finally:
        log.close()
    write_csv(args.out, [n for n, _k in rec], rows)


def simulate(args, fmu_path, md_vars, n_steps, sets, table, rec, log,
             EcosLib, EcosSimulation, EcosSimulationStructure, EcosParameterSet):

    def ident(name):
        return f"{INSTANCE}::{name}"

    def err(what, e=None):
        msg = str(e) if e else ""
        if not msg:
            try:
                msg = EcosLib.get_last_error()
            except Exception:  # noqa: BLE001
                msg = ""
        return Failure(f"{what}: {msg}" if msg else what)

    # Start values (and inputs at t=0) go into one parameter set, applied by ecos in
    # initialization mode. Typed explicitly: ecospy would pick the setter from the
    # Python type of the value.
    params = EcosParameterSet()
    initial = list(sets)
    if table is not None:
        initial += [(n, k, v) for n, k, v in zip(table.names, table.kinds, table.at(0.0))]
    for name, kind, value in initial:
        if kind == "Real":
            params.add_real(ident(name), float(value))
        elif kind == "Integer":
            params.add_int(ident(name), int(value))
        elif kind == "Boolean":
            params.add_bool(ident(name), bool(value))
        else:
            params.add_string(ident(name), str(value))

    structure = EcosSimulationStructure()
    try:
        structure.add_model(INSTANCE, fmu_path)
    except Exception as e:  # noqa: BLE001
        raise err(f"cannot load FMU {fmu_path}", e)
    if not structure.add_parameter_set("initial", params):
        raise err("cannot add parameter set")

    try:
        sim = EcosSimulation(structure=structure, step_size=args.step)
    except Exception as e:  # noqa: BLE001
        raise err("cannot create simulation", e)

    getters = {"Real": sim.get_real, "Integer": sim.get_integer, "Boolean": sim.get_bool}
    setters = {"Real": lambda i, v: sim.set_real(i, float(v)),
               "Integer": lambda i, v: sim.set_integer(i, int(v)),
               "Boolean": lambda i, v: sim.set_bool(i, bool(v))}

    def read():
        try:
            return [getters[kind](ident(name)) for name, kind in rec]
        except Exception as e:  # noqa: BLE001
            raise err("cannot read recorded variables", e)

    def check(what):
        errors = log.poll()
        if errors:
            raise Failure(f"{what}: FMU reported " + "; ".join(errors))

    rows = []
    terminated = False
    try:
        ok = sim.init(0.0, "initial")
        check("initialization failed")
        if not ok:
            raise err("initialization failed")
        rows.append((0.0, read()))
        check("initialization failed")
        for n in range(n_steps):
            t = n * args.step
            if table is not None:
                for name, kind, value in zip(table.names, table.kinds, table.at(t)):
                    try:
                        setters[kind](ident(name), value)
                    except Exception as e:  # noqa: BLE001
                        raise err(f"cannot set {name} at t={fmt_time(t)}", e)
            t_new = sim.step(1)
            check(f"step from t={fmt_time(t)} failed")
            expect = (n + 1) * args.step
            if not (isinstance(t_new, float) and math.isfinite(t_new)) or \
                    abs(t_new - expect) > 1e-6 * args.step:
                raise err(f"step from t={fmt_time(t)} failed (ecos time now {t_new})")
            values = read()
            check(f"step from t={fmt_time(t)} failed")
            rows.append((expect, values))
        try:
            sim.terminate()
        except Exception as e:  # noqa: BLE001
            raise err("terminate failed", e)
        terminated = True
        check("terminate failed")
    finally:
        if not terminated:
            try:
                sim.terminate()
            except Exception:  # noqa: BLE001
                pass
        sim.free()
        structure.free()
        params.free()
    return rows


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        run(args)
    except Failure as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001 - report anything as a failure
        print(f"{PROG}: error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Run one FMI 2.0 co-simulation FMU with DNV libcosim (libcosimpy) and record variables.

    python run_libcosim.py FMU --step H --stop T --out OUT.csv
        [--set NAME=VALUE ...] [--input-csv CSV] --record NAME [--record NAME ...]

- --set NAME=VALUE  start value (Real, Integer, Boolean or String; the type comes from
  the FMU). libcosim applies it before fmi2SetupExperiment and again in initialization mode.
- --input-csv CSV   fmpy-style table: first column "time", other columns named after input
  variables. Piecewise constant: at communication point t the value of the last row with
  time <= t is used (so two rows with the same time are a step change at that time).
  The value at t=0 is also given to the FMU as start value (seen during initialization).
- OUT.csv gets "time,NAME1,..." with one row per communication point 0, H, ..., T
  (t=0 is the state after fmi2ExitInitializationMode).

Exit status 0 on success; otherwise 1 with a message on stderr.
"""

import csv
import ctypes
import os
import shutil
import sys
import tempfile

PROG = "run_libcosim"
INSTANCE = "fmu"
_TMPDIRS = []  # removed by main() whatever happens


from runner_common import (  # noqa: E402  (shared with the other runner)
    Failure, InputTable, comm_grid, convert, fmt_time, parse_sets,
    read_model_variables, write_csv,
)
from runner_common import parse_args as common_parse_args  # noqa: E402


def parse_args(argv):
    return common_parse_args(argv, PROG, __doc__, ["trace", "debug", "info", "warning", "error", "fatal"],
                             "warning", "libcosim")



# ----------------------------------------------------------------------------- libcosim

def run(args):
    fmu_path = os.path.abspath(args.fmu)
    if not os.path.isfile(fmu_path):
        raise Failure(f"no such FMU: {args.fmu}")
    md_vars = read_model_variables(fmu_path)
    n_steps = comm_grid(args.step, args.stop)
    step_ns = int(round(args.step * 1e9))
    if step_ns <= 0 or abs(step_ns - args.step * 1e9) > 1e-6 * step_ns:
        raise Failure(f"--step {args.step} is not a whole number of nanoseconds "
                      "(libcosim counts time in integer ns)")
    sets = parse_sets(args.set, md_vars)
    table = InputTable(args.input_csv, md_vars) if args.input_csv else None
    for n in args.record:
        if n not in md_vars:
            raise Failure(f"--record: no variable {n!r} in the FMU")

    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    from libcosimpy._internal import get_last_error_message, libcosimc, wrap_function

    log_output_level(CosimLogLevel[args.log_level.upper()])
    lib = libcosimc()

    def err(what):
        msg = get_last_error_message()
        return Failure(f"{what}: {msg}" if msg else what)

    execution = CosimExecution.from_step_size(step_ns)  # start time 0
    slave = CosimLocalSlave(fmu_path, INSTANCE)
    if not slave.ptr():
        raise err(f"cannot load FMU {fmu_path}")
    idx = execution.add_local_slave(slave)
    if idx < 0:
        raise err(f"cannot add FMU {fmu_path} to the execution")

    # libcosim's own view of the variables (it ignores e.g. Enumeration variables)
    T = CosimVariableType
    cvars = {}
    for v in execution.slave_variables(idx):
        cvars[v.name.decode()] = (v.reference, T(v.type))

    def lookup(name):
        if name not in cvars:
            raise Failure(f"libcosim does not expose variable {name!r} "
                          f"(type {md_vars[name]['type']} unsupported?)")
        return cvars[name]

    def set_initial(name, value):
        vr, t = lookup(name)
        if t == T.REAL:
            ok = execution.real_initial_value(idx, vr, float(value))
        elif t == T.INTEGER:
            ok = execution.integer_initial_value(idx, vr, int(value))
        elif t == T.BOOLEAN:
            ok = execution.boolean_initial_value(idx, vr, bool(value))
        else:
            ok = execution.string_initial_value(idx, vr, str(value))
        if not ok:
            raise err(f"cannot set start value of {name}")

    for name, _kind, value in sets:
        set_initial(name, value)

    manipulator = None
    in_vars = []
    if table is not None:
        manipulator = CosimManipulator.create_override()
        if not execution.add_manipulator(manipulator):
            raise err("cannot add override manipulator")
        in_vars = [(n,) + lookup(n) for n in table.names]
        # the value at t=0 is also the start value, so initialization sees it
        for (name, _vr, _t), value in zip(in_vars, table.at(0.0)):
            set_initial(name, value)

    def apply_inputs(t):
        by_type = {}
        for (name, vr, typ), value in zip(in_vars, table.at(t)):
            by_type.setdefault(typ, ([], []))
            by_type[typ][0].append(vr)
            by_type[typ][1].append(value)
        for typ, (vrs, vals) in by_type.items():
            if typ == T.REAL:
                ok = manipulator.slave_real_values(idx, vrs, [float(x) for x in vals])
            elif typ == T.INTEGER:
                ok = manipulator.slave_integer_values(idx, vrs, [int(x) for x in vals])
            else:
                ok = manipulator.slave_boolean_values(idx, vrs, [bool(x) for x in vals])
            if not ok:
                raise err(f"cannot set inputs at t={t}")

    rec = [(n,) + lookup(n) for n in args.record]
    for name, _vr, typ in rec:
        if typ == T.STRING:
            raise Failure(f"--record {name}: String variables are not supported")

    # Last-value observer: values after each step.
    last = CosimObserver.create_last_value()
    if not execution.add_observer(last):
        raise err("cannot add last-value observer")

    # Values at t=0 (after initialization): libcosim initializes inside the first step() and
    # there is no separate "initialize" call, so the t=0 sample is taken from a time-series
    # observer (Real, Integer) and, for Booleans, from a file observer that logs step 0 only.
    ts = CosimObserver.create_time_series()
    if not execution.add_observer(ts):
        raise err("cannot add time-series observer")
    for name, vr, typ in rec:
        if typ in (T.REAL, T.INTEGER) and not ts.start_time_series(idx, vr, typ):
            raise err(f"cannot observe {name}")
    bool_names = [name for name, _vr, typ in rec if typ == T.BOOLEAN]
    file_obs = None
    tmpdir = None
    if bool_names:
        tmpdir = tempfile.mkdtemp(prefix="run_libcosim_")
        _TMPDIRS.append(tmpdir)
        cfg = os.path.join(tmpdir, "LogConfig.xml")
        with open(cfg, "w") as f:
            f.write('<?xml version="1.0" encoding="UTF-8"?>\n<simulators>\n'
                    f'  <simulator name="{INSTANCE}" decimationFactor="{2**62}">\n')
            for b in bool_names:
                f.write(f'    <variable name="{b}"/>\n')
            f.write("  </simulator>\n</simulators>\n")
        create_cfg = wrap_function(lib, "cosim_file_observer_create_from_cfg",
                                   ctypes.c_void_p, [ctypes.c_char_p, ctypes.c_char_p])
        file_obs = create_cfg(os.path.join(tmpdir, "log").encode(), cfg.encode())
        if not file_obs:
            raise err("cannot create file observer")
        add_obs = wrap_function(lib, "cosim_execution_add_observer",
                                ctypes.c_int, [ctypes.c_void_p, ctypes.c_void_p])
        exec_ptr = ctypes.cast(execution._CosimExecution__ptr, ctypes.c_void_p)
        if add_obs(exec_ptr, file_obs) != 0:
            raise err("cannot add file observer")

    get_real_samples = wrap_function(
        lib, "cosim_observer_slave_get_real_samples", ctypes.c_int64,
        [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int64, ctypes.c_size_t,
         ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int64),
         ctypes.POINTER(ctypes.c_int64)])
    get_int_samples = wrap_function(
        lib, "cosim_observer_slave_get_integer_samples", ctypes.c_int64,
        [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int64, ctypes.c_size_t,
         ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int64),
         ctypes.POINTER(ctypes.c_int64)])

    def initial_sample(name, vr, typ):
        step_no, tp = ctypes.c_int64(-1), ctypes.c_int64(-1)
        if typ == T.REAL:
            val, fn = ctypes.c_double(), get_real_samples
        else:
            val, fn = ctypes.c_int(), get_int_samples
        n = fn(ctypes.cast(ts.ptr(), ctypes.c_void_p), idx, vr, 0, 1,
               ctypes.byref(val), ctypes.byref(step_no), ctypes.byref(tp))
        if n != 1 or step_no.value != 0 or tp.value != 0:
            raise err(f"no t=0 sample for {name}")
        return val.value

    def read_last():
        by_type = {}
        for k, (name, vr, typ) in enumerate(rec):
            by_type.setdefault(typ, []).append((k, vr))
        out = [None] * len(rec)
        for typ, items in by_type.items():
            vrs = [vr for _k, vr in items]
            if typ == T.REAL:
                vals = last.last_real_values(idx, vrs)
            elif typ == T.INTEGER:
                vals = last.last_integer_values(idx, vrs)
            else:
                vals = [bool(x) for x in last.last_boolean_values(idx, vrs)]
            for (k, _vr), v in zip(items, vals):
                out[k] = v
        return out

    rows = []
    try:
        if n_steps == 0:
            raise Failure("--stop must be at least one step (libcosim initializes in its first step)")
        for n in range(n_steps):
            t = n * args.step
            if table is not None:
                apply_inputs(t)
            if not execution.step(1):
                raise err(f"step from t={fmt_time(t)} failed")
            if n == 0:
                row0 = [None] * len(rec)
                for k, (name, vr, typ) in enumerate(rec):
                    if typ != T.BOOLEAN:
                        row0[k] = initial_sample(name, vr, typ)
                rows.append((0.0, row0))
            rows.append(((n + 1) * args.step, read_last()))
        status = execution.status()
        if status.current_time != n_steps * step_ns:
            raise Failure(f"libcosim time is {status.current_time} ns, expected {n_steps * step_ns} ns")
    finally:
        execution = None  # destroys the execution: fmi2Terminate + fmi2FreeInstance
        if file_obs:
            destroy = wrap_function(lib, "cosim_observer_destroy", ctypes.c_int, [ctypes.c_void_p])
            destroy(file_obs)  # flushes the log file

    if bool_names:
        logs = [os.path.join(tmpdir, "log", f) for f in os.listdir(os.path.join(tmpdir, "log"))
                if f.endswith(".csv")]
        if len(logs) != 1:
            raise Failure("file observer wrote no log")
        with open(logs[0], newline="") as f:
            r = list(csv.reader(f))
        hdr = [h.strip() for h in r[0]]
        first = r[1]
        if float(first[hdr.index("Time")]) != 0.0 or int(first[hdr.index("StepCount")]) != 0:
            raise Failure("file observer: first row is not step 0")
        for k, (name, _vr, typ) in enumerate(rec):
            if typ == T.BOOLEAN:
                rows[0][1][k] = convert(first[hdr.index(name)], "Boolean", name)

    write_csv(args.out, args.record, rows)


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
    finally:
        for d in _TMPDIRS:
            shutil.rmtree(d, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

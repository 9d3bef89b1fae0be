#!/usr/bin/env python3
"""Run scenario2.ssp (hpfc.fmu + twobus.fmu) with libcosim, Ecos or OMSimulator and record
the coupling.

    python run_ssp.py {libcosim,ecos,omsimulator} SSP --step H --stop T --out OUT.csv

The masters load the .ssp archive as it is and apply its parameter bindings: libcosim and
OMSimulator all of them, Ecos those of the parameter set named "scenario2" (passed to its
init). OMSimulator (its C library, found as omsimulator.py says: $OMSIMULATOR_HOME or the
cache of scripts/omsimulator-check) takes its fixed communication step from the SSD's
OpenModelica annotation; the run fails if that is not H.
OUT.csv gets "time,<instance>.<variable>,..." with one row per communication point
0, H, ..., T: twobus's Vs_mag, Vs_angle, Vr_mag, Vr_angle (the phasors the HPFC holds over
the next step) and the HPFC's P_s, Q_s, P_r, Q_r, v_dc, plus the HPFC parameters read back
after initialisation (columns "param.<name>", constant). t = 0 is the state after
initialisation.

Exit status 0 on success; otherwise 1 with a message on stderr (an FMU error, a failed
step, a master that cannot load the SSP).
"""

import argparse
import csv
import ctypes
import os
import sys

RECORD = [("twobus", n) for n in ("Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle")] + \
         [("hpfc", n) for n in ("P_s", "Q_s", "P_r", "Q_r", "v_dc")]
PARAMS = [("hpfc", n) for n in ("P_ref", "Q_ref", "i_max", "u_max", "v_dc_min", "v_chopper",
                                "solver_tolerance")]
PARAMETER_SET = "scenario2"


class Failure(Exception):
    pass


def steps(h, stop):
    n = round(stop / h)
    if n < 1 or abs(n * h - stop) > 1e-9 * stop:
        raise Failure(f"--stop {stop} is not a whole number of steps {h}")
    return n


def run_libcosim(ssp, h, n):
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy._internal import get_last_error_message, libcosimc, wrap_function

    log_output_level(CosimLogLevel.WARNING)
    step_ns = int(round(h * 1e9))
    if abs(step_ns - h * 1e9) > 1e-6 * step_ns:
        raise Failure(f"--step {h} is not a whole number of nanoseconds")
    try:
        ex = CosimExecution.from_ssp_file(os.path.abspath(ssp), step_ns)
    except AssertionError as e:
        raise Failure(f"libcosim cannot load {ssp}: {get_last_error_message() or e}")
    idx = {i.name.decode(): i.index for i in ex.slave_infos()}
    refs = {s: {v.name.decode(): v.reference for v in ex.slave_variables(i)}
            for s, i in idx.items()}
    last = CosimObserver.create_last_value()
    ts = CosimObserver.create_time_series()
    ex.add_observer(last)
    ex.add_observer(ts)
    for s, v in RECORD:
        ts.start_time_series(idx[s], refs[s][v], CosimVariableType.REAL)

    def read(pairs):
        return [last.last_real_values(idx[s], [refs[s][v]])[0] for s, v in pairs]

    get_real_samples = wrap_function(
        libcosimc(), "cosim_observer_slave_get_real_samples", ctypes.c_int64,
        [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int64, ctypes.c_size_t,
         ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int64),
         ctypes.POINTER(ctypes.c_int64)])

    def initial(s, v):
        val, step_no, tp = ctypes.c_double(), ctypes.c_int64(-1), ctypes.c_int64(-1)
        got = get_real_samples(ctypes.cast(ts.ptr(), ctypes.c_void_p), idx[s], refs[s][v], 0, 1,
                               ctypes.byref(val), ctypes.byref(step_no), ctypes.byref(tp))
        if got != 1 or step_no.value != 0 or tp.value != 0:
            raise Failure(f"libcosim: no t = 0 sample of {s}.{v}")
        return val.value

    rows = []
    for k in range(n):
        if not ex.step(1):
            raise Failure(f"libcosim: step from t = {k * h:.6g} s failed: "
                          f"{get_last_error_message()}")
        if k == 0:
            # libcosim initialises inside its first step; the t = 0 values come from the
            # time-series observer's sample 0.
            rows.append([initial(s, v) for s, v in RECORD])
            params = read(PARAMS)
        rows.append(read(RECORD))
    status = ex.status()
    if status.current_time != n * step_ns:
        raise Failure(f"libcosim time is {status.current_time} ns, expected {n * step_ns}")
    return rows, params


def run_ecos(ssp, h, n):
    libdir = os.path.join(sys.prefix, "lib")
    tbb = os.path.join(libdir, "libtbb.so.12")
    if os.path.exists(tbb):
        ctypes.CDLL(tbb, mode=ctypes.RTLD_GLOBAL)
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    try:
        sim = EcosSimulation(step_size=h, ssp_path=os.path.abspath(ssp))
    except Exception as e:  # noqa: BLE001
        raise Failure(f"Ecos cannot load {ssp}: {e}")
    if not sim.init(0.0, PARAMETER_SET):
        raise Failure(f"Ecos: initialisation failed: {EcosLib.get_last_error()}")

    def read(pairs):
        return [sim.get_real(f"{s}::{v}") for s, v in pairs]

    rows = [read(RECORD)]
    params = read(PARAMS)
    for k in range(n):
        t = sim.step(1)
        if abs(t - (k + 1) * h) > 1e-9:
            raise Failure(f"Ecos: time {t} after step {k + 1}, expected {(k + 1) * h}")
        rows.append(read(RECORD))
    return rows, params


def run_omsimulator(ssp, h, n):
    import tempfile
    import xml.etree.ElementTree as ET
    import zipfile

    import omsimulator

    home = omsimulator.find_home()
    if home is None:
        raise Failure(f"no OMSimulator build: looked at {omsimulator.where_looked()}; "
                      "build it with scripts/omsimulator-check")
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    system = root.find("ssd:System", ns).get("name")
    try:
        with omsimulator.Oms(home) as oms, tempfile.TemporaryDirectory(prefix="oms-") as tmp:
            oms.temp_directory(tmp)
            model = oms.import_file(os.path.abspath(ssp))
            # The file must import without complaint ("without hand edits"); only a missing
            # schema (an install whose share/OMSimulator/schema is absent, so it could not
            # validate) is let through, with a note.
            warned = [t for k, t in oms.messages if k == "warning"]
            unvalidated = [t for t in warned if "could not load the ssd schema" in t]
            if len(warned) > len(unvalidated):
                raise Failure("OMSimulator warned on importing the SSP: "
                              + " | ".join(t for t in warned if t not in unvalidated))
            for t in unvalidated:
                print(f"run_ssp omsimulator: note: {t}", file=sys.stderr)
            top = f"{model}.{system}"
            step = oms.fixed_step_size(top)
            if abs(step - h) > 1e-12 * h:
                raise Failure(f"OMSimulator: the SSD's communication step is {step}, not --step {h}")
            oms.no_result_file(model)
            oms.instantiate(model)
            oms.initialize(model)

            def read(pairs):
                return [oms.get_real(f"{top}.{s}.{v}") for s, v in pairs]

            rows = [read(RECORD)]
            params = read(PARAMS)
            for k in range(n):
                omsimulator.step_once(oms, model, k * h, h, k)
                rows.append(read(RECORD))
            oms.terminate(model)
            oms.delete(model)
    except omsimulator.OmsError as e:
        raise Failure(f"OMSimulator: {e}")
    return rows, params


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("master", choices=["libcosim", "ecos", "omsimulator"])
    ap.add_argument("ssp")
    ap.add_argument("--step", type=float, required=True)
    ap.add_argument("--stop", type=float, required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    try:
        n = steps(a.step, a.stop)
        run = {"libcosim": run_libcosim, "ecos": run_ecos, "omsimulator": run_omsimulator}
        rows, params = run[a.master](a.ssp, a.step, n)
    except Failure as e:
        print(f"run_ssp {a.master}: {e}", file=sys.stderr)
        return 1
    with open(a.out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time"] + [f"{s}.{v}" for s, v in RECORD] + [f"param.{v}" for _s, v in PARAMS])
        for k, row in enumerate(rows):
            w.writerow([repr(k * a.step)] + [repr(x) for x in row] + [repr(x) for x in params])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

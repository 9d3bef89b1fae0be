#!/usr/bin/env python3
"""OMSimulator (OpenModelica) as a checked master: scenario 1 in Co-Simulation and
scenario2.ssp, each against its reference, with the largest differences printed.

    python check_omsimulator.py [--tol 1e-9]     (scripts/omsimulator-check runs it)

- Scenario 1: hpfc.fmu alone (CS, FT-C, centralised and decentralised, the bundled input
  table, h = 1e-4 s, 0.7 s) through run_omsimulator.py, against fmpy's simulate_fmu of
  the same (tests/python/hpfc_testlib.simulate).
- Scenario 2: target/fmu/scenario2.ssp as built, through run_ssp.py omsimulator, against
  the Python master's Jacobi run (examples/scenario2/master.run_jacobi), as
  tests/python/test_scenario2_ssp.py compares libcosim and Ecos. OMSimulator reads the
  HPFC's outputs after it has passed the new voltages on, so its P, Q are compared with
  the reference's "_fed" values (as Ecos's).

Exit status 0 when every difference is within --tol, 1 when one is not, 2 when a run
failed. The OMSimulator build is found as omsimulator.py says.
"""

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
sys.path.insert(0, str(REPO / "tests" / "python"))
sys.path.insert(0, str(REPO / "examples" / "scenario2"))

import hpfc_testlib as lib  # noqa: E402
import omsimulator  # noqa: E402

H = 1e-4
S1_RECORD = ("P_r", "Q_r", "P_s", "Q_s", "v_dc", "u1_d", "u1_q", "u2_d", "u2_q")
S2_STOP = 0.4
S2_COMPARED = ("Vs_mag", "Vr_mag", "P_r", "Q_r")
# docs/model.md section 5: the protections scenario 2 runs with (as in the SSD).
RIDE_THROUGH = {"i_max": 1.5, "u_max": 1.15, "v_dc_min": 0.75, "v_chopper": 1.1,
                "solver_tolerance": 1e-6}
TIMEOUT = 600


class RunFailed(Exception):
    pass


def _run(cmd):
    env = dict(os.environ)
    home = omsimulator.find_home()
    if home is not None:
        env["OMSIMULATOR_HOME"] = str(home)
    proc = subprocess.run([sys.executable] + [str(c) for c in cmd], capture_output=True,
                          text=True, timeout=TIMEOUT, cwd=HERE, env=env)
    if proc.returncode != 0:
        raise RunFailed(f"{Path(cmd[0]).name} exited with {proc.returncode}:\n"
                        f"{proc.stderr[-4000:]}{proc.stdout[-2000:]}")
    return proc


def scenario1(fmu, observer, out_dir, mode="cs", stop=lib.STOP_TIME):
    """(OMSimulator's table, fmpy's table) of scenario 1, FT-C."""
    table = lib.parse_input_table(lib.scenario_csv_bytes(fmu))
    csv_in = Path(out_dir) / "scenario1_input.csv"
    csv_in.write_bytes(lib.scenario_csv_bytes(fmu))
    out = Path(out_dir) / f"oms_s1_{mode}_{int(observer)}.csv"
    cmd = [HERE / "run_omsimulator.py", fmu, "--mode", mode, "--step", repr(H),
           "--stop", repr(stop), "--out", out, "--input-csv", csv_in,
           "--set", f"controller={lib.CONTROLLERS['FT-C']}",
           "--set", f"observer={str(observer).lower()}"]
    for name in S1_RECORD:
        cmd += ["--record", name]
    _run(cmd)
    got = pd.read_csv(out)
    ref = lib.simulate(fmu, table, lib.CONTROLLERS["FT-C"], observer, H, outputs=S1_RECORD,
                       stop_time=stop)
    return got, pd.DataFrame({n: ref[n] for n in ("time",) + S1_RECORD})


def scenario1_differences(got, ref):
    if len(got) != len(ref):
        raise RunFailed(f"scenario 1: OMSimulator gave {len(got)} rows, fmpy {len(ref)}")
    if not np.allclose(got["time"], ref["time"], rtol=0, atol=1e-9):
        raise RunFailed("scenario 1: the communication points differ")
    return {n: _worst(got["time"], got[n].to_numpy() - ref[n].to_numpy()) for n in S1_RECORD}


def scenario2(ssp, fmu, out_dir):
    """(OMSimulator's table, the reference table) of scenario2.ssp."""
    import master as s2

    out = Path(out_dir) / "oms_s2.csv"
    _run([HERE / "run_ssp.py", "omsimulator", ssp, "--step", repr(H), "--stop", repr(S2_STOP),
          "--out", out])
    ref, error = s2.run_jacobi(observer=False, controller=1, stop=S2_STOP, macro_step=H,
                               start_values=RIDE_THROUGH, fmu_path=fmu)
    if error is not None:
        raise RunFailed(f"the reference run failed: {error}")
    return pd.read_csv(out), ref


def scenario2_differences(got, ref, fed=True):
    """Largest |difference| per compared quantity; the HPFC's against "_fed" when `fed`
    (a master that reads after passing values on: Ecos, OMSimulator)."""
    if len(got) != len(ref):
        raise RunFailed(f"scenario 2: the master gave {len(got)} rows, the reference {len(ref)}")
    if not np.allclose(got["time"], ref["time"], rtol=0, atol=1e-12):
        raise RunFailed("scenario 2: the communication points differ")
    worst = {}
    for name in S2_COMPARED:
        instance = "twobus" if name.startswith("V") else "hpfc"
        key = name + ("_fed" if fed and instance == "hpfc" else "")
        worst[name] = _worst(got["time"], got[f"{instance}.{name}"].to_numpy() - ref[key].to_numpy())
    return worst


def _worst(time, diff):
    diff = np.abs(diff)
    if not np.all(np.isfinite(diff)):
        return (float("inf"), float(np.asarray(time)[np.argmin(np.isfinite(diff))]))
    k = int(np.argmax(diff))
    return (float(diff[k]), float(np.asarray(time)[k]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--fmu", default=str(REPO / "target" / "fmu" / "hpfc.fmu"))
    ap.add_argument("--ssp", default=str(REPO / "target" / "fmu" / "scenario2.ssp"))
    a = ap.parse_args(argv)
    home = omsimulator.find_home()
    if home is None:
        print(f"no OMSimulator build: looked at {omsimulator.where_looked()}", file=sys.stderr)
        return 2
    print(f"{omsimulator.Oms(home).version()} from {home}")
    ok = True
    try:
        with tempfile.TemporaryDirectory(prefix="omsimulator-check-") as tmp:
            for observer in (False, True):
                mode = "decentralised" if observer else "centralised"
                worst = scenario1_differences(*scenario1(a.fmu, observer, tmp))
                ok &= _report(f"scenario 1 (CS, FT-C, {mode}) vs fmpy", worst, a.tol)
            worst = scenario2_differences(*scenario2(a.ssp, a.fmu, tmp))
            ok &= _report("scenario2.ssp vs the Jacobi reference (master.run_jacobi)", worst,
                          a.tol)
    except (RunFailed, subprocess.TimeoutExpired) as e:
        print(f"FAILED: {e}", file=sys.stderr)
        return 2
    print(f"all within {a.tol:g}: met" if ok else f"within {a.tol:g}: NOT met")
    return 0 if ok else 1


def _report(what, worst, tol):
    print(f"{what}: max |difference| (at t)")
    for name, (d, t) in worst.items():
        print(f"  {name:8s} {d:.3e}  (t = {t:.4f} s)")
    return all(d <= tol for d, _ in worst.values())


if __name__ == "__main__":
    sys.exit(main())

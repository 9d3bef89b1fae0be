#!/usr/bin/env python3
"""Model Exchange through fmi-sim (a pure-Rust FMI importer, crates.io), an ME master
independent of fmpy: a 2 ms response to a set-point step, compared with fmpy's
co-simulation of the same inputs.

    python check_fmi_sim.py FMI_SIM FMU

fmi-sim integrates with forward Euler at its output interval, which has to be 1e-8 s for
this stiff model (the observer's 1 us time constants and the converter loops); it writes
every step, so the run is kept short. Exit status 0 when P_r and Q_r agree to 1e-4.
"""

import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import fmpy
import numpy as np

STEP = [(0.0, 0.8, -0.5), (0.0005, 0.8, -0.5), (0.0005, 1.2, -0.8), (0.002, 1.2, -0.8)]
STOP = 0.002


def last_row(path, names):
    with open(path, newline="") as f:
        rows = csv.reader(f)
        header = next(rows)
        last = None
        for last in rows:
            pass
    return [float(last[header.index(n)]) for n in names]


def main(fmi_sim, fmu):
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        table = Path(tmp) / "step.csv"
        table.write_text("time,P_ref,Q_ref\n" + "".join(f"{t},{p},{q}\n" for t, p, q in STEP))
        inputs = np.array(STEP, dtype=[("time", float), ("P_ref", float), ("Q_ref", float)])
        for observer in (False, True):
            out = Path(tmp) / f"me_{observer}.csv"
            cmd = [fmi_sim, "--model", fmu, "-i", str(table), "-o", str(out), "model-exchange",
                   "--init-values", f"observer={str(observer).lower()}", "-f", str(STOP),
                   "--output-interval", "1e-8"]
            run = subprocess.run(cmd, capture_output=True, text=True)
            if run.returncode != 0:
                print(f"fmi-sim failed ({run.returncode}): {run.stderr[-2000:]}", file=sys.stderr)
                return 1
            me = last_row(out, ["P_r", "Q_r"])
            cs = fmpy.simulate_fmu(fmu, stop_time=STOP, step_size=5e-6, output_interval=5e-6,
                                   input=inputs, start_values={"observer": observer},
                                   output=["P_r", "Q_r"])[-1]
            diff = max(abs(me[0] - cs["P_r"]), abs(me[1] - cs["Q_r"]))
            worst = max(worst, diff)
            mode = "decentralised" if observer else "centralised"
            print(f"{mode}: fmi-sim ME P_r = {me[0]:.9f}, Q_r = {me[1]:.9f}; "
                  f"fmpy CS P_r = {cs['P_r']:.9f}, Q_r = {cs['Q_r']:.9f}; max |diff| = {diff:.2e}")
    print("agree to 1e-4" if worst < 1e-4 else "DIFFER by more than 1e-4")
    return 0 if worst < 1e-4 else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))

#!/usr/bin/env python3
"""Scenario 1 of hpfc-fmi3.fmu through two FMI 3.0 importers this project did not write,
compared with fmpy's FMI 3.0 run of the same FMU:

- fmusim of the Reference-FMUs (C; built from source by scripts/fmi3-check): Co-Simulation
  over the whole scenario, and Model Exchange with its CVode (BDF) at rtol 1e-6;
- fmi-sim (Rust, crates.io): Co-Simulation over the whole scenario, and Model Exchange over
  2 ms after a set-point step (it integrates with forward Euler at its output interval,
  which must be 1e-8 s for this stiff model, and writes every step: scripts/fmi-sim-check).

    python check_fmi3_masters.py [--fmusim FMUSIM] [--fmi-sim FMI_SIM] FMU

Prints the largest |difference| of P_r and Q_r for each run. Co-Simulation must agree to
1e-9 (the same FMU, the same steps: what differs is how each importer applies the inputs
of the table), Model Exchange to 1e-4 (the solver tolerance; off the input events, where
the recorded values of the two integrators sit on either side of a jump). Exit status 0
when every run agrees; the module's functions serve tests/python/test_fmi3.py too.
"""

import argparse
import csv
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np

STOP = 0.7
STEP = 1e-4
EVENTS = (0.1, 0.3, 0.5)
CS_TOLERANCE = 1e-9
ME_TOLERANCE = 1e-4
# fmi-sim's Model Exchange: a set-point step at 0.5 ms, 2 ms in all (check_fmi_sim.py).
SHORT = [(0.0, 0.8, -0.5), (0.0005, 0.8, -0.5), (0.0005, 1.2, -0.8), (0.002, 1.2, -0.8)]
SHORT_STOP = 0.002


def read_csv(path):
    with open(path, newline="") as f:
        rows = csv.reader(f)
        header = [h.strip('"') for h in next(rows)]
        data = np.array([[float(x) for x in row] for row in rows if row])
    return {name: data[:, k] for k, name in enumerate(header)}


def scenario_table(fmu, directory):
    path = Path(directory) / "scenario1_input.csv"
    path.write_bytes(zipfile.ZipFile(fmu).read("resources/scenario1_input.csv"))
    return path


def fmpy_reference(fmu, table_path, fmi_type, stop=STOP, step=STEP):
    """fmpy's FMI 3.0 run of the table at `table_path`: a dict of time, P_r, Q_r."""
    import fmpy

    table = np.genfromtxt(table_path, delimiter=",", names=True, dtype=np.float64)
    options = dict(stop_time=stop, output_interval=step, input=table, output=["P_r", "Q_r"],
                   start_values={"observer": False})
    if fmi_type == "ModelExchange":
        options.update(fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-6)
    else:
        options.update(step_size=step)
    r = fmpy.simulate_fmu(str(fmu), **options)
    return {name: np.asarray(r[name]) for name in ("time", "P_r", "Q_r")}


def last_per_time(run):
    """The last row of each time (importers record an event time twice)."""
    t = run["time"]
    keep = np.append(t[1:] != t[:-1], True)
    return {k: v[keep] for k, v in run.items()}


def difference(run, reference, skip_events, after=0.0):
    """Largest |difference| of P_r and Q_r on the reference's time grid; with
    `skip_events`, not at the input events, nor for `after` seconds after each."""
    run, reference = last_per_time(run), last_per_time(reference)
    t = reference["time"]
    keep = np.ones(len(t), dtype=bool)
    if skip_events:
        keep = ~np.isin(np.round(t, 9), np.array(EVENTS))
        for e in EVENTS:
            keep &= ~((t > e) & (t < e + after))
    worst = 0.0
    for name in ("P_r", "Q_r"):
        on_grid = np.interp(t, run["time"], run[name])
        worst = max(worst, float(np.max(np.abs(on_grid - reference[name])[keep])))
    return worst


def fmusim_run(fmusim, fmu, table_path, interface, directory):
    out = Path(directory) / f"fmusim_{interface}.csv"
    cmd = [fmusim, "--interface-type", interface, "--stop-time", str(STOP),
           "--output-interval", str(STEP), "--input-file", str(table_path),
           "--start-value", "observer", "false",
           "--output-variable", "P_r", "--output-variable", "Q_r", "--output-file", str(out)]
    if interface == "me":
        cmd += ["--solver", "cvode", "--tolerance", "1e-6"]
    run = subprocess.run(cmd + [str(fmu)], capture_output=True, text=True, timeout=600)
    if run.returncode != 0:
        raise RuntimeError(f"fmusim {interface} failed ({run.returncode}): {run.stdout[-1500:]}{run.stderr[-1500:]}")
    return read_csv(out)


def fmi_sim_run(fmi_sim, fmu, table_path, interface, directory, stop, step):
    out = Path(directory) / f"fmi_sim_{interface}.csv"
    sub = {"cs": "co-simulation", "me": "model-exchange"}[interface]
    cmd = [fmi_sim, "--model", str(fmu), "-i", str(table_path), "-o", str(out), sub,
           "--init-values", "observer=false", "-f", str(stop), "--step", str(step),
           "--output-interval", str(step)]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    if run.returncode != 0:
        raise RuntimeError(f"fmi-sim {sub} failed ({run.returncode}): {run.stderr[-2000:]}")
    return read_csv(out)


# fmusim's Model Exchange restarts CVode after an event only when the FMU reports changed
# state values or nominals (FMI3MESimulation.c), not after an input event: CVode goes on
# interpolating the step it took with the old inputs, and the transient after an input step
# is missed until it takes a new one (measured: P_r stays at its old value from 0.1 s to
# about 0.15 s). Its ME run is compared outside these windows; the whole run's largest
# difference is printed too.
FMUSIM_ME_WINDOW = 0.06


def check_fmusim(fmusim, fmu):
    """[(what, |difference|, bound)] of fmusim's CS and ME runs against fmpy's."""
    with tempfile.TemporaryDirectory() as tmp:
        table = scenario_table(fmu, tmp)
        cs = fmusim_run(fmusim, fmu, table, "cs", tmp)
        me = fmusim_run(fmusim, fmu, table, "me", tmp)
        fmpy_me = fmpy_reference(fmu, table, "ModelExchange")
        return [
            ("fmusim CS", difference(cs, fmpy_reference(fmu, table, "CoSimulation"), False),
             CS_TOLERANCE),
            (f"fmusim ME (CVode), outside {FMUSIM_ME_WINDOW * 1e3:g} ms after each input event",
             difference(me, fmpy_me, True, FMUSIM_ME_WINDOW), ME_TOLERANCE),
            ("fmusim ME (CVode), whole run (not a criterion: no CVode restart at input events)",
             difference(me, fmpy_me, True), float("inf")),
        ]


def check_fmi_sim(fmi_sim, fmu):
    """[(what, |difference|, bound)] of fmi-sim's CS (scenario 1) and ME (2 ms) runs."""
    with tempfile.TemporaryDirectory() as tmp:
        table = scenario_table(fmu, tmp)
        short = Path(tmp) / "step.csv"
        short.write_text("time,P_ref,Q_ref\n" + "".join(f"{t},{p},{q}\n" for t, p, q in SHORT))
        cs = difference(fmi_sim_run(fmi_sim, fmu, table, "cs", tmp, STOP, STEP),
                        fmpy_reference(fmu, table, "CoSimulation"), False)
        me_run = fmi_sim_run(fmi_sim, fmu, short, "me", tmp, SHORT_STOP, 1e-8)
        reference = fmpy_reference(fmu, short, "CoSimulation", SHORT_STOP, 5e-6)
        me = max(abs(me_run[n][-1] - reference[n][-1]) for n in ("P_r", "Q_r"))
        return [("fmi-sim CS", cs, CS_TOLERANCE),
                ("fmi-sim ME (Euler 1e-8 s, 2 ms, end point)", float(me), ME_TOLERANCE)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmusim")
    parser.add_argument("--fmi-sim")
    parser.add_argument("fmu")
    args = parser.parse_args()
    results = []
    if args.fmusim:
        results += check_fmusim(args.fmusim, args.fmu)
    if args.fmi_sim:
        results += check_fmi_sim(args.fmi_sim, args.fmu)
    ok = True
    for what, diff, bound in results:
        agrees = diff <= bound
        ok &= agrees
        print(f"{what}: max |P_r, Q_r - fmpy's| = {diff:.3g} ({'within' if agrees else 'BEYOND'} {bound:g})")
    return 0 if ok and results else 1


if __name__ == "__main__":
    sys.exit(main())

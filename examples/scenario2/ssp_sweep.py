#!/usr/bin/env python3
"""How large a macro step scenario2.ssp takes: runs it with libcosim (or Ecos) at a range
of fixed steps and reports, per step, whether the run completed and how well it tracks.

    .venv/bin/python examples/scenario2/ssp_sweep.py [--master libcosim|ecos]
        [--steps 1e-5 2e-5 ...] [--stop 0.4]

Per step h: the outcome; the pre-fault ripple of P_r (max |P_r - 1| over 0.15-0.2 s, P* = 1);
|P_r - 1| at the end (0.35-0.4 s, max); the means of |v_s| and P_r over the fault's
settled part (0.21-0.3 s) and their deviation from the finest step's; and the largest
pointwise deviation of |v_s| from the finest run at the communication points that all
runs share (in the fault P_r, |v_s| oscillate at every step size, so pointwise deviations
measure the phase of that oscillation as much as the coupling). A run "tracks" when it
completes, P_r stays within 1 % of P* before the fault and is back within 1 % by 0.35 s,
and the fault means of |v_s| and P_r are within 0.01 pu of the finest run's.
"""

import argparse
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[2]
RUNNER = REPO / "tests" / "python" / "masters" / "run_ssp.py"
SSP = REPO / "target" / "fmu" / "scenario2.ssp"


def run(master, h, stop, out):
    env = dict(os.environ)
    env["LD_LIBRARY_PATH"] = str(Path(sys.prefix) / "lib")
    p = subprocess.run([sys.executable, str(RUNNER), master, str(SSP), "--step", repr(h),
                        "--stop", repr(stop), "--out", str(out)], capture_output=True,
                       text=True, env=env, cwd=RUNNER.parent, timeout=600)
    if p.returncode != 0:
        return None, p.stderr.strip().splitlines()[-1] if p.stderr.strip() else "failed"
    return pd.read_csv(out), None


def main(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("--master", default="libcosim", choices=["libcosim", "ecos"])
    ap.add_argument("--steps", type=float, nargs="+",
                    default=[1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2])
    ap.add_argument("--stop", type=float, default=0.4)
    a = ap.parse_args(argv)
    runs = {}
    with tempfile.TemporaryDirectory() as d:
        for h in sorted(a.steps):
            runs[h] = run(a.master, h, a.stop, Path(d) / f"{h}.csv")
    finest = min(h for h in runs if runs[h][0] is not None)
    ref = runs[finest][0]
    shared = None
    for tab, _err in runs.values():
        if tab is not None:
            times = set(np.round(tab["time"].to_numpy(), 9))
            shared = times if shared is None else shared & times
    grid = np.array(sorted(shared))

    def on_grid(tab, col):
        t = np.round(tab["time"].to_numpy(), 9)
        idx = {x: k for k, x in enumerate(t)}
        return np.array([tab[col].to_numpy()[idx[x]] for x in grid])

    print(f"master {a.master}, reference: h = {finest:g} s\n")
    def fault_means(tab):
        t = tab["time"].to_numpy()
        m = (t > 0.21 - 1e-9) & (t < 0.3 - 1e-9)
        return tab["twobus.Vs_mag"].to_numpy()[m].mean(), tab["hpfc.P_r"].to_numpy()[m].mean()

    ref_v, ref_p = fault_means(ref)
    print("| h (s) | outcome | pre-fault max abs(P_r - 1) | end max abs(P_r - 1) "
          "| fault mean abs(v_s) (dev.) | fault mean P_r (dev.) "
          "| max pointwise dev. of abs(v_s) | tracks |")
    print("|---|---|---|---|---|---|---|---|")
    for h, (tab, err) in runs.items():
        if tab is None:
            print(f"| {h:g} | error: {err} | | | | | | no |")
            continue
        t = tab["time"].to_numpy()
        P = tab["hpfc.P_r"].to_numpy()
        vs = tab["twobus.Vs_mag"].to_numpy()
        pre = (t >= 0.15) & (t < 0.2 - 1e-9)
        end = t >= 0.35 - 1e-9
        e_pre = float(np.max(np.abs(P[pre] - 1)))
        e_end = float(np.max(np.abs(P[end] - 1)))
        mv, mp = fault_means(tab)
        finite = np.all(np.isfinite(P)) and np.all(np.isfinite(vs))
        dv = float(np.max(np.abs(on_grid(tab, "twobus.Vs_mag") - on_grid(ref, "twobus.Vs_mag"))))
        ok = (finite and e_pre < 0.01 and e_end < 0.01 and abs(mv - ref_v) < 0.01
              and abs(mp - ref_p) < 0.01)
        print(f"| {h:g} | completed | {e_pre:.2e} | {e_end:.2e} | {mv:.4f} ({mv - ref_v:+.1e}) "
              f"| {mp:.4f} ({mp - ref_p:+.1e}) | {dv:.2e} | {'yes' if ok else 'no'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

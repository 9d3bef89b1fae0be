#!/usr/bin/env python3
"""The HELICS federation on this machine: a broker, the HPFC federate and the grid federate
(IEEE 30-bus, wind, HPFC on branch 1-2) as three processes, loopback only; then the same
study in one process (hpfc_grid's loop) for comparison.

    .venv/bin/python examples/helics/federation.py [--duration 5] [--macro-step 0.01] [--out-dir out]

Writes DIR/helics_ieee30.csv and DIR/helics_ieee30.png and prints the agreement and the
time per step. See README.md here for running the federates on different machines.
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(HERE))

import grid_federate  # noqa: E402


def run(duration=1.5, macro_step=0.01, fmu_path=None, timeout_s=300.0, fed_timeout_s=30.0,
        env=None, progress=False):
    """(the grid federate's table, wall time, {process: (return code, stderr)})."""
    from hpfc_grid import FederationError
    from hpfc_grid.helics import run_federation

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "grid.csv"
        cmd = [sys.executable, str(HERE / "grid_federate.py"), "--duration", str(duration),
               "--macro-step", str(macro_step), "--out", str(out),
               "--timeout", str(fed_timeout_s), "--start-timeout", str(timeout_s)]
        if fmu_path:
            cmd += ["--fmu", str(fmu_path)]
        if progress:
            cmd.append("--progress")
        started = time.perf_counter()
        procs = run_federation(cmd, ["hpfc"], timeout_s=timeout_s, fed_timeout_s=fed_timeout_s,
                               fmu_path=fmu_path, env=env,
                               grid_stdout=None if progress else subprocess.DEVNULL)
        wall = time.perf_counter() - started
        failed = {k: v for k, v in procs.items() if v[0] != 0}
        if failed:
            raise FederationError("; ".join(f"{k} exited with {rc}: {err.strip()[-400:]}"
                                            for k, (rc, err) in failed.items()))
        return pd.read_csv(out), wall, procs


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=5.0)
    p.add_argument("--macro-step", type=float, default=0.01)
    p.add_argument("--out-dir", type=Path, default=REPO / "out")
    args = p.parse_args(argv)
    fed, wall, procs = run(args.duration, args.macro_step, progress=True)
    c, hook, sample = grid_federate.coupling(None, args.macro_step)
    local = c.run(args.duration, hook=hook, sample=sample, progress=True)
    dev = max(float(np.max(np.abs(fed[k] - local[k]))) for k in local.columns)
    n = len(fed) - 1
    args.out_dir.mkdir(parents=True, exist_ok=True)
    csv, png = args.out_dir / "helics_ieee30.csv", args.out_dir / "helics_ieee30.png"
    fed.to_csv(csv, index=False, float_format="%.12g")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for ax, col, title in zip(axes, ("hpfc.P_r", "hpfc.Q_r", "va_2"),
                              ("P_r into bus 2, pu", "Q_r into bus 2, pu", "bus 2 angle, deg")):
        ax.plot(fed.time, fed[col], lw=2, label="HELICS federation (3 processes)")
        ax.plot(local.time, local[col], "--", lw=1, label="one process (hpfc_grid loop)")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[-1].set_xlabel("time, s")
    fig.suptitle("IEEE 30-bus + wind, HPFC on branch 1-2: HELICS against one process")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    print(f"federation: {n} steps, {wall:.2f} s wall time including start-up; grid "
          f"federate's loop {procs['grid'][1].strip().splitlines()[-1]}")
    print(f"one process: {c.runtime_s:.2f} s ({c.runtime_s / n * 1e3:.2f} ms per step)")
    print(f"largest deviation federation - one process over all columns: {dev:.2e}")
    print(f"wrote {csv} and {png}")


if __name__ == "__main__":
    main()

"""How the baseline's solver and tolerances were chosen (not part of scripts/bench).

Runs scenario 1 (FT-C, centralised and decentralised) with several solve_ivp methods and
tolerances, and prints wall time (best of --reps), right-hand side evaluations and the max
|P_r - P_r(FMU)| over the 1e-4 s grid against the FMU traces that hpfc-bench wrote:

    target/release/hpfc-bench --quick      # writes target/bench/fmu_P_r_*.csv
    .venv/bin/python benches/baseline/study.py [--traces target/bench] [--reps 3]
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import hpfc_scipy as h  # noqa: E402

CANDIDATES = [
    ("Radau", 1e-3, 1e-6), ("Radau", 3e-4, 3e-6), ("Radau", 1e-4, 1e-6),
    ("BDF", 1e-4, 1e-6), ("BDF", 3e-5, 3e-7),
    ("LSODA", 3e-4, 3e-6), ("LSODA", 1e-4, 1e-6), ("LSODA", 1e-5, 1e-7),
]
EXPLICIT = [("RK45", 1e-4, 1e-6), ("DOP853", 1e-5, 1e-7)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--traces", default="target/bench")
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    print("| mode | method | rtol | atol | wall (s) | f evals | max abs dP_r vs FMU |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for observer in (False, True):
        mode = "decentralised" if observer else "centralised"
        fmu = np.genfromtxt(Path(a.traces) / f"fmu_P_r_{mode}.csv", delimiter=",", names=True)
        for method, rtol, atol in CANDIDATES + ([] if observer else EXPLICIT):
            best = float("inf")
            for _ in range(a.reps):
                t0 = time.perf_counter()
                _, p, _, nfev = h.run_scenario1("FT-C", observer, method, rtol, atol)
                best = min(best, time.perf_counter() - t0)
            dp = np.abs(p - fmu["P_r"]).max()
            print(f"| {mode} | {method} | {rtol:g} | {atol:g} | {best:.3f} | {nfev} | {dp:.1e} |",
                  flush=True)


if __name__ == "__main__":
    main()

"""The Python half of the hpfc-fmu benchmarks, and the summary of all targets.

Reads what hpfc-bench (the Rust half) measured in the same run (--rust: rust.json and the
FMU's P_r traces), then measures

- fmpy.simulate_fmu of scenario 1 end to end, with the FMU's bundled input table
  resources/scenario1_input.csv, and the share of its wall time spent inside the FMU (the
  in-process time of the same run divided by fmpy's wall time);
- the SciPy baseline (baseline/hpfc_scipy.py) on scenario 1, its max |P_r - P_r(FMU)| and
  how much faster the FMU is;

and prints Markdown tables on stdout, ending with the table of targets.

    .venv/bin/python benches/python_bench.py [--rust target/bench] [--fmu target/fmu/hpfc.fmu] [--quick]
"""

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE / "baseline"))
import hpfc_scipy  # noqa: E402

# The baseline's solver: chosen with baseline/study.py (see docs/benchmarks.md) as the
# fastest solve_ivp method meeting max |dP_r| <= 1e-4 against the FMU with margin.
BASELINE_METHOD, BASELINE_RTOL, BASELINE_ATOL = "LSODA", 1e-4, 1e-6
# Informative second row: tolerances at which SciPy is about as accurate as the FMU itself
# (its P_r against the 10x finer FMU run as close as the FMU's own).
TIGHT_RTOL, TIGHT_ATOL = 1e-6, 1e-8
P_R_TOLERANCE = 1e-4
MODES = (("centralised", False), ("decentralised", True))


def verdict(met):
    return "met" if met else "**not met**"


class Best:
    """Smallest wall and CPU (process) seconds seen, and the last result."""

    def __init__(self):
        self.wall = self.cpu = float("inf")
        self.out = None

    def run(self, f):
        w0, c0 = time.perf_counter(), time.process_time()
        self.out = f()
        self.wall = min(self.wall, time.perf_counter() - w0)
        self.cpu = min(self.cpu, time.process_time() - c0)
        return self.out

    def add(self, wall, cpu):
        self.wall, self.cpu = min(self.wall, wall), min(self.cpu, cpu)


def rust_in_process(bench_bin, key, best):
    """Best of three in-process runs of hpfc-bench, measured now, between our own runs."""
    out = subprocess.run([str(bench_bin), "--time-scenario", key], check=True,
                         capture_output=True, text=True).stdout.split()
    best.add(float(out[0]), float(out[1]))


def same_period(rounds, jobs):
    """Runs every job once per round, round after round, so that a busy spell of the
    machine falls on all of them alike. jobs: {name: callable(Best)}."""
    best = {name: Best() for name in jobs}
    for _ in range(rounds):
        for name, job in jobs.items():
            job(best[name])
    return best


def fmpy_section(fmu, bench_bin, traces, rounds):
    import fmpy
    from fmpy.util import read_csv

    work = Path(tempfile.mkdtemp(prefix="hpfc-bench-fmpy-"))
    try:
        with zipfile.ZipFile(fmu) as z:
            (work / "scenario1_input.csv").write_bytes(z.read("resources/scenario1_input.csv"))
        table = read_csv(work / "scenario1_input.csv")
        unzipdir = fmpy.extract(str(fmu), unzipdir=str(work / "unzipped"))
        md = fmpy.read_model_description(unzipdir, validate=False)

        def end_to_end(observer, output=None):
            return fmpy.simulate_fmu(
                str(fmu), fmi_type="CoSimulation", stop_time=0.7, step_size=1e-4,
                output_interval=1e-4, start_values={"observer": observer}, input=table,
                output=output)

        def loop_only(observer, output=None):
            return fmpy.simulate_fmu(
                unzipdir, validate=False, model_description=md, fmi_type="CoSimulation",
                stop_time=0.7, step_size=1e-4, output_interval=1e-4,
                start_values={"observer": observer}, input=table, output=output)

        rows, figs = [], {}
        for mode, observer in MODES:
            key = "ftc_" + mode[:3]
            b = same_period(rounds, {
                "rust": lambda best: rust_in_process(bench_bin, key, best),
                "all": lambda best: best.run(lambda: end_to_end(observer)),
                "pq": lambda best: best.run(lambda: end_to_end(observer, ["P_r", "Q_r"])),
                "loop": lambda best: best.run(lambda: loop_only(observer, ["P_r", "Q_r"])),
            })
            res, res_pq = b["all"].out, b["pq"].out
            fmu_trace = traces[mode]["P_r"]
            same = float(np.abs(res_pq["P_r"][: len(fmu_trace)] - fmu_trace).max()) \
                if len(res_pq) >= len(fmu_trace) else float("nan")
            inproc = b["rust"]
            rows.append(
                f"| FT-C | {mode} | {b['all'].wall * 1e3:.0f} ({len(res.dtype.names) - 1} outputs) "
                f"| {b['pq'].wall * 1e3:.0f} | {b['loop'].wall * 1e3:.0f} | {inproc.wall * 1e3:.1f} "
                f"| {100 * inproc.wall / b['all'].wall:.1f} % ({100 * inproc.cpu / b['all'].cpu:.1f} %) "
                f"| {100 * inproc.wall / b['loop'].wall:.1f} % ({100 * inproc.cpu / b['loop'].cpu:.1f} %) "
                f"| {len(res_pq)} rows, {same:.0e} |")
            figs[f"fmpy_{key}_s"] = b["all"].wall
            figs[f"fmpy_{key}_share"] = inproc.wall / b["all"].wall
            figs[f"fmpy_{key}_share_cpu"] = inproc.cpu / b["all"].cpu
        print(f"### fmpy {fmpy.__version__}: simulate_fmu of scenario 1 (best of {rounds})\n")
        print("Co-simulation, step_size = output_interval = 1e-4 s, input = the FMU's "
              "resources/scenario1_input.csv. End to end: from the .fmu path with fmpy's "
              "defaults (unzip, XML validation, all outputs recorded; then only P_r, Q_r). "
              "Loop only: pre-extracted, model description read once, P_r and Q_r. The FMU's "
              "share is the in-process time of the same run (Rust API, 7000 calls, measured "
              "in rounds with the fmpy runs) over fmpy's time, wall (CPU in brackets). Last "
              "column: max |P_r(fmpy) - P_r(Rust API)|.\n")
        print("| controller | mode | end to end (ms) | end to end, P_r Q_r (ms) | loop only (ms) "
              "| in process (ms) | FMU share, end to end | FMU share, loop only | same P_r |")
        print("|---|---|---:|---:|---:|---:|---:|---:|---|")
        print("\n".join(rows) + "\n")
        return figs
    finally:
        shutil.rmtree(work, ignore_errors=True)


def baseline_section(bench_bin, traces, rust, rounds, modes):
    rows, figs = [], {}
    for mode, observer in modes:
        key = "ftc_" + mode[:3]
        fmu_p = traces[mode]["P_r"]
        mise_fmu = rust.get(f"inproc_{key}_mise_p", float("nan"))
        fine_fmu = rust.get(f"fine_{key}_max_dPr", float("nan"))
        rtol, atol = BASELINE_RTOL, BASELINE_ATOL
        for _ in range(3):  # tighten if the chosen tolerances miss 1e-4 on this machine's SciPy
            _, p, _, _ = hpfc_scipy.run_scenario1("FT-C", observer, BASELINE_METHOD, rtol, atol)
            if float(np.abs(p - fmu_p).max()) <= P_R_TOLERANCE:
                break
            rtol, atol = rtol / 10, atol / 10
        settings = [("P_r within 1e-4 of the FMU", rtol, atol),
                    ("as accurate as the FMU", TIGHT_RTOL, TIGHT_ATOL)]

        def scipy_job(rt, at):
            return lambda best: best.run(lambda: hpfc_scipy.run_scenario1(
                "FT-C", observer, BASELINE_METHOD, rt, at))

        jobs = {"rust": lambda best: rust_in_process(bench_bin, key, best)}
        jobs.update({what: scipy_job(rt, at) for what, rt, at in settings})
        b = same_period(rounds, jobs)
        inproc = b["rust"]
        for n, (what, rt, at) in enumerate(settings):
            _, pr, yr, nf = b[what].out
            dp = float(np.abs(pr - fmu_p).max())
            dp_fine = float(np.abs(pr - traces[mode]["P_r_fine"]).max())
            mise = hpfc_scipy.measures(yr)["MISE_P"]
            ratio, ratio_cpu = b[what].wall / inproc.wall, b[what].cpu / inproc.cpu
            rows.append(
                f"| {mode} | {what} | {BASELINE_METHOD} {rt:g} / {at:g} | {b[what].wall * 1e3:.0f} "
                f"| {nf} | {dp:.1e} | {dp_fine:.1e} ({fine_fmu:.1e}) | {mise:.5e} / {mise_fmu:.5e} "
                f"| {inproc.wall * 1e3:.1f} | {ratio:.2f}x ({ratio_cpu:.2f}x) |")
            tag = "" if n == 0 else "tight_"
            figs[f"scipy_{tag}{key}_s"] = b[what].wall
            figs[f"scipy_{tag}{key}_dPr"] = dp
            figs[f"scipy_{tag}{key}_ratio"] = ratio
            figs[f"scipy_{tag}{key}_ratio_cpu"] = ratio_cpu
            figs[f"inproc_again_{key}_ms"] = inproc.wall * 1e3
    print(f"### Baseline: the model in NumPy/SciPy (solve_ivp, best of {rounds})\n")
    print("benches/baseline/hpfc_scipy.py, written from docs/model.md: one ODE of the closed loop "
          "(24 states centralised, 42 with the observer), restarted at each input step, P_r on "
          "the same 1e-4 s grid, FT-C. dP_r: max |P_r(SciPy) - P_r(FMU)|, and against the FMU's "
          "reference run, RK4 on a fixed 5e-7 s grid (in brackets: the default FMU's own "
          "deviation from it). "
          "Speed-up: SciPy's time over the in-process FMU run (Rust API, 7000 calls, measured "
          "in rounds with the SciPy runs), wall (CPU in brackets); the first row of each mode "
          "is the target's comparison.\n")
    print("| mode | SciPy tolerances chosen for | method rtol / atol | wall (ms) | f evals "
          "| dP_r vs FMU | dP_r vs fine FMU | MISE_P SciPy / FMU | FMU in process (ms) "
          "| FMU speed-up |")
    print("|---|---|---|---:|---:|---:|---:|---|---:|---:|")
    print("\n".join(rows) + "\n")
    return figs


def scenario2_fmpy(fmu, rust, rounds):
    """Scenario 2 of the Rust half (three-level FT-C, 10 kHz carrier, protections, a sag to
    0.5 pu from 0.2 s for five cycles) through fmpy's FMU2Slave, 5000 steps of 1e-4 s."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    work = Path(tempfile.mkdtemp(prefix="hpfc-bench-s2-"))
    try:
        unzipdir = fmpy.extract(str(fmu), unzipdir=str(work / "unzipped"))
        md = fmpy.read_model_description(unzipdir, validate=False)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        reals = {"i_max": 1.5, "u_max": 1.15, "v_dc_min": 0.75, "v_chopper": 1.1,
                 "solver_tolerance": 1e-6, "P_ref": 1.0, "Q_ref": 0.0}

        def run():
            s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s2")
            s.instantiate()
            s.setInteger([vr["converter_model"]], [2])
            s.setBoolean([vr["observer"]], [False])
            s.setReal([vr[k] for k in reals], list(reals.values()))
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.exitInitializationMode()
            vin, vout = [vr["Vs_mag"], vr["Vr_mag"]], [vr["P_r"], vr["Q_r"]]
            h = 1e-4
            for k in range(5000):
                t = k * h
                v = 0.5 if 0.2 - 1e-9 <= t < 0.3 - 1e-9 else 1.0
                s.setReal(vin, [v, v])
                s.doStep(t, h)
                s.getReal(vout)
            s.terminate()
            s.freeInstance()

        best = min(_timed(run) for _ in range(max(rounds, 1)))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    inproc = rust.get("scenario2_three-level_10k_inproc_ms", float("nan")) / 1e3
    print("### Scenario 2 through fmpy\n")
    print("| three-level FT-C, 5000 steps of 1e-4 s | wall (ms) |\n|---|---:|")
    print(f"| fmpy FMU2Slave (set 2, step, get 2 per step) | {best * 1e3:.1f} |")
    print(f"| in process (Rust half) | {inproc * 1e3:.1f} |\n")
    return {"scenario2_fmpy_s": best, "scenario2_fmpy_ratio": best / inproc}


def _timed(f):
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def targets_table(r, p):
    """Every target of the issue with its figure from this run."""
    nan = float("nan")
    g = lambda d, k: d.get(k, nan)  # noqa: E731
    fine = max(g(r, "fine_ftc_cen_max_dPr"), g(r, "fine_ftc_dec_max_dPr"))
    fine_all = max(v for k, v in r.items() if k.startswith("fine_") and "dftc" not in k)
    per_inst = max(g(r, "abi_heap_bytes"), g(r, "size_of_hpfc") + g(r, "inproc_heap_bytes"))
    rows = [
        ("Scenario 1 centralised FT-C in process < 10 ms", f"{g(r, 'inproc_ftc_cen_ms'):.1f} ms",
         g(r, "inproc_ftc_cen_ms") < 10),
        ("Scenario 1 decentralised FT-C in process < 30 ms",
         f"{g(r, 'inproc_ftc_dec_ms'):.1f} ms", g(r, "inproc_ftc_dec_ms") < 30),
        ("P_r within 1e-4 of RK4 on a grid 10x finer than the base step (FT-C, both modes)",
         f"{fine:.1e} pu (FT-C, ECN-C, PI-C: {fine_all:.1e}; DFT-C: "
         f"{max(g(r, 'fine_dftc_cen_max_dPr'), g(r, 'fine_dftc_dec_max_dPr')):.1e})",
         fine <= 1e-4),
        (">= 100x faster than SciPy, centralised FT-C, same accuracy",
         f"{g(p, 'scipy_ftc_cen_ratio'):.2f}x (CPU time: {g(p, 'scipy_ftc_cen_ratio_cpu'):.2f}x)",
         g(p, "scipy_ftc_cen_ratio") >= 100),
    ]
    if "scipy_ftc_dec_ratio" in p:
        rows.append((">= 100x faster than SciPy, decentralised FT-C, same accuracy",
                     f"{p['scipy_ftc_dec_ratio']:.2f}x (CPU time: {p['scipy_ftc_dec_ratio_cpu']:.2f}x)",
                     p["scipy_ftc_dec_ratio"] >= 100))
    # Issue 18's target for the stiff solver (the default solver is the one timed above).
    rows.append((">= 30x faster than SciPy, centralised FT-C, same accuracy (issue 18)",
                 f"{g(p, 'scipy_ftc_cen_ratio'):.2f}x", g(p, "scipy_ftc_cen_ratio") >= 30))
    s2 = g(r, "scenario2_three-level_10k_inproc_ms")
    rows += [
        ("Scenario 2, three-level model at the default carrier, 0.5 s in process < 250 ms",
         f"{s2:.1f} ms", s2 < 250),
        ("Scenario 2 through fmpy at 1e-4 s within 2x of that target (< 500 ms)",
         f"{g(p, 'scenario2_fmpy_s') * 1e3:.0f} ms ({g(p, 'scenario2_fmpy_ratio'):.1f}x the "
         "in-process time: fmpy's own cost per step dominates)",
         g(p, "scenario2_fmpy_s") < 0.5),
        ("fmi2DoStep overhead beyond the model's work < 100 ns",
         f"{g(r, 'dostep_overhead_ns'):.0f} ns", g(r, "dostep_overhead_ns") < 100),
        ("fmi2GetReal of 10 values < 100 ns", f"{g(r, 'getreal10_ns'):.0f} ns",
         g(r, "getreal10_ns") < 100),
        ("Memory < 16 KiB per instance", f"{per_inst / 1024:.1f} KiB", per_inst < 16 * 1024),
        ("2 threads >= 1.8x the throughput of 1, 1000 instances",
         f"{g(r, 'scaling_1000_ratio'):.2f}x (from CPU time per step on idle cores: "
         f"{g(r, 'scaling_1000_cpu_ratio'):.2f}x)", g(r, "scaling_1000_ratio") >= 1.8),
    ]
    print("### Targets\n")
    print("| target | this run | |\n|---|---|---|")
    for what, value, met in rows:
        print(f"| {what} | {value} | {verdict(met)} |")
    print()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rust", default=str(REPO / "target" / "bench"))
    ap.add_argument("--fmu", default=str(REPO / "target" / "fmu" / "hpfc.fmu"))
    ap.add_argument("--bench-bin", default=str(REPO / "target" / "release" / "hpfc-bench"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-decentralised-baseline", action="store_true",
                    help="skip the (slower, stiffer) decentralised SciPy run")
    a = ap.parse_args()
    rust_dir = Path(a.rust)
    rust = json.loads((rust_dir / "rust.json").read_text())
    traces = {mode: np.genfromtxt(rust_dir / f"fmu_P_r_{mode}.csv", delimiter=",", names=True)
              for mode, _ in MODES}
    reps = 1 if a.quick else 5
    t0 = time.perf_counter()
    py = {}
    py.update(fmpy_section(Path(a.fmu), a.bench_bin, traces, reps))
    modes = MODES[:1] if a.no_decentralised_baseline else MODES
    py.update(baseline_section(a.bench_bin, traces, rust, reps, modes))
    py.update(scenario2_fmpy(Path(a.fmu), rust, reps))
    targets_table(rust, py)
    py["python_bench_seconds"] = time.perf_counter() - t0
    (rust_dir / "python.json").write_text(json.dumps(py, indent=1) + "\n")
    print(f"Rust half {rust.get('rust_bench_seconds', 0):.0f} s, Python half "
          f"{py['python_bench_seconds']:.0f} s.")


if __name__ == "__main__":
    main()

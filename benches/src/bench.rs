//! # hpfc-bench: how fast, how small, how it scales
//!
//! Measures the HPFC FMU on this machine, in one run: scenario 1 in process through
//! `fmu_core` and through the C ABI of the packaged `hpfc.so`, the per-call cost of the
//! FMI functions, the accuracy of the default solver step against a 10x finer one, the
//! memory of an instance, and the throughput of many instances on one and two threads.
//! It prints Markdown tables on stdout and writes the figures and the P_r traces that the
//! Python half of the suite (fmpy, the SciPy baseline) needs into `--out` (default
//! target/bench). Not a test: nothing here asserts a target, it prints "met"/"not met".
//!
//!     hpfc-bench [--quick] [--out DIR]
//!     hpfc-bench --time-scenario ftc_cen    # one configuration's best wall and CPU seconds
//!     hpfc-bench --scenario2                # only the scenario-2 table
//!     hpfc-bench --step-cost                # only the cost of a step against its length
//!
//! Run it through `scripts/bench`, which builds it with the release profile.

mod abi;
mod alloc;

use abi::{Api, Fmu};
use fmu_core::scenario::{SCENARIO1_END, run_scenario1, scenario1_inputs, with_ride_through};
use fmu_core::{ControllerKind, ConverterModel, Hpfc, Inputs, Parameters, SolverKind};
use std::fmt::Write as _;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[global_allocator]
static COUNTING: alloc::Counting = alloc::Counting;

/// Master step of the scenario runs (s): 7000 communication points over 0.7 s.
const MASTER_STEP: f64 = 1e-4;
/// The reference run: classical RK4 on a fixed grid of 5e-7 s, 10x finer than the solver's
/// base step of 5 us (and some 170x finer than the error-controlled solver's mean step).
const FINE_STEP: f64 = 5e-7;

/// The reference run's parameters for `p`.
fn fine(p: &Parameters) -> Parameters {
    Parameters {
        solver_step: FINE_STEP,
        solver_tolerance: 0.0,
        ..p.clone()
    }
}
/// The seven inputs, in the order a master sets them every step.
const INPUTS: [&str; 7] = [
    "Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "P_ref", "Q_ref", "Qsh1_ref",
];
/// Ten outputs read by the fmi2GetReal-of-10 measurement.
const TEN_OUTPUTS: [&str; 10] = [
    "P_r", "Q_r", "P_s", "Q_s", "i_d", "i_q", "v_dc", "u1_d", "u1_q", "u2_d",
];

struct Config {
    reps: usize,
    out: PathBuf,
    /// Calls per timed batch of the per-call measurements.
    batch: usize,
    /// Instance-seconds simulated by each scaling measurement.
    scaling_work: f64,
    scaling_rounds: usize,
}

/// Figures for the JSON file, in the order they were measured.
#[derive(Default)]
struct Figures(Vec<(String, f64)>);

impl Figures {
    fn put(&mut self, key: impl Into<String>, v: f64) {
        self.0.push((key.into(), v));
    }
    fn json(&self) -> String {
        let body: Vec<String> = self
            .0
            .iter()
            .map(|(k, v)| {
                let v = if v.is_finite() {
                    format!("{v:e}")
                } else {
                    "null".into()
                };
                format!("  \"{k}\": {v}")
            })
            .collect();
        format!("{{\n{}\n}}\n", body.join(",\n"))
    }
}

fn verdict(met: bool) -> &'static str {
    if met { "met" } else { "**not met**" }
}

fn mode(observer: bool) -> &'static str {
    if observer {
        "decentralised"
    } else {
        "centralised"
    }
}

fn key(kind: ControllerKind, observer: bool) -> String {
    format!(
        "{}_{}",
        kind.label().replace('-', "").to_lowercase(),
        if observer { "dec" } else { "cen" }
    )
}

fn params(kind: ControllerKind, observer: bool) -> Parameters {
    Parameters {
        controller: kind,
        observer,
        ..Parameters::default()
    }
}

/// Best of `reps` timings of `f`.
fn best<T>(reps: usize, mut f: impl FnMut() -> T) -> (Duration, T) {
    let mut best = Duration::MAX;
    let mut last = None;
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        let r = f();
        let dt = t0.elapsed();
        best = best.min(dt);
        last = Some(r);
    }
    (best, last.unwrap())
}

#[repr(C)]
struct Timespec {
    sec: i64,
    nsec: i64,
}

unsafe extern "C" {
    fn clock_gettime(clock: i32, t: *mut Timespec) -> i32;
}

/// CPU time consumed by the calling thread (CLOCK_THREAD_CPUTIME_ID): on a shared machine
/// it tells time spent computing from time spent waiting for a core.
fn thread_cpu() -> Duration {
    let mut t = Timespec { sec: 0, nsec: 0 };
    unsafe { clock_gettime(3, &mut t) };
    Duration::new(t.sec as u64, t.nsec as u32)
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Scenario 1 in process with the master's 1e-4 s step, optionally recording P_r.
fn scenario_in_process(p: &Parameters, trace: Option<&mut Vec<f64>>) -> Hpfc {
    let mut m = Hpfc::new(p.clone());
    match trace {
        Some(tr) => run_scenario1(&mut m, MASTER_STEP, |m| tr.push(m.outputs().p_r)),
        None => run_scenario1(&mut m, MASTER_STEP, |m| {
            black_box(m.outputs().p_r);
        }),
    }
    .expect("scenario 1 runs");
    m
}

/// Scenario 1 in process with one `advance_to` per constant-input segment (4 calls).
fn scenario_in_segments(p: &Parameters) -> Hpfc {
    let mut m = Hpfc::new(p.clone());
    m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
    m.initialize(0.0).unwrap();
    for (t0, t1) in [(0.0, 0.1), (0.1, 0.3), (0.3, 0.5), (0.5, SCENARIO1_END)] {
        m.set_inputs(|i| *i = scenario1_inputs(t0 + 1e-12)).unwrap();
        m.advance_to(t1).unwrap();
    }
    black_box(m.outputs().p_r);
    m
}

fn input_values(i: &Inputs) -> [f64; 7] {
    [
        i.vs_mag, i.vs_angle, i.vr_mag, i.vr_angle, i.p_ref, i.q_ref, i.qsh1_ref,
    ]
}

/// Scenario 1 through the C ABI as a master runs it: per step fmi2SetReal of the seven
/// inputs, fmi2DoStep and fmi2GetReal of P_r, Q_r. Instantiation to free included.
fn scenario_abi(api: &Api, kind: ControllerKind, observer: bool, trace: Option<&mut Vec<f64>>) {
    let in_vrs = api.vrs(&INPUTS);
    let out_vrs = api.vrs(&["P_r", "Q_r"]);
    let s = Fmu::instantiate(api);
    let start: Vec<(&str, f64)> = INPUTS
        .iter()
        .copied()
        .zip(input_values(&scenario1_inputs(0.0)))
        .collect();
    s.initialize(kind as i32, observer, &start);
    let mut pq = [0.0; 2];
    s.get(&out_vrs, &mut pq);
    let n = (SCENARIO1_END / MASTER_STEP).round() as usize;
    let mut tr = trace;
    if let Some(tr) = tr.as_deref_mut() {
        tr.push(pq[0]);
    }
    for k in 0..n {
        let t = k as f64 * MASTER_STEP;
        s.set(&in_vrs, &input_values(&scenario1_inputs(t + 1e-12)));
        s.step(t, MASTER_STEP);
        s.get(&out_vrs, &mut pq);
        match tr.as_deref_mut() {
            Some(tr) => tr.push(pq[0]),
            None => {
                black_box(pq);
            }
        }
    }
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "traces of different length");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn write_trace(path: &std::path::Path, cols: &[(&str, &[f64])]) {
    let mut s = String::from("time");
    for (name, _) in cols {
        s.push(',');
        s.push_str(name);
    }
    s.push('\n');
    for k in 0..cols[0].1.len() {
        write!(s, "{:?}", k as f64 * MASTER_STEP).unwrap();
        for (_, v) in cols {
            write!(s, ",{:?}", v[k]).unwrap();
        }
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

/// Nanoseconds per call of `f`, best of `reps` batches of `n` calls.
fn per_call(reps: usize, n: usize, mut f: impl FnMut()) -> f64 {
    let (d, _) = best(reps, || {
        for _ in 0..n {
            f();
        }
    });
    d.as_secs_f64() * 1e9 / n as f64
}

/// Per call of `a` and of `b`, alternating batches so that both see the same machine load.
fn per_call_pair(reps: usize, n: usize, mut a: impl FnMut(), mut b: impl FnMut()) -> (f64, f64) {
    let (mut ba, mut bb) = (f64::MAX, f64::MAX);
    for _ in 0..reps {
        ba = ba.min(per_call(1, n, &mut a));
        bb = bb.min(per_call(1, n, &mut b));
    }
    (ba, bb)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let out = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|k| args.get(k + 1))
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target/bench"));
    let cfg = Config {
        reps: if quick { 2 } else { 7 },
        out,
        batch: if quick { 2_000 } else { 5_000 },
        scaling_work: if quick { 0.2 } else { 2.0 },
        scaling_rounds: if quick { 2 } else { 5 },
    };
    if let Some(k) = args.iter().position(|a| a == "--time-scenario") {
        time_scenario(args.get(k + 1).map(String::as_str).unwrap_or("ftc_cen"));
        return;
    }
    std::fs::create_dir_all(&cfg.out).unwrap();
    if args.iter().any(|a| a == "--solvers") {
        let (mut fig, mut md) = (Figures::default(), String::new());
        solver_table(&cfg, &mut fig, &mut md);
        print!("{md}");
        return;
    }
    if args.iter().any(|a| a == "--step-cost") {
        let (mut fig, mut md) = (Figures::default(), String::new());
        step_cost_table(&cfg, &mut fig, &mut md);
        print!("{md}");
        return;
    }
    if args.iter().any(|a| a == "--scenario2") {
        let api = Api::load(
            std::path::Path::new(hpfc_fmu::FMU_PATH),
            &std::env::temp_dir().join(format!("hpfc-bench-{}", std::process::id())),
        );
        let (mut fig, mut md) = (Figures::default(), String::new());
        scenario2_table(&cfg, &api, &mut fig, &mut md);
        print!("{md}");
        return;
    }
    let api = Api::load(
        std::path::Path::new(hpfc_fmu::FMU_PATH),
        &std::env::temp_dir().join(format!("hpfc-bench-{}", std::process::id())),
    );
    let mut fig = Figures::default();
    let mut md = String::new();

    let run_t0 = Instant::now();
    scenario_tables(&cfg, &api, &mut fig, &mut md);
    eprintln!(
        "hpfc-bench: scenario runs done ({:.1} s)",
        run_t0.elapsed().as_secs_f64()
    );
    solver_table(&cfg, &mut fig, &mut md);
    eprintln!(
        "hpfc-bench: solver comparison done ({:.1} s)",
        run_t0.elapsed().as_secs_f64()
    );
    step_cost_table(&cfg, &mut fig, &mut md);
    eprintln!(
        "hpfc-bench: step cost against its length done ({:.1} s)",
        run_t0.elapsed().as_secs_f64()
    );
    tolerance_sweep_table(&cfg, &mut fig, &mut md);
    eprintln!(
        "hpfc-bench: tolerance sweep done ({:.1} s)",
        run_t0.elapsed().as_secs_f64()
    );
    call_table(&cfg, &api, &mut fig, &mut md);
    eprintln!(
        "hpfc-bench: per-call costs done ({:.1} s)",
        run_t0.elapsed().as_secs_f64()
    );
    memory_table(&cfg, &api, &mut fig, &mut md);
    eprintln!(
        "hpfc-bench: memory done ({:.1} s)",
        run_t0.elapsed().as_secs_f64()
    );
    scaling_table(&cfg, &api, &mut fig, &mut md);
    eprintln!(
        "hpfc-bench: scaling done ({:.1} s)",
        run_t0.elapsed().as_secs_f64()
    );
    scenario2_table(&cfg, &api, &mut fig, &mut md);
    eprintln!(
        "hpfc-bench: scenario 2 done ({:.1} s)",
        run_t0.elapsed().as_secs_f64()
    );
    fig.put("rust_bench_seconds", run_t0.elapsed().as_secs_f64());

    std::fs::write(cfg.out.join("rust.json"), fig.json()).unwrap();
    print!("{md}");
}

/// Scenario 1 in process with calls of `h`, P_r after each.
fn scenario_trace(p: &Parameters, h: f64) -> Vec<f64> {
    let mut m = Hpfc::new(p.clone());
    let mut tr = Vec::new();
    run_scenario1(&mut m, h, |m| tr.push(m.outputs().p_r)).expect("scenario 1 runs");
    tr
}

/// 10 s of constant inputs (scenario 1's first) in 1000 calls of 10 ms.
fn at_rest(p: &Parameters) -> Hpfc {
    let mut m = Hpfc::new(p.clone());
    m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
    m.initialize(0.0).unwrap();
    for k in 1..=1000 {
        m.advance_to(k as f64 * 1e-2).expect("the run at rest");
    }
    black_box(m.outputs().p_r);
    m
}

/// Issue 22: the cost of one call against the communication step, at t = 0.5 s of
/// scenario 1 (FT-C, decentralised), for both error-controlled solvers. An independent
/// probe had found Dormand-Prince 20-40x dearer at steps off the observer's ladder
/// (1e-6 .. 8e-6 s) than at 1e-5 s. Target: the dearest step length at most 4x the
/// cheapest per call (a step that integrates more costs more, but never a fresh
/// propagator per call).
fn step_cost_table(cfg: &Config, fig: &mut Figures, md: &mut String) {
    const STEPS: [f64; 8] = [1e-7, 1e-6, 2e-6, 3e-6, 4.9e-6, 6e-6, 8e-6, 1e-5];
    let mut rows = String::new();
    let mut verdicts = String::new();
    for solver in [SolverKind::DormandPrince, SolverKind::Rosenbrock] {
        let mut m = Hpfc::new(Parameters {
            solver,
            ..Parameters::default()
        });
        m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
        m.initialize(0.0).unwrap();
        for k in 0..5000 {
            m.set_inputs(|i| *i = scenario1_inputs(k as f64 * MASTER_STEP + 1e-12))
                .unwrap();
            m.advance_to((k + 1) as f64 * MASTER_STEP).unwrap();
        }
        let costs: Vec<f64> = STEPS
            .iter()
            .map(|&h| {
                let calls = cfg.batch / 5;
                let (d, _) = best(cfg.reps, || {
                    let mut c = m.clone();
                    let mut t = c.time();
                    for _ in 0..calls {
                        t += h;
                        c.advance_to(t).unwrap();
                    }
                    black_box(c.outputs().p_r)
                });
                d.as_secs_f64() * 1e6 / calls as f64
            })
            .collect();
        let name = match solver {
            SolverKind::DormandPrince => "1 (Dormand-Prince)",
            SolverKind::Rosenbrock => "2 (stiff)",
        };
        let cells: Vec<String> = costs.iter().map(|c| format!("{c:.2}")).collect();
        let _ = writeln!(rows, "| {name} | {} |", cells.join(" | "));
        let (lo, hi) = costs
            .iter()
            .fold((f64::MAX, 0.0f64), |(lo, hi), &c| (lo.min(c), hi.max(c)));
        fig.put(format!("step_cost_ratio_solver{}", solver as i32), hi / lo);
        let _ = writeln!(
            verdicts,
            "- solver {name}: dearest / cheapest {:.1}x (target <= 4x): {}",
            hi / lo,
            verdict(hi / lo <= 4.0)
        );
    }
    let heads: Vec<String> = STEPS.iter().map(|h| format!("{h:e} s")).collect();
    let _ = writeln!(
        md,
        "\n### The cost of one call against the communication step (us per call, t = 0.5 s)\n"
    );
    let _ = writeln!(md, "| solver | {} |", heads.join(" | "));
    let _ = writeln!(md, "|---|{}", "---|".repeat(STEPS.len()));
    md.push_str(&rows);
    md.push('\n');
    md.push_str(&verdicts);
}

/// Issue 18: the stiff solver (ROS34PW2, `solver = 2`) against Dormand-Prince (`solver = 1`,
/// the default before it), FT-C, both at the default tolerance, in the same rounds.
fn solver_table(cfg: &Config, fig: &mut Figures, md: &mut String) {
    let mut rows = String::new();
    let mut verdicts = String::new();
    for observer in [false, true] {
        let reference = scenario_trace(
            &fine(&params(ControllerKind::FiniteTime, observer)),
            MASTER_STEP,
        );
        let mut wall = [f64::INFINITY; 2];
        let mut rest = [f64::INFINITY; 2];
        let mut out = Vec::new();
        for solver in [SolverKind::DormandPrince, SolverKind::Rosenbrock] {
            let p = Parameters {
                solver,
                ..params(ControllerKind::FiniteTime, observer)
            };
            let trace = scenario_trace(&p, MASTER_STEP);
            let coarse = scenario_trace(&p, 1e-3);
            let finer = scenario_trace(&p, 1e-5);
            let split = coarse
                .iter()
                .enumerate()
                .map(|(k, c)| (c - trace[10 * k]).abs().max((c - finer[100 * k]).abs()))
                .fold(0.0, f64::max);
            out.push((p, max_abs_diff(&trace, &reference), split));
        }
        // Rounds: each repetition times every solver once, so a busy spell hits both.
        let mut counts = [(0, 0, 0, 0); 2];
        for _ in 0..cfg.reps.max(3) {
            for (s, (p, ..)) in out.iter().enumerate() {
                let (d, m) = best(1, || scenario_in_process(p, None));
                wall[s] = wall[s].min(ms(d));
                let (d, r) = best(1, || at_rest(p));
                rest[s] = rest[s].min(ms(d));
                counts[s] = (m.steps(), m.rejected_steps(), r.steps(), r.rejected_steps());
            }
        }
        for (s, (p, dp, split)) in out.iter().enumerate() {
            let (st, rj, rst, rrj) = counts[s];
            writeln!(
                rows,
                "| {} | {:?} | {:.2} | {st} | {rj} | {dp:.1e} | {split:.1e} | {:.2} | {rst} | {rrj} | {:.0}x |",
                mode(observer),
                p.solver,
                wall[s],
                rest[s],
                10.0 / (rest[s] * 1e-3)
            )
            .unwrap();
            let k = format!(
                "{}_{}",
                if observer { "dec" } else { "cen" },
                p.solver as i32
            );
            fig.put(format!("solver_{k}_ms"), wall[s]);
            fig.put(format!("solver_{k}_rest_ms"), rest[s]);
            fig.put(format!("solver_{k}_max_dPr"), *dp);
            fig.put(format!("solver_{k}_split"), *split);
        }
        let (_, dp, split) = out[1];
        let limit = if observer { 5.0 } else { 3.0 };
        writeln!(
            verdicts,
            "| Scenario 1 FT-C {} in process, 7000 calls, < {limit} ms | {:.2} ms (Dormand-Prince {:.2} ms, {:.2}x) | {} |\n\
             | 10 s at rest in 10 ms calls, FT-C {}, < 2 ms | {:.2} ms (Dormand-Prince {:.1} ms) | {} |\n\
             | P_r within 1e-4 of the fine RK4 run, FT-C {} | {dp:.1e} | {} |\n\
             | P_r within 1e-6 between calls of 1e-3, 1e-4, 1e-5 s, FT-C {} | {split:.1e} | {} |",
            mode(observer),
            wall[1],
            wall[0],
            wall[0] / wall[1],
            verdict(wall[1] < limit),
            mode(observer),
            rest[1],
            rest[0],
            verdict(rest[1] < 2.0),
            mode(observer),
            verdict(dp <= 1e-4),
            mode(observer),
            verdict(split <= 1e-6),
        )
        .unwrap();
    }
    // The Jacobian's cost at scenario 1's t = 0.2 s, decentralised FT-C.
    let mut m = Hpfc::new(params(ControllerKind::FiniteTime, true));
    m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
    m.initialize(0.0).unwrap();
    m.advance_to(0.2).unwrap();
    let c = m.jacobian_costs();
    fig.put("jacobian_rate_ns", c.rate);
    fig.put("jacobian_rate_jacobian_ns", c.rate_jacobian);
    fig.put("jacobian_stiff_jacobian_ns", c.stiff_jacobian);
    writeln!(
        verdicts,
        "\nThe exact Jacobians at t = 0.2 s (decentralised FT-C, one dual pass each, best of 5): \
         the plant's right-hand side {:.0} ns, its 24 x 14 Jacobian {:.0} ns ({:.1} right-hand sides); \
         the stiff system's right-hand side {:.0} ns, its 20 x 20 Jacobian {:.0} ns ({:.1}).",
        c.rate,
        c.rate_jacobian,
        c.rate_jacobian / c.rate,
        c.stiff_rate,
        c.stiff_jacobian,
        c.stiff_jacobian / c.stiff_rate
    )
    .unwrap();
    writeln!(
        md,
        "### The stiff solver against Dormand-Prince (issue 18; FT-C, default tolerance 1e-7, best of {} rounds)\n\n\
         Scenario 1 in process with 7000 calls as above; max |dP_r| against RK4 on the fixed 5e-7 s grid; \
         split: max |dP_r| at the 1e-3 s points between runs with calls of 1e-3, 1e-4 and 1e-5 s; at rest: \
         10 s of constant inputs in 1000 calls of 10 ms (real time over wall time in the last column).\n\n\
         | mode | solver | 7000 calls (ms) | steps | rejected | max abs dP_r | split | 10 s at rest (ms) | steps | rejected | x real time |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n{rows}\n\
         | target | measured | verdict |\n|---|---|---|\n{verdicts}\n",
        cfg.reps.max(3)
    )
    .unwrap();
}

/// Wall and thread-CPU time of one call of `f`.
fn timed<T>(f: impl FnOnce() -> T) -> (Duration, Duration, T) {
    let (c0, t0) = (thread_cpu(), Instant::now());
    let r = f();
    (t0.elapsed(), thread_cpu() - c0, r)
}

/// Keeps the smallest wall and CPU times seen.
#[derive(Clone, Copy)]
struct Best {
    wall: Duration,
    cpu: Duration,
}

impl Best {
    const NONE: Best = Best {
        wall: Duration::MAX,
        cpu: Duration::MAX,
    };
    fn add(&mut self, wall: Duration, cpu: Duration) {
        self.wall = self.wall.min(wall);
        self.cpu = self.cpu.min(cpu);
    }
}

/// `--time-scenario KEY` (e.g. ftc_cen, pic_dec): best wall and CPU seconds of three
/// in-process scenario 1 runs, for python_bench.py to interleave with its own runs.
fn time_scenario(which: &str) {
    let (kind, observer) = ControllerKind::ALL
        .iter()
        .flat_map(|&k| [(k, false), (k, true)])
        .find(|&(k, o)| key(k, o) == which)
        .unwrap_or_else(|| panic!("--time-scenario: unknown configuration {which}"));
    let p = params(kind, observer);
    let mut best = Best::NONE;
    for _ in 0..3 {
        let (w, u, _) = timed(|| scenario_in_process(&p, None));
        best.add(w, u);
    }
    println!("{:e} {:e}", best.wall.as_secs_f64(), best.cpu.as_secs_f64());
}

fn scenario_tables(cfg: &Config, api: &Api, fig: &mut Figures, md: &mut String) {
    let reps = cfg.reps;
    let configs: Vec<(ControllerKind, bool)> = ControllerKind::ALL
        .iter()
        .flat_map(|&k| [(k, false), (k, true)])
        .collect();
    let mut acc_rows = String::new();
    let mut traces = Vec::new();
    // Untimed: the P_r traces of the default step, of the 10x finer one and of the C ABI.
    for &(kind, observer) in &configs {
        let k = key(kind, observer);
        let p = params(kind, observer);
        let mut trace = Vec::new();
        let m = scenario_in_process(&p, Some(&mut trace));
        fig.put(format!("inproc_{k}_mise_p"), m.outputs().mise_p);
        let mut fine_trace = Vec::new();
        scenario_in_process(&fine(&p), Some(&mut fine_trace));
        let dp = max_abs_diff(&trace, &fine_trace);
        fig.put(format!("fine_{k}_max_dPr"), dp);
        writeln!(
            acc_rows,
            "| {} | {} | {:.1e} | {} |",
            kind.label(),
            mode(observer),
            dp,
            verdict(dp <= 1e-4)
        )
        .unwrap();
        if kind == ControllerKind::FiniteTime {
            write_trace(
                &cfg.out.join(format!("fmu_P_r_{}.csv", mode(observer))),
                &[("P_r", &trace), ("P_r_fine", &fine_trace)],
            );
        }
        let mut abi_trace = Vec::new();
        scenario_abi(api, kind, observer, Some(&mut abi_trace));
        traces.push((
            m.steps(),
            m.rejected_steps(),
            max_abs_diff(&trace, &abi_trace),
        ));
    }
    // Timed, in rounds over all configurations, so that a busy spell of the machine hits
    // every configuration alike instead of all repetitions of one.
    let mut comm = vec![Best::NONE; configs.len()];
    let mut seg = comm.clone();
    let mut abi = comm.clone();
    for _ in 0..reps {
        for (c, &(kind, observer)) in configs.iter().enumerate() {
            let p = params(kind, observer);
            let (w, u, _) = timed(|| scenario_in_process(&p, None));
            comm[c].add(w, u);
            let (w, u, _) = timed(|| scenario_in_segments(&p));
            seg[c].add(w, u);
            let (w, u, _) = timed(|| scenario_abi(api, kind, observer, None));
            abi[c].add(w, u);
        }
    }
    let mut rows = String::new();
    let mut abi_rows = String::new();
    for (c, &(kind, observer)) in configs.iter().enumerate() {
        let k = key(kind, observer);
        let (steps, rejected, same) = traces[c];
        let attempts = (steps + rejected) as f64;
        let ns = |d: Duration| d.as_secs_f64() * 1e9 / attempts;
        writeln!(
            rows,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.0} | {} | {} | {:.0} |",
            kind.label(),
            mode(observer),
            ms(comm[c].wall),
            ms(comm[c].cpu),
            ms(seg[c].wall),
            SCENARIO1_END / comm[c].wall.as_secs_f64(),
            steps,
            rejected,
            ns(comm[c].wall),
        )
        .unwrap();
        fig.put(format!("inproc_{k}_ms"), ms(comm[c].wall));
        fig.put(format!("inproc_{k}_cpu_ms"), ms(comm[c].cpu));
        fig.put(format!("inproc_segments_{k}_ms"), ms(seg[c].wall));
        fig.put(format!("inproc_{k}_steps"), steps as f64);
        fig.put(format!("inproc_{k}_rejected"), rejected as f64);
        fig.put(format!("inproc_{k}_ns_per_step"), ns(comm[c].wall));
        fig.put(format!("abi_{k}_ms"), ms(abi[c].wall));
        writeln!(
            abi_rows,
            "| {} | {} | {:.2} | {:.2} | {:.3} | {:.2} | {:.3} | {:.0e} |",
            kind.label(),
            mode(observer),
            ms(abi[c].wall),
            ms(comm[c].wall),
            abi[c].wall.as_secs_f64() / comm[c].wall.as_secs_f64(),
            ms(abi[c].cpu),
            abi[c].cpu.as_secs_f64() / comm[c].cpu.as_secs_f64(),
            same
        )
        .unwrap();
    }
    let ft_cen = fig_get(fig, "inproc_ftc_cen_ms");
    let ft_dec = fig_get(fig, "inproc_ftc_dec_ms");
    let worst_ft = fig_get(fig, "fine_ftc_cen_max_dPr").max(fig_get(fig, "fine_ftc_dec_max_dPr"));
    writeln!(
        md,
        "### Scenario 1 in process (Rust API, release, best of {reps})\n\n\
         Master step 1e-4 s (7000 `set_inputs` + `advance_to` calls, as `run_scenario1`), and one \
         `advance_to` per constant-input segment (4 calls). CPU: the thread's CPU time of the \
         7000-call run, which a busy machine inflates less than wall time. Internal steps: those \
         the solver took in the 7000-call run, and those its error control rejected and repeated \
         (DFT-C: RK4 on the fixed 5 us grid, no rejections). ns/step = wall / (taken + rejected). \
         Repetitions run in rounds over all rows.\n\n\
         | controller | mode | wall, 7000 calls (ms) | CPU, 7000 calls (ms) | wall, 4 calls (ms) | sim s / wall s | internal steps | rejected | ns/step |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---:|\n{rows}\n\
         Targets: centralised FT-C under 10 ms: {ft_cen:.2} ms, {}; decentralised FT-C under 30 ms: {ft_dec:.2} ms, {}.\n",
        verdict(ft_cen < 10.0),
        verdict(ft_dec < 30.0)
    )
    .unwrap();
    writeln!(
        md,
        "### Accuracy of the default solver\n\n\
         max |dP_r| over the 7001 communication points against the same run with classical RK4 on \
         a fixed grid of 5e-7 s (`solver_tolerance = 0`, `solver_step = 5e-7`), 10x finer than \
         the base step. DFT-C samples its sign on the solver grid, so a finer step is a \
         faster-sampling controller with different chattering, not a converged reference.\n\n\
         | controller | mode | max abs dP_r (pu) | within 1e-4 |\n|---|---|---:|---|\n{acc_rows}\n\
         Target (FT-C, both modes) P_r within 1e-4 of the fine run: {worst_ft:.1e}, {}.\n",
        verdict(worst_ft <= 1e-4)
    )
    .unwrap();
    writeln!(
        md,
        "### Scenario 1 through the C ABI (hpfc.so from hpfc.fmu, libloading, best of {reps})\n\n\
         fmi2Instantiate ... fmi2FreeInstance with 7000 x (fmi2SetReal of the 7 inputs, fmi2DoStep of 1e-4 s, \
         fmi2GetReal of P_r, Q_r). Last column: max |P_r(C ABI) - P_r(in process)| over the run.\n\n\
         | controller | mode | C ABI wall (ms) | in process wall (ms) | ratio | C ABI CPU (ms) | CPU ratio | same P_r |\n\
         |---|---|---:|---:|---:|---:|---:|---:|\n{abi_rows}"
    )
    .unwrap();
}

fn fig_get(fig: &Figures, k: &str) -> f64 {
    fig.0
        .iter()
        .rev()
        .find(|(n, _)| n == k)
        .map(|x| x.1)
        .unwrap_or(f64::NAN)
}

/// What the tolerance buys: FT-C with the error-controlled solver at several tolerances,
/// and with RK4 on the fixed 5 us grid (the solver before the error control), against the
/// fine reference.
fn tolerance_sweep_table(cfg: &Config, fig: &mut Figures, md: &mut String) {
    const TOLERANCES: [f64; 5] = [0.0, 1e-5, 1e-6, 1e-7, 1e-8];
    let mut cells = Vec::new();
    for observer in [false, true] {
        let base = params(ControllerKind::FiniteTime, observer);
        let mut fine_trace = Vec::new();
        scenario_in_process(&fine(&base), Some(&mut fine_trace));
        for tol in TOLERANCES {
            let p = Parameters {
                solver_tolerance: tol,
                ..base.clone()
            };
            let mut m = Hpfc::new(p.clone());
            let mut trace = Vec::new();
            let ok = run_scenario1(&mut m, MASTER_STEP, |m| trace.push(m.outputs().p_r));
            let result = ok.map(|_| {
                (
                    m.steps(),
                    m.rejected_steps(),
                    max_abs_diff(&trace, &fine_trace),
                )
            });
            cells.push((observer, tol, p, result, Best::NONE));
        }
    }
    for _ in 0..cfg.reps {
        for (_, _, p, result, best) in cells.iter_mut() {
            if result.is_ok() {
                let (w, u, _) = timed(|| scenario_in_process(p, None));
                best.add(w, u);
            }
        }
    }
    let mut rows = String::new();
    for (observer, tol, _, result, best) in &cells {
        let solver = if *tol == 0.0 {
            "fixed-grid RK4, 5e-6 s".to_string()
        } else {
            format!("Dormand-Prince 5(4), tolerance {tol:e}")
        };
        match result {
            Err(e) => writeln!(
                rows,
                "| {} | {solver} | fails: {e} | | | | | |",
                mode(*observer)
            ),
            Ok((steps, rejected, dp)) => {
                fig.put(
                    format!("sweep_{}_{tol:e}_ms", if *observer { "dec" } else { "cen" }),
                    ms(best.wall),
                );
                fig.put(
                    format!(
                        "sweep_{}_{tol:e}_max_dPr",
                        if *observer { "dec" } else { "cen" }
                    ),
                    *dp,
                );
                writeln!(
                    rows,
                    "| {} | {solver} | {:.2} | {:.2} | {steps} | {rejected} | {dp:.1e} | {} |",
                    mode(*observer),
                    ms(best.wall),
                    ms(best.cpu),
                    verdict(*dp <= 1e-4)
                )
            }
        }
        .unwrap();
    }
    writeln!(
        md,
        "### FT-C with other solver settings (the default is tolerance 1e-7)\n\n\
         Scenario 1 in process (7000 calls), best of {}; max |dP_r| against RK4 on the fixed \
         5e-7 s grid.\n\n\
         | mode | solver | wall (ms) | CPU (ms) | internal steps | rejected | max abs dP_r | within 1e-4 |\n\
         |---|---|---:|---:|---:|---:|---:|---|\n{rows}",
        cfg.reps
    )
    .unwrap();
}

/// An in-process instance and an FMU instance in the same state (default parameters,
/// scenario 1's first inputs, 1 ms advanced so that the observer has settled).
fn twin(api: &Api) -> (Hpfc, Fmu<'_>) {
    let mut m = Hpfc::default();
    m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
    m.initialize(0.0).unwrap();
    m.advance_to(1e-3).unwrap();
    let s = Fmu::instantiate(api);
    let start: Vec<(&str, f64)> = INPUTS
        .iter()
        .copied()
        .zip(input_values(&scenario1_inputs(0.0)))
        .collect();
    s.initialize(ControllerKind::FiniteTime as i32, true, &start);
    s.step(0.0, 1e-3);
    (m, s)
}

fn call_table(cfg: &Config, api: &Api, fig: &mut Figures, md: &mut String) {
    // Many short batches: the best of them is the least disturbed by other processes.
    let (reps, n) = (if cfg.reps > 2 { 31 } else { 5 }, cfg.batch);
    let mut rows = String::new();
    let mut row = |what: &str, abi: f64, native: Option<f64>, target: Option<(f64, f64)>| {
        let (nat, over) = match native {
            Some(v) => (format!("{v:.1}"), format!("{:.1}", abi - v)),
            None => ("-".into(), "-".into()),
        };
        let tgt = match target {
            Some((limit, value)) => format!("< {limit:.0} ns: {}", verdict(value < limit)),
            None => String::new(),
        };
        writeln!(rows, "| {what} | {abi:.1} | {nat} | {over} | {tgt} |").unwrap();
    };

    // fmi2DoStep against advance_to over the same interval on an identical instance.
    let (mut m, s) = twin(api);
    let mut t_m = m.time();
    let mut t_s = 1e-3;
    let mut m_null = m.clone();
    let t_null = m_null.time();
    // A step of negligible work: h below the grid tolerance takes no internal step, only
    // the output refresh that every step ends with.
    let tiny = 1e-13;
    let (abi_null, nat_null) = per_call_pair(
        reps,
        n,
        || s.step(black_box(t_s), tiny),
        || m_null.advance_to(black_box(t_null + tiny)).unwrap(),
    );
    let over_null = abi_null - nat_null;
    row(
        "fmi2DoStep, h = 1e-13 s (no internal step, output refresh only)",
        abi_null,
        Some(nat_null),
        Some((100.0, over_null)),
    );
    let h = 5e-6;
    let steps = n / 10;
    let (abi_one, nat_one) = per_call_pair(
        reps,
        steps,
        || {
            s.step(t_s, h);
            t_s += h;
        },
        || {
            t_m += h;
            m.advance_to(t_m).unwrap();
        },
    );
    row(
        "fmi2DoStep, h = 5e-6 s (one internal step)",
        abi_one,
        Some(nat_one),
        None,
    );
    let rhs = per_call(reps, n, || {
        black_box(black_box(&m).state_rate());
    });
    fig.put("rhs_ns", rhs);
    fig.put("dostep_null_abi_ns", abi_null);
    fig.put("dostep_null_native_ns", nat_null);
    fig.put("dostep_overhead_ns", over_null);
    fig.put("dostep_one_abi_ns", abi_one);
    fig.put("dostep_one_native_ns", nat_one);

    let one = [api.vr("P_r")];
    let ten = api.vrs(&TEN_OUTPUTS);
    let mut out = [0.0f64; 10];
    let g1 = per_call(reps, n * 10, || s.get(black_box(&one), &mut out[..1]));
    let g10 = per_call(reps, n * 10, || s.get(black_box(&ten), &mut out));
    let g10_native = per_call(reps, n * 10, || {
        let o = black_box(&m).outputs();
        out = [
            o.p_r, o.q_r, o.p_s, o.q_s, o.i[0], o.i[1], o.v_dc, o.u1[0], o.u1[1], o.u2[0],
        ];
        black_box(&out);
    });
    row("fmi2GetReal, 1 value", g1, None, None);
    row(
        "fmi2GetReal, 10 values",
        g10,
        Some(g10_native),
        Some((100.0, g10)),
    );
    fig.put("getreal1_ns", g1);
    fig.put("getreal10_ns", g10);

    let p_ref = [api.vr("P_ref")];
    // The seven inputs and three of them again: ten values in one call.
    let mut ten_in: Vec<&str> = INPUTS.to_vec();
    ten_in.extend(["Vr_angle", "P_ref", "Q_ref"]);
    let ten_in = api.vrs(&ten_in);
    let v0 = input_values(&scenario1_inputs(0.0));
    let mut vals10 = v0.to_vec();
    vals10.extend([v0[3], v0[4], v0[5]]);
    let (s1, s1_native) = per_call_pair(
        reps,
        n * 10,
        || s.set(black_box(&p_ref), &[0.8]),
        || m.set_inputs(|i| i.p_ref = black_box(0.8)).unwrap(),
    );
    let s10 = per_call(reps, n * 10, || s.set(black_box(&ten_in), &vals10));
    row("fmi2SetReal, 1 value", s1, Some(s1_native), None);
    row(
        "fmi2SetReal, 10 values (7 inputs + 3 again)",
        s10,
        None,
        None,
    );
    fig.put("setreal1_ns", s1);
    fig.put("setreal10_ns", s10);
    drop(s);
    writeln!(
        rows,
        "| (in process only) `Hpfc::state_rate`: one evaluation of the right-hand side | - | {rhs:.1} | - | |"
    )
    .unwrap();

    writeln!(
        md,
        "### Per-call cost of the FMI functions (ns per call, best of {reps} batches)\n\n\
         Decentralised FT-C instance 1 ms into scenario 1. \"in process\" is the same operation on \
         an identical `fmu_core::Hpfc` (`advance_to`, reading `outputs()`, `set_inputs`); the \
         difference is what the C ABI adds (state machine, pointer and value-reference checks, \
         panic guard).\n\n\
         | call | C ABI | in process | overhead | target |\n|---|---:|---:|---:|---|\n{rows}"
    )
    .unwrap();
}

fn memory_table(cfg: &Config, api: &Api, fig: &mut Figures, md: &mut String) {
    const N: usize = 1000;
    let size = std::mem::size_of::<Hpfc>();

    // In process: heap owned by 1000 initialised instances, and allocations while stepping.
    let mut v: Vec<Hpfc> = Vec::with_capacity(N);
    let (a0, l0) = alloc::counters();
    for _ in 0..N {
        let mut m = Hpfc::default();
        m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
        m.initialize(0.0).unwrap();
        v.push(m);
    }
    let (a1, l1) = alloc::counters();
    let heap = (l1 - l0) as f64 / N as f64;
    let allocs_init = (a1 - a0) as f64 / N as f64;
    let m = &mut v[0];
    let steps0 = m.steps();
    let (a2, _) = alloc::counters();
    for k in 1..=100 {
        m.advance_to(k as f64 * 1e-4).unwrap();
    }
    let (a3, _) = alloc::counters();
    let allocs_per_step = (a3 - a2) as f64 / (m.steps() - steps0) as f64;
    drop(v);

    // Through the C ABI: glibc's heap and the RSS over 1000 initialised instances.
    let start: Vec<(&str, f64)> = INPUTS
        .iter()
        .copied()
        .zip(input_values(&scenario1_inputs(0.0)))
        .collect();
    let mut fmus = Vec::with_capacity(N);
    let (h0, r0) = (alloc::malloc_in_use(), alloc::rss());
    for _ in 0..N {
        let s = Fmu::instantiate(api);
        s.initialize(1, true, &start);
        fmus.push(s);
    }
    let h1 = alloc::malloc_in_use();
    // Stepping touches the propagator caches; count what that adds too.
    for s in &fmus {
        s.step(0.0, 1e-3);
    }
    let (h2, r2) = (alloc::malloc_in_use(), alloc::rss());
    drop(fmus);
    let abi_heap = h1.saturating_sub(h0) as f64 / N as f64;
    let abi_heap_stepped = h2.saturating_sub(h0) as f64 / N as f64;
    let abi_rss = r2.saturating_sub(r0) as f64 / N as f64;

    // Life cycle cost, per instance.
    let reps = cfg.reps.min(3);
    let (t_abi, _) = best(reps, || {
        for _ in 0..N {
            let s = Fmu::instantiate(api);
            s.initialize(1, true, &start);
            drop(s);
        }
    });
    let (t_inst, _) = best(reps, || {
        for _ in 0..N {
            drop(black_box(Fmu::instantiate(api)));
        }
    });
    let (t_native, _) = best(reps, || {
        for _ in 0..N {
            let mut m = Hpfc::default();
            m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
            m.initialize(0.0).unwrap();
            black_box(&m);
        }
    });
    let us = |d: Duration| d.as_secs_f64() * 1e6 / N as f64;

    let per_instance = abi_heap_stepped.max(size as f64 + heap);
    fig.put("size_of_hpfc", size as f64);
    fig.put("inproc_heap_bytes", heap);
    fig.put("abi_heap_bytes", abi_heap_stepped);
    fig.put("abi_rss_bytes", abi_rss);
    fig.put("allocs_per_step", allocs_per_step);
    fig.put("abi_lifecycle_us", us(t_abi));
    fig.put("inproc_lifecycle_us", us(t_native));
    fig.put("abi_instantiate_free_us", us(t_inst));
    writeln!(
        md,
        "### Memory and life cycle per instance (over {N} instances)\n\n\
         | quantity | value |\n|---|---:|\n\
         | `size_of::<Hpfc>()` | {size} B |\n\
         | heap owned by an initialised `Hpfc` (counting allocator) | {heap:.0} B in {allocs_init:.1} allocations during new + initialize |\n\
         | heap allocations per internal step while stepping | {allocs_per_step} |\n\
         | C ABI: malloc heap in use per initialised instance (glibc mallinfo2) | {abi_heap:.0} B |\n\
         | C ABI: the same after a 1 ms fmi2DoStep | {abi_heap_stepped:.0} B |\n\
         | C ABI: RSS growth per instance | {abi_rss:.0} B |\n\
         | C ABI: fmi2Instantiate + SetupExperiment + Enter/ExitInitializationMode + FreeInstance | {:.1} us |\n\
         | C ABI: of which fmi2Instantiate + fmi2FreeInstance | {:.1} us |\n\
         | in process: `Hpfc::default` + `set_inputs` + `initialize` + drop | {:.1} us |\n\n\
         Target under 16 KiB per instance: {:.1} KiB, {}.\n",
        us(t_abi),
        us(t_inst),
        us(t_native),
        per_instance / 1024.0,
        verdict(per_instance < 16.0 * 1024.0)
    )
    .unwrap();
}

/// Steps `fmus` (already initialised and 1 ms advanced) for `horizon` seconds each on
/// `threads` threads, round-robin per 1e-4 s communication step as a master does, and
/// returns the wall time.
fn step_many(fmus: &mut [Fmu<'_>], t0: f64, horizon: f64, threads: usize) -> (Duration, Duration) {
    let n = (horizon / MASTER_STEP).round() as usize;
    let vrs = fmus[0].api.vrs(&["P_r", "Q_r"]);
    let chunk = fmus.len().div_ceil(threads);
    let start = Instant::now();
    let cpu = std::thread::scope(|sc| {
        let handles: Vec<_> = fmus
            .chunks_mut(chunk)
            .map(|part| {
                let vrs = &vrs;
                sc.spawn(move || {
                    let c0 = thread_cpu();
                    let mut pq = [0.0; 2];
                    for k in 0..n {
                        let t = t0 + k as f64 * MASTER_STEP;
                        for s in part.iter() {
                            s.step(t, MASTER_STEP);
                            s.get(vrs, &mut pq);
                        }
                    }
                    black_box(pq);
                    thread_cpu() - c0
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap())
            .sum::<Duration>()
    });
    (start.elapsed(), cpu)
}

/// Internal steps (taken and rejected) of one scaling-table instance over `horizon` after
/// its untimed first millisecond, counted on an identical in-process instance.
fn steps_over(horizon: f64) -> f64 {
    let mut m = Hpfc::new(params(ControllerKind::FiniteTime, true));
    m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
    m.initialize(0.0).unwrap();
    m.advance_to(1e-3).unwrap();
    let before = m.steps() + m.rejected_steps();
    for k in 1..=(horizon / MASTER_STEP).round() as usize {
        m.advance_to(1e-3 + k as f64 * MASTER_STEP).unwrap();
    }
    (m.steps() + m.rejected_steps() - before) as f64
}

fn scaling_table(cfg: &Config, api: &Api, fig: &mut Figures, md: &mut String) {
    let start: Vec<(&str, f64)> = INPUTS
        .iter()
        .copied()
        .zip(input_values(&scenario1_inputs(0.0)))
        .collect();
    let mut rows = String::new();
    let mut ratio_1000 = f64::NAN;
    let mut cpu_ratio_1000 = f64::NAN;
    for n in [1usize, 2, 1000] {
        // Equal work for every n: cfg.scaling_work instance-seconds in total.
        let horizon = (cfg.scaling_work / n as f64 / MASTER_STEP).round().max(1.0) * MASTER_STEP;
        let mut best_t = [Duration::MAX; 2];
        let mut cpu_at_best = [Duration::ZERO; 2];
        let thread_counts: &[usize] = if n == 1 { &[1] } else { &[1, 2] };
        for _round in 0..cfg.scaling_rounds {
            for &threads in thread_counts {
                let mut fmus: Vec<Fmu> = (0..n)
                    .map(|_| {
                        let s = Fmu::instantiate(api);
                        s.initialize(1, true, &start);
                        s.step(0.0, 1e-3);
                        s
                    })
                    .collect();
                let (d, cpu) = step_many(&mut fmus, 1e-3, horizon, threads);
                if d < best_t[threads - 1] {
                    best_t[threads - 1] = d;
                    cpu_at_best[threads - 1] = cpu;
                }
            }
        }
        let steps = n as f64 * steps_over(horizon);
        for &threads in thread_counts {
            let d = best_t[threads - 1].as_secs_f64();
            let thr = steps / d;
            let (speedup, eff) = if threads == 2 {
                let s = best_t[0].as_secs_f64() / d;
                (format!("{s:.2}x"), format!("{:.0} %", 50.0 * s))
            } else {
                ("1.00x".into(), "-".into())
            };
            writeln!(
                rows,
                "| {n} | {threads} | {horizon:.4} | {:.1} | {:.2} | {:.0} | {:.2} | {:.1} | {speedup} | {eff} |",
                d * 1e3,
                cpu_at_best[threads - 1].as_secs_f64() / d,
                cpu_at_best[threads - 1].as_secs_f64() * 1e9 / steps,
                thr / 1e6,
                n as f64 * horizon / d,
            )
            .unwrap();
            fig.put(format!("scaling_{n}x{threads}_msteps_per_s"), thr / 1e6);
        }
        if n == 1000 {
            ratio_1000 = best_t[0].as_secs_f64() / best_t[1].as_secs_f64();
            // Two threads on two free cores: twice the work per CPU-second, less any slowdown
            // of each thread's steps.
            cpu_ratio_1000 = 2.0 * cpu_at_best[0].as_secs_f64() / cpu_at_best[1].as_secs_f64();
        }
    }
    fig.put("scaling_1000_ratio", ratio_1000);
    fig.put("scaling_1000_cpu_ratio", cpu_ratio_1000);
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    writeln!(
        md,
        "### Many instances on 1 and 2 threads (C ABI, best of {})\n\n\
         Decentralised FT-C instances, initialised and 1 ms advanced (untimed), then stepped by \
         fmi2DoStep of 1e-4 s + fmi2GetReal of P_r, Q_r, round-robin over the instances at each \
         communication point; instances split evenly between the threads. Every row simulates \
         {:.1} instance-seconds in total. CPUs busy: the threads' CPU time over wall time (below \
         the thread count when other processes held the cores); CPU ns/step: the threads' CPU \
         time per internal step (equal for 1 and 2 threads if the instances do not slow each \
         other down). Load average at the end: {}.\n\n\
         | instances | threads | s per instance | wall (ms) | CPUs busy | CPU ns/step | M internal steps/s | instance-s / s | speed-up | efficiency |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n{rows}\n\
         Target 2 threads >= 1.8x the throughput of 1 with 1000 instances: {ratio_1000:.2}x, {} \
         (from CPU time per step, two otherwise idle cores would give {cpu_ratio_1000:.2}x).\n",
        cfg.scaling_rounds,
        cfg.scaling_work,
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" "),
        verdict(ratio_1000 >= 1.8)
    )
    .unwrap();
}

/// Scenario 2's run for the benchmark: 0.5 s of FT-C with the ride-through protections,
/// P* = 1, Q* = 0, both terminal voltages sagging to 0.5 pu from 0.2 s for five cycles
/// (prescribed here; the network master computes them), 1e-4 s communication steps.
const SCENARIO2_END: f64 = 0.5;

fn scenario2_voltage(t: f64) -> f64 {
    if (0.2 - 1e-9..0.3 - 1e-9).contains(&t) {
        0.5
    } else {
        1.0
    }
}

fn scenario2_params(converter_model: ConverterModel, f_carrier: f64) -> Parameters {
    with_ride_through(Parameters {
        observer: false,
        converter_model,
        f_carrier,
        ..Parameters::default()
    })
}

/// Runs scenario 2 in process: the model at the end and its P_r just before the sag, or the
/// error if the run stopped.
fn scenario2_in_process(p: &Parameters) -> Result<(Hpfc, f64), fmu_core::CoreError> {
    let mut m = Hpfc::new(p.clone());
    m.set_inputs(|i| {
        i.p_ref = 1.0;
        i.q_ref = 0.0;
    })?;
    m.initialize(0.0)?;
    let n = (SCENARIO2_END / MASTER_STEP).round() as usize;
    let mut before = f64::NAN;
    for k in 0..n {
        let t = k as f64 * MASTER_STEP;
        let v = scenario2_voltage(t);
        m.set_inputs(|i| {
            i.vs_mag = v;
            i.vr_mag = v;
        })?;
        m.advance_to((k + 1) as f64 * MASTER_STEP)?;
        black_box(m.outputs().p_r);
        if k + 1 == 2000 {
            before = m.outputs().p_r;
        }
    }
    Ok((m, before))
}

/// Scenario 2 through the C ABI, reading P_r, Q_r after every step.
fn scenario2_abi(api: &Api, p: &Parameters) {
    let s = Fmu::instantiate(api);
    let reals = [
        ("i_max", p.i_max),
        ("u_max", p.u_max),
        ("v_dc_min", p.v_dc_min),
        ("v_chopper", p.v_chopper),
        ("solver_tolerance", p.solver_tolerance),
        ("f_carrier", p.f_carrier),
    ];
    s.set(&api.vrs(&reals.map(|r| r.0)), &reals.map(|r| r.1));
    let model = p.converter_model as i32;
    unsafe {
        assert_eq!(
            (api.set_integer)(s.c, &api.vr("converter_model"), 1, &model),
            abi::OK
        );
    }
    s.initialize(1, false, &[("P_ref", 1.0), ("Q_ref", 0.0)]);
    let (vin, vout) = (api.vrs(&["Vs_mag", "Vr_mag"]), api.vrs(&["P_r", "Q_r"]));
    let mut pq = [0.0; 2];
    let n = (SCENARIO2_END / MASTER_STEP).round() as usize;
    for k in 0..n {
        let t = k as f64 * MASTER_STEP;
        let v = scenario2_voltage(t);
        s.set(&vin, &[v, v]);
        s.step(t, MASTER_STEP);
        s.get(&vout, &mut pq);
        black_box(pq);
    }
}

fn scenario2_table(cfg: &Config, api: &Api, fig: &mut Figures, md: &mut String) {
    writeln!(
        md,
        "### Scenario 2: the three-level model through a sag\n\n0.5 s of FT-C, centralised, with the ride-through protections, both terminals at 0.5 pu from 0.2 s for five cycles, communication step 1e-4 s (5000 calls). Best of {} runs.\n",
        cfg.reps
    )
    .unwrap();
    writeln!(
        md,
        "| model | carrier | P_r before the sag (P* = 1) | in process (ms) | C ABI (ms) | steps | rejected | real time x |\n|---|---:|---:|---:|---:|---:|---:|---:|"
    )
    .unwrap();
    let cases = [
        (ConverterModel::Average, 10_000.0, "average"),
        (ConverterModel::ThreeLevel, 10_000.0, "three-level"),
        (ConverterModel::ThreeLevel, 2_000.0, "three-level"),
    ];
    for (cm, fc, name) in cases {
        let p = scenario2_params(cm, fc);
        let carrier = if cm == ConverterModel::Average {
            "-".to_string()
        } else {
            format!("{} kHz", fc / 1e3)
        };
        match scenario2_in_process(&p) {
            Ok((m, before)) => {
                let (wall, _) = best(cfg.reps, || scenario2_in_process(&p).unwrap());
                let (abi_wall, _) = best(cfg.reps, || scenario2_abi(api, &p));
                let tag = format!("scenario2_{name}_{}k", fc / 1e3);
                fig.put(format!("{tag}_inproc_ms"), ms(wall));
                fig.put(format!("{tag}_abi_ms"), ms(abi_wall));
                fig.put(format!("{tag}_steps"), m.steps() as f64);
                writeln!(
                    md,
                    "| {name} | {carrier} | {before:.4} | {:.1} | {:.1} | {} | {} | {:.1} |",
                    ms(wall),
                    ms(abi_wall),
                    m.steps(),
                    m.rejected_steps(),
                    SCENARIO2_END / wall.as_secs_f64()
                )
                .unwrap();
            }
            Err(e) => {
                writeln!(md, "| {name} | {carrier} | stopped: {e} | | | | | |").unwrap();
            }
        }
    }
    let t = fig_get(fig, "scenario2_three-level_10k_inproc_ms");
    writeln!(
        md,
        "\nTarget: 0.5 s of scenario 2 with the switching model at the default carrier in under 250 ms in process: {:.1} ms, {}. (The specification's 2 kHz carrier is not the default: sampled at 4 kHz the paper's FT-C gains are beyond the discrete loop's stability limit, see docs/model.md.)\n",
        t,
        verdict(t < 250.0)
    )
    .unwrap();
}

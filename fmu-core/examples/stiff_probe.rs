//! Exploration: scenario 1 with both error-controlled solvers against a fine RK4 run.
use fmu_core::scenario::run_scenario1;
use fmu_core::{Hpfc, Parameters, SolverKind};
use std::time::Instant;

fn run(p: Parameters, h: f64) -> (Vec<f64>, f64, u64, u64) {
    let mut best = f64::INFINITY;
    let mut out = (vec![], 0, 0);
    for _ in 0..3 {
        let mut m = Hpfc::new(p.clone());
        let mut pr = vec![];
        let t = Instant::now();
        run_scenario1(&mut m, h, |m| pr.push(m.outputs().p_r)).unwrap();
        best = best.min(t.elapsed().as_secs_f64() * 1e3);
        out = (pr, m.steps(), m.rejected_steps());
    }
    (out.0, best, out.1, out.2)
}

fn main() {
    let tols: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    if std::env::var("LONG").is_ok() {
        for observer in [false, true] {
            for solver in [SolverKind::DormandPrince, SolverKind::Rosenbrock] {
                for &tol in &tols {
                    let p = Parameters {
                        observer,
                        solver,
                        solver_tolerance: tol,
                        ..Parameters::default()
                    };
                    let mut best = f64::INFINITY;
                    let mut m = Hpfc::new(p.clone());
                    for _ in 0..3 {
                        m = Hpfc::new(p.clone());
                        m.initialize(0.0).unwrap();
                        let t = Instant::now();
                        for k in 1..=1000 {
                            m.advance_to(k as f64 * 0.01).unwrap();
                        }
                        best = best.min(t.elapsed().as_secs_f64() * 1e3);
                    }
                    println!(
                        "10 s constant, observer {observer} {solver:?} {tol:e}: {best:.2} ms, {} steps, {} rejected, P_r {:.6}",
                        m.steps(),
                        m.rejected_steps(),
                        m.outputs().p_r
                    );
                }
            }
        }
        return;
    }
    if std::env::var("ONLY").is_ok() {
        let p = Parameters {
            observer: false,
            solver: SolverKind::Rosenbrock,
            solver_tolerance: tols[0],
            ..Parameters::default()
        };
        for _ in 0..100 {
            run(p.clone(), 1e-4);
        }
        return;
    }
    for observer in [false, true] {
        let fine = Parameters {
            observer,
            solver_tolerance: 0.0,
            solver_step: 5e-7,
            ..Parameters::default()
        };
        let (reference, ..) = run(fine, 1e-4);
        for (solver, tol) in tols
            .iter()
            .map(|&t| (SolverKind::DormandPrince, t))
            .chain(tols.iter().map(|&t| (SolverKind::Rosenbrock, t)))
        {
            let p = Parameters {
                observer,
                solver,
                solver_tolerance: tol,
                ..Parameters::default()
            };
            let (pr, ms, steps, rej) = run(p.clone(), 1e-4);
            let d = pr
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            // Splitting: P_r at the 1e-3 grid from runs at 1e-3 and 1e-5.
            let (coarse, ..) = run(p.clone(), 1e-3);
            let (finer, ..) = run(p.clone(), 1e-5);
            let split = coarse
                .iter()
                .enumerate()
                .map(|(k, a)| (a - pr[10 * k]).abs().max((a - finer[100 * k]).abs()))
                .fold(0.0, f64::max);
            if std::env::var("WHERE").is_ok() {
                for (k, a) in coarse.iter().enumerate() {
                    let (d1, d2) = ((a - pr[10 * k]).abs(), (a - finer[100 * k]).abs());
                    if d1.max(d2) > 1e-5 {
                        println!(
                            "  t {:.3}: 1e-3 {a:.6} 1e-4 {:.6} 1e-5 {:.6}",
                            k as f64 * 1e-3,
                            pr[10 * k],
                            finer[100 * k]
                        );
                    }
                }
            }
            println!(
                "observer {observer} {solver:?} tol {tol:e}: {ms:.2} ms, {steps} steps, {rej} rejected, max dP_r {d:.2e}, split {split:.2e}"
            );
        }
    }
}

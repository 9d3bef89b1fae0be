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
    let tols: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    for observer in [false, true] {
        let fine = Parameters { observer, solver_tolerance: 0.0, solver_step: 5e-7, ..Parameters::default() };
        let (reference, ..) = run(fine, 1e-4);
        for (solver, tol) in [(SolverKind::DormandPrince, 1e-7)].into_iter().chain(tols.iter().map(|&t| (SolverKind::Rosenbrock, t))) {
            let p = Parameters { observer, solver, solver_tolerance: tol, ..Parameters::default() };
            let (pr, ms, steps, rej) = run(p, 1e-4);
            let d = pr.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            println!("observer {observer} {solver:?} tol {tol:e}: {ms:.2} ms, {steps} steps, {rej} rejected, max dP_r {d:.2e}");
        }
    }
}

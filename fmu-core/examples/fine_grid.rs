//! Cost of one internal step on a fine fixed grid (`solver_tolerance = 0`,
//! `solver_step = 1e-8`) early and late in a run: a step length computed from two
//! absolute times carries their rounding, and nothing keyed by it may miss because of that.
//!
//! `cargo run --release -p fmu-core --example fine_grid`

use fmu_core::{Hpfc, Parameters};
use std::time::Instant;

fn main() {
    const H: f64 = 1e-8;
    const SPAN: f64 = 2e-4;
    println!("| start of the timed span (s) | steps | us per step |");
    println!("|---|---|---|");
    for t0 in [0.1, 0.6] {
        let mut m = Hpfc::new(Parameters {
            solver_tolerance: 0.0,
            solver_step: H,
            ..Parameters::default()
        });
        m.initialize(t0).expect("initialise");
        // The observer's matrices settle within about 50 us; from then on it is propagated.
        m.advance_to(t0 + 1e-4).expect("settle");
        let steps0 = m.steps();
        let start = Instant::now();
        m.advance_to(t0 + 1e-4 + SPAN).expect("timed span");
        let us = start.elapsed().as_secs_f64() * 1e6 / (m.steps() - steps0) as f64;
        println!("| {t0} | {} | {us:.3} |", m.steps() - steps0);
    }
}

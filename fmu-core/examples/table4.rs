//! Prints the paper's Table 4 measures (docs/model.md section 7) of scenario 1 for all four
//! controllers, centralised and decentralised, as a Markdown table.
//!
//! `cargo run --release -p fmu-core --example table4`

use fmu_core::scenario::run_scenario1;
use fmu_core::{ControllerKind, Hpfc, Parameters};
use std::time::Instant;

fn main() {
    println!(
        "| mode | controller | MISE_P | MIAE_P | MITAE_P | MISE_Q | MIAE_Q | MITAE_Q | effort u1_d | effort u2_d | wall ms | steps |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for observer in [false, true] {
        for kind in ControllerKind::ALL {
            let mut m = Hpfc::new(Parameters {
                controller: kind,
                observer,
                ..Parameters::default()
            });
            let start = Instant::now();
            let result = run_scenario1(&mut m, 1e-4, |_| {});
            let wall = start.elapsed().as_secs_f64() * 1e3;
            let mode = if observer {
                "decentralised"
            } else {
                "centralised"
            };
            match result {
                Ok(()) => {
                    let o = m.outputs();
                    println!(
                        "| {mode} | {} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.4} | {:.4} | {wall:.1} | {} |",
                        kind.label(),
                        o.mise_p,
                        o.miae_p,
                        o.mitae_p,
                        o.mise_q,
                        o.miae_q,
                        o.mitae_q,
                        o.effort[0],
                        o.effort[2],
                        m.steps()
                    );
                }
                Err(e) => println!("| {mode} | {} | failed: {e} |||||||||| ", kind.label()),
            }
        }
    }
}

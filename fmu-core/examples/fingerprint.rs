//! A fingerprint of every communication point of scenario 1 (calls of 1e-4 s): for each
//! configuration - converter model, mode, controller, solver - an FNV-1a hash of the bits of
//! P_r, Q_r, P_s, Q_s, v_dc and the plant currents after every call. Two builds that print
//! the same lines computed the same numbers, bit for bit: run it before and after a change
//! that must not change behaviour.
//!
//!     cargo run --release -p fmu-core --example fingerprint [-- --quick]
//!
//! `--quick` runs the three-level model for 0.1 s instead of all of scenario 1.
//! `--ideal-devices` runs the three-level model as it was before its devices (docs/model.md
//! section 2.3) were modelled: no computation delay, no dead time, no losses, a 10 kHz
//! carrier - the lines of a build from before then, bit for bit.

use fmu_core::scenario::{SCENARIO1_END, scenario1_inputs};
use fmu_core::{ControllerKind, ConverterModel, Hpfc, Parameters, SolverKind};

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let ideal = std::env::args().any(|a| a == "--ideal-devices");
    for converter_model in [ConverterModel::Average, ConverterModel::ThreeLevel] {
        for observer in [false, true] {
            for controller in ControllerKind::ALL {
                for solver in [SolverKind::DormandPrince, SolverKind::Rosenbrock] {
                    let mut p = Parameters {
                        converter_model,
                        observer,
                        controller,
                        solver,
                        ..Parameters::default()
                    };
                    if ideal {
                        p.computation_delay = false;
                        p.t_dead = 0.0;
                        p.v_on = 0.0;
                        p.e_sw = 0.0;
                        p.f_carrier = 10e3;
                    }
                    let end = match (converter_model, quick) {
                        (ConverterModel::ThreeLevel, true) => 0.1,
                        _ => SCENARIO1_END,
                    };
                    let (hash, points) = fingerprint(p, end);
                    println!(
                        "{converter_model:?} observer={observer} {controller:?} {solver:?}: {hash:016x} ({points} points)"
                    );
                }
            }
        }
    }
}

fn fingerprint(p: Parameters, end: f64) -> (u64, usize) {
    let h = 1e-4;
    let mut m = Hpfc::new(p);
    m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
    m.initialize(0.0).unwrap();
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    let n = (end / h).round() as usize;
    for k in 0..n {
        m.set_inputs(|i| *i = scenario1_inputs(k as f64 * h + 1e-12))
            .unwrap();
        m.advance_to((k + 1) as f64 * h).unwrap();
        let o = m.outputs();
        let values = [
            o.p_r, o.q_r, o.p_s, o.q_s, o.v_dc, o.i[0], o.i[1], o.i_sh1[0], o.i_sh1[1],
        ];
        for x in values {
            for b in x.to_bits().to_le_bytes() {
                hash = (hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    (hash, n)
}

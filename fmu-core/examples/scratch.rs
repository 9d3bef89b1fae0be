use fmu_core::{ConverterModel, Hpfc, Parameters};
fn main() {
    let fc: f64 = std::env::var("FC")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10000.0);
    for k_np in [0.0, 1.0, 5.0, 20.0] {
        let mut m = Hpfc::new(Parameters {
            observer: false,
            converter_model: ConverterModel::ThreeLevel,
            f_carrier: fc,
            k_np,
            ..Parameters::default()
        });
        m.initialize(0.0).unwrap();
        let h = 1e-5;
        let mut line = String::new();
        let (mut lo, mut hi, mut sum, mut n) = (1.0f64, -1.0f64, 0.0, 0);
        for k in 0..50000 {
            if let Err(e) = m.advance_to((k + 1) as f64 * h) {
                line += &format!(" ERR {e}");
                break;
            }
            let v = m.outputs().v_np;
            lo = lo.min(v);
            hi = hi.max(v);
            sum += v;
            n += 1;
            if (k + 1) % 5000 == 0 {
                line += &format!(
                    " [{:.3}: {:.4}..{:.4} mean {:.4}]",
                    (k + 1) as f64 * h,
                    lo,
                    hi,
                    sum / n as f64
                );
                lo = 1.0;
                hi = -1.0;
                sum = 0.0;
                n = 0;
            }
        }
        println!("k_np {k_np}:{line}");
    }
}

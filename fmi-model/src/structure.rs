//! Which states and inputs each state derivative and output depends on, found by
//! perturbing the model itself, so that the ModelStructure cannot drift from the physics.
//!
//! For every combination of the Integer and Boolean parameters (the controller choice and
//! the observer mode), at two times and a generic point near the initial state and the
//! start values of the inputs, every
//! continuous state and every Real input is nudged in turn; an unknown depends on it if it
//! moves. The union over all of them holds whatever the parameters. A structural zero can
//! only be missed if every probe lands where the dependence vanishes, which the random
//! offset of the probe point rules out in practice. A model with exact directional
//! derivatives adds what they find non-zero at the same points, which no threshold hides.

use crate::table::{Access, Causality, FmuModel, Known, Unknown};

/// Dependencies by table index (0-based), for the derivatives and the outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Dependencies {
    /// For the k-th continuous state: the states and inputs its derivative depends on.
    pub derivatives: Vec<Vec<usize>>,
    /// For each output, in table order: the states and inputs it depends on.
    pub outputs: Vec<Vec<usize>>,
}

/// A tiny deterministic generator, so the XML (and the GUID) are reproducible.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

/// Every combination of the discrete parameters' values, as (table index, value) lists:
/// what the probe visits.
pub fn configurations<M: FmuModel>() -> Vec<Vec<(usize, i32)>> {
    let mut configs: Vec<Vec<(usize, i32)>> = vec![vec![]];
    for (k, v) in M::variables().iter().enumerate() {
        if v.causality != Causality::Parameter {
            continue;
        }
        let range = match v.access {
            Access::Integer { min, max, .. } => min..=max,
            Access::Boolean { .. } => 0..=1,
            Access::Real { .. } => continue,
        };
        configs = configs
            .into_iter()
            .flat_map(|c| {
                range
                    .clone()
                    .map(move |x| [c.clone(), vec![(k, x)]].concat())
            })
            .collect();
    }
    configs
}

fn apply<M: FmuModel>(m: &mut M, config: &[(usize, i32)]) -> bool {
    config.iter().all(|&(k, x)| match M::variables()[k].access {
        Access::Integer { set: Some(set), .. } => set(m, x).is_ok(),
        Access::Boolean { set: Some(set), .. } => set(m, x != 0).is_ok(),
        _ => false,
    })
}

/// Derivatives, then outputs, at the model's current point.
fn unknowns<M: FmuModel>(m: &mut M, outputs: &[usize]) -> Option<Vec<f64>> {
    let mut d = vec![0.0; M::CONTINUOUS_STATES];
    m.derivatives(&mut d).ok()?;
    for &k in outputs {
        if let Access::Real { get, .. } = M::variables()[k].access {
            d.push(get(m));
        }
    }
    Some(d)
}

/// Marks what the model's exact directional derivatives find non-zero at its current point
/// (unknowns and knowns in the layout of [`dependencies`]). A dependence too weak for the
/// differences' threshold is found here (der(S_x11) on S_x21 through w is 3e-14 of the
/// rate near the observer's start); a configuration without them is left to the probe.
fn exact_dependencies<M: FmuModel>(
    m: &mut M,
    outputs: &[usize],
    inputs: &[usize],
    found: &mut [Vec<bool>],
) {
    let n = M::CONTINUOUS_STATES;
    let unknowns: Vec<Unknown> = (0..n)
        .map(Unknown::Derivative)
        .chain(outputs.iter().map(|&vr| Unknown::Output(vr)))
        .collect();
    let knowns = (0..n)
        .map(Known::State)
        .chain(inputs.iter().map(|&vr| Known::Input(vr)));
    let mut out = vec![0.0; unknowns.len()];
    for (col, known) in knowns.enumerate() {
        if !matches!(
            m.directional_derivative(&unknowns, &[known], &[1.0], &mut out),
            Some(Ok(()))
        ) {
            return;
        }
        for (row, d) in out.iter().enumerate() {
            if *d != 0.0 {
                found[row][col] = true;
            }
        }
    }
}

/// Finds the dependencies; panics if the model cannot be probed at all.
pub fn dependencies<M: FmuModel>() -> Dependencies {
    let vars = M::variables();
    let n = M::CONTINUOUS_STATES;
    let index_of = |name: &str| {
        vars.iter()
            .position(|v| v.name == name)
            .expect("derivative of a known state")
    };
    let states: Vec<usize> = vars
        .iter()
        .filter_map(|v| v.derivative_of)
        .map(index_of)
        .collect();
    let inputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Input)
        .map(|(k, _)| k)
        .collect();
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(k, _)| k)
        .collect();
    assert_eq!(
        states.len(),
        n,
        "each continuous state needs a local variable"
    );
    let mut nominal = vec![0.0; n];
    M::nominals(&mut nominal);

    let mut found = vec![vec![false; states.len() + inputs.len()]; n + outputs.len()];
    let mut rng = Lcg(0x9e37_79b9_7f4a_7c15);
    let mut probed = 0;
    for config in configurations::<M>() {
        let mut m = M::with_start_values();
        if !apply(&mut m, &config) || m.initialize(0.0).is_err() {
            continue;
        }
        let mut x0 = vec![0.0; n];
        if m.continuous_states(&mut x0).is_err() {
            continue;
        }
        for t in [0.0, 0.5] {
            // Off the start values too, where e.g. a zero angle hides sin(angle) terms.
            for &k in &inputs {
                if let Access::Real {
                    get,
                    set: Some(set),
                    ..
                } = vars[k].access
                {
                    let x = get(&m);
                    set(&mut m, x + 0.02 * x.abs().max(1.0) * rng.next()).ok();
                }
            }
            let base: Vec<f64> = x0
                .iter()
                .zip(&nominal)
                .map(|(x, s)| x + 1e-3 * s * rng.next())
                .collect();
            m.set_time(t);
            if m.set_continuous_states(&base).is_err() {
                continue;
            }
            let Some(u0) = unknowns(&mut m, &outputs) else {
                continue;
            };
            let mut mark = |m: &mut M, col: usize| {
                if let Some(u) = unknowns(m, &outputs) {
                    for (row, (a, b)) in u0.iter().zip(&u).enumerate() {
                        if (a - b).abs() > 1e-9 * (a.abs() + b.abs()) + 1e-300 {
                            found[row][col] = true;
                        }
                    }
                }
            };
            for j in 0..n {
                let mut x = base.clone();
                x[j] += 1e-6 * nominal[j].max(x[j].abs());
                if m.set_continuous_states(&x).is_ok() {
                    mark(&mut m, j);
                }
            }
            m.set_continuous_states(&base).ok();
            for (c, &k) in inputs.iter().enumerate() {
                let Access::Real {
                    get,
                    set: Some(set),
                    ..
                } = vars[k].access
                else {
                    continue;
                };
                let old = get(&m);
                if set(&mut m, old + 1e-6 * old.abs().max(1.0)).is_ok() {
                    mark(&mut m, n + c);
                    set(&mut m, old).ok();
                }
            }
            if M::PROVIDES_DIRECTIONAL_DERIVATIVE {
                exact_dependencies(&mut m, &outputs, &inputs, &mut found);
            }
            probed += 1;
        }
    }
    assert!(
        probed > 0,
        "the model could not be probed for its dependencies"
    );
    let columns: Vec<usize> = states.iter().chain(&inputs).copied().collect();
    let to_indices = |row: &Vec<bool>| {
        let mut ks: Vec<usize> = row
            .iter()
            .zip(&columns)
            .filter(|(f, _)| **f)
            .map(|(_, &k)| k)
            .collect();
        ks.sort_unstable();
        ks
    };
    Dependencies {
        derivatives: found[..n].iter().map(to_indices).collect(),
        outputs: found[n..].iter().map(to_indices).collect(),
    }
}

//! Exact directional derivatives of the average model, by forward-mode automatic
//! differentiation ([`crate::dual`]) of the right-hand side the simulation runs: of the
//! Model Exchange state derivatives and of the outputs with respect to the continuous
//! states and the inputs (fmi2GetDirectionalDerivative), and the plant solver's Jacobian
//! with respect to its plant and controller states (for an implicit solver).
//!
//! What is differentiated is exactly what [`Hpfc::derivatives`] and [`Hpfc::outputs`]
//! return at the current time, states and inputs. What is held there is constant here:
//! the time (the metric window, the frame angle of the phase outputs), DFT-C's sampled
//! sign, and in the centralised mode a delayed sample of v_r (with the observer the
//! controller uses its state v_r^u; without a delay, the measured input v_r). The right-hand
//! side is smooth except at
//!
//! * `e = 0` of a channel of FT-C (`sig^alpha`, infinite slope; its derivative is taken as
//!   0 there), `e_P = 0` and `e_Q = 0` in the metric integrands and a channel's `e = 0` in
//!   `V_lyapunov` (|e|: the derivative of the side the value is on);
//! * the limits when they are on (`i_max`, `u_max`, `v_dc_min`, `v_chopper`: at their
//!   thresholds) and the anti-windup switches of the integrators.
//!
//! There, as everywhere, the derivative is that of the branch the value is on.
//! The three-level model (`converter_model = 2`) switches at instants set by its carrier
//! and has no such derivative: it is refused with [`CoreError::NoDirectionalDerivative`].

use super::closed_loop::{ClosedLoop, Frame, State, v2};
use super::states::{N, ix};
use super::{Engine, Hpfc, INPUT_NAMES, N_CONTINUOUS, Outputs, Phase, continuous_state_names};
use crate::control::reference::Setpoints;
use crate::dq::constant;
use crate::dual::{Dual, Real};
use crate::error::CoreError;
use crate::observer::{N_OBSERVER, PACKED_THETA_HAT, PACKED_V_RU};
use nalgebra::{SMatrix, SVector, Vector2};

/// What a directional derivative is taken of.
#[derive(Debug, Clone, Copy)]
pub enum Unknown {
    /// The time derivative of continuous state `k` ([`continuous_state_names`] order).
    Derivative(usize),
    /// An output, by the field of [`Outputs`] that holds it.
    Output(fn(&Outputs) -> f64),
}

/// What a directional derivative is taken with respect to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Known {
    /// Continuous state `k` ([`continuous_state_names`] order).
    State(usize),
    /// Input `k` ([`INPUT_NAMES`] order).
    Input(usize),
}

/// The derivatives of all unknowns along one direction ([`Hpfc::tangent`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Tangent {
    /// Of the state derivatives, in [`continuous_state_names`] order.
    pub derivatives: SVector<f64, N_CONTINUOUS>,
    /// Of the outputs, field by field.
    pub outputs: Outputs,
}

/// Columns of [`Hpfc::rate_jacobian`]: the plant (9), x_dc and the PI-C integrators (4);
/// the performance integrals feed back into nothing.
pub const RATE_JACOBIAN_COLUMNS: usize = ix::MET;

impl<T: Real> Frame<T> {
    /// The same frame in another scalar, as constants.
    pub(super) fn lift<U: Real>(&self) -> Frame<U>
    where
        T: Into<U>,
    {
        let v = |x: &Vector2<T>| Vector2::new(x.x.into(), x.y.into());
        Frame {
            v_s: v(&self.v_s),
            v_r: v(&self.v_r),
            set: Setpoints {
                p_ref: self.set.p_ref.into(),
                q_ref: self.set.q_ref.into(),
                qsh1_ref: self.set.qsh1_ref.into(),
            },
        }
    }
}

impl Hpfc {
    /// `out = J seed`: the derivatives of `unknowns` along the direction `seed` of the
    /// `knowns` (FMI 2.0 section 2.1.9), at the current time, states and inputs; `seed`
    /// holds one value per known, `out` one per unknown. Refused before initialisation,
    /// for the three-level model, for states a step would refuse, and where a derivative
    /// is not finite.
    pub fn directional_derivative(
        &self,
        unknowns: &[Unknown],
        knowns: &[Known],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), CoreError> {
        if out.len() != unknowns.len() {
            return Err(CoreError::NoDirectionalDerivative {
                reason: format!("{} unknowns but {} result slots", unknowns.len(), out.len()),
            });
        }
        if let Some(k) = unknowns.iter().find_map(|u| match *u {
            Unknown::Derivative(k) if k >= N_CONTINUOUS => Some(k),
            _ => None,
        }) {
            return Err(CoreError::NoDirectionalDerivative {
                reason: format!("there is no continuous state {k} (this model has {N_CONTINUOUS})"),
            });
        }
        let tangent = self.tangent(knowns, seed)?;
        for (slot, u) in out.iter_mut().zip(unknowns) {
            let (v, what) = match *u {
                Unknown::Derivative(k) => (
                    tangent.derivatives[k],
                    format!("der({})", continuous_state_names()[k]),
                ),
                Unknown::Output(pick) => (pick(&tangent.outputs), "an output".into()),
            };
            if !v.is_finite() {
                return Err(CoreError::NoDirectionalDerivative {
                    reason: format!(
                        "the derivative of {what} is {v} at t = {} s",
                        self.core.time
                    ),
                });
            }
            *slot = v;
        }
        Ok(())
    }

    /// The derivatives of every state derivative and every output along the direction
    /// `seed` of the `knowns`: [`Hpfc::directional_derivative`] before it picks the
    /// unknowns (and checks that they are finite).
    pub fn tangent(&self, knowns: &[Known], seed: &[f64]) -> Result<Tangent, CoreError> {
        let refuse = |reason: String| Err(CoreError::NoDirectionalDerivative { reason });
        if self.core.phase == Phase::Configuring {
            return refuse(
                "the instance is not initialised (its unknowns then depend on the steady state that initialisation computes)".into(),
            );
        }
        if matches!(self.engine, Engine::ThreeLevel(_)) {
            return refuse("the three-level model (converter_model = 2) switches at instants set by its PWM carrier and a sampled controller; its outputs have no derivative with respect to states and inputs".into());
        }
        if seed.len() != knowns.len() {
            return refuse(format!(
                "{} knowns but {} seed values",
                knowns.len(),
                seed.len()
            ));
        }
        type D = Dual<1>;
        let mut x = self.continuous_states().map(D::constant);
        let mut inputs = self.core.inputs.as_array().map(D::constant);
        for (known, &s) in knowns.iter().zip(seed) {
            match *known {
                Known::State(k) if k < N_CONTINUOUS => x[k].eps[0] += s,
                Known::Input(k) if k < INPUT_NAMES.len() => inputs[k].eps[0] += s,
                _ => return refuse(format!("{known:?} is no continuous state or input")),
            }
        }
        self.core.check(&self.core.y, self.core.time)?;
        let f = Frame::of(&inputs);
        let y: SVector<D, N> = x.fixed_rows::<N>(0).into();
        let observer: SVector<D, N_OBSERVER> = x.fixed_rows::<N_OBSERVER>(N).into();
        let (theta_hat, filtered) = (v2(&observer, PACKED_THETA_HAT), v2(&observer, PACKED_V_RU));
        Ok(Tangent {
            derivatives: self.derivatives_at(&f, &x).map(|d| d.eps[0]),
            outputs: self
                .core
                .average_outputs(&f, &y, &theta_hat, &filtered)
                .map(|d| d.eps[0]),
        })
    }
}

/// The closed loop's Jacobian for an implicit solver.
impl ClosedLoop {
    /// The Jacobian of [`ClosedLoop::rate`]`(f, y, v_ru, t, in_window)` (all [`N`] rows) with
    /// respect to `y[..RATE_JACOBIAN_COLUMNS]`, from one pass of the right-hand side over
    /// dual numbers with that many directions. The metric integrals' columns would be zero.
    /// The stiff solver (`model/stiff.rs`) differentiates its own right-hand side, the
    /// plant with the observer's estimates, the same way; its plant block is this.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(super) fn rate_jacobian(
        &self,
        f: &Frame,
        y: &State,
        v_ru: &Vector2<f64>,
        t: f64,
        in_window: bool,
    ) -> SMatrix<f64, N, RATE_JACOBIAN_COLUMNS> {
        type D = Dual<RATE_JACOBIAN_COLUMNS>;
        let yd = SVector::<D, N>::from_fn(|k, _| match k < RATE_JACOBIAN_COLUMNS {
            true => D::variable(y[k], k),
            false => D::constant(y[k]),
        });
        let r = self.rate(&f.lift(), &yd, &constant(v_ru), t, in_window);
        SMatrix::from_fn(|i, j| r[i].eps[j])
    }
}

/// What the right-hand sides and their Jacobians cost at one state, in ns a call (best of
/// five rounds): what `hpfc-bench --solvers` prints.
#[derive(Debug, Clone, Copy)]
pub struct JacobianCosts {
    /// One f64 right-hand side of the plant solver.
    pub rate: f64,
    /// Its Jacobian against the 14 plant and controller states, one dual pass.
    pub rate_jacobian: f64,
    /// The stiff system's right-hand side (plant and observer estimates).
    pub stiff_rate: f64,
    /// Its 20 x 20 Jacobian, one dual pass.
    pub stiff_jacobian: f64,
}

impl Hpfc {
    /// Times [`JacobianCosts`] at the current state (for the benchmark; not a model
    /// function).
    #[doc(hidden)]
    pub fn jacobian_costs(&self) -> JacobianCosts {
        let c = &self.core;
        let f = c.frame();
        let v_ru = c.v_ru_now(&f);
        let time = |calls: u32, g: &dyn Fn() -> f64| {
            let mut best = f64::INFINITY;
            for _ in 0..5 {
                let t0 = std::time::Instant::now();
                let mut acc = 0.0;
                for _ in 0..calls {
                    acc += g();
                }
                std::hint::black_box(acc);
                best = best.min(t0.elapsed().as_secs_f64() / f64::from(calls));
            }
            best * 1e9
        };
        let (y, t) = (std::hint::black_box(c.y), c.time);
        let z = ClosedLoop::stiff_state(&y, &c.observer.estimates());
        JacobianCosts {
            rate: time(200_000, &|| c.rate(&f, &y, &v_ru, t, false)[0]),
            rate_jacobian: time(20_000, &|| c.rate_jacobian(&f, &y, &v_ru, t, false)[(0, 0)]),
            stiff_rate: time(200_000, &|| c.stiff_rate(&f, &z, t, false)[0]),
            stiff_jacobian: time(20_000, &|| c.stiff_jacobian(&f, &z, t, false)[(0, 0)]),
        }
    }
}

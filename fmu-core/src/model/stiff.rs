//! The average model's stiff stepping (`solver = 2`): the linearly implicit Rosenbrock-W
//! method ROS2 with the Jacobian of the right-hand side, on the step ladder that
//! Dormand-Prince uses, with steps that pass communication points while the inputs stay
//! unchanged.
//!
//! ROS2 (Verwer, Spee, Blom and Hundsdorfer, SIAM J. Sci. Comput. 20, 1999) takes two
//! stages with one matrix `W = I - gamma h J`, `gamma = 1 + 1/sqrt(2)`:
//!
//! ```text
//! W k1 = f(t0, y0)
//! W k2 = f(t0 + h, y0 + h k1) - 2 k1
//! y1   = y0 + h (3/2 k1 + 1/2 k2)
//! ```
//!
//! It is L-stable, so the converter loops' eigenvalues near -5.2e4 1/s and the 3.3 kHz
//! resonance no longer bound the step, and it keeps its second order for any `J` (a
//! W-method): a Jacobian may serve several steps, and the time dependence of the believed
//! v_r^u (slow beside the plant) needs no `f_t` term. The embedded first-order solution
//! `y0 + h k1` gives the error estimate.
//!
//! A step is taken with the inputs of its start. When its end lies beyond the master's
//! communication point, the instance reports the point from the step's dense output (the
//! Hermite cubic of the ends and their rates, for the plant and the frozen observer's
//! estimates) and keeps the step ([`Flight`]); the next call continues from it if nothing
//! changed, and restarts from the interpolated state if an input or parameter did.

use super::average::{Belief, COUPLING_GAIN, MIN_RUNG};
use super::*;
use crate::observer::{COARSEST, Estimates};
use nalgebra::SMatrix;

/// The states the stages solve for: plant, x_dc and the PI integrators. The performance
/// integrals feed back into nothing: their rows of `W` are those of the identity plus
/// their coupling to these, solved explicitly.
pub(super) const ND: usize = ix::MET;

/// The Jacobian of the right-hand side (all rows) with respect to the first [`ND`] states.
pub(super) type Jacobian = SMatrix<f64, N, ND>;

/// ROS2's gamma: 1 + 1/sqrt(2) makes it L-stable.
const GAMMA: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

/// A full-length step with an error below this doubles the next one: the estimate is the
/// first-order solution's local error, O(h^2), so the doubled step's is expected near 0.8.
const GROW_BELOW: f64 = 0.2;

/// Accepted steps one Jacobian serves before it is evaluated afresh (a rejection
/// re-evaluates it at once).
const JACOBIAN_SERVES: u32 = 8;

/// Accepted Dormand-Prince steps between two tries of an implicit step.
const PROBE_EVERY: u64 = 16;

/// The implicit solver hands back to the explicit one when its step falls below
/// `solver_step 2^IMPLICIT_FLOOR`.
const IMPLICIT_FLOOR: i32 = 2;

/// An accepted step whose end lies beyond the current time, with its dense output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Flight {
    t0: f64,
    t1: f64,
    y0: State,
    y1: State,
    /// Rates at both ends.
    d0: State,
    d1: State,
    /// The observer's estimates at both ends and their rates.
    e0: Estimates,
    e1: Estimates,
    r0: Estimates,
    r1: Estimates,
    /// What the step left for the next one's first stage ([`Hpfc::rate_now`]).
    rate_end: Option<(State, bool)>,
}

/// `v(t)` on the Hermite cubic through `(t0, v0, d0)` and `(t1, v1, d1)`.
fn hermite<const M: usize>(
    t: f64,
    (t0, t1): (f64, f64),
    (v0, v1): (&SVector<f64, M>, &SVector<f64, M>),
    (d0, d1): (&SVector<f64, M>, &SVector<f64, M>),
) -> SVector<f64, M> {
    let h = t1 - t0;
    let s = (t - t0) / h;
    let r = 1.0 - s;
    let (a0, a1) = ((1.0 + 2.0 * s) * r * r, s * s * (3.0 - 2.0 * s));
    let (b0, b1) = (s * r * r * h, -s * s * r * h);
    SVector::from_fn(|k, _| v0[k] * a0 + v1[k] * a1 + d0[k] * b0 + d1[k] * b1)
}

impl Flight {
    fn state_at(&self, t: f64) -> State {
        let mut y = self.y0;
        let h = self.t1 - self.t0;
        let s = (t - self.t0) / h;
        let r = 1.0 - s;
        let (a0, a1) = ((1.0 + 2.0 * s) * r * r, s * s * (3.0 - 2.0 * s));
        let (b0, b1) = (s * r * r * h, -s * s * r * h);
        for k in 0..ix::MET {
            y[k] = self.y0[k] * a0 + self.y1[k] * a1 + self.d0[k] * b0 + self.d1[k] * b1;
        }
        // The quadratures as increments on the start, within the step's range: the sum of
        // four rounded terms could fall by an ulp between two points.
        for k in ix::MET..N {
            let (q0, q1) = (self.y0[k], self.y1[k]);
            let rise =
                s * s * (3.0 - 2.0 * s) * (q1 - q0) + h * s * r * (r * self.d0[k] - s * self.d1[k]);
            y[k] = (q0 + rise).clamp(q0.min(q1), q0.max(q1));
        }
        y
    }

    fn estimates_at(&self, t: f64) -> Estimates {
        hermite(
            t,
            (self.t0, self.t1),
            (&self.e0, &self.e1),
            (&self.r0, &self.r1),
        )
    }
}

/// End slopes for the Hermite cubic of a quadrature rising by `rise` over `h` that keep
/// it monotone (Fritsch and Carlson): the performance integrals read at points inside a
/// step must never fall.
fn monotone_slopes(rise: f64, h: f64, d0: f64, d1: f64) -> (f64, f64) {
    let secant = rise / h;
    if secant == 0.0 || d0 * secant < 0.0 || d1 * secant < 0.0 {
        // Flat, or slopes against the rise: the line.
        return (secant, secant);
    }
    let (a, b) = (d0 / secant, d1 / secant);
    let r = a * a + b * b;
    if r > 9.0 {
        let tau = 3.0 / r.sqrt();
        (tau * d0, tau * d1)
    } else {
        (d0, d1)
    }
}

/// The line current and node-2 voltage the observer measures, at state `y`.
fn measurements(f: &Frame, y: &State) -> SVector<f64, 4> {
    let v_2 = f.v_s - v2(y, ix::VC);
    SVector::<f64, 4>::new(y[ix::LINE], y[ix::LINE + 1], v_2.x, v_2.y)
}

impl Hpfc {
    /// One move of the stiff solver towards `t_end`: report `t_end` from a step in flight,
    /// or finish that step, or take a new one (which may pass `t_end`).
    pub(super) fn step_stiff(&mut self, f: &Frame, t_end: f64) -> Result<(), CoreError> {
        let grid = Grid {
            h: self.params.solver_step,
        };
        if let Some(flight) = &self.flight {
            if t_end < flight.t1 - grid.tolerance() {
                let (y, e) = (flight.state_at(t_end), flight.estimates_at(t_end));
                self.land_at(t_end, y, &e)?;
            } else if let Some(flight) = self.flight.take() {
                self.finish(&flight);
            }
            return Ok(());
        }
        let window = [self.params.metric_t_start, self.params.metric_t_end];
        if !self.implicit {
            return self.step_explicit(f, t_end);
        }
        let bound = grid.next_breakpoint(self.time, grid.horizon(), &window);
        // Until the observer's matrices settle its RK4 sub-steps follow the plant step:
        // it may not pass the master's point then.
        let stop = if self.observer.is_frozen() {
            bound
        } else {
            bound.min(t_end)
        };
        if let Some(flight) = self.step_ros(f, stop)? {
            if flight.t1 > t_end + grid.tolerance() {
                self.land(&flight, t_end)?;
                self.flight = Some(flight);
            } else {
                self.finish(&flight);
            }
        }
        Ok(())
    }

    /// A Dormand-Prince step while the transient after a change sets the step by accuracy;
    /// every [`PROBE_EVERY`] steps, once the observer has settled, a ROS2 step of the same
    /// length tries whether the implicit method holds the tolerance, and the solver stays
    /// implicit from the first one accepted (its steps then grow as the error allows).
    fn step_explicit(&mut self, f: &Frame, t_end: f64) -> Result<(), CoreError> {
        let window = [self.params.metric_t_start, self.params.metric_t_end];
        let grid = Grid {
            h: self.params.solver_step,
        };
        let steps = self.steps;
        let stop = grid.next_breakpoint(self.time, t_end, &window);
        self.step_dp5(f, stop)?;
        if self.steps == steps {
            return Ok(());
        }
        self.explicit_steps = self.explicit_steps.wrapping_add(1);
        let due = self.explicit_steps.is_multiple_of(PROBE_EVERY);
        if !due || !self.observer.is_frozen() {
            return Ok(());
        }
        // At the explicit step's own length: a longer one (two rungs up) was rejected in
        // scenario 1's second segment for all of its 0.2 s (ROS2's error grows as h^2).
        let rung = self.rung;
        let bound = grid.next_breakpoint(self.time, grid.horizon(), &window);
        match self.step_ros(f, bound)? {
            Some(flight) => {
                self.implicit = true;
                if flight.t1 > t_end + grid.tolerance() {
                    self.land(&flight, t_end)?;
                    self.flight = Some(flight);
                } else {
                    self.finish(&flight);
                }
            }
            None => self.rung = rung,
        }
        Ok(())
    }

    /// Moves to the end of a step.
    fn finish(&mut self, flight: &Flight) {
        self.y = flight.y1;
        self.observer.set_estimates(&flight.e1);
        self.time = flight.t1;
        self.rate_now = flight.rate_end;
    }

    /// Moves to the point `t` inside a step, from its dense output.
    fn land(&mut self, flight: &Flight, t: f64) -> Result<(), CoreError> {
        self.land_at(t, flight.state_at(t), &flight.estimates_at(t))
    }

    fn land_at(&mut self, t: f64, y: State, e: &Estimates) -> Result<(), CoreError> {
        self.check(&y, t)?;
        self.y = y;
        self.observer.set_estimates(e);
        self.time = t;
        self.rate_now = None;
        Ok(())
    }

    /// One attempt of a ROS2 step towards `stop` on the ladder `solver_step 2^rung`; the
    /// accepted step, or `None` when the error control rejected it (the rung is lowered).
    /// At the lowest rung a rejection is an error. The observer is left at the step's end.
    fn step_ros(&mut self, f: &Frame, stop: f64) -> Result<Option<Flight>, CoreError> {
        let grid = Grid {
            h: self.params.solver_step,
        };
        let tolerance = self.params.solver_tolerance;
        let t0 = self.time;
        let top = if self.observer.is_frozen() {
            COARSEST
        } else {
            0
        };
        let rung = self.rung.clamp(MIN_RUNG, COARSEST).min(top);
        let h_rung = grid.h * f64::from(rung).exp2();
        let t1 = if stop - t0 <= 1.5 * h_rung + grid.tolerance() {
            stop
        } else if rung >= 0 {
            grid.snap(t0 + h_rung)
        } else {
            t0 + h_rung
        };
        let h = t1 - t0;
        let belief = self.belief(f, true);
        let in_window = self.in_window(t0, t1);
        let at = |s: f64| if s == h { t1 } else { t0 + s };
        let y0 = self.y;
        let d0 = match self.rate_now {
            Some((k, window)) if window == in_window => k,
            _ => self.rate(f, &y0, &belief.at(0.0), t0, in_window),
        };
        let fresh = !matches!(self.jacobian, Some((_, served)) if served < JACOBIAN_SERVES);
        if fresh {
            let jac = self.rate_jacobian(f, &y0, &belief.at(0.0), t0, in_window);
            self.jacobian = Some((jac, 0));
            self.w_inverse = None;
        }
        let jac = self
            .jacobian
            .map(|(j, _)| j)
            .unwrap_or_else(Jacobian::zeros);
        let w_inv = match self.w_inverse {
            Some((len, m)) if len == h => m,
            _ => {
                let w = SMatrix::<f64, ND, ND>::identity()
                    - jac.fixed_view::<ND, ND>(0, 0) * (GAMMA * h);
                let m = w.try_inverse().ok_or(CoreError::ToleranceNotMet {
                    time: t0,
                    step: h,
                    error: f64::INFINITY,
                    tolerance,
                })?;
                self.w_inverse = Some((h, m));
                m
            }
        };
        // W k = r: the stage states from W's inverse, the quadratures from their rows.
        let solve = |r: &State| -> State {
            let kd = w_inv * r.fixed_rows::<ND>(0);
            let kq = r.fixed_rows::<{ N - ND }>(ND)
                + jac.fixed_view::<{ N - ND }, ND>(ND, 0) * kd * (GAMMA * h);
            let mut k = State::zeros();
            k.fixed_rows_mut::<ND>(0).copy_from(&kd);
            k.fixed_rows_mut::<{ N - ND }>(ND).copy_from(&kq);
            k
        };
        let k1 = solve(&d0);
        let f2 = self.rate(f, &(y0 + k1 * h), &belief.at(h), at(h), in_window);
        let k2 = solve(&(f2 - k1 * 2.0));
        let mut y1 = y0 + (k1 * 1.5 + k2 * 0.5) * h;
        // Against the first-order solution y0 + h k1, unfiltered: Shampine's W^-1 filter
        // passed steps in the transients after an input change whose dense output then
        // missed P_r by 2.4e-4 at communication steps of 1e-5 s.
        let mut error = self.error_norm(&y0, &y1, &((k1 + k2) * (0.5 * h)));

        let saved = self.observer.checkpoint();
        let (w0, e0) = (measurements(f, &y0), self.observer.estimates());
        let r0 = self.observer.estimates_rate(&self.obs_gains, &w0);
        let mut d1 = State::zeros();
        if error <= 1.0 {
            d1 = self.rate(f, &y1, &belief.at(h), t1, in_window);
            if in_window {
                // The performance integrals by Simpson's rule over the step's dense output:
                // ROS2's own quadrature can fall by a little where the integrands are near
                // zero, and the measures must never fall.
                let mid = hermite(t0 + 0.5 * h, (t0, t1), (&y0, &y1), (&d0, &d1));
                let rate_mid = self.rate(f, &mid, &belief.at(0.5 * h), t0 + 0.5 * h, true);
                for k in ix::MET..N {
                    y1[k] = y0[k] + h / 6.0 * (d0[k] + 4.0 * rate_mid[k] + d1[k]);
                }
            }
            if let Err(e) = self.advance_observer(f, h, t1, &y0, &y1, Some((&d0, &d1))) {
                self.observer.restore(&saved);
                return Err(e);
            }
            if let Belief::Quadratic(..) = belief {
                // As in Dormand-Prince's step: the references' extrapolated v_r^u against
                // the observer's, through the converter loops.
                let off = (belief.at(h) - self.observer.v_ru).amax();
                let reach = (COUPLING_GAIN * h / self.current_loop_time_constant()).min(1.0);
                error = error.max(reach * off / tolerance);
            }
        }
        let stretched = h > 1.000001 * h_rung;
        if error > 1.0 {
            self.observer.restore(&saved);
            if rung == MIN_RUNG {
                return Err(CoreError::ToleranceNotMet {
                    time: t0,
                    step: h,
                    error,
                    tolerance,
                });
            }
            let tried = ((h / grid.h).log2().floor() as i32).clamp(MIN_RUNG, rung);
            let drop = ((-(0.9 * error.powf(-0.5)).log2()).ceil() as i32).max(1);
            self.rung = (tried - drop.max(i32::from(stretched))).max(MIN_RUNG);
            self.rejected = self.rejected.wrapping_add(1);
            // An old Jacobian may be what failed: the retry takes a fresh one.
            if !fresh {
                self.jacobian = None;
            }
            // Down where the explicit method's steps are, it is the cheaper one again.
            if self.rung < IMPLICIT_FLOOR {
                self.implicit = false;
            }
            return Ok(None);
        }
        if let Err(e) = self.check(&y1, t1) {
            self.observer.restore(&saved);
            return Err(e);
        }
        if let Some((_, served)) = &mut self.jacobian {
            *served += 1;
        }
        self.steps = self.steps.wrapping_add(1);
        let grown = error <= GROW_BELOW && h >= 0.999999 * h_rung && self.observer.is_frozen();
        self.rung = if grown && rung < COARSEST {
            rung + 1
        } else {
            rung
        };
        let w1 = measurements(f, &y1);
        let (mut s0, mut s1) = (d0, d1);
        for k in ix::MET..N {
            (s0[k], s1[k]) = monotone_slopes(y1[k] - y0[k], h, d0[k], d1[k]);
        }
        Ok(Some(Flight {
            t0,
            t1,
            y0,
            y1,
            d0: s0,
            d1: s1,
            e0,
            e1: self.observer.estimates(),
            r0,
            r1: self.observer.estimates_rate(&self.obs_gains, &w1),
            rate_end: match belief {
                Belief::Held(_) => Some((d1, in_window)),
                _ => None,
            },
        }))
    }

    /// The Jacobian of [`Hpfc::rate`] with respect to the first [`ND`] states, by forward
    /// differences (a stand-in until the exact one lands).
    pub(super) fn rate_jacobian(
        &self,
        f: &Frame,
        y: &State,
        v_ru: &Vector2<f64>,
        t: f64,
        in_window: bool,
    ) -> Jacobian {
        let base = self.rate(f, y, v_ru, t, in_window);
        let mut jac = Jacobian::zeros();
        for c in 0..ND {
            let d = 1.5e-8 * y[c].abs().max(1e-2);
            let mut yp = *y;
            yp[c] += d;
            let col = (self.rate(f, &yp, v_ru, t, in_window) - base) / d;
            jac.set_column(c, &col);
        }
        jac
    }
}

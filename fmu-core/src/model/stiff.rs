//! The average model's stiff stepping (`solver = 2`): the linearly implicit Rosenbrock-W
//! method ROS34PW2 with the Jacobian of the right-hand side, on the step ladder that
//! Dormand-Prince uses, with steps that pass communication points while the inputs stay
//! unchanged.
//!
//! ROS34PW2 (Rang and Angermann, BIT Numer. Math. 45, 2005) takes four stages with one
//! matrix `W = I - gamma h J`:
//!
//! ```text
//! W k_i = h f(y0 + sum_j a_ij k_j) + h J sum_j g_ij k_j,    y1 = y0 + sum_i b_i k_i
//! ```
//!
//! It is L-stable and stiffly accurate, so the converter loops' eigenvalues near -5.2e4 1/s,
//! the 3.3 kHz resonance and the observer's 1 us modes no longer bound the step, and it
//! keeps its third order for any `J` (a W-method): a Jacobian may serve several steps, and
//! the time dependence of the performance integrals needs no `f_t` term. Its embedded
//! second-order solution gives the error estimate.
//!
//! Once the observer's matrices have settled, its estimates (z_hat, theta_hat, v_r^u) are a
//! linear ODE driven by the plant; the stiff solver integrates them together with the plant
//! as one system, so the plant sees the observer's v_r^u of each stage instead of an
//! extrapolation (split across a 640 us step, the two kicked the line/capacitor resonance
//! at every step and held the decentralised model at rest to 0.6 ms steps).
//!
//! A step is taken with the inputs of its start. When its end lies beyond the master's
//! communication point, the instance reports the point from the step's dense output (the
//! Hermite cubic of the ends and their rates, for the plant and the observer's estimates)
//! and keeps the step ([`Flight`]); the next call continues from it if nothing changed, and
//! restarts from the interpolated state if an input or parameter did.

use super::average::{MIN_RUNG, ladder_step};
use super::*;
use crate::dual::Dual;
use crate::observer::Estimates;
use nalgebra::SMatrix;

/// The plant solver's states the stages solve for: plant, x_dc and the PI integrators.
/// The performance integrals feed back into nothing: W's rows for them are the identity's,
/// and Simpson's rule over the step's dense output gives their values.
pub(super) const ND: usize = ix::MET;
/// The observer's estimates.
pub(super) const NE: usize = 6;
/// The stage-solved states: the plant's ND, then the estimates.
pub(super) const NS: usize = ND + NE;
/// The quadratures.
const NQ: usize = N - ND;
/// The stiff system: the stage-solved states, then the quadratures.
pub(super) const NZ: usize = NS + NQ;
type Z = SVector<f64, NZ>;

/// The Jacobian of the stiff system's stage-solved rows with respect to its stage-solved
/// states (the quadratures' rows are not needed: Simpson's rule replaces the method's
/// quadrature, and their rates are zero outside the metric window).
pub(super) type Jacobian = SMatrix<f64, NS, NS>;

/// ROS34PW2 (Rang and Angermann 2005): four stages, order 3 for any W (a W-method),
/// embedded order 2, L-stable and stiffly accurate.
const STAGES: usize = 4;
const GAMMA: f64 = 4.358_665_215_084_59e-1;
const A: [[f64; 3]; STAGES] = [
    [0.0, 0.0, 0.0],
    [8.717_330_430_169_18e-1, 0.0, 0.0],
    [8.445_706_001_536_942e-1, -1.129_906_423_648_418_5e-1, 0.0],
    [0.0, 0.0, 1.0],
];
const G: [[f64; 3]; STAGES] = [
    [0.0, 0.0, 0.0],
    [-8.717_330_430_169_18e-1, 0.0, 0.0],
    [-9.033_805_701_304_408e-1, 5.418_067_238_809_533e-2, 0.0],
    [
        2.421_238_070_609_534_6e-1,
        -1.223_250_583_904_514_7,
        5.452_602_553_351_021e-1,
    ],
];
/// The stages' times: the row sums of A.
const C: [f64; STAGES] = [0.0, 8.717_330_430_169_18e-1, 7.315_799_577_888_524e-1, 1.0];
const B: [f64; STAGES] = [
    2.421_238_070_609_534_6e-1,
    -1.223_250_583_904_514_7,
    1.545_260_255_335_102,
    4.358_665_215_084_59e-1,
];
const B_EMBEDDED: [f64; STAGES] = [
    3.781_090_314_581_937e-1,
    -9.604_229_221_242_318e-2,
    0.5,
    2.179_332_607_542_295e-1,
];

/// One ROS34PW2 step of `z' = f(z)` from `z0` (rate `d0`) over `h`: the end and the error
/// estimate (the difference to the embedded second-order solution), or `None` if `solve`
/// (`W k = r` with `W = I - GAMMA h J`) found W singular. `rate(c, z)` is f at the stage
/// time `c h` into the step; `jac` couples the first `NS` of the `NZ` states (the rest are
/// quadratures, solved as they are by `solve`).
pub(super) fn ros34pw2<const NS: usize, const NZ: usize>(
    z0: &SVector<f64, NZ>,
    d0: &SVector<f64, NZ>,
    h: f64,
    jac: &SMatrix<f64, NS, NS>,
    rate: impl Fn(f64, &SVector<f64, NZ>) -> SVector<f64, NZ>,
    solve: impl Fn(&SVector<f64, NZ>) -> Option<SVector<f64, NZ>>,
) -> Option<(SVector<f64, NZ>, SVector<f64, NZ>)> {
    // The stages, k_i including h.
    let mut k = [SVector::<f64, NZ>::zeros(); STAGES];
    for i in 0..STAGES {
        let mut zi = *z0;
        let mut coupled = SVector::<f64, NS>::zeros();
        for j in 0..i {
            zi.axpy(A[i][j], &k[j], 1.0);
            coupled.axpy(G[i][j], &k[j].fixed_rows::<NS>(0), 1.0);
        }
        let fi = match i {
            0 => *d0,
            _ => rate(C[i], &zi),
        };
        let mut r = fi * h;
        r.fixed_rows_mut::<NS>(0).axpy(h, &(jac * coupled), 1.0);
        k[i] = solve(&r)?;
    }
    let mut z1 = *z0;
    let mut estimate = SVector::<f64, NZ>::zeros();
    for (i, ki) in k.iter().enumerate() {
        z1.axpy(B[i], ki, 1.0);
        estimate.axpy(B[i] - B_EMBEDDED[i], ki, 1.0);
    }
    Some((z1, estimate))
}

/// A full-length step with an error below this doubles the next one: the estimate is
/// O(h^3), so the doubled step's is expected near 0.8.
const GROW_BELOW: f64 = 0.1;

/// Accepted steps one Jacobian serves before it is evaluated afresh (a rejection
/// re-evaluates it at once).
const JACOBIAN_SERVES: u32 = 8;

/// The stiff solver's steps reach `solver_step 2^COARSEST` (0.33 s at the default 5 us).
const COARSEST: i32 = 16;

/// Accepted Dormand-Prince steps between two tries of an implicit step.
const PROBE_EVERY: u64 = 16;

/// The implicit solver hands back to the explicit one when its step falls below
/// `solver_step 2^IMPLICIT_FLOOR`.
const IMPLICIT_FLOOR: i32 = 2;

/// `W = I - gamma h J` for the step `h`, LU-factorised.
#[derive(Debug, Clone)]
pub(super) struct Factored {
    h: f64,
    lu: nalgebra::linalg::LU<f64, nalgebra::Const<NS>, nalgebra::Const<NS>>,
}

/// A cache: two instances are alike whatever their factorisations.
impl PartialEq for Factored {
    fn eq(&self, _: &Factored) -> bool {
        true
    }
}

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
}

/// The cubic Hermite basis at `t` in the step `(t0, t1)`: the weights of the values at
/// both ends, then of the rates.
fn hermite_weights(t: f64, (t0, t1): (f64, f64)) -> [f64; 4] {
    let h = t1 - t0;
    let s = (t - t0) / h;
    let r = 1.0 - s;
    [
        (1.0 + 2.0 * s) * r * r,
        s * s * (3.0 - 2.0 * s),
        s * r * r * h,
        -s * s * r * h,
    ]
}

/// `v(t)` on the Hermite cubic through `(t0, v0, d0)` and `(t1, v1, d1)`.
fn hermite<const M: usize>(
    t: f64,
    span: (f64, f64),
    (v0, v1): (&SVector<f64, M>, &SVector<f64, M>),
    (d0, d1): (&SVector<f64, M>, &SVector<f64, M>),
) -> SVector<f64, M> {
    let [a0, a1, b0, b1] = hermite_weights(t, span);
    SVector::from_fn(|k, _| v0[k] * a0 + v1[k] * a1 + d0[k] * b0 + d1[k] * b1)
}

impl Flight {
    fn state_at(&self, t: f64) -> State {
        let mut y = self.y0;
        let [a0, a1, b0, b1] = hermite_weights(t, (self.t0, self.t1));
        for k in 0..ix::MET {
            y[k] = self.y0[k] * a0 + self.y1[k] * a1 + self.d0[k] * b0 + self.d1[k] * b1;
        }
        // The quadratures as increments on the start (a0 + a1 = 1), within the step's range:
        // the sum of four rounded terms could fall by an ulp between two points.
        for k in ix::MET..N {
            let (q0, q1) = (self.y0[k], self.y1[k]);
            let rise = a1 * (q1 - q0) + b0 * self.d0[k] + b1 * self.d1[k];
            // max/min rather than clamp: a corrupted state may hold NaN here.
            y[k] = (q0 + rise).max(q0.min(q1)).min(q0.max(q1));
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
        match self.step_ros(f, stop)? {
            Some(flight) => self.take(flight, t_end),
            None => Ok(()),
        }
    }

    /// A Dormand-Prince step while the transient after a change sets the step by accuracy;
    /// every [`PROBE_EVERY`] steps, once the observer has settled, an implicit step of the same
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
        // scenario 1's second segment for all of its 0.2 s with ROS2, and gains nothing with
        // ROS34PW2 (1,426 steps at the same length, 1,607 two rungs up).
        let rung = self.rung;
        let bound = grid.next_breakpoint(self.time, grid.horizon(), &window);
        match self.step_ros(f, bound)? {
            Some(flight) => {
                self.implicit = true;
                self.take(flight, t_end)
            }
            None => {
                self.rung = rung;
                Ok(())
            }
        }
    }

    /// Goes on from an accepted step: to its end, or to `t_end` inside it, keeping it.
    fn take(&mut self, flight: Flight, t_end: f64) -> Result<(), CoreError> {
        let grid = Grid {
            h: self.params.solver_step,
        };
        if flight.t1 > t_end + grid.tolerance() {
            self.land(&flight, t_end)?;
            self.flight = Some(flight);
        } else {
            self.finish(&flight);
        }
        Ok(())
    }

    /// Moves to the end of a step.
    fn finish(&mut self, flight: &Flight) {
        self.y = flight.y1;
        self.observer.set_estimates(&flight.e1);
        self.time = flight.t1;
        self.rate_now = None;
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

    /// The stiff system's state: the plant's stage-solved states, the observer's estimates,
    /// the quadratures.
    pub(super) fn stiff_state<T: Real>(y: &SVector<T, N>, e: &SVector<T, NE>) -> SVector<T, NZ> {
        let mut z = SVector::<T, NZ>::zeros();
        z.fixed_rows_mut::<ND>(0).copy_from(&y.fixed_rows::<ND>(0));
        z.fixed_rows_mut::<NE>(ND).copy_from(e);
        z.fixed_rows_mut::<NQ>(NS)
            .copy_from(&y.fixed_rows::<NQ>(ND));
        z
    }

    /// The plant solver's states and the estimates of a stiff state.
    pub(super) fn split<T: Real>(z: &SVector<T, NZ>) -> (SVector<T, N>, SVector<T, NE>) {
        let mut y = SVector::<T, N>::zeros();
        y.fixed_rows_mut::<ND>(0).copy_from(&z.fixed_rows::<ND>(0));
        y.fixed_rows_mut::<NQ>(ND)
            .copy_from(&z.fixed_rows::<NQ>(NS));
        (y, z.fixed_rows::<NE>(ND).into())
    }

    /// The right-hand side of the plant and the observer's estimates together: the
    /// references use the v_r^u of `z` (decentralised) or the measured v_r.
    pub(super) fn stiff_rate<T: Real>(
        &self,
        f: &Frame<T>,
        z: &SVector<T, NZ>,
        t: f64,
        in_window: bool,
    ) -> SVector<T, NZ> {
        let (y, e) = Self::split(z);
        let p = &self.params;
        // Without the filter v_r^u is theta_hat.
        let filtered = match p.tau_f > 0.0 {
            true => Vector2::new(e[4], e[5]),
            false => Vector2::new(e[2], e[3]),
        };
        let v_ru = self.v_ru_with(f, &filtered);
        let dy = self.rate(f, &y, &v_ru, t, in_window);
        let mut de = self
            .observer
            .estimates_rate_at(&self.obs_gains, &e, &measurements(f, &y));
        if p.tau_f == 0.0 {
            // Without the filter v_r^u is theta_hat: the same ODE from the same value.
            de[4] = de[2];
            de[5] = de[3];
        }
        Self::stiff_state(&dy, &de)
    }

    /// The error estimate against the tolerance: the plant's as Dormand-Prince weighs it,
    /// the estimates' relative to max(|e|, 1).
    fn stiff_error(&self, z0: &Z, z1: &Z, est: &Z) -> f64 {
        let ((y0, e0), (y1, e1), (dy, de)) = (Self::split(z0), Self::split(z1), Self::split(est));
        let plant = self.error_norm(&y0, &y1, &dy);
        let estimates = (0..NE)
            .map(|k| de[k].abs() / e0[k].abs().max(e1[k].abs()).max(1.0))
            .fold(0.0, f64::max)
            / self.params.solver_tolerance;
        // A NaN must not pass.
        if plant.is_nan() || estimates.is_nan() {
            f64::NAN
        } else {
            plant.max(estimates)
        }
    }

    /// One attempt of a ROS34PW2 step towards `stop` on the ladder `solver_step 2^rung`;
    /// the accepted step, or `None` when the error control rejected it (the rung is
    /// lowered). At the lowest rung a rejection is an error. The observer's estimates are
    /// left at the step's end.
    fn step_ros(&mut self, f: &Frame, stop: f64) -> Result<Option<Flight>, CoreError> {
        let grid = Grid {
            h: self.params.solver_step,
        };
        let t0 = self.time;
        let rung = self.rung.clamp(MIN_RUNG, COARSEST);
        let (h_rung, t1) = ladder_step(&grid, rung, t0, stop);
        let h = t1 - t0;
        let in_window = self.in_window(t0, t1);
        let at = |s: f64| if s == h { t1 } else { t0 + s };
        let z0 = Self::stiff_state(&self.y, &self.observer.estimates());
        let d0 = self.stiff_rate(f, &z0, t0, in_window);
        let fresh = !matches!(self.jacobian, Some((_, served)) if served < JACOBIAN_SERVES);
        if fresh {
            let jac = self.stiff_jacobian(f, &z0, t0, in_window);
            self.jacobian = Some((jac, 0));
            self.w_factors = None;
        }
        let jac = self
            .jacobian
            .map(|(j, _)| j)
            .unwrap_or_else(Jacobian::zeros);
        if !matches!(&self.w_factors, Some(w) if w.h == h) {
            let w = SMatrix::<f64, NS, NS>::identity() - jac * (GAMMA * h);
            self.w_factors = Some(Factored { h, lu: w.lu() });
        }
        let Some(w) = &self.w_factors else {
            unreachable!("factorised just above")
        };
        // W k = r: the stage-solved states from W's factors, the quadratures as they are
        // (None: W is singular).
        let solve = |r: &Z| -> Option<Z> {
            let ks = w.lu.solve(&r.fixed_rows::<NS>(0).into_owned())?;
            let mut k = *r;
            k.fixed_rows_mut::<NS>(0).copy_from(&ks);
            Some(k)
        };
        let stages = ros34pw2(
            &z0,
            &d0,
            h,
            &jac,
            |c, z| self.stiff_rate(f, z, at(c * h), in_window),
            solve,
        );
        // A singular W counts as a failed step (NaN).
        let (mut z1, error) = match stages {
            Some((z1, estimate)) => (z1, self.stiff_error(&z0, &z1, &estimate)),
            None => (z0, f64::NAN),
        };
        let stretched = h > 1.000001 * h_rung;
        if error > 1.0 || error.is_nan() {
            self.rejected = self.rejected.wrapping_add(1);
            if rung == MIN_RUNG || error.is_nan() {
                // Where even the shortest implicit step fails (the kinks of sig^alpha and
                // the limits under inputs that change at every call), the explicit method
                // takes over; it reports the error if it fails too.
                self.implicit = false;
                return Ok(None);
            }
            let tried = ((h / grid.h).log2().floor() as i32).clamp(MIN_RUNG, rung);
            let drop = ((-(0.9 * error.powf(-1.0 / 3.0)).log2()).ceil() as i32).max(1);
            self.rung = (tried - drop.max(i32::from(stretched))).max(MIN_RUNG);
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
        let mut d1 = self.stiff_rate(f, &z1, t1, in_window);
        if in_window {
            // The performance integrals by Simpson's rule over the step's dense output:
            // the method's own quadrature can fall by a little where the integrands are
            // near zero, and the measures must never fall.
            let mid = hermite(t0 + 0.5 * h, (t0, t1), (&z0, &z1), (&d0, &d1));
            let rate_mid = self.stiff_rate(f, &mid, t0 + 0.5 * h, true);
            for q in NS..NZ {
                z1[q] = z0[q] + h / 6.0 * (d0[q] + 4.0 * rate_mid[q] + d1[q]);
            }
            d1 = self.stiff_rate(f, &z1, t1, in_window);
        }
        let (y1, e1) = Self::split(&z1);
        self.check(&y1, t1)?;
        if let Some(k) = (0..NE).find(|&k| !e1[k].is_finite() || e1[k].abs() > DIVERGENCE_LIMIT) {
            return Err(CoreError::Diverged {
                variable: "vr_hat",
                value: e1[k],
                time: t1,
            });
        }
        self.observer.set_estimates(&e1);
        if let Some((_, served)) = &mut self.jacobian {
            *served += 1;
        }
        self.steps = self.steps.wrapping_add(1);
        let grown = error <= GROW_BELOW && h >= 0.999999 * h_rung;
        self.rung = if grown && rung < COARSEST {
            rung + 1
        } else {
            rung
        };
        let ((y0, e0), (dy0, de0), (dy1, de1)) =
            (Self::split(&z0), Self::split(&d0), Self::split(&d1));
        let (mut s0, mut s1) = (dy0, dy1);
        for k in ix::MET..N {
            (s0[k], s1[k]) = monotone_slopes(y1[k] - y0[k], h, dy0[k], dy1[k]);
        }
        Ok(Some(Flight {
            t0,
            t1,
            y0,
            y1,
            d0: s0,
            d1: s1,
            e0,
            e1,
            r0: de0,
            r1: de1,
        }))
    }

    /// The Jacobian of [`Hpfc::stiff_rate`] with respect to the stage-solved states: one
    /// pass of it over dual numbers with a direction for each ([`crate::dual`]), exact.
    pub(super) fn stiff_jacobian(&self, f: &Frame, z: &Z, t: f64, in_window: bool) -> Jacobian {
        type D = Dual<NS>;
        let zd = SVector::<D, NZ>::from_fn(|k, _| match k < NS {
            true => D::variable(z[k], k),
            false => D::constant(z[k]),
        });
        let r = self.stiff_rate(&f.lift(), &zd, t, in_window);
        Jacobian::from_fn(|i, j| r[i].eps[j])
    }
}

/// ROS34PW2's tableau against the order conditions of a W-method (order 3 for any J,
/// embedded order 2), and the step itself against its order at fixed steps. An independent
/// check changed G[2][0] in its fourth digit: error control hid it from every result test.
#[cfg(test)]
mod tableau_tests {
    use super::*;

    /// The conditions, from expanding `W k_i = h f(y0 + sum a_ij k_j) + h T sum g_ij k_j`
    /// with `T` independent of f' (so every term with a T vanishes for the exact solution).
    /// `a_i` and `g_i` are the row sums of A and of G with GAMMA on its diagonal.
    fn conditions(b: &[f64; STAGES], order: usize) -> Vec<(&'static str, f64, f64)> {
        let a: Vec<f64> = (0..STAGES).map(|i| A[i].iter().sum()).collect();
        let g: Vec<f64> = (0..STAGES)
            .map(|i| G[i].iter().sum::<f64>() + GAMMA)
            .collect();
        let gam = |i: usize, j: usize| if i == j { GAMMA } else { G[i][j] };
        let sum = |f: &dyn Fn(usize) -> f64| (0..STAGES).map(|i| b[i] * f(i)).sum::<f64>();
        let mut c = vec![
            ("sum b = 1", sum(&|_| 1.0), 1.0),
            ("sum b a = 1/2", sum(&|i| a[i]), 0.5),
            ("sum b g = 0", sum(&|i| g[i]), 0.0),
        ];
        if order >= 3 {
            c.extend([
                ("sum b a^2 = 1/3", sum(&|i| a[i] * a[i]), 1.0 / 3.0),
                (
                    "sum b A a = 1/6",
                    sum(&|i| (0..i).map(|j| A[i][j] * a[j]).sum()),
                    1.0 / 6.0,
                ),
                (
                    "sum b A g = 0",
                    sum(&|i| (0..i).map(|j| A[i][j] * g[j]).sum()),
                    0.0,
                ),
                (
                    "sum b G a = 0",
                    sum(&|i| (0..=i).map(|j| gam(i, j) * a[j]).sum()),
                    0.0,
                ),
                (
                    "sum b G g = 0",
                    sum(&|i| (0..=i).map(|j| gam(i, j) * g[j]).sum()),
                    0.0,
                ),
            ]);
        }
        c
    }

    #[test]
    fn the_tableau_meets_the_order_conditions_of_a_third_order_w_method() {
        for (what, got, want) in conditions(&B, 3) {
            assert!((got - want).abs() < 1e-14, "{what}: {got:e}");
        }
        for (what, got, want) in conditions(&B_EMBEDDED, 2) {
            assert!((got - want).abs() < 1e-14, "embedded {what}: {got:e}");
        }
        // Not third order itself, or its estimate would be no estimate.
        let third = conditions(&B_EMBEDDED, 3);
        assert!(third.iter().any(|(_, got, want)| (got - want).abs() > 1e-3));
        for i in 0..STAGES {
            let row: f64 = A[i].iter().sum();
            assert!((C[i] - row).abs() < 1e-15, "C[{i}] is not A's row sum");
        }
        // Stiffly accurate: the last stage is the solution.
        for j in 0..3 {
            assert!(
                (A[3][j] + G[3][j] - B[j]).abs() < 1e-15,
                "b_{j} is not a_4j + g_4j"
            );
        }
        assert!((B[3] - GAMMA).abs() < 1e-16);
    }

    /// The step at fixed steps on a stiff, nonlinear, non-autonomous-free problem (van der
    /// Pol, mu = 5): halving h divides the error at t = 0.5 by about 8, with the exact J and
    /// with a J 20 % off (a W-method keeps its order for any J), and the embedded estimate
    /// of one step falls as h^3 (its local error).
    #[test]
    fn the_step_is_third_order_for_any_jacobian() {
        const MU: f64 = 5.0;
        type V = SVector<f64, 2>;
        let f = |y: &V| V::new(y[1], MU * (1.0 - y[0] * y[0]) * y[1] - y[0]);
        let jac = |y: &V| {
            SMatrix::<f64, 2, 2>::new(
                0.0,
                1.0,
                -2.0 * MU * y[0] * y[1] - 1.0,
                MU * (1.0 - y[0] * y[0]),
            )
        };
        let run = |n: usize, off: f64| {
            let h = 0.5 / n as f64;
            let mut y = V::new(2.0, 0.0);
            let mut first_estimate = 0.0;
            for k in 0..n {
                let j = jac(&y) * (1.0 + off);
                let lu = (SMatrix::<f64, 2, 2>::identity() - j * (GAMMA * h)).lu();
                let (y1, est) = ros34pw2(&y, &f(&y), h, &j, |_, z| f(z), |r| lu.solve(r)).unwrap();
                if k == 0 {
                    first_estimate = est.amax();
                }
                y = y1;
            }
            (y, first_estimate)
        };
        // The reference: the same method at 1/8 of the finest step, 3rd order: 500x closer.
        let (exact, _) = run(1280, 0.0);
        for off in [0.0, 0.2] {
            let (y1, l1) = run(40, off);
            let (y2, l2) = run(80, off);
            let (y3, _) = run(160, off);
            let (e1, e2, e3) = (
                (y1 - exact).amax(),
                (y2 - exact).amax(),
                (y3 - exact).amax(),
            );
            let (r1, r2) = (e1 / e2, e2 / e3);
            assert!(
                r1 > 6.5 && r2 > 6.5,
                "J off by {off}: error ratios {r1} {r2}"
            );
            let local = l1 / l2;
            assert!(local > 6.0, "J off by {off}: estimate ratio {local}");
        }
    }
}

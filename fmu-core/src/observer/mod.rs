//! The adaptive observer of the decentralised mode (docs/model.md section 6, paper Eqs. 29-31) and
//! the low-pass filter on its estimate.
//!
//! It estimates theta = v_r from the local line current z = i and node voltage v_2. Its 2x2
//! matrices (S_x, Lambda, S_theta) obey ODEs that do not depend on the measurements, so they
//! settle to a fixed point within tens of microseconds at the paper's gains. Until then the
//! whole observer is integrated with classical RK4 sub-steps sized to its stiffness. Once
//! the matrices stop moving (relative change per step below 1e-12, near round-off) they are
//! frozen, and the remaining observer (z_hat, theta_hat, filter) is linear time-invariant: it
//! is then advanced exactly by a matrix exponential, with the measurements taken as linear over
//! the step (first-order hold). Its ~1 us time constants therefore cost nothing in accuracy or
//! step size.

use crate::dual::Real;
use crate::facts::{ErrorScale, StateFact};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
use serde::{Deserialize, Serialize};

mod equations;

pub use equations::ObserverGains;
pub(crate) use equations::packed_rate;
use equations::{estimate_rates, gains, matrix_rates};

/// Observer block states in the frozen phase: z_hat (2), theta_hat (2), filtered v_r^u (2).
const NO: usize = 6;
/// Measurements: z = i (2), v_2 (2).
pub(crate) const NW: usize = 4;
/// The frozen observer and the measurements with their first three derivatives.
const NAUG: usize = NO + 4 * NW;

type Meas = SVector<f64, NW>;

/// The measurements over one step as a cubic `w(s) = w0 + d0 s + c2 s^2 + c3 s^3`: the
/// Hermite interpolant of their values and rates at both ends, or the line between the
/// values when the rates are not known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hold {
    w0: Meas,
    d0: Meas,
    c2: Meas,
    c3: Meas,
}

impl Hold {
    /// The line from `w0` to `w1` over `h`.
    pub fn linear(w0: &Meas, w1: &Meas, h: f64) -> Hold {
        Hold {
            w0: *w0,
            d0: (w1 - w0) / h,
            c2: Meas::zeros(),
            c3: Meas::zeros(),
        }
    }

    /// The cubic through `w0`, `w1` with rates `d0`, `d1` at the ends of a step of `h`.
    pub fn hermite(w0: &Meas, w1: &Meas, d0: &Meas, d1: &Meas, h: f64) -> Hold {
        let slope = (w1 - w0) / h;
        Hold {
            w0: *w0,
            d0: *d0,
            c2: (slope * 3.0 - d0 * 2.0 - d1) / h,
            c3: (d0 + d1 - slope * 2.0) / (h * h),
        }
    }

    /// The measurements `s` into the step.
    pub fn at(&self, s: f64) -> Meas {
        self.w0 + (self.d0 + (self.c2 + self.c3 * s) * s) * s
    }

    /// The measurements and their first three derivatives `s` into the step, stacked.
    fn derivatives(&self, s: f64) -> SVector<f64, { 4 * NW }> {
        let mut d = SVector::<f64, { 4 * NW }>::zeros();
        for k in 0..NW {
            let (d0, c2, c3) = (self.d0[k], self.c2[k], self.c3[k]);
            d[k] = self.w0[k] + (d0 + (c2 + c3 * s) * s) * s;
            d[NW + k] = d0 + (2.0 * c2 + 3.0 * c3 * s) * s;
            d[2 * NW + k] = 2.0 * c2 + 6.0 * c3 * s;
            d[3 * NW + k] = 6.0 * c3;
        }
        d
    }
}

/// Exact one-step map of the frozen observer over `h` for cubic measurements whose value and
/// first three derivatives at the start are `w_0 ... w_3`: `o1 = phi o0 + sum_j gamma_j w_j`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Propagator {
    h: f64,
    phi: SMatrix<f64, NO, NO>,
    /// gamma_0 ... gamma_3 side by side.
    gamma: SMatrix<f64, NO, { 4 * NW }>,
}

/// Observer state. Plain data: cloning it saves it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveObserver {
    pub s_x: Matrix2<f64>,
    pub lambda: Matrix2<f64>,
    pub s_th: Matrix2<f64>,
    pub z_hat: Vector2<f64>,
    pub theta_hat: Vector2<f64>,
    /// The filtered estimate v_r^u that the reference calculator uses.
    pub v_ru: Vector2<f64>,
    frozen: bool,
    /// Propagators for the steps `base 2^k` of the solver's ladder, and for the most recent
    /// step of another length.
    ladder: [Option<Propagator>; LADDER],
    partial: Option<Propagator>,
}

#[cfg(test)]
thread_local! {
    /// How many propagators (matrix exponentials) this thread has computed.
    pub(crate) static EXPONENTIALS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// The longest sliver `|F| dt` by which a cached remainder's propagator may fall short of
/// (or overshoot) the remainder asked for; an RK4 step of the frozen observer makes it up.
const SLIVER: f64 = 1e-2;

/// Largest norm of `F h` whose exponential is taken (2^40: 40 squarings).
const MAX_EXP_NORM: f64 = 1.1e12;

/// The solver's steps are `solver_step 2^k` for k from `-FINER` to `COARSER`; the
/// observer keeps a propagator for each of them.
pub const FINER: i32 = 4;
pub const COARSER: i32 = 6;
const LADDER: usize = (FINER + COARSER + 1) as usize;
/// The estimates that move once the matrices have settled: z_hat, theta_hat, v_r^u.
pub type Estimates = SVector<f64, NO>;

/// A copy of the observer's states, to undo a failed step.
#[derive(Debug, Clone, Copy)]
pub struct Checkpoint {
    packed: Packed,
    frozen: bool,
}

/// Number of observer states when it is integrated as one ODE.
pub const N_OBSERVER: usize = 18;

/// RK4 sub-steps one [`AdaptiveObserver::advance`] may take before the observer counts as
/// too stiff to integrate (the defaults take about ten).
pub const MAX_SUBSTEPS: f64 = 1e5;

/// Full observer state, packed: S_x, Lambda, S_th (column-major), z_hat, theta_hat, v_r^u.
pub type Packed = SVector<f64, N_OBSERVER>;

/// Where theta_hat and v_r^u start in [`Packed`].
pub const PACKED_THETA_HAT: usize = 14;
/// Where the estimates (z_hat, theta_hat, v_r^u: [`Estimates`]) start in [`Packed`].
pub const PACKED_ESTIMATES: usize = 12;
pub const PACKED_V_RU: usize = 16;

const fn matrix(name: &'static str, description: &'static str, nominal: f64) -> StateFact {
    StateFact {
        name,
        unit: "1",
        rate_unit: "1/s",
        description,
        scale: ErrorScale::Unweighed,
        nominal,
        bound: None,
    }
}

const fn estimate(name: &'static str, description: &'static str) -> StateFact {
    StateFact {
        name,
        unit: "pu",
        rate_unit: "pu/s",
        description,
        scale: ErrorScale::Magnitude,
        nominal: 1.0,
        bound: Some(crate::facts::DIVERGENCE_LIMIT),
    }
}

/// The packed observer states: the matrices are integrated by RK4 sub-steps sized to their
/// stiffness (no error control), the estimates by the plant's solver or exactly.
pub const PACKED_STATES: [StateFact; N_OBSERVER] = [
    matrix("S_x11", "observer matrix S_x, entry 11", 1e-4),
    matrix("S_x21", "observer matrix S_x, entry 21", 1e-4),
    matrix("S_x12", "observer matrix S_x, entry 12", 1e-4),
    matrix("S_x22", "observer matrix S_x, entry 22", 1e-4),
    matrix("Lambda11", "observer matrix Lambda, entry 11", 1e-3),
    matrix("Lambda21", "observer matrix Lambda, entry 21", 1e-3),
    matrix("Lambda12", "observer matrix Lambda, entry 12", 1e-3),
    matrix("Lambda22", "observer matrix Lambda, entry 22", 1e-3),
    matrix("S_th11", "observer matrix S_theta, entry 11", 1e-10),
    matrix("S_th21", "observer matrix S_theta, entry 21", 1e-10),
    matrix("S_th12", "observer matrix S_theta, entry 12", 1e-10),
    matrix("S_th22", "observer matrix S_theta, entry 22", 1e-10),
    estimate("z_hat_d", "observer estimate of the line current, d"),
    estimate("z_hat_q", "observer estimate of the line current, q"),
    estimate("theta_hat_d", "observer estimate of v_r, d"),
    estimate("theta_hat_q", "observer estimate of v_r, q"),
    estimate("vr_u_d", "filtered estimate v_r^u, d"),
    estimate("vr_u_q", "filtered estimate v_r^u, q"),
];

/// Names of the packed observer states.
pub const PACKED_NAMES: [&str; N_OBSERVER] = crate::facts::names(&PACKED_STATES);

impl AdaptiveObserver {
    /// Initial state of Table 3: identity matrices, z_hat = z(0), theta_hat = (V_nom, 0).
    pub fn new(z0: Vector2<f64>, theta0: Vector2<f64>) -> AdaptiveObserver {
        AdaptiveObserver {
            s_x: Matrix2::identity(),
            lambda: Matrix2::identity(),
            s_th: Matrix2::identity(),
            z_hat: z0,
            theta_hat: theta0,
            v_ru: theta0,
            frozen: false,
            ladder: [None; LADDER],
            partial: None,
        }
    }

    /// What [`AdaptiveObserver::restore`] needs to undo a step: the states, not the cached
    /// propagators (they depend only on the gains and the step).
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            packed: self.pack(),
            frozen: self.frozen,
        }
    }

    /// Returns to a [`AdaptiveObserver::checkpoint`].
    pub fn restore(&mut self, c: &Checkpoint) {
        self.unpack(&c.packed);
        self.frozen = c.frozen;
    }

    /// The whole observer state as one vector.
    pub fn packed(&self) -> Packed {
        self.pack()
    }

    /// Takes the whole observer state from an external integrator (Model Exchange). The
    /// matrices are then no longer known to have settled.
    pub fn set_packed(&mut self, p: &Packed) {
        self.unpack(p);
        self.frozen = false;
        self.invalidate();
    }

    /// Refuses a packed state whose S_x or S_theta the gains cannot invert: Eqs. 29-31
    /// divide by them, and only positive m keeps them positive definite on their own.
    pub fn check_packed(p: &Packed) -> Result<(), String> {
        for (name, at) in [("S_x", 0), ("S_th", 8)] {
            let m = Matrix2::from_column_slice(&p.as_slice()[at..at + 4]);
            let invertible = m
                .try_inverse()
                .is_some_and(|inv| inv.iter().all(|v| v.is_finite()));
            if !invertible {
                return Err(format!(
                    "{name} = [[{:e}, {:e}], [{:e}, {:e}]] is singular, and the observer gains invert it",
                    m[(0, 0)],
                    m[(0, 1)],
                    m[(1, 0)],
                    m[(1, 1)]
                ));
            }
        }
        Ok(())
    }

    /// z_hat, theta_hat and v_r^u, stacked.
    pub fn estimates(&self) -> Estimates {
        let mut e = Estimates::zeros();
        e.fixed_rows_mut::<2>(0).copy_from(&self.z_hat);
        e.fixed_rows_mut::<2>(2).copy_from(&self.theta_hat);
        e.fixed_rows_mut::<2>(4).copy_from(&self.v_ru);
        e
    }

    /// Sets z_hat, theta_hat and v_r^u, keeping the matrices and the propagators (a point
    /// inside a step of the frozen observer, from its dense output).
    pub fn set_estimates(&mut self, e: &Estimates) {
        self.z_hat = e.fixed_rows::<2>(0).into();
        self.theta_hat = e.fixed_rows::<2>(2).into();
        self.v_ru = e.fixed_rows::<2>(4).into();
    }

    /// Time derivative of the estimates `e` with this observer's matrices, for measurements
    /// `w` (the frozen observer as part of a larger ODE).
    pub fn estimates_rate_at<T: Real>(
        &self,
        g: &ObserverGains,
        e: &SVector<T, NO>,
        w: &SVector<T, NW>,
    ) -> SVector<T, NO> {
        // The matrices are this observer's, constants: their gains once, in f64.
        let (k1, k2) = self.gains(g);
        estimate_rates(g, &k1.map(T::from), &k2.map(T::from), e, w)
    }

    /// Typical magnitudes of the packed states, for a variable-step solver's error control:
    /// at the paper's gains S_x settles near 1e-4 I, Lambda near 1e-3 I, S_theta near 1e-10 I.
    pub fn nominals() -> Packed {
        Packed::from_fn(|k, _| PACKED_STATES[k].nominal)
    }

    /// Whether the gain matrices have reached their fixed point.
    pub fn is_frozen(&self) -> bool {
        self.frozen
    }

    /// Whether a step that is no multiple of the ladder's base left its own propagator.
    #[cfg(test)]
    pub(crate) fn holds_an_off_ladder_propagator(&self) -> bool {
        self.partial.is_some()
    }

    /// Forgets cached propagators (after the gains changed).
    pub fn invalidate(&mut self) {
        self.ladder = [None; LADDER];
        self.partial = None;
    }

    /// The filter's rate at the start of a step, for the reference calculator's prediction.
    pub fn v_ru_rate(&self, g: &ObserverGains) -> Vector2<f64> {
        if g.tau_f > 0.0 {
            (self.theta_hat - self.v_ru) / g.tau_f
        } else {
            Vector2::zeros()
        }
    }

    /// The filter's second derivative at the start of a step, from the estimate's rate
    /// `theta_hat' = K2 (z - z_hat)` with the measured line current `z`.
    pub fn v_ru_accel(&self, g: &ObserverGains, z: &Vector2<f64>) -> Vector2<f64> {
        if g.tau_f > 0.0 {
            let (_, k2) = self.gains(g);
            (k2 * (z - self.z_hat) - self.v_ru_rate(g)) / g.tau_f
        } else {
            Vector2::zeros()
        }
    }

    /// Advances by `h` with the measurements `w = [i_d, i_q, v_2d, v_2q]` following `hold`. `solver_step` is the solver's regular step: the
    /// propagators of steps `solver_step 2^k` are kept, and the matrices count as settled
    /// when they would not move over one. `t_end` is the absolute time the step ends at:
    /// `h`, a difference of two such times, is only known to a few ulp of it. An observer
    /// too stiff to integrate in [`MAX_SUBSTEPS`] sub-steps is an error carrying the
    /// stiffness; the observer is then left part-way.
    pub fn advance(
        &mut self,
        g: &ObserverGains,
        h: f64,
        t_end: f64,
        solver_step: f64,
        hold: &Hold,
    ) -> Result<(), f64> {
        if self.frozen {
            let slack = 4.0 * f64::EPSILON * t_end.abs();
            self.advance_frozen(g, h, solver_step * (-FINER as f64).exp2(), slack, hold)?;
        } else {
            self.advance_rk4(g, h, hold)?;
            self.frozen = self.matrices_settled(g, solver_step);
        }
        if g.tau_f == 0.0 {
            self.v_ru = self.theta_hat;
        }
        Ok(())
    }

    fn matrices_settled(&self, g: &ObserverGains, h: f64) -> bool {
        let (dsx, dl, dst) = matrix_rates(g, &self.s_x, &self.lambda, &self.s_th);
        let tiny = |d: &Matrix2<f64>, m: &Matrix2<f64>| d.norm() * h <= 1e-12 * m.norm();
        tiny(&dsx, &self.s_x) && tiny(&dl, &self.lambda) && tiny(&dst, &self.s_th)
    }

    fn pack(&self) -> Packed {
        let mut p = Packed::zeros();
        p.fixed_rows_mut::<4>(0)
            .copy_from_slice(self.s_x.as_slice());
        p.fixed_rows_mut::<4>(4)
            .copy_from_slice(self.lambda.as_slice());
        p.fixed_rows_mut::<4>(8)
            .copy_from_slice(self.s_th.as_slice());
        p.fixed_rows_mut::<2>(12).copy_from(&self.z_hat);
        p.fixed_rows_mut::<2>(14).copy_from(&self.theta_hat);
        p.fixed_rows_mut::<2>(16).copy_from(&self.v_ru);
        p
    }

    fn unpack(&mut self, p: &Packed) {
        self.s_x = Matrix2::from_column_slice(&p.as_slice()[0..4]);
        self.lambda = Matrix2::from_column_slice(&p.as_slice()[4..8]);
        self.s_th = Matrix2::from_column_slice(&p.as_slice()[8..12]);
        self.z_hat = p.fixed_rows::<2>(12).into();
        self.theta_hat = p.fixed_rows::<2>(14).into();
        self.v_ru = p.fixed_rows::<2>(16).into();
    }

    /// Stiffness estimate of the full observer, to size the RK4 sub-steps (h lambda <= 1).
    fn stiffness(&self, g: &ObserverGains) -> f64 {
        let sx_inv = self.s_x.try_inverse().map_or(f64::INFINITY, |m| m.norm());
        let sth_inv = self.s_th.try_inverse().map_or(f64::INFINITY, |m| m.norm());
        let lam = self.lambda.norm();
        let filt = if g.tau_f > 0.0 { 1.0 / g.tau_f } else { 0.0 };
        g.az.norm()
            + g.rho_x
            + g.rho_th
            + g.m * (sx_inv + lam * lam * sth_inv)
            + (g.m * sth_inv * lam * g.inv_l).sqrt()
            + filt
    }

    fn advance_rk4(&mut self, g: &ObserverGains, h: f64, hold: &Hold) -> Result<(), f64> {
        let mut done = 0.0;
        let mut substeps = 0.0;
        while done < h {
            let stiffness = self.stiffness(g);
            let dt = (1.0 / stiffness).min(h - done);
            // Huge gains, a tiny filter constant or a singular S make dt vanish: without
            // this bound the loop would never end.
            substeps += 1.0;
            if dt.is_nan() || dt <= 0.0 || substeps + (h - done - dt) / dt > MAX_SUBSTEPS {
                return Err(stiffness);
            }
            let s0 = done;
            let f = |s: f64, p: &Packed| packed_rate(g, p, &hold.at(s0 + s));
            let p = crate::solver::rk4_step_t(&f, &self.pack(), dt);
            self.unpack(&p);
            done = if h - done - dt <= 1e-12 * h {
                h
            } else {
                done + dt
            };
        }
        Ok(())
    }

    /// `slack`: how far `h` may be from its true length by the rounding of the times it was
    /// computed from.
    fn advance_frozen(
        &mut self,
        g: &ObserverGains,
        h: f64,
        base: f64,
        slack: f64,
        hold: &Hold,
    ) -> Result<(), f64> {
        // The step is cut into pieces base 2^k (the binary digits of h / base, longest
        // first), plus a remainder if h is not a multiple of base. Each piece starts from the
        // hold's value and derivatives at its start, so the composition is still exact, and only the
        // ladder's few propagators are ever computed. Grid steps k h - (k-1) h differ from a
        // multiple of base by rounding that grows with k: that is no remainder. Late in a run
        // on a fine grid that rounding outgrows 1e-9 of the step (at t / h = 5e7 it is 1e-8
        // of it); taken for a remainder, it would cost a fresh matrix exponential every step.
        let units = h / base;
        let off = (units - units.round()).abs() * base;
        let multiple = off <= (1e-9 * h.max(base)).max(slack);
        let whole = if multiple {
            units.round()
        } else {
            units.floor()
        };
        let mut o = SVector::<f64, NO>::zeros();
        o.fixed_rows_mut::<2>(0).copy_from(&self.z_hat);
        o.fixed_rows_mut::<2>(2).copy_from(&self.theta_hat);
        o.fixed_rows_mut::<2>(4).copy_from(&self.v_ru);
        let mut done = 0.0;
        let mut apply = |o: &mut SVector<f64, NO>, p: &Propagator| {
            *o = p.phi * *o + p.gamma * hold.derivatives(done);
            done += p.h;
        };
        let mut left = whole as u64;
        let top = (LADDER - 1) as u32;
        while left > 0 {
            let k = (63 - left.leading_zeros()).min(top);
            let prop = self.rung(g, base, k as usize)?;
            apply(&mut o, &prop);
            left -= 1u64 << k;
        }
        let rest = h - whole * base;
        if !multiple && rest > 0.0 {
            // A master's clock makes the remainders of equal steps differ by a few ulp of t
            // (1e-15 s at t = 0.5 s), more than `slack`. The cached remainder's propagator
            // then serves a remainder that long give or take a sliver, and one RK4 step of
            // the frozen observer makes up the sliver: with |F| sliver <= SLIVER its error
            // is 1e-12 of the state's fast part. A fresh exponential per call cost 50 us.
            let mut sliver = None;
            let prop = match self.partial {
                Some(p) if (p.h - rest).abs() <= slack => p,
                Some(p) => {
                    let (f, gm) = self.linear_system(g);
                    if (p.h - rest).abs() <= SLIVER / f.norm() {
                        sliver = Some((f, gm));
                        p
                    } else {
                        self.fresh_partial(g, rest)?
                    }
                }
                None => self.fresh_partial(g, rest)?,
            };
            apply(&mut o, &prop);
            if let Some((f, gm)) = sliver {
                let at = done;
                let rate = |s: f64, o: &SVector<f64, NO>| f * o + gm * hold.at(at + s);
                o = crate::solver::rk4_step_t(&rate, &o, rest - prop.h);
            }
        }
        self.z_hat = o.fixed_rows::<2>(0).into();
        self.theta_hat = o.fixed_rows::<2>(2).into();
        self.v_ru = o.fixed_rows::<2>(4).into();
        Ok(())
    }

    /// The propagator of a remainder `h`, kept for the remainders to come.
    fn fresh_partial(&mut self, g: &ObserverGains, h: f64) -> Result<Propagator, f64> {
        let p = self.propagator(g, h)?;
        self.partial = Some(p);
        Ok(p)
    }

    /// The ladder's propagator for `base 2^k`, computed once.
    fn rung(&mut self, g: &ObserverGains, base: f64, k: usize) -> Result<Propagator, f64> {
        if let Some(p) = self.ladder[k] {
            return Ok(p);
        }
        let p = self.propagator(g, base * f64::from(1u32 << k))?;
        self.ladder[k] = Some(p);
        Ok(p)
    }

    /// The frozen observer as the linear system `o' = F o + G w`: (F, G).
    fn linear_system(&self, g: &ObserverGains) -> (SMatrix<f64, NO, NO>, SMatrix<f64, NO, NW>) {
        let (k1, k2) = self.gains(g);
        let mut f = SMatrix::<f64, NO, NO>::zeros();
        let mut gm = SMatrix::<f64, NO, NW>::zeros();
        f.fixed_view_mut::<2, 2>(0, 0).copy_from(&(g.az - k1));
        f.fixed_view_mut::<2, 2>(0, 2).copy_from(&g.phi());
        f.fixed_view_mut::<2, 2>(2, 0).copy_from(&(-k2));
        if g.tau_f > 0.0 {
            let a = Matrix2::identity() / g.tau_f;
            f.fixed_view_mut::<2, 2>(4, 2).copy_from(&a);
            f.fixed_view_mut::<2, 2>(4, 4).copy_from(&(-a));
        }
        gm.fixed_view_mut::<2, 2>(0, 0).copy_from(&k1);
        gm.fixed_view_mut::<2, 2>(0, 2)
            .copy_from(&(g.inv_l * Matrix2::identity()));
        gm.fixed_view_mut::<2, 2>(2, 0).copy_from(&k2);
        (f, gm)
    }

    /// Exact discretisation of the frozen observer `o' = F o + G w` for `w` linear in time;
    /// an error with the stiffness if the matrix exponential cannot be taken.
    fn propagator(&self, g: &ObserverGains, h: f64) -> Result<Propagator, f64> {
        #[cfg(test)]
        EXPONENTIALS.with(|n| n.set(n.get() + 1));
        let (f, gm) = self.linear_system(g);
        let mut aug = SMatrix::<f64, NAUG, NAUG>::zeros();
        aug.fixed_view_mut::<NO, NO>(0, 0).copy_from(&(f * h));
        aug.fixed_view_mut::<NO, NW>(0, NO).copy_from(&(gm * h));
        // The measurements' chain w_0' = w_1, ..., w_3' = 0.
        for j in 0..3 {
            aug.fixed_view_mut::<NW, NW>(NO + j * NW, NO + (j + 1) * NW)
                .copy_from(&(SMatrix::<f64, NW, NW>::identity() * h));
        }
        // exp() squares 2^-s-scaled copies with s ~ log2 |aug|: a non-finite norm (a
        // corrupted FMU state) would never end. At the paper's gains |aug| is ~1.6e9 h.
        let norm = aug.norm();
        if norm.is_nan() || norm > MAX_EXP_NORM {
            return Err(norm / h);
        }
        let e = aug.exp();
        Ok(Propagator {
            h,
            phi: e.fixed_view::<NO, NO>(0, 0).into(),
            gamma: e.fixed_view::<NO, { 4 * NW }>(0, NO).into(),
        })
    }

    /// Output injection gains `K1 = m (Lam S_th^-1 Lam^T + S_x^-1)` and `K2 = m S_th^-1 Lam^T`.
    fn gains(&self, g: &ObserverGains) -> (Matrix2<f64>, Matrix2<f64>) {
        gains(g, &self.s_x, &self.lambda, &self.s_th)
    }
}

#[cfg(test)]
mod tests;

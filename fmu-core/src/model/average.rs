//! The average model's stepping: the error-controlled Dormand-Prince 5(4) driver on the
//! step ladder, classical RK4 on the fixed grid (DFT-C, a communication delay,
//! `solver_tolerance = 0`), and the observer advanced over each plant step.

use super::*;

/// The error-controlled solver's steps are `solver_step 2^rung`, rung in MIN_RUNG..=MAX_RUNG.
pub(super) const MIN_RUNG: i32 = -crate::observer::FINER;
pub(super) const MAX_RUNG: i32 = crate::observer::COARSER;

/// A full-length step with an error below this (relative to the tolerance) doubles the next
/// one: at fifth order the doubled step's error is then expected below 0.6.
const GROW_BELOW: f64 = 0.45 * 0.45 * 0.45 * 0.45 * 0.45;

/// How strongly an error in v_r^u reaches the converter currents, beyond the linear gains of
/// [`Hpfc::current_loop_time_constant`]: |di*/dv_r^u| ~ |i*| / |v_r| is up to 1.5 in
/// scenario 1, and the slope of FT-C's sig^alpha at its small steady errors adds about as
/// much as mu + rho g_m eps. In scenario 1, 1 and 3 now give the same decentralised P_r
/// (within 3.4e-7 of a fine grid, 2e-7 between communication steps of 1e-3 and 1e-5 s;
/// 3 takes 2 % more steps); before the observer's measurements were a cubic over the step,
/// 1 left 2.1e-6 between the communication steps and 3 left 7e-8.
const COUPLING_GAIN: f64 = 3.0;

/// Scale of the DC-voltage and PI integrator states in the error norm: their effect on a
/// current reference is Ki times their error, with Ki ~ 10.
const INTEGRATOR_SCALE: f64 = 0.1;

/// The length `solver_step 2^rung` of a step on the ladder from `t0`, and where the step
/// ends: at `stop` when that is at most half a step further, else on the grid (rungs from 0
/// up) or at the rung's length.
pub(super) fn ladder_step(grid: &Grid, rung: i32, t0: f64, stop: f64) -> (f64, f64) {
    let h_rung = grid.h * f64::from(rung).exp2();
    let t1 = if stop - t0 <= 1.5 * h_rung + grid.tolerance() {
        stop
    } else if rung >= 0 {
        grid.snap(t0 + h_rung)
    } else {
        t0 + h_rung
    };
    (h_rung, t1)
}

/// The receiving-end voltage the reference calculator believes in over one step.
#[derive(Clone, Copy)]
enum Belief {
    Held(Vector2<f64>),
    /// `v0 + s rate` at `s` seconds into the step.
    Linear(Vector2<f64>, Vector2<f64>),
    /// `v0 + s rate + s^2 accel / 2`.
    Quadratic(Vector2<f64>, Vector2<f64>, Vector2<f64>),
}

impl Belief {
    fn at(&self, s: f64) -> Vector2<f64> {
        match *self {
            Belief::Held(v) => v,
            Belief::Linear(v0, rate) => v0 + rate * s,
            Belief::Quadratic(v0, rate, accel) => v0 + (rate + accel * (0.5 * s)) * s,
        }
    }
}

impl Hpfc {
    /// [`Hpfc::advance_to`] with at most `budget` step attempts of the error-controlled
    /// solver (its steps may be far shorter than `solver_step`, which bounds the fixed grid's).
    pub(super) fn advance_within(&mut self, t_end: f64, budget: f64) -> Result<(), CoreError> {
        let t_end = self.checked_target(t_end)?;
        let grid = Grid {
            h: self.params.solver_step,
        };
        let f = self.frame();
        let window = [self.params.metric_t_start, self.params.metric_t_end];
        let controlled = self.error_controlled();
        // Wrapping: a restored state may carry any counts.
        let attempts_so_far = |m: &Hpfc| m.steps.wrapping_add(m.rejected);
        let (from, attempts_before) = (self.time, attempts_so_far(self));
        while t_end - self.time > grid.tolerance() {
            let attempts = attempts_so_far(self).wrapping_sub(attempts_before) as f64;
            if controlled && attempts >= budget {
                self.phase = Phase::Failed;
                self.invalidate();
                return Err(CoreError::StepBudgetExceeded {
                    from,
                    reached: self.time,
                    to: t_end,
                    attempts,
                });
            }
            let done = if controlled && self.params.solver == SolverKind::Rosenbrock {
                self.step_stiff(&f, t_end)
            } else if controlled {
                let stop = grid.next_breakpoint(self.time, t_end, &window);
                self.step_dp5(&f, stop)
            } else {
                let t1 = grid.next_stop(self.time, t_end, &window);
                self.step(&f, t1)
            };
            if let Err(e) = done {
                self.phase = Phase::Failed;
                return Err(e);
            }
        }
        self.invalidate();
        self.refresh_outputs()
    }

    /// The receiving voltage the references believe in over a step from the current time:
    /// the filtered estimate extrapolated to first or, with `second_order`, second order.
    fn belief(&self, f: &Frame, second_order: bool) -> Belief {
        let p = &self.params;
        if p.observer {
            if p.tau_f > 0.0 {
                let (o, g) = (&self.observer, &self.obs_gains);
                match second_order {
                    true => Belief::Quadratic(
                        o.v_ru,
                        o.v_ru_rate(g),
                        o.v_ru_accel(g, &v2(&self.y, ix::LINE)),
                    ),
                    false => Belief::Linear(o.v_ru, o.v_ru_rate(g)),
                }
            } else {
                Belief::Held(self.observer.theta_hat)
            }
        } else {
            Belief::Held(self.delay.delayed(self.time, &f.v_r))
        }
    }

    /// Whether a step from `t0` to `t1` integrates the performance integrals.
    pub(super) fn in_window(&self, t0: f64, t1: f64) -> bool {
        let mid = t0 + 0.5 * (t1 - t0);
        mid >= self.params.metric_t_start && mid < self.params.metric_t_end
    }

    /// Advances the observer over the plant step `y0 -> y1` of length `h` ending at `t1`,
    /// with the measurements the Hermite cubic of their values and `rates` at both ends, or
    /// linear in between without rates. On failure it may be left part-way: the caller
    /// restores its checkpoint.
    fn advance_observer(
        &mut self,
        f: &Frame,
        h: f64,
        t1: f64,
        y0: &State,
        y1: &State,
        rates: Option<(&State, &State)>,
    ) -> Result<(), CoreError> {
        // v_s is held over the step, so v_2' = -v_c'.
        let meas_rate = |d: &State| {
            SVector::<f64, 4>::new(d[ix::LINE], d[ix::LINE + 1], -d[ix::VC], -d[ix::VC + 1])
        };
        let (w0, w1) = (measurements(f, y0), measurements(f, y1));
        let hold = match rates {
            Some((d0, d1)) => Hold::hermite(&w0, &w1, &meas_rate(d0), &meas_rate(d1), h),
            None => Hold::linear(&w0, &w1, h),
        };
        self.advance_observer_with(h, t1, &hold)
    }

    /// One attempt of an error-controlled step towards `stop` (the next communication point
    /// or metric bound). Steps are `solver_step 2^rung` long, stretched to reach `stop` when
    /// it is at most half a step further. A step whose error estimate exceeds the tolerance
    /// is undone and the rung lowered; at the lowest rung it is an error.
    pub(super) fn step_dp5(&mut self, f: &Frame, stop: f64) -> Result<(), CoreError> {
        let grid = Grid {
            h: self.params.solver_step,
        };
        let tolerance = self.params.solver_tolerance;
        let t0 = self.time;
        // A restored state carries its rung; keep it on the ladder whatever it says. Until
        // the observer's matrices settle, it is sub-stepped by RK4 while they move fast:
        // steps of at most solver_step keep that accurate.
        let rung = self.rung.clamp(MIN_RUNG, MAX_RUNG);
        let rung = if self.observer.is_frozen() {
            rung
        } else {
            rung.min(0)
        };
        let (h_rung, t1) = ladder_step(&grid, rung, t0, stop);
        let h = t1 - t0;
        let belief = self.belief(f, true);
        let in_window = self.in_window(t0, t1);
        let at = |s: f64| if s == h { t1 } else { t0 + s };
        let rhs = |s: f64, y: &State| self.rate(f, y, &belief.at(s), at(s), in_window);
        // It holds for this step if the step integrates the same terms.
        let k1 = match self.rate_now {
            Some((k, window)) if window == in_window => k,
            _ => rhs(0.0, &self.y),
        };
        let step = dp5_step_t(&rhs, &self.y, &k1, h);
        let mut error = self.error_norm(&self.y, &step.y, &step.error);
        let y0 = self.y;
        let saved = self.observer.checkpoint();
        // A step that the plant's error already rejects need not move the observer.
        if error <= 1.0 {
            if let Err(e) =
                self.advance_observer(f, h, t1, &y0, &step.y, Some((&k1, &step.rate_end)))
            {
                self.observer.restore(&saved);
                return Err(e);
            }
            if let Belief::Quadratic(..) = belief {
                // The references saw v_r^u extrapolated from the step's start; the observer
                // has now computed it. Their difference is this step's error in the
                // coupling. Through a converter loop of time constant tau it moves the plant
                // by about COUPLING_GAIN h / tau of that within the step.
                let off = (belief.at(h) - self.observer.v_ru).amax();
                let reach = (COUPLING_GAIN * h / self.current_loop_time_constant()).min(1.0);
                error = error.max(reach * off / tolerance);
            }
        }
        let stretched = h > 1.000001 * h_rung;

        if error > 1.0 && rung == MIN_RUNG {
            self.observer.restore(&saved);
            return Err(CoreError::ToleranceNotMet {
                time: t0,
                step: h,
                error,
                tolerance,
            });
        }
        if error > 1.0 {
            self.observer.restore(&saved);
            // The step that failed may have been shortened to reach `stop`.
            let tried = ((h / grid.h).log2().floor() as i32).clamp(MIN_RUNG, rung);
            let drop = ((-(0.9 * error.powf(-0.2)).log2()).ceil() as i32).max(1);
            self.rung = (tried - drop.max(i32::from(stretched))).max(MIN_RUNG);
            self.rejected = self.rejected.wrapping_add(1);
            return Ok(());
        }
        if let Err(e) = self.check(&step.y, t1) {
            self.observer.restore(&saved);
            return Err(e);
        }
        self.y = step.y;
        self.time = t1;
        self.steps = self.steps.wrapping_add(1);
        // With the belief held, the end rate is the next step's first stage; an
        // extrapolated belief restarts from the observer's value, which differs.
        self.rate_now = match belief {
            Belief::Held(_) => Some((step.rate_end, in_window)),
            _ => None,
        };
        // Grow only from a step that used the rung's full length.
        let grown = error <= GROW_BELOW && h >= 0.999999 * h_rung && self.observer.is_frozen();
        if grown && rung < MAX_RUNG {
            self.rung = rung + 1;
        } else {
            self.rung = rung;
        }
        Ok(())
    }

    /// The converter current loops' time constant from their linear gains: how fast an
    /// error in the current references reaches the currents.
    fn current_loop_time_constant(&self) -> f64 {
        let (c1, c2) = self.converters();
        let p = &self.params;
        let gain = |c: &Converter| match p.controller {
            ControllerKind::ProportionalIntegral => c.kp,
            _ => p.mu + p.rho * p.g_m * p.eps,
        };
        // Zero gains leave the loop open; the plant's own R/L then sets the pace.
        (c1.l_hat / (gain(&c1) + c1.r_hat)).min(c2.l_hat / (gain(&c2) + c2.r_hat))
    }

    /// The local error estimate against the tolerance: the largest over the plant and
    /// controller states of |error| / (tolerance x scale). The performance integrals are
    /// quadratures of the state and do not steer the step.
    pub(super) fn error_norm(&self, y0: &State, y1: &State, err: &State) -> f64 {
        let w_ref = self.plant_c.dc_energy(self.params.v_dc_ref);
        // The largest |error| / scale, as a fraction (num, den): a division only when a
        // component beats the current worst.
        let (mut num, mut den) = (0.0, 1.0);
        for k in 0..ix::MET {
            let scale = match k {
                ix::W => w_ref,
                // x_dc and the PI integrators.
                k if k >= ix::XDC => INTEGRATOR_SCALE,
                _ => y0[k].abs().max(y1[k].abs()).max(1.0),
            };
            let e = err[k].abs();
            // A NaN error must not be passed over.
            if e * den > num * scale || e.is_nan() {
                (num, den) = (e, scale);
            }
        }
        num / den / self.params.solver_tolerance
    }

    /// Samples DFT-C's error signs from the current state.
    pub(super) fn sample_dft_sign(&mut self, f: &Frame) {
        if self.params.controller != ControllerKind::DiscontinuousFiniteTime {
            return;
        }
        let v_ru = self.v_ru_now(f);
        let refs = self.closed_loop(f, &self.y, &v_ru).refs;
        let e1 = v2(&self.y, ix::SH1) - refs.shunt1;
        let e2 = v2(&self.y, ix::SH2) - refs.shunt2;
        let sgn = |e: f64| control::switching(ControllerKind::DiscontinuousFiniteTime, 0.0, e);
        self.dft_sign = [sgn(e1.x), sgn(e1.y), sgn(e2.x), sgn(e2.y)];
    }

    /// One internal RK4 step to `t1` on the fixed grid.
    fn step(&mut self, f: &Frame, t1: f64) -> Result<(), CoreError> {
        let t0 = self.time;
        let grid = Grid {
            h: self.params.solver_step,
        };
        if grid.snap(t0) == (t0 / grid.h).round() * grid.h {
            self.sample_dft_sign(f);
        }
        let h = t1 - t0;
        let belief = self.belief(f, false);
        let in_window = self.in_window(t0, t1);
        let rhs = |s: f64, y: &State| self.rate(f, y, &belief.at(s), t0 + s, in_window);
        let y1 = rk4_step_t(&rhs, &self.y, h);
        self.check(&y1, t1)?;
        let y0 = self.y;
        // A failed step must leave the last good observer state readable; its evolving part
        // is small, so save that rather than the whole observer with its cached propagators.
        let saved = self.observer.checkpoint();
        if let Err(e) = self.advance_observer(f, h, t1, &y0, &y1, None) {
            self.observer.restore(&saved);
            return Err(e);
        }
        self.delay.record(t0, t1, &f.v_r);
        self.y = y1;
        self.time = t1;
        self.steps = self.steps.wrapping_add(1);
        Ok(())
    }
}

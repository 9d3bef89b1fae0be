//! The step-size control of the average model's error-controlled solvers: steps are
//! `solver_step 2^rung` (so that the observer's propagators for them can be computed once
//! and kept), a rejected step drops as many rungs as its error asks for, and a full-length
//! step well inside the tolerance lets the next one double.

use super::Grid;

/// One solver's policy on the ladder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ladder {
    /// The lowest and highest rungs.
    pub min: i32,
    pub max: i32,
    /// The exponent of the error in the step's change: -1 / (order of the estimate + 1).
    pub exponent: f64,
    /// A full-length step with an error below this (relative to the tolerance) doubles the
    /// next one.
    pub grow_below: f64,
}

impl Ladder {
    /// The length `solver_step 2^rung` of a step on the ladder from `t0`, and where the
    /// step ends: at `stop` when that is at most half a step further, else on the grid
    /// (rungs from 0 up) or at the rung's length.
    pub fn step(grid: &Grid, rung: i32, t0: f64, stop: f64) -> (f64, f64) {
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

    /// The rung after a rejected step of length `h` from `rung` with `error` (> 1): the
    /// rung the step was on (it may have been shortened to reach a stop) less what the
    /// error asks for, at least one, two if the step was stretched to reach a stop.
    pub fn after_rejection(
        &self,
        grid: &Grid,
        rung: i32,
        h: f64,
        error: f64,
        stretched: bool,
    ) -> i32 {
        let tried = ((h / grid.h).log2().floor() as i32).clamp(self.min, rung);
        let drop = ((-(0.9 * error.powf(self.exponent)).log2()).ceil() as i32).max(1);
        (tried - drop.max(i32::from(stretched))).max(self.min)
    }

    /// The rung after an accepted step of length `h` on `rung` (of length `h_rung`) with
    /// `error`: one up if the step used the rung's full length, its error was below
    /// [`Ladder::grow_below`] and `may_grow`.
    pub fn after_acceptance(
        &self,
        rung: i32,
        h: f64,
        h_rung: f64,
        error: f64,
        may_grow: bool,
    ) -> i32 {
        let grown = error <= self.grow_below && h >= 0.999999 * h_rung && may_grow;
        if grown && rung < self.max {
            rung + 1
        } else {
            rung
        }
    }
}

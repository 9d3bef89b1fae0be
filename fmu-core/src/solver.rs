//! Time integration: classical RK4 on a fixed grid anchored at t = 0.
//!
//! The integrator never takes a step across a grid point `k h`, a metric window boundary
//! or a communication point. When the master's communication points lie on the grid (any
//! multiple of `h`), the sequence of internal steps - and so the result - is the same however
//! the interval is split into calls. Off-grid points cost one shortened step, whose result
//! differs from the unsplit run by RK4's local error.

use nalgebra::SVector;

/// One classical RK4 step of the non-autonomous system `y' = f(s, y)`, `s` measured from the
/// step's start.
#[inline]
pub fn rk4_step_t<const N: usize, F>(f: &F, y: &SVector<f64, N>, h: f64) -> SVector<f64, N>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let k1 = f(0.0, y);
    let k2 = f(0.5 * h, &(y + k1 * (0.5 * h)));
    let k3 = f(0.5 * h, &(y + k2 * (0.5 * h)));
    let k4 = f(h, &(y + k3 * h));
    y + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
}

/// One RK4 step of the autonomous system `y' = f(y)`.
pub fn rk4_step<const N: usize, F>(f: &F, y: &SVector<f64, N>, h: f64) -> SVector<f64, N>
where
    F: Fn(&SVector<f64, N>) -> SVector<f64, N>,
{
    rk4_step_t(&|_, y: &SVector<f64, N>| f(y), y, h)
}

/// The solver's time grid `t_k = k h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub h: f64,
}

impl Grid {
    /// Times closer than this to a grid point are that grid point: masters accumulate time
    /// in doubles, and a sliver step of 1e-16 s would be pure rounding noise.
    pub fn tolerance(&self) -> f64 {
        1e-6 * self.h
    }

    /// The largest |t| at which consecutive grid points are still far apart in doubles
    /// (2^40 steps: the rounding of `k h` stays below h / 4096). Beyond it the integrator
    /// would make no progress.
    pub fn horizon(&self) -> f64 {
        self.h * 2f64.powi(40)
    }

    /// `t`, moved onto the grid if it lies within [`Grid::tolerance`] of a grid point.
    pub fn snap(&self, t: f64) -> f64 {
        let k = (t / self.h).round();
        let g = k * self.h;
        if (t - g).abs() <= self.tolerance() {
            g
        } else {
            t
        }
    }

    /// End of the next internal step from `t` towards `t_end`, stopping at grid points and at
    /// the given breakpoints.
    pub fn next_stop(&self, t: f64, t_end: f64, breakpoints: &[f64]) -> f64 {
        let k = ((t + self.tolerance()) / self.h).floor() + 1.0;
        let mut next = (k * self.h).min(t_end);
        for &b in breakpoints {
            if b > t + self.tolerance() && b < next {
                next = b;
            }
        }
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_fourth_order() {
        // y' = -y: halving h divides the error by ~16.
        let f = |y: &SVector<f64, 1>| -y;
        let err = |n: usize| {
            let h = 1.0 / n as f64;
            let mut y = SVector::<f64, 1>::new(1.0);
            for _ in 0..n {
                y = rk4_step(&f, &y, h);
            }
            (y[0] - (-1.0f64).exp()).abs()
        };
        let ratio = err(10) / err(20);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }

    #[test]
    fn grid_stops_at_grid_points_and_breakpoints() {
        let g = Grid { h: 5e-6 };
        assert_eq!(g.next_stop(0.0, 1.0, &[]), 5e-6);
        assert_eq!(g.next_stop(5e-6, 1.0, &[]), 10e-6);
        assert_eq!(g.next_stop(2e-6, 1.0, &[]), 5e-6);
        assert_eq!(g.next_stop(0.0, 3e-6, &[]), 3e-6);
        assert_eq!(g.next_stop(0.0, 1.0, &[1e-6]), 1e-6);
        assert_eq!(g.snap(1e-4 + 1e-19), 20.0 * 5e-6);
        assert_eq!(g.snap(1.1e-5), 1.1e-5);
    }
}

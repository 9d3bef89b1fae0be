//! Time integration: the Dormand-Prince 5(4) step of the error-controlled solver, and
//! classical RK4 on a fixed grid anchored at t = 0.
//!
//! On the fixed grid the integrator never takes a step across a grid point `k h`, a metric
//! window boundary or a communication point. When the master's communication points lie on
//! the grid (any multiple of `h`), the sequence of internal steps - and so the result - is
//! the same however the interval is split into calls. Off-grid points cost one shortened
//! step, whose result differs from the unsplit run by RK4's local error.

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

/// One Dormand-Prince 5(4) step: the fifth-order solution, its derivative at the end
/// (first-same-as-last: the next step's first stage) and the embedded error estimate
/// (fifth minus fourth order).
pub struct Dp5Step<const N: usize> {
    pub y: SVector<f64, N>,
    pub rate_end: SVector<f64, N>,
    pub error: SVector<f64, N>,
}

/// A Dormand-Prince 5(4) step of `y' = f(s, y)` over `h`, `s` measured from the step's start,
/// given the rate `k1 = f(0, y)`. `f` is called at `s = h` exactly for the last two stages, so
/// that the end rate equals a fresh evaluation at the end point.
pub fn dp5_step_t<const N: usize, F>(
    f: &F,
    y: &SVector<f64, N>,
    k1: &SVector<f64, N>,
    h: f64,
) -> Dp5Step<N>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    // `y + h sum a_j k_j`, one axpy per term and no temporaries.
    let at = |terms: &[(f64, &SVector<f64, N>)]| {
        let mut out = *y;
        for &(a, k) in terms {
            out.axpy(h * a, k, 1.0);
        }
        out
    };
    let k2 = f(h / 5.0, &at(&[(1.0 / 5.0, k1)]));
    let k3 = f(0.3 * h, &at(&[(3.0 / 40.0, k1), (9.0 / 40.0, &k2)]));
    let k4 = f(
        0.8 * h,
        &at(&[(44.0 / 45.0, k1), (-56.0 / 15.0, &k2), (32.0 / 9.0, &k3)]),
    );
    let k5 = f(
        h * (8.0 / 9.0),
        &at(&[
            (19372.0 / 6561.0, k1),
            (-25360.0 / 2187.0, &k2),
            (64448.0 / 6561.0, &k3),
            (-212.0 / 729.0, &k4),
        ]),
    );
    let k6 = f(
        h,
        &at(&[
            (9017.0 / 3168.0, k1),
            (-355.0 / 33.0, &k2),
            (46732.0 / 5247.0, &k3),
            (49.0 / 176.0, &k4),
            (-5103.0 / 18656.0, &k5),
        ]),
    );
    let y1 = at(&[
        (35.0 / 384.0, k1),
        (500.0 / 1113.0, &k3),
        (125.0 / 192.0, &k4),
        (-2187.0 / 6784.0, &k5),
        (11.0 / 84.0, &k6),
    ]);
    let k7 = f(h, &y1);
    let mut error = SVector::<f64, N>::zeros();
    for (i, e) in error.iter_mut().enumerate() {
        *e = h
            * (71.0 / 57600.0 * k1[i] - 71.0 / 16695.0 * k3[i] + 71.0 / 1920.0 * k4[i]
                - 17253.0 / 339200.0 * k5[i]
                + 22.0 / 525.0 * k6[i]
                - 1.0 / 40.0 * k7[i]);
    }
    Dp5Step {
        y: y1,
        rate_end: k7,
        error,
    }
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

    /// The first of `t_end` and the breakpoints after `t`.
    pub fn next_breakpoint(&self, t: f64, t_end: f64, breakpoints: &[f64]) -> f64 {
        breakpoints
            .iter()
            .copied()
            .filter(|&b| b > t + self.tolerance())
            .fold(t_end, f64::min)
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
    fn dp5_is_fifth_order_and_its_estimate_fourth() {
        // y' = -y + cos(s): halving h divides the global error by ~32, the local error
        // estimate of one step by ~32 (it is the 4th-order solution's local error, O(h^5)).
        let f = |s: f64, y: &SVector<f64, 1>| SVector::<f64, 1>::new(-y[0] + s.cos());
        let exact = |t: f64| 0.5 * (t.cos() + t.sin()) + 0.5 * (-t).exp();
        let run = |n: usize| {
            let h = 2.0 / n as f64;
            let mut y = SVector::<f64, 1>::new(1.0);
            let mut first_estimate = 0.0;
            for k in 0..n {
                let t0 = k as f64 * h;
                let g = |s: f64, y: &SVector<f64, 1>| f(t0 + s, y);
                let step = dp5_step_t(&g, &y, &g(0.0, &y), h);
                if k == 0 {
                    first_estimate = step.error[0].abs();
                }
                y = step.y;
            }
            ((y[0] - exact(2.0)).abs(), first_estimate)
        };
        let (e1, l1) = run(10);
        let (e2, l2) = run(20);
        assert!((e1 / e2 - 32.0).abs() < 6.0, "global ratio {}", e1 / e2);
        assert!((l1 / l2 - 32.0).abs() < 8.0, "local ratio {}", l1 / l2);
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

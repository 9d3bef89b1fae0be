//! The linearly implicit Rosenbrock-W method ROS34PW2 (Rang and Angermann, BIT Numer.
//! Math. 45, 2005): four stages with one matrix `W = I - gamma h J`,
//!
//! ```text
//! W k_i = h f(y0 + sum_j a_ij k_j) + h J sum_j g_ij k_j,    y1 = y0 + sum_i b_i k_i
//! ```
//!
//! L-stable and stiffly accurate, third order for any `J` (a W-method: a Jacobian may serve
//! several steps, and a time-dependent right-hand side needs no `f_t` term), with an
//! embedded second-order solution for the error estimate.

use nalgebra::{SMatrix, SVector};

/// ROS34PW2 (Rang and Angermann 2005): four stages, order 3 for any W (a W-method),
/// embedded order 2, L-stable and stiffly accurate.
const STAGES: usize = 4;
pub const GAMMA: f64 = 4.358_665_215_084_59e-1;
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
pub fn ros34pw2<const NS: usize, const NZ: usize>(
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

/// ROS34PW2's tableau against the order conditions of a W-method (order 3 for any J,
/// embedded order 2), and the step itself against its order at fixed steps. An independent
/// check changed G[2][0] in its fourth digit: error control hid it from every result test.
#[cfg(test)]
mod tests {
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

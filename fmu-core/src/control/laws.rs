//! The current controllers of docs/model.md section 4: FT-C, ECN-C, DFT-C and PI-C.
//!
//! Each converter has a d and a q channel. With error `e = i - i*` the nonlinear laws are
//! `u = R_hat i - c + v_t - mu e - rho g_m sgn(e) - beta sig^alpha(e)` (the last term only
//! for the finite-time laws), which leaves the nominal closed loop
//! `L_hat de/dt = -mu e - rho g_m sgn(e) - beta sig^alpha(e)`.

use crate::dq::{constant, j, norm, scale};
use crate::dual::Real;
use crate::params::{ControllerKind, Parameters};
use nalgebra::Vector2;

/// The nominal data of one converter's coupling inductor and its PI gains.
#[derive(Debug, Clone, Copy)]
pub struct Converter {
    pub r_hat: f64,
    pub l_hat: f64,
    pub w: f64,
    pub kp: f64,
    pub ki: f64,
}

/// `sig^alpha(e) = |e|^alpha sign(e)` (paper Eq. 23), as `exp(alpha ln|e|)`: relative error
/// within a few 1e-16 (|ln e| < 750), and half the cost of libm's correctly rounded `pow`.
pub fn sig_pow<T: Real>(e: T, alpha: f64) -> T {
    if e.value() == 0.0 {
        T::zero()
    } else {
        (e.abs().ln() * alpha).exp().copysign(e)
    }
}

/// The switching function `sgn(e)`: tanh(eps e) (chattering-free, Eq. 28) or, for DFT-C,
/// the plain sign with sign(0) = 0.
pub fn switching<T: Real>(kind: ControllerKind, eps: f64, e: T) -> T {
    match kind {
        ControllerKind::DiscontinuousFiniteTime => {
            let e = e.value();
            T::from(if e == 0.0 { 0.0 } else { e.signum() })
        }
        _ => tanh(e * eps),
    }
}

/// tanh through one exponential: `1 - 2 / (e^2|x| + 1)` with the sign of x. Absolute error
/// within a few 1e-16 (libm's tanh is relative-exact, which the controller cannot use, and
/// costs two libm calls).
pub fn tanh<T: Real>(x: T) -> T {
    let a = x.abs();
    if a.value() < 0.05 {
        // The controllers' errors are small in steady state (eps e ~ 1e-4 ... 1e-2): the
        // Taylor series to x^15 is exact there to ~1e-21 relative, and needs no exp.
        const C: [f64; 8] = [
            1.0,
            -1.0 / 3.0,
            2.0 / 15.0,
            -17.0 / 315.0,
            62.0 / 2835.0,
            -1382.0 / 155_925.0,
            21_844.0 / 6_081_075.0,
            -929_569.0 / 638_512_875.0,
        ];
        let x2 = x * x;
        let mut p = T::from(C[7]);
        for &c in C[..7].iter().rev() {
            p = p * x2 + c;
        }
        return x * p;
    }
    if a.value() > 20.0 {
        return T::from(1f64.copysign(x.value()));
    }
    (T::one() - T::from(2.0) / ((a * 2.0).exp() + 1.0)).copysign(x)
}

/// Voltage correction `mu e + rho g_m s + beta sig^alpha(e)` of one channel of the
/// nonlinear laws (Eqs. 14, 23, 28), with `s` the switching value `sgn(e)`.
pub fn nonlinear_correction<T: Real>(kind: ControllerKind, p: &Parameters, e: T, s: T) -> T {
    let mut v = e * p.mu + s * (p.rho * p.g_m);
    if kind != ControllerKind::ExponentialConvergent {
        v += sig_pow(e, p.alpha) * p.beta;
    }
    v
}

/// Unlimited terminal voltage of a converter with current `i`, reference `i_ref`, terminal
/// voltage `v_t` and PI integrator state `x_pi` (used by PI-C only). `held` is DFT-C's
/// sampled sign of the error (see [`crate::model`]); the smooth laws ignore it.
#[allow(clippy::too_many_arguments)]
pub fn converter_voltage<T: Real>(
    kind: ControllerKind,
    p: &Parameters,
    conv: &Converter,
    i: &Vector2<T>,
    i_ref: &Vector2<T>,
    v_t: &Vector2<T>,
    x_pi: &Vector2<T>,
    held: &Vector2<f64>,
) -> Vector2<T> {
    let e = i - i_ref;
    // Cross term c = (w L_hat i_q, -w L_hat i_d) = -w L_hat j(i).
    let cross = scale(&j(i), -conv.w * conv.l_hat);
    match kind {
        ControllerKind::ProportionalIntegral => {
            v_t - cross - scale(&e, conv.kp) - scale(x_pi, conv.ki)
        }
        _ => {
            let s = match kind {
                ControllerKind::DiscontinuousFiniteTime => constant(held),
                _ => e.map(|ek| switching(kind, p.eps, ek)),
            };
            let corr = Vector2::new(
                nonlinear_correction(kind, p, e.x, s.x),
                nonlinear_correction(kind, p, e.y, s.y),
            );
            scale(i, conv.r_hat) - cross + v_t - corr
        }
    }
}

/// Applies the converter voltage limit `|u| <= u_max` (0: none) by scaling the vector, and
/// returns whether it was active.
pub fn limit_voltage<T: Real>(u: Vector2<T>, u_max: f64) -> (Vector2<T>, bool) {
    if u_max <= 0.0 {
        return (u, false);
    }
    let mag = norm(&u);
    if mag.value() > u_max {
        (u * (T::from(u_max) / mag), true)
    } else {
        (u, false)
    }
}

/// PI integrator rate with conditional integration as anti-windup: while the converter is
/// limited, a channel stops integrating in the direction that would push it further out.
pub fn pi_integrator_rate<T: Real>(
    e: &Vector2<T>,
    u_unlimited: &Vector2<T>,
    limited: bool,
) -> Vector2<T> {
    if !limited {
        return *e;
    }
    // u contains -Ki x, so integrating e moves u by -Ki e: it winds up when u and -e agree.
    let keep = |ek: T, uk: T| {
        if uk.value() * ek.value() < 0.0 {
            T::zero()
        } else {
            ek
        }
    };
    Vector2::new(keep(e.x, u_unlimited.x), keep(e.y, u_unlimited.y))
}

/// Settling time of one channel under the pure finite-time law (mu = rho = 0), exact:
/// `T = L_hat |e0|^(1-alpha) / (beta (1-alpha))` (docs/model.md section 4).
pub fn finite_time_bound(l_hat: f64, e0: f64, beta: f64, alpha: f64) -> f64 {
    l_hat * e0.abs().powf(1.0 - alpha) / (beta * (1.0 - alpha))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sig_pow_agrees_with_libm() {
        let mut worst: f64 = 0.0;
        for k in -3000..=3000 {
            let e = (k as f64 * 1e-2).exp2() * if k % 2 == 0 { 1.0 } else { -1.0 };
            let exact = e.abs().powf(7.0 / 9.0).copysign(e);
            worst = worst.max(((sig_pow(e, 7.0 / 9.0) - exact) / exact).abs());
        }
        assert!(worst < 1e-14, "{worst:e}");
        assert_eq!(sig_pow(0.0, 0.5), 0.0);
        assert_eq!(sig_pow(-4.0, 0.5), -2.0);
    }

    #[test]
    fn tanh_agrees_with_libm() {
        let mut worst: f64 = 0.0;
        for k in -40_000..=40_000 {
            let x = k as f64 * 1e-3 + 1e-7;
            worst = worst.max((tanh(x) - x.tanh()).abs());
        }
        assert!(worst < 1e-15, "{worst:e}");
        // Relative accuracy of the series, up to its bound of 0.05.
        let mut worst: f64 = 0.0;
        for k in -2000..=0 {
            let x = (k as f64 * 1e-2).exp2() * 0.05 * (1.0 - 1e-12);
            worst = worst.max(((tanh(x) - x.tanh()) / x.tanh()).abs());
        }
        assert!(worst < 4e-16, "{worst:e}");
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(-1e3), -1.0);
        assert!(tanh(f64::NAN).is_nan());
    }
    use crate::solver::rk4_step;
    use nalgebra::SVector;

    /// One VSC channel (nominal inductor, plant = nominal) tracking a constant reference under
    /// FT-C with mu = rho = 0 settles exactly at the analytic finite time.
    #[test]
    fn pure_finite_time_term_settles_at_the_analytic_time() {
        let p = Parameters {
            mu: 0.0,
            rho: 0.0,
            ..Parameters::default()
        };
        let w = 2.0 * std::f64::consts::PI * p.f_nominal;
        let conv = Converter {
            r_hat: p.nominal.r_sh1,
            l_hat: p.nominal.x_sh1 / w,
            w,
            kp: 0.0,
            ki: 0.0,
        };
        let v_t = Vector2::new(1.0, 0.0);
        let i_ref = Vector2::new(0.3, -0.2);
        let e0 = 0.1;
        // Only the d channel starts off its reference; q starts on it.
        let y0 = SVector::<f64, 2>::new(i_ref.x + e0, i_ref.y);
        let f = |y: &SVector<f64, 2>| {
            let i = Vector2::new(y[0], y[1]);
            let u = converter_voltage(
                ControllerKind::FiniteTime,
                &p,
                &conv,
                &i,
                &i_ref,
                &v_t,
                &Vector2::zeros(),
                &Vector2::zeros(),
            );
            // Plant equation of VSC1 with the nominal parameters.
            let di = (u - v_t - conv.r_hat * i + conv.w * conv.l_hat * Vector2::new(i.y, -i.x))
                / conv.l_hat;
            SVector::<f64, 2>::new(di.x, di.y)
        };
        let t_bound = finite_time_bound(conv.l_hat, e0, p.beta, p.alpha);
        let h = t_bound / 20_000.0;
        let (mut y, mut t) = (y0, 0.0);
        let mut settled_at = None;
        while t < 1.5 * t_bound {
            y = rk4_step(&f, &y, h);
            t += h;
            let e = (y[0] - i_ref.x).abs().max((y[1] - i_ref.y).abs());
            if settled_at.is_none() && e < 1e-9 {
                settled_at = Some(t);
            }
            if t < 0.9 * t_bound {
                assert!(
                    e > 1e-9,
                    "settled too early: e = {e:e} at t = {t:e} (T = {t_bound:e})"
                );
            }
        }
        let ts = settled_at.expect("never settled");
        assert!(
            (ts - t_bound).abs() < 0.05 * t_bound,
            "settled at {ts:e}, bound {t_bound:e}"
        );
    }

    #[test]
    fn anti_windup_freezes_only_the_winding_direction() {
        let e = Vector2::new(0.1, -0.1);
        let u = Vector2::new(-2.0, -2.0);
        let r = pi_integrator_rate(&e, &u, true);
        assert_eq!(r, Vector2::new(0.0, -0.1));
        assert_eq!(pi_integrator_rate(&e, &u, false), e);
    }

    #[test]
    fn limit_scales_the_vector() {
        let (u, on) = limit_voltage(Vector2::new(3.0, 4.0), 1.0);
        assert!(on && (u.norm() - 1.0).abs() < 1e-15 && (u.x / u.y - 0.75).abs() < 1e-15);
        let (u, on) = limit_voltage(Vector2::new(3.0, 4.0), 0.0);
        assert!(!on && u == Vector2::new(3.0, 4.0));
    }
}

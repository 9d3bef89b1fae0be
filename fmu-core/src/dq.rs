//! Synchronous-frame helpers (docs/model.md section 1): phasors, port powers, Eq. 6, and the
//! small vector operations the generic right-hand side needs (nalgebra's `norm` and
//! `f64 * vector` want a field, not a [`Real`]).

use crate::dual::Real;
use nalgebra::{Matrix2, Vector2};

/// dq components of a phasor with magnitude `mag` and angle `angle` (rad).
pub fn from_polar<T: Real>(mag: T, angle: T) -> Vector2<T> {
    Vector2::new(mag * angle.cos(), mag * angle.sin())
}

/// Active and reactive power through a port with voltage `v` and current `i`:
/// `P = 1.5 v.i`, `Q = 1.5 (v_q i_d - v_d i_q)`.
pub fn port_power<T: Real>(v: &Vector2<T>, i: &Vector2<T>) -> (T, T) {
    (v.dot(i) * 1.5, (v.y * i.x - v.x * i.y) * 1.5)
}

/// The current that delivers `p`, `q` through a port at voltage `v` (paper Eq. 6, the inverse
/// of [`port_power`]). `v` must be non-zero; callers validate voltages before they get here.
pub fn current_for_power<T: Real>(p: T, q: T, v: &Vector2<T>) -> Vector2<T> {
    let k = T::from(2.0 / 3.0) / norm_squared(v);
    Vector2::new(k * (p * v.x + q * v.y), k * (p * v.y - q * v.x))
}

/// `j w x`: the steady-state derivative term of a dq quantity rotating with the frame.
pub fn j<T: Real>(x: &Vector2<T>) -> Vector2<T> {
    Vector2::new(-x.y, x.x)
}

/// `c v`, as nalgebra's `c * v` computes it.
#[inline(always)]
pub fn scale<T: Real>(v: &Vector2<T>, c: f64) -> Vector2<T> {
    Vector2::new(v.x * c, v.y * c)
}

/// `v / c`, as nalgebra's `v / c` computes it.
#[inline(always)]
pub fn divide<T: Real>(v: &Vector2<T>, c: f64) -> Vector2<T> {
    Vector2::new(v.x / c, v.y / c)
}

/// `c m`, as nalgebra's `c * m` computes it.
#[inline(always)]
pub fn scale_matrix<T: Real>(m: &Matrix2<T>, c: f64) -> Matrix2<T> {
    m.map(|x| x * c)
}

/// `|v|^2`, as nalgebra's `norm_squared` computes it.
#[inline(always)]
pub fn norm_squared<T: Real>(v: &Vector2<T>) -> T {
    v.x * v.x + v.y * v.y
}

/// `|v|`, as nalgebra's `norm` computes it.
#[inline(always)]
pub fn norm<T: Real>(v: &Vector2<T>) -> T {
    norm_squared(v).sqrt()
}

/// `|v_x| + |v_y|`, as nalgebra's `v.abs().sum()` computes it.
#[inline(always)]
pub fn abs_sum<T: Real>(v: &Vector2<T>) -> T {
    v.x.abs() + v.y.abs()
}

/// The values of a vector of duals (or the vector itself).
#[inline(always)]
pub fn values<T: Real>(v: &Vector2<T>) -> Vector2<f64> {
    Vector2::new(v.x.value(), v.y.value())
}

/// A vector of constants.
#[inline(always)]
pub fn constant<T: Real>(v: &Vector2<f64>) -> Vector2<T> {
    Vector2::new(T::from(v.x), T::from(v.y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq6_inverts_port_power() {
        let v = from_polar(1.02, -0.3);
        for (p, q) in [(0.8, -0.5), (-1.2, 0.8), (0.0, 0.3)] {
            let i = current_for_power(p, q, &v);
            let (p2, q2) = port_power(&v, &i);
            assert!(
                (p - p2).abs() < 1e-14 && (q - q2).abs() < 1e-14,
                "{p} {q} -> {p2} {q2}"
            );
        }
    }
}

//! Synchronous-frame helpers (MODEL.md section 1): phasors, port powers, Eq. 6.

use nalgebra::Vector2;

/// dq components of a phasor with magnitude `mag` and angle `angle` (rad).
pub fn from_polar(mag: f64, angle: f64) -> Vector2<f64> {
    Vector2::new(mag * angle.cos(), mag * angle.sin())
}

/// Active and reactive power through a port with voltage `v` and current `i`:
/// `P = 1.5 v.i`, `Q = 1.5 (v_q i_d - v_d i_q)`.
pub fn port_power(v: &Vector2<f64>, i: &Vector2<f64>) -> (f64, f64) {
    (1.5 * v.dot(i), 1.5 * (v.y * i.x - v.x * i.y))
}

/// The current that delivers `p`, `q` through a port at voltage `v` (paper Eq. 6, the inverse
/// of [`port_power`]). `v` must be non-zero; callers validate voltages before they get here.
pub fn current_for_power(p: f64, q: f64, v: &Vector2<f64>) -> Vector2<f64> {
    let k = (2.0 / 3.0) / v.norm_squared();
    Vector2::new(k * (p * v.x + q * v.y), k * (p * v.y - q * v.x))
}

/// `j w x`: the steady-state derivative term of a dq quantity rotating with the frame.
pub fn j(x: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-x.y, x.x)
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

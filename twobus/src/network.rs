//! The phasor network of scenario 2 (docs/model.md section 9; the network data in
//! examples/scenario2/README.md): two sources behind reactances, the HPFC branch between
//! bus s and bus r (as injections), line 2 in two halves with a shunt fault resistance at
//! its middle m. Per unit of the network (S = V conj(I), 100 MVA), the
//! same equations as examples/scenario2/network.py.

use serde::{Deserialize, Serialize};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A complex number; only what the network needs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct C {
    pub re: f64,
    pub im: f64,
}

pub const fn c(re: f64, im: f64) -> C {
    C { re, im }
}

impl C {
    pub fn polar(mag: f64, angle: f64) -> C {
        c(mag * angle.cos(), mag * angle.sin())
    }
    pub fn conj(self) -> C {
        c(self.re, -self.im)
    }
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    pub fn arg(self) -> f64 {
        self.im.atan2(self.re)
    }
    pub fn inv(self) -> C {
        let d = self.re * self.re + self.im * self.im;
        c(self.re / d, -self.im / d)
    }
    pub fn is_finite(self) -> bool {
        self.re.is_finite() && self.im.is_finite()
    }
}

impl Add for C {
    type Output = C;
    fn add(self, o: C) -> C {
        c(self.re + o.re, self.im + o.im)
    }
}
impl Sub for C {
    type Output = C;
    fn sub(self, o: C) -> C {
        c(self.re - o.re, self.im - o.im)
    }
}
impl Mul for C {
    type Output = C;
    fn mul(self, o: C) -> C {
        c(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}
impl Mul<f64> for C {
    type Output = C;
    fn mul(self, k: f64) -> C {
        c(self.re * k, self.im * k)
    }
}
impl Div for C {
    type Output = C;
    fn div(self, o: C) -> C {
        let d = o.re * o.re + o.im * o.im;
        c(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
}
impl Neg for C {
    type Output = C;
    fn neg(self) -> C {
        c(-self.re, -self.im)
    }
}

/// The network's data (network pu).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Data {
    pub e_s: C,
    pub e_r: C,
    pub x_s: f64,
    pub x_r: f64,
    /// Line 2, both halves together.
    pub z_line: C,
}

/// One solution: bus voltages and the voltage at the fault point m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Solution {
    pub v_s: C,
    pub v_r: C,
    pub v_m: C,
}

/// The 2x2 bus admittance matrix (buses s, r; m eliminated), the sources' Norton currents,
/// the admittance of one half of line 2 and m's self-admittance.
struct Admittance {
    y: [[C; 2]; 2],
    i_src: [C; 2],
    y_h: C,
    y_mm: C,
}

fn admittance(d: &Data, r_f: Option<f64>) -> Admittance {
    let y_s = c(0.0, d.x_s).inv();
    let y_r = c(0.0, d.x_r).inv();
    let y_h = c(2.0, 0.0) / d.z_line;
    let y_mm = y_h * 2.0 + c(r_f.map_or(0.0, |r| 1.0 / r), 0.0);
    let k = y_h * y_h / y_mm;
    Admittance {
        y: [[y_s + y_h - k, -k], [-k, y_r + y_h - k]],
        i_src: [y_s * d.e_s, y_r * d.e_r],
        y_h,
        y_mm,
    }
}

fn solve2(y: &[[C; 2]; 2], b: [C; 2]) -> Option<[C; 2]> {
    let det = y[0][0] * y[1][1] - y[0][1] * y[1][0];
    if det.abs() == 0.0 {
        return None;
    }
    let v = [
        (b[0] * y[1][1] - y[0][1] * b[1]) / det,
        (y[0][0] * b[1] - b[0] * y[1][0]) / det,
    ];
    (v[0].is_finite() && v[1].is_finite() && v[0].abs() > 0.0 && v[1].abs() > 0.0).then_some(v)
}

fn solution(a: &Admittance, v: [C; 2]) -> Solution {
    Solution {
        v_s: v[0],
        v_r: v[1],
        v_m: a.y_h * (v[0] + v[1]) / a.y_mm,
    }
}

/// Linear solve with the HPFC as current injections: `i_s` drawn from bus s, `i_r`
/// delivered into bus r.
pub fn solve_currents(d: &Data, i_s: C, i_r: C, r_f: Option<f64>) -> Result<Solution, String> {
    let a = admittance(d, r_f);
    let b = [a.i_src[0] - i_s, a.i_src[1] + i_r];
    solve2(&a.y, b).map(|v| solution(&a, v)).ok_or_else(|| {
        format!(
            "two-bus network: singular current-injection solve (R_f = {r_f:?}, I_s = {i_s:?}, I_r = {i_r:?})"
        )
    })
}

/// Largest current mismatch at a bus, pu (network.py's NEWTON_TOL).
pub const NEWTON_TOL: f64 = 1e-11;
pub const NEWTON_MAX_ITER: usize = 40;

/// Newton on the complex bus voltages with constant-power injections `s_s` (drawn at bus s)
/// and `s_r` (delivered into bus r), from `start`, then from the network without the HPFC.
pub fn solve_powers(
    d: &Data,
    s_s: C,
    s_r: C,
    r_f: Option<f64>,
    start: Option<[C; 2]>,
) -> Result<Solution, String> {
    let a = admittance(d, r_f);
    let s_inj = [-s_s, s_r];
    let no_load = solve2(&a.y, a.i_src).ok_or("two-bus network: singular admittance matrix")?;
    let mut worst = f64::NAN;
    for v0 in start.into_iter().chain([no_load]) {
        match newton(&a, s_inj, v0) {
            Ok(v) => return Ok(solution(&a, v)),
            Err(r) => worst = r,
        }
    }
    Err(format!(
        "two-bus network: Newton did not converge in {NEWTON_MAX_ITER} iterations (residual {worst:.3e} pu) with the HPFC drawing S_s = {:.4}{:+.4}j at bus s and delivering S_r = {:.4}{:+.4}j at bus r, R_f = {r_f:?}: no network solution with these constant-power injections",
        s_s.re, s_s.im, s_r.re, s_r.im
    ))
}

fn residual(a: &Admittance, s_inj: [C; 2], v: [C; 2]) -> [C; 2] {
    let mut f = [C::default(); 2];
    for i in 0..2 {
        f[i] = a.y[i][0] * v[0] + a.y[i][1] * v[1] - a.i_src[i] - (s_inj[i] / v[i]).conj();
    }
    f
}

fn norm(f: &[C; 2]) -> f64 {
    f[0].abs().max(f[1].abs())
}

/// Gaussian elimination with partial pivoting on a 4x4 system.
fn solve4(mut m: [[f64; 4]; 4], mut b: [f64; 4]) -> Option<[f64; 4]> {
    for col in 0..4 {
        let p = (col..4).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[p][col] == 0.0 {
            return None;
        }
        m.swap(col, p);
        b.swap(col, p);
        let pivot = m[col];
        for row in col + 1..4 {
            let f = m[row][col] / pivot[col];
            for (x, &y) in m[row].iter_mut().zip(&pivot).skip(col) {
                *x -= f * y;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 4];
    for row in (0..4).rev() {
        let s: f64 = (row + 1..4).map(|k| m[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / m[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// network.py's `_newton`: F(V) = Y V - I_src - conj(S / V); dF = A dV + B conj(dV) with
/// A = Y, B = diag(conj(S) / conj(V)^2); backtracking on the residual. Err: the residual.
fn newton(a: &Admittance, s_inj: [C; 2], mut v: [C; 2]) -> Result<[C; 2], f64> {
    let mut f = residual(a, s_inj, v);
    let mut r = norm(&f);
    for _ in 0..NEWTON_MAX_ITER {
        if !r.is_finite() {
            return Err(r);
        }
        if r < NEWTON_TOL {
            return Ok(v);
        }
        let b = [
            s_inj[0].conj() / (v[0].conj() * v[0].conj()),
            s_inj[1].conj() / (v[1].conj() * v[1].conj()),
        ];
        let mut j = [[0.0; 4]; 4];
        for row in 0..2 {
            for col in 0..2 {
                let bb = if row == col { b[row] } else { C::default() };
                let p = a.y[row][col] + bb; // A + B
                let q = c(0.0, 1.0) * (a.y[row][col] - bb); // j (A - B)
                j[row][col] = p.re;
                j[row][col + 2] = q.re;
                j[row + 2][col] = p.im;
                j[row + 2][col + 2] = q.im;
            }
        }
        let rhs = [-f[0].re, -f[1].re, -f[0].im, -f[1].im];
        let dx = solve4(j, rhs).ok_or(r)?;
        let dv = [c(dx[0], dx[2]), c(dx[1], dx[3])];
        let mut lam = 1.0;
        let (v_new, f_new, r_new) = loop {
            if lam <= 1e-4 {
                return Err(r);
            }
            let vn = [v[0] + dv[0] * lam, v[1] + dv[1] * lam];
            if vn[0].abs() > 1e-6 && vn[1].abs() > 1e-6 {
                let fnew = residual(a, s_inj, vn);
                let rn = norm(&fnew);
                if rn < r || rn < NEWTON_TOL {
                    break (vn, fnew, rn);
                }
            }
            lam /= 2.0;
        };
        (v, f, r) = (v_new, f_new, r_new);
    }
    if r < NEWTON_TOL { Ok(v) } else { Err(r) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data() -> Data {
        Data {
            e_s: C::polar(1.05, 0.37),
            e_r: C::polar(1.09, -0.43),
            x_s: 0.25,
            x_r: 0.25,
            z_line: c(0.055, 0.275) * (1.0 / 1.5),
        }
    }

    /// Kirchhoff at every node of the full three-node circuit (s, m, r), written
    /// independently of the reduced admittance matrix.
    fn kcl(d: &Data, sol: &Solution, i_s: C, i_r: C, r_f: Option<f64>) -> f64 {
        let z = d.z_line * 0.5;
        let from_es = (d.e_s - sol.v_s) / c(0.0, d.x_s);
        let from_er = (d.e_r - sol.v_r) / c(0.0, d.x_r);
        let s_to_m = (sol.v_s - sol.v_m) / z;
        let m_to_r = (sol.v_m - sol.v_r) / z;
        let fault = r_f.map_or(C::default(), |r| sol.v_m * (1.0 / r));
        let at_s = from_es - s_to_m - i_s;
        let at_m = s_to_m - m_to_r - fault;
        let at_r = from_er + m_to_r + i_r;
        at_s.abs().max(at_m.abs()).max(at_r.abs())
    }

    #[test]
    fn current_solve_satisfies_kirchhoff_with_and_without_the_fault() {
        let d = data();
        for r_f in [None, Some(0.07), Some(1e-4)] {
            let (i_s, i_r) = (c(1.0, -0.2), c(0.9, 0.1));
            let sol = solve_currents(&d, i_s, i_r, r_f).unwrap();
            assert!(kcl(&d, &sol, i_s, i_r, r_f) < 1e-12, "{r_f:?}");
        }
    }

    #[test]
    fn power_solve_delivers_the_powers_asked_for() {
        let d = data();
        let (s_s, s_r) = (c(1.06, 0.0), c(1.0, 0.0));
        let sol = solve_powers(&d, s_s, s_r, None, None).unwrap();
        let i_s = (s_s / sol.v_s).conj();
        let i_r = (s_r / sol.v_r).conj();
        assert!(kcl(&d, &sol, i_s, i_r, None) < 1e-10);
        assert!((sol.v_s * i_s.conj() - s_s).abs() < 1e-12);
        // Far beyond what the network can carry: a clear refusal, not a number.
        let e = solve_powers(&d, c(50.0, 0.0), s_r, Some(1e-3), None).unwrap_err();
        assert!(e.contains("did not converge"), "{e}");
    }

    #[test]
    fn solve4_matches_a_known_system() {
        let m = [
            [0.0, 2.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 3.0, 0.0],
            [0.0, 1.0, 0.0, 1.0],
        ];
        let x = solve4(m, [4.0, 1.0, 9.0, 3.0]).unwrap();
        for (a, b) in x.iter().zip([1.0, 1.0, 3.0, 2.0]) {
            assert!((a - b).abs() < 1e-14);
        }
    }
}

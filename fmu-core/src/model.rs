//! One HPFC instance: parameters, inputs, the closed loop of plant, references, current
//! controllers and observer, and its stepping.

use crate::control::{self, Converter};
use crate::delay::DelayLine;
use crate::dq::{current_for_power, from_polar, j, port_power};
use crate::error::CoreError;
use crate::observer::{AdaptiveObserver, Hold, N_OBSERVER, ObserverGains, PACKED_NAMES, Packed};
use crate::params::{ControllerKind, Parameters};
use crate::plant::{self, Circuit, PlantState};
use crate::reference::{self, References, Setpoints};
use crate::solver::{Grid, dp5_step_t, rk4_step_t};
use nalgebra::{SVector, Vector2};
use serde::{Deserialize, Serialize};

/// Number of states integrated by the plant solver: plant (9), DC PI (1), PI-C integrators
/// (4) and the performance-measure integrals (10).
pub const N: usize = 24;
type State = SVector<f64, N>;

/// Positions in the plant solver's state vector.
mod ix {
    pub const LINE: usize = 0;
    pub const SH1: usize = 2;
    pub const SH2: usize = 4;
    pub const VC: usize = 6;
    pub const W: usize = 8;
    pub const XDC: usize = 9;
    pub const XPI1: usize = 10;
    pub const XPI2: usize = 12;
    /// Integrals of e_P^2, |e_P|, (t - t_a)|e_P|, the same for Q, then u^2 of u1_d, u1_q, u2_d, u2_q.
    pub const MET: usize = 14;
}

/// Names of the plant solver's states, for error messages.
const STATE_NAMES: [&str; N] = [
    "i_d",
    "i_q",
    "i_sh1d",
    "i_sh1q",
    "i_sh2d",
    "i_sh2q",
    "v_cd",
    "v_cq",
    "dc_energy",
    "x_dc",
    "x_pi_sh1d",
    "x_pi_sh1q",
    "x_pi_sh2d",
    "x_pi_sh2q",
    "int_eP2",
    "int_abs_eP",
    "int_t_abs_eP",
    "int_eQ2",
    "int_abs_eQ",
    "int_t_abs_eQ",
    "int_u1d2",
    "int_u1q2",
    "int_u2d2",
    "int_u2q2",
];

/// Number of continuous states of the Model Exchange form: the plant solver's states, then
/// the observer's packed states.
pub const N_CONTINUOUS: usize = N + N_OBSERVER;

/// Names of the continuous states, in order.
pub fn continuous_state_names() -> [&'static str; N_CONTINUOUS] {
    let mut names = [""; N_CONTINUOUS];
    names[..N].copy_from_slice(&STATE_NAMES);
    names[N..].copy_from_slice(&PACKED_NAMES);
    names
}

/// A plant current or voltage beyond this (pu) means the closed loop has gone unstable.
const DIVERGENCE_LIMIT: f64 = 1e3;

/// Internal steps one [`Hpfc::advance_to`] may take (500 s at the default 5 us, minutes of
/// computing): a longer request is refused rather than left running for hours.
const MAX_STEPS_PER_CALL: f64 = 1e8;

/// The error-controlled solver's steps are `solver_step 2^rung`, rung in MIN_RUNG..=MAX_RUNG.
const MIN_RUNG: i32 = -crate::observer::FINER;
const MAX_RUNG: i32 = crate::observer::COARSER;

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

/// The master's inputs: bus voltage phasors and the set-points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    pub vs_mag: f64,
    pub vs_angle: f64,
    pub vr_mag: f64,
    pub vr_angle: f64,
    pub p_ref: f64,
    pub q_ref: f64,
    pub qsh1_ref: f64,
}

impl Default for Inputs {
    fn default() -> Self {
        Inputs {
            vs_mag: 1.0,
            vs_angle: 0.0,
            vr_mag: 1.0,
            vr_angle: 5f64.to_radians(),
            p_ref: 0.8,
            q_ref: -0.5,
            qsh1_ref: 0.0,
        }
    }
}

impl Inputs {
    /// Rejects values outside their domains ([`crate::params::domain`]).
    pub fn validate(&self) -> Result<(), CoreError> {
        use crate::params::domain::{ANGLE, POWER, VOLTAGE};
        for (name, v, range) in [
            ("Vs_mag", self.vs_mag, VOLTAGE),
            ("Vs_angle", self.vs_angle, ANGLE),
            ("Vr_mag", self.vr_mag, VOLTAGE),
            ("Vr_angle", self.vr_angle, ANGLE),
            ("P_ref", self.p_ref, POWER),
            ("Q_ref", self.q_ref, POWER),
            ("Qsh1_ref", self.qsh1_ref, POWER),
        ] {
            if !range.contains(v) {
                return Err(CoreError::OutOfRange {
                    input: true,
                    name,
                    value: v,
                    min: range.min,
                    max: range.max,
                });
            }
        }
        Ok(())
    }
}

/// Everything a user can read, computed from the state at the current time.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Outputs {
    pub p_r: f64,
    pub q_r: f64,
    pub p_s: f64,
    pub q_s: f64,
    pub i: [f64; 2],
    pub i_sh1: [f64; 2],
    pub i_sh2: [f64; 2],
    pub v_c: [f64; 2],
    pub v_dc: f64,
    pub u1: [f64; 2],
    pub u2: [f64; 2],
    pub v_2: [f64; 2],
    pub i_ref: [f64; 2],
    pub i_sh1_ref: [f64; 2],
    pub i_sh2_ref: [f64; 2],
    /// Observer estimate theta_hat.
    pub vr_hat: [f64; 2],
    /// The v_r^u the reference calculator uses.
    pub vr_used: [f64; 2],
    /// theta_hat - v_r.
    pub vr_error: [f64; 2],
    /// Lyapunov function V = sum L_hat |e| over the four current channels.
    pub lyapunov: f64,
    pub mise_p: f64,
    pub miae_p: f64,
    pub mitae_p: f64,
    pub mise_q: f64,
    pub miae_q: f64,
    pub mitae_q: f64,
    /// Control effort (1/t_d) int u^2 dt of u1_d, u1_q, u2_d, u2_q.
    pub effort: [f64; 4],
}

/// Where the instance is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Parameters and inputs may be set; no state exists yet.
    Configuring,
    /// Initialised; stepping.
    Running,
    /// A step failed; only a reset helps.
    Failed,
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

/// What stays constant over one step: the inputs, resolved into dq.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Frame {
    v_s: Vector2<f64>,
    v_r: Vector2<f64>,
    set: Setpoints,
}

/// The algebraic signals of the closed loop at one instant.
struct Signals {
    refs: References,
    u1: Vector2<f64>,
    u2: Vector2<f64>,
    u1_unlimited: Vector2<f64>,
    u2_unlimited: Vector2<f64>,
    limited1: bool,
    limited2: bool,
    v_dc: f64,
}

/// One HPFC: plain data, so `clone()` saves its complete state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hpfc {
    params: Parameters,
    inputs: Inputs,
    phase: Phase,
    time: f64,
    y: State,
    observer: AdaptiveObserver,
    delay: DelayLine,
    plant_c: Circuit,
    nominal_c: Circuit,
    obs_gains: ObserverGains,
    steps: u64,
    /// DFT-C's sign of the four channel errors (sh1 d/q, sh2 d/q), sampled on the solver
    /// grid and held in between, as a digital controller at 1/h would apply it. A sign that
    /// flipped inside RK4's stages would make the chattering - and so every measure - hinge
    /// on rounding and on where the master puts its communication points.
    dft_sign: [f64; 4],
    /// The error-controlled solver's current step is `solver_step 2^rung`.
    rung: i32,
    /// Steps the error control rejected since initialisation.
    rejected: u64,
    /// The right-hand side at the current state, left by the last step (first same as last)
    /// while nothing has changed since, with the metric-window flag it was computed for.
    /// Recomputing it gives the same bits.
    #[serde(skip)]
    rate_now: Option<(State, bool)>,
    /// The inputs resolved into dq (two sin/cos pairs), while they have not changed.
    #[serde(skip)]
    frame: Option<Frame>,
    outputs: Outputs,
    /// Derivatives of the continuous states, refreshed with the outputs.
    #[serde(skip, default = "zero_derivatives")]
    derivatives: SVector<f64, N_CONTINUOUS>,
    #[serde(skip)]
    outputs_fresh: bool,
    #[serde(skip)]
    derivatives_fresh: bool,
}

fn zero_derivatives() -> SVector<f64, N_CONTINUOUS> {
    SVector::zeros()
}

impl Default for Hpfc {
    fn default() -> Self {
        Hpfc::new(Parameters::default())
    }
}

fn v2(y: &State, at: usize) -> Vector2<f64> {
    Vector2::new(y[at], y[at + 1])
}

fn put(y: &mut State, at: usize, v: &Vector2<f64>) {
    y[at] = v.x;
    y[at + 1] = v.y;
}

fn arr(v: &Vector2<f64>) -> [f64; 2] {
    [v.x, v.y]
}

impl Hpfc {
    /// A new instance in the configuring phase with default inputs.
    pub fn new(params: Parameters) -> Hpfc {
        let plant_c = Circuit::new(&params.plant, params.f_nominal);
        let nominal_c = Circuit::new(&params.nominal, params.f_nominal);
        let obs_gains = ObserverGains::new(
            &nominal_c,
            params.m_obs,
            params.rho_x,
            params.rho_th,
            params.tau_f,
        );
        Hpfc {
            inputs: Inputs::default(),
            phase: Phase::Configuring,
            time: 0.0,
            y: State::zeros(),
            observer: AdaptiveObserver::new(
                Vector2::zeros(),
                Vector2::new(params.vr_hat_start, 0.0),
            ),
            delay: DelayLine::new(0.0, params.solver_step, Vector2::zeros()),
            plant_c,
            nominal_c,
            obs_gains,
            steps: 0,
            dft_sign: [0.0; 4],
            rung: 0,
            rejected: 0,
            rate_now: None,
            frame: None,
            outputs: Outputs::default(),
            derivatives: zero_derivatives(),
            outputs_fresh: false,
            derivatives_fresh: false,
            params,
        }
    }

    pub fn params(&self) -> &Parameters {
        &self.params
    }

    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Internal steps taken since initialisation (rejected ones not counted).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Internal steps the error control rejected since initialisation.
    pub fn rejected_steps(&self) -> u64 {
        self.rejected
    }

    /// Whether the error-controlled solver runs (else classical RK4 on the fixed grid).
    pub fn error_controlled(&self) -> bool {
        let p = &self.params;
        p.solver_tolerance > 0.0
            && p.controller != ControllerKind::DiscontinuousFiniteTime
            && (p.observer || p.comm_delay == 0.0)
    }

    /// Whether the observer's gain matrices have reached their fixed point.
    pub fn observer_settled(&self) -> bool {
        self.observer.is_frozen()
    }

    /// Changes parameters. The whole set is validated before it is taken; after
    /// initialisation only the tunable ones (gains, references, limit) may change.
    pub fn set_params(&mut self, edit: impl FnOnce(&mut Parameters)) -> Result<(), CoreError> {
        let mut p = self.params.clone();
        edit(&mut p);
        p.validate()?;
        if self.phase != Phase::Configuring
            && let Some(name) = first_fixed_change(&self.params, &p)
        {
            return Err(CoreError::NotTunable { name });
        }
        self.params = p;
        self.derive_constants();
        self.changed();
        Ok(())
    }

    /// Changes inputs; they are validated before they are taken.
    pub fn set_inputs(&mut self, edit: impl FnOnce(&mut Inputs)) -> Result<(), CoreError> {
        let mut i = self.inputs;
        edit(&mut i);
        i.validate()?;
        if i != self.inputs {
            self.inputs = i;
            self.changed();
            self.frame = Some(self.resolve_inputs());
        }
        Ok(())
    }

    /// Back to the configuring phase with default parameters and inputs.
    pub fn reset(&mut self) {
        *self = Hpfc::default();
    }

    fn derive_constants(&mut self) {
        let p = &self.params;
        self.plant_c = Circuit::new(&p.plant, p.f_nominal);
        self.nominal_c = Circuit::new(&p.nominal, p.f_nominal);
        self.obs_gains = ObserverGains::new(&self.nominal_c, p.m_obs, p.rho_x, p.rho_th, p.tau_f);
    }

    /// The inputs in dq: kept from the last change of the inputs (a restored state
    /// recomputes them until the next).
    fn frame(&self) -> Frame {
        self.frame.unwrap_or_else(|| self.resolve_inputs())
    }

    fn resolve_inputs(&self) -> Frame {
        let i = &self.inputs;
        Frame {
            v_s: from_polar(i.vs_mag, i.vs_angle),
            v_r: from_polar(i.vr_mag, i.vr_angle),
            set: Setpoints {
                p_ref: i.p_ref,
                q_ref: i.q_ref,
                qsh1_ref: i.qsh1_ref,
            },
        }
    }

    fn converters(&self) -> (Converter, Converter) {
        let (n, p) = (&self.nominal_c, &self.params);
        (
            Converter {
                r_hat: n.r_sh1,
                l_hat: n.l_sh1,
                w: n.w,
                kp: p.kp1,
                ki: p.ki1,
            },
            Converter {
                r_hat: n.r_sh2,
                l_hat: n.l_sh2,
                w: n.w,
                kp: p.kp2,
                ki: p.ki2,
            },
        )
    }

    fn plant_state(y: &State) -> PlantState {
        PlantState {
            line_current: v2(y, ix::LINE),
            shunt1_current: v2(y, ix::SH1),
            shunt2_current: v2(y, ix::SH2),
            capacitor_voltage: v2(y, ix::VC),
            dc_energy: y[ix::W],
        }
    }

    /// References and converter voltages for state `y` and believed receiving voltage `v_ru`.
    fn closed_loop(&self, f: &Frame, y: &State, v_ru: &Vector2<f64>) -> Signals {
        let x = Self::plant_state(y);
        // Guard only the square root: a collapsed link is reported after the step.
        let v_dc = self.plant_c.dc_voltage(x.dc_energy.max(0.0));
        let refs = reference::references(
            &self.nominal_c,
            &self.params,
            &x,
            &f.v_s,
            v_ru,
            &f.set,
            v_dc,
            y[ix::XDC],
        );
        let (c1, c2) = self.converters();
        let kind = self.params.controller;
        let v_2 = x.node2_voltage(&f.v_s);
        let u1_unlimited = control::converter_voltage(
            kind,
            &self.params,
            &c1,
            &x.shunt1_current,
            &refs.shunt1,
            &f.v_s,
            &v2(y, ix::XPI1),
            &Vector2::new(self.dft_sign[0], self.dft_sign[1]),
        );
        let u2_unlimited = control::converter_voltage(
            kind,
            &self.params,
            &c2,
            &x.shunt2_current,
            &refs.shunt2,
            &v_2,
            &v2(y, ix::XPI2),
            &Vector2::new(self.dft_sign[2], self.dft_sign[3]),
        );
        let (u1, limited1) = control::limit_voltage(u1_unlimited, self.params.u_max);
        let (u2, limited2) = control::limit_voltage(u2_unlimited, self.params.u_max);
        Signals {
            refs,
            u1,
            u2,
            u1_unlimited,
            u2_unlimited,
            limited1,
            limited2,
            v_dc,
        }
    }

    /// The right-hand side of the plant solver's states at absolute time `t`.
    fn rate(&self, f: &Frame, y: &State, v_ru: &Vector2<f64>, t: f64, in_window: bool) -> State {
        let x = Self::plant_state(y);
        let s = self.closed_loop(f, y, v_ru);
        let dx = plant::derivative(&self.plant_c, &x, &f.v_s, &f.v_r, &s.u1, &s.u2);
        let mut d = State::zeros();
        put(&mut d, ix::LINE, &dx.line_current);
        put(&mut d, ix::SH1, &dx.shunt1_current);
        put(&mut d, ix::SH2, &dx.shunt2_current);
        put(&mut d, ix::VC, &dx.capacitor_voltage);
        d[ix::W] = dx.dc_energy;
        d[ix::XDC] = self.params.v_dc_ref - s.v_dc;
        if self.params.controller == ControllerKind::ProportionalIntegral {
            let e1 = x.shunt1_current - s.refs.shunt1;
            let e2 = x.shunt2_current - s.refs.shunt2;
            put(
                &mut d,
                ix::XPI1,
                &control::pi_integrator_rate(&e1, &s.u1_unlimited, s.limited1),
            );
            put(
                &mut d,
                ix::XPI2,
                &control::pi_integrator_rate(&e2, &s.u2_unlimited, s.limited2),
            );
        }
        if in_window {
            let (p_r, q_r) = port_power(&f.v_r, &x.line_current);
            let age = t - self.params.metric_t_start;
            let (e_p, e_q) = (p_r - f.set.p_ref, q_r - f.set.q_ref);
            let m = ix::MET;
            d[m] = e_p * e_p;
            d[m + 1] = e_p.abs();
            d[m + 2] = age * e_p.abs();
            d[m + 3] = e_q * e_q;
            d[m + 4] = e_q.abs();
            d[m + 5] = age * e_q.abs();
            d[m + 6] = s.u1.x * s.u1.x;
            d[m + 7] = s.u1.y * s.u1.y;
            d[m + 8] = s.u2.x * s.u2.x;
            d[m + 9] = s.u2.y * s.u2.y;
        }
        d
    }

    /// The receiving voltage the controller uses at the current time.
    fn v_ru_now(&self, f: &Frame) -> Vector2<f64> {
        if self.params.observer {
            self.observer.v_ru
        } else {
            self.delay.delayed(self.time, &f.v_r)
        }
    }

    /// Sets up the operating point of MODEL.md section 8 for the current inputs at `t_start`:
    /// the plant in the steady state of the t = 0 references with the true v_r.
    pub fn initialize(&mut self, t_start: f64) -> Result<(), CoreError> {
        if !t_start.is_finite() {
            return Err(CoreError::InvalidParameter {
                name: "startTime",
                value: t_start,
                reason: "must be finite",
            });
        }
        self.params.validate()?;
        self.inputs.validate()?;
        let grid = Grid {
            h: self.params.solver_step,
        };
        if t_start.abs() > grid.horizon() {
            return Err(CoreError::TimeBeyondGrid {
                time: t_start,
                solver_step: grid.h,
                horizon: grid.horizon(),
            });
        }
        self.derive_constants();
        let f = self.frame();
        let (pc, p) = (self.plant_c, &self.params);

        let i = current_for_power(f.set.p_ref, f.set.q_ref, &f.v_r);
        let v_2 = f.v_r + pc.r_line * i + pc.w * pc.l_line * j(&i);
        let v_c = f.v_s - v_2;
        let i_c = pc.w * pc.c_series * j(&v_c);
        let i_sh2 = i - i_c;
        let u2 = v_2 + pc.r_sh2 * i_sh2 + pc.w * pc.l_sh2 * j(&i_sh2);
        let p_sh2 = plant::converter_power(&u2, &i_sh2);

        // VSC1: reactive part fixed by Q_sh1*, active part `a` along v_s from the DC balance
        // 1.5 (|v_s| a + R_sh1 |i_sh1|^2) = -P_sh2, the root near zero.
        let vs_abs = f.v_s.norm();
        let along = f.v_s / vs_abs;
        let across = Vector2::new(along.y, -along.x);
        let b = (2.0 / 3.0) * f.set.qsh1_ref / vs_abs;
        let c = pc.r_sh1 * b * b + p_sh2 / 1.5;
        let disc = vs_abs * vs_abs - 4.0 * pc.r_sh1 * c;
        if disc < 0.0 {
            return Err(CoreError::NoSteadyState {
                reason: format!(
                    "VSC1 cannot return P_sh2 = {p_sh2:.4} pu through R_sh1 = {} pu at |v_s| = {vs_abs:.4} pu",
                    pc.r_sh1
                ),
            });
        }
        let a = -2.0 * c / (vs_abs + disc.sqrt());
        let i_sh1 = a * along + b * across;
        let u1 = f.v_s + pc.r_sh1 * i_sh1 + pc.w * pc.l_sh1 * j(&i_sh1);

        let mut y = State::zeros();
        put(&mut y, ix::LINE, &i);
        put(&mut y, ix::SH1, &i_sh1);
        put(&mut y, ix::SH2, &i_sh2);
        put(&mut y, ix::VC, &v_c);
        y[ix::W] = pc.dc_energy(p.v_dc_ref);

        self.time = t_start;
        self.steps = 0;
        let theta0 = Vector2::new(p.vr_hat_start, 0.0);
        self.observer = AdaptiveObserver::new(i, theta0);
        self.delay = DelayLine::new(
            if p.observer { 0.0 } else { p.comm_delay },
            p.solver_step,
            f.v_r,
        );

        // x_dc so that i*_sh1 along v_s equals the steady `a`.
        let v_ru = self.v_ru_now(&f);
        let refs = self.closed_loop(&f, &y, &v_ru).refs;
        if self.params.ki_dc > 0.0 {
            y[ix::XDC] = (refs.shunt1.dot(&along) - a) / self.params.ki_dc;
        }
        // PI integrators so that PI-C's u equals the steady u (no start-up kick).
        let (c1, c2) = self.converters();
        let refs = self.closed_loop(&f, &y, &v_ru).refs;
        for (conv, at, i_k, i_ref, v_t, u_ss) in [
            (c1, ix::XPI1, i_sh1, refs.shunt1, f.v_s, u1),
            (c2, ix::XPI2, i_sh2, refs.shunt2, v_2, u2),
        ] {
            if conv.ki > 0.0 {
                let unintegrated = control::converter_voltage(
                    ControllerKind::ProportionalIntegral,
                    &self.params,
                    &conv,
                    &i_k,
                    &i_ref,
                    &v_t,
                    &Vector2::zeros(),
                    &Vector2::zeros(),
                );
                put(&mut y, at, &((unintegrated - u_ss) / conv.ki));
            }
        }
        // Extreme (if valid) data can still give an operating point no step could start
        // from: refuse it here, where the master can still change the parameters.
        let unusable = |k: usize| {
            let v = y[k];
            !v.is_finite() || (k < ix::MET && v.abs() > DIVERGENCE_LIMIT)
        };
        if let Some(k) = (0..N).find(|&k| unusable(k)) {
            return Err(CoreError::NoSteadyState {
                reason: format!(
                    "the operating point has {} = {:e}, not a finite value below {DIVERGENCE_LIMIT:e}",
                    STATE_NAMES[k], y[k]
                ),
            });
        }
        self.y = y;
        self.rung = 0;
        self.rejected = 0;
        self.sample_dft_sign(&f);
        self.phase = Phase::Running;
        self.changed();
        self.refresh_outputs()
    }

    /// Integrates to `t_end` with the inputs held. On error the state stays at the last
    /// good step and the instance is marked failed.
    pub fn advance_to(&mut self, t_end: f64) -> Result<(), CoreError> {
        self.advance_within(t_end, MAX_STEPS_PER_CALL)
    }

    /// [`Hpfc::advance_to`] with at most `budget` step attempts of the error-controlled
    /// solver (its steps may be far shorter than `solver_step`, which bounds the fixed grid's).
    fn advance_within(&mut self, t_end: f64, budget: f64) -> Result<(), CoreError> {
        if self.phase != Phase::Running {
            return Err(CoreError::NoSteadyState {
                reason: "the instance is not initialised".into(),
            });
        }
        let grid = Grid {
            h: self.params.solver_step,
        };
        let t_end = grid.snap(t_end);
        if t_end < self.time - grid.tolerance() {
            return Err(CoreError::TimeReversal {
                now: self.time,
                requested: t_end,
            });
        }
        if t_end.is_nan() || t_end.abs() > grid.horizon() {
            return Err(CoreError::TimeBeyondGrid {
                time: t_end,
                solver_step: grid.h,
                horizon: grid.horizon(),
            });
        }
        let steps = (t_end - self.time) / grid.h;
        if steps > MAX_STEPS_PER_CALL {
            return Err(CoreError::StepTooLong {
                from: self.time,
                to: t_end,
                steps,
                limit: MAX_STEPS_PER_CALL,
            });
        }
        if self.frame.is_none() {
            self.frame = Some(self.resolve_inputs());
        }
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
            let done = if controlled {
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
    fn in_window(&self, t0: f64, t1: f64) -> bool {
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
        let meas = |y: &State| {
            let v_2 = f.v_s - v2(y, ix::VC);
            SVector::<f64, 4>::new(y[ix::LINE], y[ix::LINE + 1], v_2.x, v_2.y)
        };
        // v_s is held over the step, so v_2' = -v_c'.
        let meas_rate = |d: &State| {
            SVector::<f64, 4>::new(d[ix::LINE], d[ix::LINE + 1], -d[ix::VC], -d[ix::VC + 1])
        };
        let (w0, w1) = (meas(y0), meas(y1));
        let hold = match rates {
            Some((d0, d1)) => Hold::hermite(&w0, &w1, &meas_rate(d0), &meas_rate(d1), h),
            None => Hold::linear(&w0, &w1, h),
        };
        let o = &mut self.observer;
        let advanced = o
            .advance(&self.obs_gains, h, t1, self.params.solver_step, &hold)
            .map_err(|stiffness| CoreError::ObserverTooStiff {
                stiffness,
                time: t1,
            });
        let healthy = || {
            o.theta_hat
                .iter()
                .chain(o.v_ru.iter())
                .chain(o.z_hat.iter())
                .all(|v| v.is_finite() && v.abs() < DIVERGENCE_LIMIT)
        };
        advanced.and_then(|()| match healthy() {
            true => Ok(()),
            false => Err(CoreError::Diverged {
                variable: "vr_hat",
                value: o.theta_hat.norm(),
                time: t1,
            }),
        })
    }

    /// One attempt of an error-controlled step towards `stop` (the next communication point
    /// or metric bound). Steps are `solver_step 2^rung` long, stretched to reach `stop` when
    /// it is at most half a step further. A step whose error estimate exceeds the tolerance
    /// is undone and the rung lowered; at the lowest rung it is an error.
    fn step_dp5(&mut self, f: &Frame, stop: f64) -> Result<(), CoreError> {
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
        let h_rung = grid.h * f64::from(rung).exp2();
        let t1 = if stop - t0 <= 1.5 * h_rung + grid.tolerance() {
            stop
        } else if rung >= 0 {
            grid.snap(t0 + h_rung)
        } else {
            t0 + h_rung
        };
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
    fn error_norm(&self, y0: &State, y1: &State, err: &State) -> f64 {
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
    fn sample_dft_sign(&mut self, f: &Frame) {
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

    fn check(&self, y: &State, t: f64) -> Result<(), CoreError> {
        for (k, v) in y.iter().enumerate() {
            let physical = k < ix::MET;
            if !v.is_finite() || (physical && v.abs() > DIVERGENCE_LIMIT) {
                return Err(CoreError::Diverged {
                    variable: STATE_NAMES[k],
                    value: *v,
                    time: t,
                });
            }
        }
        if y[ix::W] <= 0.0 {
            return Err(CoreError::DcLinkCollapsed {
                energy: y[ix::W],
                time: t,
            });
        }
        Ok(())
    }

    /// Recomputes the outputs if inputs, parameters or the state changed. Before
    /// initialisation they, and the states, are those of the operating point the current
    /// values would give.
    pub fn refresh_outputs(&mut self) -> Result<(), CoreError> {
        if self.outputs_fresh {
            return Ok(());
        }
        if self.phase == Phase::Configuring {
            let mut probe = self.clone();
            probe.initialize(0.0)?;
            self.outputs = probe.outputs;
            // Not used until initialisation overwrites them, but readable meanwhile.
            self.y = probe.y;
            self.observer = probe.observer;
            self.dft_sign = probe.dft_sign;
            self.delay = probe.delay;
            self.outputs_fresh = true;
            return Ok(());
        }
        self.inputs.validate()?;
        self.outputs = self.compute_outputs();
        self.outputs_fresh = true;
        Ok(())
    }

    /// Recomputes the state derivatives (and the outputs) if anything changed. Kept apart
    /// from the outputs: co-simulation masters rarely read them.
    pub fn refresh_derivatives(&mut self) -> Result<(), CoreError> {
        self.refresh_outputs()?;
        if !self.derivatives_fresh {
            // States set by an external integrator may be anywhere: the guard of a step first.
            self.check(&self.y, self.time)?;
            let d = self.compute_derivatives();
            if let Some(k) = d.iter().position(|v| !v.is_finite()) {
                return Err(CoreError::NonFiniteDerivative {
                    state: continuous_state_names()[k],
                    value: d[k],
                    time: self.time,
                });
            }
            self.derivatives = d;
            self.derivatives_fresh = true;
        }
        Ok(())
    }

    /// Marks outputs and derivatives as out of date.
    fn invalidate(&mut self) {
        self.outputs_fresh = false;
        self.derivatives_fresh = false;
    }

    /// Marks everything derived from the state, inputs or parameters as out of date.
    fn changed(&mut self) {
        self.invalidate();
        self.rate_now = None;
    }

    /// The outputs as of the last [`Hpfc::refresh_outputs`].
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    fn compute_outputs(&self) -> Outputs {
        let f = self.frame();
        let y = &self.y;
        let x = Self::plant_state(y);
        let v_ru = self.v_ru_now(&f);
        let s = self.closed_loop(&f, y, &v_ru);
        let (p_r, q_r) = port_power(&f.v_r, &x.line_current);
        let (p_s, q_s) = port_power(&f.v_s, &(x.capacitor_current() - x.shunt1_current));
        let (c1, c2) = self.converters();
        let l1 = (x.shunt1_current - s.refs.shunt1).abs().sum() * c1.l_hat;
        let l2 = (x.shunt2_current - s.refs.shunt2).abs().sum() * c2.l_hat;
        let t_d = self.params.metric_t_end - self.params.metric_t_start;
        let m = |k: usize| y[ix::MET + k] / t_d;
        Outputs {
            p_r,
            q_r,
            p_s,
            q_s,
            i: arr(&x.line_current),
            i_sh1: arr(&x.shunt1_current),
            i_sh2: arr(&x.shunt2_current),
            v_c: arr(&x.capacitor_voltage),
            v_dc: s.v_dc,
            u1: arr(&s.u1),
            u2: arr(&s.u2),
            v_2: arr(&x.node2_voltage(&f.v_s)),
            i_ref: arr(&s.refs.line),
            i_sh1_ref: arr(&s.refs.shunt1),
            i_sh2_ref: arr(&s.refs.shunt2),
            vr_hat: arr(&self.observer.theta_hat),
            vr_used: arr(&v_ru),
            vr_error: arr(&(self.observer.theta_hat - f.v_r)),
            lyapunov: l1 + l2,
            mise_p: m(0),
            miae_p: m(1),
            mitae_p: m(2),
            mise_q: m(3),
            miae_q: m(4),
            mitae_q: m(5),
            effort: [m(6), m(7), m(8), m(9)],
        }
    }

    /// Derivatives of the continuous states as of the last [`Hpfc::refresh_derivatives`].
    pub fn derivatives(&self) -> &SVector<f64, N_CONTINUOUS> {
        &self.derivatives
    }

    /// Why this configuration has no Model Exchange form, if it has none.
    pub fn model_exchange_support(&self) -> Result<(), CoreError> {
        if self.params.controller == ControllerKind::DiscontinuousFiniteTime {
            return Err(CoreError::NotInModelExchange {
                reason: "DFT-C's plain sign makes the continuous-time loop a sliding mode with unbounded switching (controller = 3)",
            });
        }
        if !self.params.observer && self.params.comm_delay > 0.0 {
            return Err(CoreError::NotInModelExchange {
                reason: "the communication delay (comm_delay > 0) is a delay line, not an ODE",
            });
        }
        Ok(())
    }

    /// The continuous states: the plant solver's, then the observer's.
    pub fn continuous_states(&self) -> SVector<f64, N_CONTINUOUS> {
        let mut x = SVector::<f64, N_CONTINUOUS>::zeros();
        x.fixed_rows_mut::<N>(0).copy_from(&self.y);
        x.fixed_rows_mut::<N_OBSERVER>(N)
            .copy_from(&self.observer.packed());
        x
    }

    /// Takes continuous states from an external integrator.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), CoreError> {
        if x.len() != N_CONTINUOUS {
            return Err(CoreError::BadContinuousStates {
                reason: format!("{} values given, {N_CONTINUOUS} expected", x.len()),
            });
        }
        let names = continuous_state_names();
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(CoreError::BadContinuousStates {
                reason: format!("{} = {}", names[k], x[k]),
            });
        }
        let observer = Packed::from_column_slice(&x[N..]);
        AdaptiveObserver::check_packed(&observer)
            .map_err(|reason| CoreError::BadContinuousStates { reason })?;
        self.y.copy_from_slice(&x[..N]);
        self.observer.set_packed(&observer);
        self.changed();
        Ok(())
    }

    /// Checks states given by an external integrator for the faults a step would report.
    pub fn check_continuous_states(&self) -> Result<(), CoreError> {
        self.check(&self.y, self.time)
    }

    /// Sets the time of the Model Exchange form.
    pub fn set_time(&mut self, t: f64) {
        self.time = t;
        self.changed();
    }

    /// The next time at which the right-hand side jumps (the metric window's bounds).
    pub fn next_time_event(&self) -> Option<f64> {
        [self.params.metric_t_start, self.params.metric_t_end]
            .into_iter()
            .find(|&t| t > self.time)
    }

    /// Nominal magnitudes of the continuous states.
    pub fn continuous_state_nominals() -> SVector<f64, N_CONTINUOUS> {
        let mut n = SVector::<f64, N_CONTINUOUS>::from_element(1.0);
        n.fixed_rows_mut::<10>(ix::MET).fill(1e-3);
        n.fixed_rows_mut::<N_OBSERVER>(N)
            .copy_from(&AdaptiveObserver::nominals());
        n
    }

    fn compute_derivatives(&self) -> SVector<f64, N_CONTINUOUS> {
        let f = self.frame();
        let v_ru = self.v_ru_now(&f);
        let t = self.time;
        let in_window = t >= self.params.metric_t_start && t < self.params.metric_t_end;
        let mut d = SVector::<f64, N_CONTINUOUS>::zeros();
        d.fixed_rows_mut::<N>(0)
            .copy_from(&self.rate(&f, &self.y, &v_ru, t, in_window));
        let v_2 = f.v_s - v2(&self.y, ix::VC);
        let w = SVector::<f64, 4>::new(self.y[ix::LINE], self.y[ix::LINE + 1], v_2.x, v_2.y);
        d.fixed_rows_mut::<N_OBSERVER>(N)
            .copy_from(&self.observer.rate(&self.obs_gains, &w));
        d
    }

    /// Time derivative of the plant solver's states at the current state (for tests and linearisation).
    pub fn state_rate(&self) -> SVector<f64, N> {
        let f = self.frame();
        let v_ru = self.v_ru_now(&f);
        self.rate(&f, &self.y, &v_ru, self.time, false)
    }
}

/// The first parameter that differs between `a` and `b` and may not change after
/// initialisation, by its FMU name.
fn first_fixed_change(a: &Parameters, b: &Parameters) -> Option<&'static str> {
    use crate::params::{NOMINAL_NAMES, PLANT_NAMES};
    let fields = |x: &crate::params::BranchParams| {
        [
            x.r_sh1, x.x_sh1, x.r_sh2, x.x_sh2, x.r_line, x.x_line, x.x_dc, x.c_series,
        ]
    };
    for (k, (u, v)) in fields(&a.plant)
        .iter()
        .zip(fields(&b.plant).iter())
        .enumerate()
    {
        if u != v {
            return Some(PLANT_NAMES[k]);
        }
    }
    for (k, (u, v)) in fields(&a.nominal)
        .iter()
        .zip(fields(&b.nominal).iter())
        .enumerate()
    {
        if u != v {
            return Some(NOMINAL_NAMES[k]);
        }
    }
    let scalars = [
        ("f_nominal", a.f_nominal, b.f_nominal),
        ("comm_delay", a.comm_delay, b.comm_delay),
        ("tau_f", a.tau_f, b.tau_f),
        ("rho_x", a.rho_x, b.rho_x),
        ("rho_th", a.rho_th, b.rho_th),
        ("m_obs", a.m_obs, b.m_obs),
        ("Vr_hat_start", a.vr_hat_start, b.vr_hat_start),
        ("metric_t_start", a.metric_t_start, b.metric_t_start),
        ("metric_t_end", a.metric_t_end, b.metric_t_end),
        ("solver_step", a.solver_step, b.solver_step),
        ("solver_tolerance", a.solver_tolerance, b.solver_tolerance),
    ];
    if let Some((name, _, _)) = scalars.iter().find(|(_, u, v)| u != v) {
        return Some(name);
    }
    if a.controller != b.controller {
        return Some("controller");
    }
    if a.observer != b.observer {
        return Some("observer");
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::BranchParams;
    use crate::scenario::{SCENARIO1_EVENTS, run_scenario1, scenario1_inputs};
    use rand::{Rng, SeedableRng};

    fn with(kind: ControllerKind, observer: bool) -> Hpfc {
        Hpfc::new(Parameters {
            controller: kind,
            observer,
            ..Parameters::default()
        })
    }

    #[test]
    fn operating_point_is_a_fixed_point_without_mismatch() {
        for kind in ControllerKind::ALL {
            let mut m = Hpfc::new(Parameters {
                controller: kind,
                observer: false,
                plant: BranchParams::NOMINAL,
                ..Parameters::default()
            });
            m.initialize(0.0).unwrap();
            let d = m.state_rate();
            for (k, v) in d.iter().enumerate() {
                assert!(
                    v.abs() < 1e-9,
                    "{}: d{}/dt = {v:e}",
                    kind.label(),
                    STATE_NAMES[k]
                );
            }
        }
    }

    /// Runs scenario 1 and returns (t, P_r, P*) samples and the final outputs.
    fn scenario(kind: ControllerKind, observer: bool) -> (Vec<(f64, f64, f64)>, Outputs) {
        let mut m = with(kind, observer);
        let mut trace = Vec::new();
        run_scenario1(&mut m, 1e-4, |m| {
            trace.push((m.time(), m.outputs().p_r, m.inputs().p_ref))
        })
        .unwrap();
        (trace, *m.outputs())
    }

    #[test]
    fn scenario1_centralised_reproduces_the_paper_ordering() {
        let o: Vec<Outputs> = ControllerKind::ALL
            .iter()
            .map(|&k| scenario(k, false).1)
            .collect();
        let (ft, ecn, dft, pi) = (&o[0], &o[1], &o[2], &o[3]);
        type Pick = fn(&Outputs) -> f64;
        let picks: [(&str, Pick); 2] = [("MISE_P", |o| o.mise_p), ("MISE_Q", |o| o.mise_q)];
        for (what, f) in picks {
            let (a, b, c, d) = (f(ft), f(ecn), f(dft), f(pi));
            assert!(
                a < b && a < c,
                "{what}: FT-C {a:e} must beat ECN-C {b:e} and DFT-C {c:e}"
            );
            assert!(
                b < d && c < d,
                "{what}: PI-C {d:e} must be worst (ECN-C {b:e}, DFT-C {c:e})"
            );
        }
        assert!(
            pi.mise_p >= 5.0 * ft.mise_p,
            "PI-C {:e} vs FT-C {:e}",
            pi.mise_p,
            ft.mise_p
        );
    }

    #[test]
    fn ft_c_tracks_p_within_one_percent_20_ms_after_each_step() {
        let (trace, _) = scenario(ControllerKind::FiniteTime, false);
        let mut starts = vec![0.0];
        starts.extend(SCENARIO1_EVENTS);
        for (k, &t0) in starts.iter().enumerate() {
            let t1 = starts.get(k + 1).copied().unwrap_or(0.7);
            let from = if t0 == 0.0 { 0.0 } else { t0 + 0.02 };
            let samples: Vec<_> = trace
                .iter()
                .filter(|(t, _, _)| *t >= from && *t < t1)
                .collect();
            assert!(!samples.is_empty());
            for &&(t, p, p_ref) in &samples {
                assert!(
                    (p - p_ref).abs() < 0.01 * p_ref.abs(),
                    "t = {t}: P_r = {p}, P* = {p_ref}"
                );
            }
        }
    }

    #[test]
    fn decentralised_mode_tracks_without_measuring_v_r() {
        let (trace, o) = scenario(ControllerKind::FiniteTime, true);
        for &(t, p, p_ref) in trace.iter().filter(|(t, _, _)| {
            SCENARIO1_EVENTS
                .iter()
                .any(|e| *t >= e + 0.02 && *t < e + 0.1)
        }) {
            assert!(
                (p - p_ref).abs() < 0.02 * p_ref.abs(),
                "t = {t}: P_r = {p}, P* = {p_ref}"
            );
        }
        assert!(
            o.vr_error[0].abs() < 0.05 && o.vr_error[1].abs() < 0.05,
            "{:?}",
            o.vr_error
        );
    }

    #[test]
    fn observer_converges_to_v_r_within_5_ms_without_mismatch() {
        let mut m = Hpfc::new(Parameters {
            plant: BranchParams::NOMINAL,
            ..Parameters::default()
        });
        m.initialize(0.0).unwrap();
        let before = m.outputs().vr_error;
        assert!(
            before[1].abs() > 0.08,
            "theta_hat(0) = (1, 0) is off by sin 5 deg: {before:?}"
        );
        m.advance_to(5e-3).unwrap();
        let e = m.outputs().vr_error;
        assert!(
            e[0].abs() < 1e-3 && e[1].abs() < 1e-3,
            "estimation error after 5 ms: {e:?}"
        );
        assert!(m.observer_settled());
    }

    fn final_p_r(kind: ControllerKind, splits: &[f64]) -> Outputs {
        let mut m = with(kind, true);
        m.initialize(0.0).unwrap();
        for &t in splits {
            m.advance_to(t).unwrap();
        }
        assert_eq!(m.time(), 0.7);
        *m.outputs()
    }

    #[test]
    fn result_does_not_depend_on_how_the_interval_is_split() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut random = Vec::new();
        let mut t: f64 = 0.0;
        while t < 0.7 {
            t = (t + rng.random_range(1e-6..3e-3)).min(0.7);
            random.push(t);
        }
        let fine: Vec<f64> = (1..=7000).map(|k| k as f64 * 1e-4).collect();
        for kind in ControllerKind::ALL {
            let one = final_p_r(kind, &[0.7]);
            let many = final_p_r(kind, &fine);
            let rand = final_p_r(kind, &random);
            if kind == ControllerKind::DiscontinuousFiniteTime {
                for o in [&many, &rand] {
                    assert!(
                        (o.mise_p - one.mise_p).abs() <= 0.01 * one.mise_p,
                        "{}: MISE {} vs {}",
                        kind.label(),
                        o.mise_p,
                        one.mise_p
                    );
                }
            } else {
                for o in [&many, &rand] {
                    let rel = (o.p_r - one.p_r).abs() / one.p_r.abs();
                    assert!(
                        rel < 1e-6,
                        "{}: P_r {} vs {} (rel {rel:e})",
                        kind.label(),
                        o.p_r,
                        one.p_r
                    );
                }
            }
        }
    }

    /// The error-controlled solver at its default tolerance against RK4 on a grid 5x finer
    /// than the default, through the first step of scenario 1 and its transient.
    #[test]
    fn error_controlled_solver_matches_a_fine_fixed_grid() {
        for observer in [false, true] {
            let trace = |edit: fn(&mut Parameters)| {
                let mut p = Parameters {
                    observer,
                    ..Parameters::default()
                };
                edit(&mut p);
                let mut m = Hpfc::new(p);
                m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
                m.initialize(0.0).unwrap();
                let mut out = Vec::new();
                for k in 1..=1150 {
                    let t = k as f64 * 1e-4;
                    m.set_inputs(|i| *i = scenario1_inputs(t - 1e-4 + 1e-12))
                        .unwrap();
                    m.advance_to(t).unwrap();
                    out.push(m.outputs().p_r);
                }
                (out, m.steps())
            };
            let (controlled, steps) = trace(|_| ());
            let (fine, fine_steps) = trace(|p| {
                p.solver_tolerance = 0.0;
                p.solver_step = 1e-6;
            });
            let worst = controlled
                .iter()
                .zip(&fine)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst < 2e-5, "observer {observer}: max |dP_r| {worst:e}");
            assert!(
                steps * 20 < fine_steps,
                "observer {observer}: {steps} steps against {fine_steps}"
            );
        }
    }

    /// A call that cannot finish within its budget of step attempts stops with an error
    /// naming how far it got, instead of running for hours.
    #[test]
    fn a_call_stops_when_its_step_budget_is_spent() {
        let mut m = with(ControllerKind::FiniteTime, true);
        m.initialize(0.0).unwrap();
        let err = m.advance_within(0.2, 500.0).unwrap_err();
        match err {
            CoreError::StepBudgetExceeded {
                reached, attempts, ..
            } => {
                assert_eq!(attempts, 500.0);
                assert!(reached > 0.0 && reached < 0.2, "reached {reached}");
            }
            other => panic!("expected StepBudgetExceeded, got {other:?}"),
        }
        assert_eq!(m.phase(), Phase::Failed);
        assert!(m.outputs().p_r.is_finite());
    }

    /// A restored state may carry any rung and counts (a corrupted blob with a valid
    /// checksum): the solver stays on its ladder and keeps making progress.
    #[test]
    fn corrupted_solver_counters_do_not_stall_the_solver() {
        for (rung, count) in [(i32::MIN, u64::MAX), (i32::MAX, u64::MAX - 3), (-7, 0)] {
            let mut m = with(ControllerKind::FiniteTime, true);
            m.initialize(0.0).unwrap();
            m.advance_to(1e-3).unwrap();
            m.rung = rung;
            m.steps = count;
            m.rejected = count;
            m.advance_to(2e-3).unwrap();
            assert_eq!(m.time(), 2e-3);
            assert!((MIN_RUNG..=MAX_RUNG).contains(&m.rung), "rung {}", m.rung);
        }
    }

    /// Late in a run on a fine fixed grid a step length `t1 - t0` differs from solver_step
    /// by 1e-8 of itself (at t / h = 5e7). The observer must still take it for a grid step
    /// and use its ladder; a propagator of its own every step made each step 31 times
    /// dearer after t = 0.5 s.
    #[test]
    fn grid_steps_late_in_a_run_use_the_observer_ladder() {
        let mut m = Hpfc::new(Parameters {
            solver_tolerance: 0.0,
            solver_step: 1e-8,
            ..Parameters::default()
        });
        m.initialize(0.5).unwrap();
        m.advance_to(0.5 + 1e-4).unwrap();
        assert!(m.observer_settled());
        m.advance_to(0.5 + 1.1e-4).unwrap();
        assert!(!m.observer.holds_an_off_ladder_propagator());
        // A true remainder still gets one: 1e-4 + 3e-13 s is 3e-13 off the grid.
        m.advance_to(0.5 + 1.2e-4 + 3e-13).unwrap();
        assert!(m.observer.holds_an_off_ladder_propagator());
    }

    #[test]
    fn a_clone_continues_bit_identically() {
        let mut a = with(ControllerKind::FiniteTime, true);
        a.initialize(0.0).unwrap();
        a.advance_to(0.05).unwrap();
        let mut b = a.clone();
        for m in [&mut a, &mut b] {
            m.set_inputs(|i| *i = scenario1_inputs(0.15)).unwrap();
            m.advance_to(0.2).unwrap();
        }
        assert_eq!(a, b);
        assert_eq!(a.outputs().p_r.to_bits(), b.outputs().p_r.to_bits());
    }

    #[test]
    fn bad_values_are_typed_errors() {
        let mut m = Hpfc::default();
        assert!(matches!(
            m.set_params(|p| p.plant.r_line = -1.0),
            Err(CoreError::OutOfRange {
                name: "plant.R_line",
                ..
            })
        ));
        assert!(matches!(
            m.set_params(|p| p.alpha = 1.5),
            Err(CoreError::OutOfRange { name: "alpha", .. })
        ));
        assert_eq!(
            m.params().alpha,
            7.0 / 9.0,
            "a rejected value must not be taken"
        );
        assert!(matches!(
            m.set_inputs(|i| i.p_ref = f64::NAN),
            Err(CoreError::OutOfRange { name: "P_ref", .. })
        ));
        assert!(matches!(
            m.set_inputs(|i| i.vr_mag = 0.0),
            Err(CoreError::OutOfRange { name: "Vr_mag", .. })
        ));
        m.initialize(0.0).unwrap();
        assert!(matches!(
            m.set_params(|p| p.plant.x_line = 0.3),
            Err(CoreError::NotTunable {
                name: "plant.X_line"
            })
        ));
        m.set_params(|p| p.mu = 2.0).unwrap();
        assert!(matches!(
            m.advance_to(-1.0),
            Err(CoreError::TimeReversal { .. })
        ));
    }

    /// The Model Exchange form (derivatives of all continuous states, integrated here by a
    /// fine external RK4) follows the co-simulation stepping.
    #[test]
    fn model_exchange_form_agrees_with_co_simulation() {
        for (kind, observer) in [
            (ControllerKind::FiniteTime, false),
            (ControllerKind::ProportionalIntegral, true),
        ] {
            let mut cs = with(kind, observer);
            cs.initialize(0.0).unwrap();
            let mut me = cs.clone();
            me.model_exchange_support().unwrap();
            cs.set_inputs(|i| *i = scenario1_inputs(0.15)).unwrap();
            me.set_inputs(|i| *i = scenario1_inputs(0.15)).unwrap();
            cs.advance_to(0.01).unwrap();
            let h = 2e-7;
            let rhs = |m: &mut Hpfc, x: &SVector<f64, N_CONTINUOUS>, t: f64| {
                m.set_time(t);
                m.set_continuous_states(x.as_slice()).unwrap();
                m.refresh_derivatives().unwrap();
                *m.derivatives()
            };
            let mut x = me.continuous_states();
            for k in 0..50_000 {
                let t = k as f64 * h;
                let k1 = rhs(&mut me, &x, t);
                let k2 = rhs(&mut me, &(x + k1 * (h / 2.0)), t + h / 2.0);
                let k3 = rhs(&mut me, &(x + k2 * (h / 2.0)), t + h / 2.0);
                let k4 = rhs(&mut me, &(x + k3 * h), t + h);
                x += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
            }
            me.set_time(0.01);
            me.set_continuous_states(x.as_slice()).unwrap();
            me.refresh_outputs().unwrap();
            let (a, b) = (cs.outputs(), me.outputs());
            assert!(
                (a.p_r - b.p_r).abs() < 1e-5 && (a.q_r - b.q_r).abs() < 1e-5,
                "{}: CS {} {} vs ME {} {}",
                kind.label(),
                a.p_r,
                a.q_r,
                b.p_r,
                b.q_r
            );
            assert!(
                (a.vr_hat[1] - b.vr_hat[1]).abs() < 1e-4,
                "{:?} vs {:?}",
                a.vr_hat,
                b.vr_hat
            );
        }
        let dft = with(ControllerKind::DiscontinuousFiniteTime, false);
        assert!(matches!(
            dft.model_exchange_support(),
            Err(CoreError::NotInModelExchange { .. })
        ));
        let delayed = Hpfc::new(Parameters {
            observer: false,
            comm_delay: 0.01,
            ..Parameters::default()
        });
        assert!(delayed.model_exchange_support().is_err());
    }

    #[test]
    fn an_unstable_loop_stops_with_an_error_not_a_nan() {
        let stiff = Parameters {
            controller: ControllerKind::ProportionalIntegral,
            kp1: 1e3,
            kp2: 1e3,
            ..Parameters::default()
        };
        // The loop itself is stable (L / Kp = 0.5 us): the error control finds steps for it,
        // and agrees with RK4 on a grid 100x finer than the default.
        let run = |edit: fn(&mut Parameters)| {
            let mut p = stiff.clone();
            edit(&mut p);
            let mut m = Hpfc::new(p);
            m.initialize(0.0).unwrap();
            m.advance_to(2e-3).unwrap();
            (m.outputs().p_r, m.steps())
        };
        let (controlled, steps) = run(|_| ());
        let (fine, _) = run(|p| {
            p.solver_tolerance = 0.0;
            p.solver_step = 5e-8;
        });
        assert!(
            (controlled - fine).abs() < 1e-5,
            "P_r {controlled} vs {fine}"
        );
        assert!(steps > 400, "{steps} steps for a 0.5 us loop");
        // RK4 on the fixed 5 us grid is not.
        let mut m = Hpfc::new(Parameters {
            solver_tolerance: 0.0,
            ..stiff
        });
        m.initialize(0.0).unwrap();
        let err = m
            .advance_to(0.7)
            .expect_err("Kp = 1000 must not be stable at h = 5 us");
        assert!(
            matches!(
                err,
                CoreError::Diverged { .. } | CoreError::DcLinkCollapsed { .. }
            ),
            "{err}"
        );
        assert_eq!(m.phase(), Phase::Failed);
        let o = m.outputs();
        assert!(o.p_r.is_finite() && o.v_dc.is_finite());
    }
}

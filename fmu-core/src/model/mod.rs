//! One HPFC instance: parameters, inputs, the closed loop of plant, references, current
//! controllers and observer, and its stepping.

use crate::control::{self, Converter};
use crate::delay::DelayLine;
use crate::dq::{abs_sum, constant, current_for_power, from_polar, j, port_power, values};
use crate::dual::Real;
use crate::error::CoreError;
use crate::observer::{
    AdaptiveObserver, Hold, N_OBSERVER, ObserverGains, PACKED_NAMES, PACKED_V_RU, Packed,
    packed_rate,
};
use crate::params::{ControllerKind, ConverterModel, Parameters, SolverKind};
use crate::plant::{self, Circuit, PlantState};
use crate::reference::{self, References, Setpoints};
use crate::solver::{Grid, dp5_step_t, rk4_step_t};
use nalgebra::{SVector, Vector2};
use serde::{Deserialize, Serialize};

mod average;
mod exchange;
pub mod jacobian;
mod stiff;
mod three_level;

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

/// An input change below this, relative to max(|value|, 1), counts as rounding (pu, rad).
const NEGLIGIBLE_INPUT_CHANGE: f64 = 1e-12;

/// The inputs' FMU names, in the order of [`Inputs::as_array`].
pub const INPUT_NAMES: [&str; 7] = [
    "Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "P_ref", "Q_ref", "Qsh1_ref",
];

impl Inputs {
    /// The inputs in the order of [`INPUT_NAMES`].
    pub fn as_array(&self) -> [f64; 7] {
        [
            self.vs_mag,
            self.vs_angle,
            self.vr_mag,
            self.vr_angle,
            self.p_ref,
            self.q_ref,
            self.qsh1_ref,
        ]
    }

    /// Whether every input of `other` lies within rounding of this one's.
    fn differs_negligibly_from(&self, other: &Inputs) -> bool {
        self.as_array()
            .iter()
            .zip(other.as_array())
            .all(|(a, b)| (a - b).abs() <= NEGLIGIBLE_INPUT_CHANGE * a.abs().max(1.0))
    }

    /// Rejects values outside their domains ([`crate::params::domain`]).
    pub fn validate(&self) -> Result<(), CoreError> {
        use crate::params::domain::{ANGLE, POWER, VOLTAGE};
        let ranges = [VOLTAGE, ANGLE, VOLTAGE, ANGLE, POWER, POWER, POWER];
        for ((name, v), range) in INPUT_NAMES.into_iter().zip(self.as_array()).zip(ranges) {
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

/// Everything a user can read, computed from the state at the current time (of duals: with
/// their derivatives, see [`jacobian`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Outputs<T = f64> {
    pub p_r: T,
    pub q_r: T,
    pub p_s: T,
    pub q_s: T,
    pub i: [T; 2],
    pub i_sh1: [T; 2],
    pub i_sh2: [T; 2],
    pub v_c: [T; 2],
    pub v_dc: T,
    pub u1: [T; 2],
    pub u2: [T; 2],
    pub v_2: [T; 2],
    pub i_ref: [T; 2],
    pub i_sh1_ref: [T; 2],
    pub i_sh2_ref: [T; 2],
    /// Observer estimate theta_hat.
    pub vr_hat: [T; 2],
    /// The v_r^u the reference calculator uses.
    pub vr_used: [T; 2],
    /// theta_hat - v_r.
    pub vr_error: [T; 2],
    /// Lyapunov function V = sum L_hat |e| over the four current channels.
    pub lyapunov: T,
    pub mise_p: T,
    pub miae_p: T,
    pub mitae_p: T,
    pub mise_q: T,
    pub miae_q: T,
    pub mitae_q: T,
    /// Control effort (1/t_d) int u^2 dt of u1_d, u1_q, u2_d, u2_q.
    pub effort: [T; 4],
    /// Leg voltages of VSC1 and VSC2, phases a, b, c, relative to the DC neutral point
    /// (three-level model: +v_C1, 0 or -v_C2; average model: the phase voltages of u).
    pub u1_abc: [T; 3],
    pub u2_abc: [T; 3],
    /// Phase currents of the line, VSC1 and VSC2.
    pub i_abc: [T; 3],
    pub i_sh1_abc: [T; 3],
    pub i_sh2_abc: [T; 3],
    /// Upper and lower DC capacitor voltages and the neutral point's (v_C1 - v_C2) / 2.
    pub v_c1: T,
    pub v_c2: T,
    pub v_np: T,
    /// Instantaneous port powers (P_r ... are carrier-period means in the three-level model).
    pub p_r_inst: T,
    pub q_r_inst: T,
    pub p_s_inst: T,
    pub q_s_inst: T,
}

impl<T: Copy> Outputs<T> {
    /// Every value through `f`, field by field in declaration order (the derivative parts of
    /// outputs of duals, for instance).
    pub fn map<U>(&self, mut f: impl FnMut(T) -> U) -> Outputs<U> {
        Outputs {
            p_r: f(self.p_r),
            q_r: f(self.q_r),
            p_s: f(self.p_s),
            q_s: f(self.q_s),
            i: self.i.map(&mut f),
            i_sh1: self.i_sh1.map(&mut f),
            i_sh2: self.i_sh2.map(&mut f),
            v_c: self.v_c.map(&mut f),
            v_dc: f(self.v_dc),
            u1: self.u1.map(&mut f),
            u2: self.u2.map(&mut f),
            v_2: self.v_2.map(&mut f),
            i_ref: self.i_ref.map(&mut f),
            i_sh1_ref: self.i_sh1_ref.map(&mut f),
            i_sh2_ref: self.i_sh2_ref.map(&mut f),
            vr_hat: self.vr_hat.map(&mut f),
            vr_used: self.vr_used.map(&mut f),
            vr_error: self.vr_error.map(&mut f),
            lyapunov: f(self.lyapunov),
            mise_p: f(self.mise_p),
            miae_p: f(self.miae_p),
            mitae_p: f(self.mitae_p),
            mise_q: f(self.mise_q),
            miae_q: f(self.miae_q),
            mitae_q: f(self.mitae_q),
            effort: self.effort.map(&mut f),
            u1_abc: self.u1_abc.map(&mut f),
            u2_abc: self.u2_abc.map(&mut f),
            i_abc: self.i_abc.map(&mut f),
            i_sh1_abc: self.i_sh1_abc.map(&mut f),
            i_sh2_abc: self.i_sh2_abc.map(&mut f),
            v_c1: f(self.v_c1),
            v_c2: f(self.v_c2),
            v_np: f(self.v_np),
            p_r_inst: f(self.p_r_inst),
            q_r_inst: f(self.q_r_inst),
            p_s_inst: f(self.p_s_inst),
            q_s_inst: f(self.q_s_inst),
        }
    }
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

/// What stays constant over one step: the inputs, resolved into dq.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Frame<T: Real = f64> {
    v_s: Vector2<T>,
    v_r: Vector2<T>,
    set: Setpoints<T>,
}

impl<T: Real> Frame<T> {
    /// The frame of the inputs in the order of [`INPUT_NAMES`].
    fn of(i: &[T; 7]) -> Frame<T> {
        Frame {
            v_s: from_polar(i[0], i[1]),
            v_r: from_polar(i[2], i[3]),
            set: Setpoints {
                p_ref: i[4],
                q_ref: i[5],
                qsh1_ref: i[6],
            },
        }
    }
}

/// The algebraic signals of the closed loop at one instant.
struct Signals<T: Real = f64> {
    refs: References<T>,
    u1: Vector2<T>,
    u2: Vector2<T>,
    u1_unlimited: Vector2<T>,
    u2_unlimited: Vector2<T>,
    limited1: bool,
    limited2: bool,
    v_dc: T,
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
    /// The switching model's circuit, modulator and sampled controller (converter_model 2).
    three_level: Option<three_level::ThreeLevel>,
    /// The stiff solver's step whose end lies beyond the current time (solver 2).
    flight: Option<stiff::Flight>,
    /// Whether the stiff solver is in its implicit phase (else Dormand-Prince steps, after
    /// a change of the inputs), and the explicit steps it took.
    implicit: bool,
    explicit_steps: u64,
    /// The stiff solver's Jacobian and the steps it has served.
    jacobian: Option<(stiff::Jacobian, u32)>,
    /// `W = I - gamma h J` factorised for the step `h`: recomputed from the Jacobian.
    #[serde(skip)]
    w_factors: Option<stiff::Factored>,
}

fn zero_derivatives() -> SVector<f64, N_CONTINUOUS> {
    SVector::zeros()
}

impl Default for Hpfc {
    fn default() -> Self {
        Hpfc::new(Parameters::default())
    }
}

fn v2<T: Real, const D: usize>(y: &SVector<T, D>, at: usize) -> Vector2<T> {
    Vector2::new(y[at], y[at + 1])
}

fn put<T: Real, const D: usize>(y: &mut SVector<T, D>, at: usize, v: &Vector2<T>) {
    y[at] = v.x;
    y[at + 1] = v.y;
}

/// The line current and node-2 voltage the observer measures, at plant-solver state `y`.
fn measurements<T: Real>(f: &Frame<T>, y: &SVector<T, N>) -> SVector<T, 4> {
    let v_2 = f.v_s - v2(y, ix::VC);
    SVector::<T, 4>::new(y[ix::LINE], y[ix::LINE + 1], v_2.x, v_2.y)
}

fn arr<T: Real>(v: &Vector2<T>) -> [T; 2] {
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
            three_level: None,
            flight: None,
            implicit: false,
            explicit_steps: 0,
            jacobian: None,
            w_factors: None,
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

    /// The largest |time| the solver grid reaches ([`Grid::horizon`]: 2^40 solver steps).
    pub fn time_horizon(&self) -> f64 {
        Grid {
            h: self.params.solver_step,
        }
        .horizon()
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
        if p != self.params {
            self.params = p;
            self.derive_constants();
            self.changed();
        }
        Ok(())
    }

    /// Checks a state decoded from outside: parameters and inputs within their domains and
    /// a finite time (the states are checked where they are used, as those an external
    /// integrator sets).
    pub fn check_restored(&self) -> Result<(), CoreError> {
        self.params.validate()?;
        self.inputs.validate()?;
        if !self.time.is_finite() {
            return Err(CoreError::InvalidParameter {
                name: "time",
                value: self.time,
                reason: "must be finite",
            });
        }
        Ok(())
    }

    /// Changes inputs; they are validated before they are taken.
    pub fn set_inputs(&mut self, edit: impl FnOnce(&mut Inputs)) -> Result<(), CoreError> {
        let mut i = self.inputs;
        edit(&mut i);
        i.validate()?;
        if i != self.inputs {
            let negligible = self.inputs.differs_negligibly_from(&i);
            self.inputs = i;
            if negligible {
                // Masters that interpolate inputs between equal table values wobble them by
                // an ulp: that starts no transient, so the stiff solver's step in flight
                // (whose error it would not change measurably) goes on.
                self.invalidate();
                self.rate_now = None;
            } else {
                self.changed();
            }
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
        Frame::of(&self.inputs.as_array())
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

    fn plant_state<T: Real>(y: &SVector<T, N>) -> PlantState<T> {
        PlantState {
            line_current: v2(y, ix::LINE),
            shunt1_current: v2(y, ix::SH1),
            shunt2_current: v2(y, ix::SH2),
            capacitor_voltage: v2(y, ix::VC),
            dc_energy: y[ix::W],
        }
    }

    /// References and converter voltages for state `y` and believed receiving voltage `v_ru`.
    fn closed_loop<T: Real>(
        &self,
        f: &Frame<T>,
        y: &SVector<T, N>,
        v_ru: &Vector2<T>,
    ) -> Signals<T> {
        let x = Self::plant_state(y);
        // Guard only the square root: a collapsed link is reported after the step.
        let v_dc = self.plant_c.dc_voltage(x.dc_energy.max(T::zero()));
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
    fn rate<T: Real>(
        &self,
        f: &Frame<T>,
        y: &SVector<T, N>,
        v_ru: &Vector2<T>,
        t: f64,
        in_window: bool,
    ) -> SVector<T, N> {
        let x = Self::plant_state(y);
        let s = self.closed_loop(f, y, v_ru);
        let dx = plant::derivative(
            &self.plant_c,
            &x,
            &f.v_s,
            &f.v_r,
            &s.u1,
            &s.u2,
            self.params.v_chopper,
        );
        let mut d = SVector::<T, N>::zeros();
        put(&mut d, ix::LINE, &dx.line_current);
        put(&mut d, ix::SH1, &dx.shunt1_current);
        put(&mut d, ix::SH2, &dx.shunt2_current);
        put(&mut d, ix::VC, &dx.capacitor_voltage);
        d[ix::W] = dx.dc_energy;
        d[ix::XDC] = if s.refs.dc_limited {
            T::zero()
        } else {
            T::from(self.params.v_dc_ref) - s.v_dc
        };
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
            d[m + 2] = e_p.abs() * age;
            d[m + 3] = e_q * e_q;
            d[m + 4] = e_q.abs();
            d[m + 5] = e_q.abs() * age;
            d[m + 6] = s.u1.x * s.u1.x;
            d[m + 7] = s.u1.y * s.u1.y;
            d[m + 8] = s.u2.x * s.u2.x;
            d[m + 9] = s.u2.y * s.u2.y;
        }
        d
    }

    /// Advances the observer by `h` to `t1` with the measurements following `hold`, for
    /// either converter model; an observer too stiff to integrate or an estimate that left
    /// the physical range is an error (the observer may then be left part-way).
    fn advance_observer_with(&mut self, h: f64, t1: f64, hold: &Hold) -> Result<(), CoreError> {
        let o = &mut self.observer;
        o.advance(&self.obs_gains, h, t1, self.params.solver_step, hold)
            .map_err(|stiffness| CoreError::ObserverTooStiff {
                stiffness,
                time: t1,
            })?;
        let healthy = o
            .theta_hat
            .iter()
            .chain(o.v_ru.iter())
            .chain(o.z_hat.iter())
            .all(|v| v.is_finite() && v.abs() < DIVERGENCE_LIMIT);
        match healthy {
            true => Ok(()),
            false => Err(CoreError::Diverged {
                variable: "vr_hat",
                value: o.theta_hat.norm(),
                time: t1,
            }),
        }
    }

    /// The receiving voltage the controller uses at the current time.
    fn v_ru_now(&self, f: &Frame) -> Vector2<f64> {
        self.v_ru_with(f, &self.observer.v_ru)
    }

    /// The receiving voltage the controller uses at the current time when the observer's
    /// filtered estimate is `filtered`: that estimate in the decentralised mode, else the
    /// measured v_r, or its delayed sample (which the current inputs do not move).
    fn v_ru_with<T: Real>(&self, f: &Frame<T>, filtered: &Vector2<T>) -> Vector2<T> {
        if self.params.observer {
            *filtered
        } else if self.delay.is_active() {
            constant(&self.delay.delayed(self.time, &values(&f.v_r)))
        } else {
            f.v_r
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
        self.three_level = None;
        if self.params.converter_model == ConverterModel::ThreeLevel {
            self.start_three_level()?;
        }
        self.phase = Phase::Running;
        self.changed();
        self.refresh_outputs()
    }

    /// Integrates to `t_end` with the inputs held. On error the state stays at the last
    /// good step and the instance is marked failed.
    pub fn advance_to(&mut self, t_end: f64) -> Result<(), CoreError> {
        match self.three_level {
            Some(_) => self.advance_three_level(t_end),
            None => self.advance_within(t_end, MAX_STEPS_PER_CALL),
        }
    }

    /// `t_end` snapped to the solver grid, if the instance may step there: initialised, not
    /// backwards, within the grid's horizon and the per-call step limit. Resolves the
    /// inputs for the steps to come.
    fn checked_target(&mut self, t_end: f64) -> Result<f64, CoreError> {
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
        Ok(t_end)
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
        // A step in flight assumed the inputs of its start: restart from the current point.
        self.flight = None;
        self.implicit = false;
        self.jacobian = None;
        self.w_factors = None;
    }

    /// The outputs as of the last [`Hpfc::refresh_outputs`].
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    fn compute_outputs(&self) -> Outputs {
        if let Some(tl) = &self.three_level {
            return self.three_level_outputs(tl);
        }
        let o = &self.observer;
        self.average_outputs(&self.frame(), &self.y, &o.theta_hat, &o.v_ru)
    }

    /// The average model's outputs for inputs `f`, plant solver states `y` and the observer's
    /// estimate `theta_hat` and filtered estimate `filtered`, at the current time.
    fn average_outputs<T: Real>(
        &self,
        f: &Frame<T>,
        y: &SVector<T, N>,
        theta_hat: &Vector2<T>,
        filtered: &Vector2<T>,
    ) -> Outputs<T> {
        let x = Self::plant_state(y);
        let v_ru = self.v_ru_with(f, filtered);
        let s = self.closed_loop(f, y, &v_ru);
        let (p_r, q_r) = port_power(&f.v_r, &x.line_current);
        let (p_s, q_s) = port_power(&f.v_s, &(x.capacitor_current() - x.shunt1_current));
        let (c1, c2) = self.converters();
        let l1 = abs_sum(&(x.shunt1_current - s.refs.shunt1)) * c1.l_hat;
        let l2 = abs_sum(&(x.shunt2_current - s.refs.shunt2)) * c2.l_hat;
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
            vr_hat: arr(theta_hat),
            vr_used: arr(&v_ru),
            vr_error: arr(&(theta_hat - f.v_r)),
            lyapunov: l1 + l2,
            mise_p: m(0),
            miae_p: m(1),
            mitae_p: m(2),
            mise_q: m(3),
            miae_q: m(4),
            mitae_q: m(5),
            effort: [m(6), m(7), m(8), m(9)],
            ..self.phase_outputs(f, &x, &s, p_r, q_r, p_s, q_s)
        }
    }

    /// The average model's three-phase view at the frame angle w t: phase quantities of
    /// the dq vectors, both DC halves at v_dc, port powers as they are.
    #[allow(clippy::too_many_arguments)]
    fn phase_outputs<T: Real>(
        &self,
        _f: &Frame<T>,
        x: &PlantState<T>,
        s: &Signals<T>,
        p_r: T,
        q_r: T,
        p_s: T,
        q_s: T,
    ) -> Outputs<T> {
        let angle = self.plant_c.w * self.time;
        let abc = |v: &Vector2<T>| crate::npc::phases(&crate::npc::rotate(v, angle));
        Outputs {
            u1_abc: abc(&s.u1),
            u2_abc: abc(&s.u2),
            i_abc: abc(&x.line_current),
            i_sh1_abc: abc(&x.shunt1_current),
            i_sh2_abc: abc(&x.shunt2_current),
            v_c1: s.v_dc,
            v_c2: s.v_dc,
            v_np: T::zero(),
            p_r_inst: p_r,
            q_r_inst: q_r,
            p_s_inst: p_s,
            q_s_inst: q_s,
            ..Outputs::default()
        }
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
    if a.converter_model != b.converter_model {
        return Some("converter_model");
    }
    if a.f_carrier != b.f_carrier {
        return Some("f_carrier");
    }
    if a.solver != b.solver {
        return Some("solver");
    }
    None
}

#[cfg(test)]
mod jacobian_tests;
#[cfg(test)]
mod stiff_tests;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod three_level_tests;

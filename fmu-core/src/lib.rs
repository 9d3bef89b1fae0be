//! # fmu-core: the HPFC model behind `hpfc.fmu`
//!
//! The hybrid power flow controller of Shotorbani et al. (JOAPE 2017) as docs/model.md
//! describes it: the circuit in two models on the same elements ([`circuit`]: the 9-state
//! average model of two shunt converters and a series capacitor, and the three-level NPC
//! converters with their modulator), the controller ([`control`]: the feed-forward power
//! loop and the four current laws FT-C, ECN-C, DFT-C and PI-C), the adaptive observer of
//! the decentralised mode ([`observer`]), the communication delay of the centralised mode
//! ([`delay`]), the solvers ([`solver`]), and the performance measures of the paper's
//! Eq. 32, all stepped by [`Hpfc`] ([`model`]). Each state's facts are written once
//! ([`facts`]). Pure Rust on nalgebra, no FFI: [`fmi`] is its variable table behind the
//! `fmi-model` trait, and `fmi-abi` makes the C ABI of it.
//!
//! ## Solver
//!
//! The states split into two groups with very different speeds.
//!
//! * The plant, the DC-voltage and PI integrators and the performance integrals (24 states)
//!   are integrated by the Dormand-Prince 5(4) pair with error control
//!   (`solver_tolerance`, default 1e-7, on each state relative to its scale). Its steps are
//!   `solver_step 2^k` (default 5 us, k from -4 to 6: 0.31 us to 320 us), so that the
//!   observer's propagators for them can be computed once and kept. A step whose error
//!   estimate exceeds the tolerance is repeated at a lower rung; a step well inside it
//!   lets the next one double. The fastest dynamics are the lightly damped
//!   line/series-capacitor resonance near 3.3 kHz and the non-Lipschitz `sig^alpha` term,
//!   whose stiffness near e = 0 limits the steps in the steady states to some 40-100 us.
//! * The adaptive observer has time constants near 1 us. Its gain matrices are integrated
//!   with RK4 sub-steps sized to their stiffness until they settle (about 50 us; the plant
//!   stays at steps of at most `solver_step` until then), then frozen; from then on the
//!   observer is linear and is advanced exactly by matrix exponentials with the measured
//!   line current and node voltage taken as linear over the step (see [`observer`]).
//!   Within a plant step the filtered estimate v_r^u that the references use is
//!   extrapolated to second order from the step's start; the error control also weighs the
//!   gap between that extrapolation and the observer's result, scaled by how far it can
//!   move the converter currents within the step.
//!
//! Steps end at every communication point and at the bounds of the metrics window, and
//! inputs are held constant over a communication step. The results therefore depend on
//! how the master splits time only at the level of the tolerance (P_r within 1e-6 between
//! communication steps of 1e-3 and 1e-5 s in scenario 1).
//!
//! DFT-C samples its sign once per `solver_step` like a digital controller, and the
//! communication delay is a line of samples: these, and `solver_tolerance = 0`, use
//! classical RK4 on the fixed grid `solver_step` anchored at t = 0 (see [`solver`]). There,
//! communication points on the grid give results that do not depend at all on how the
//! master splits time.
//!
//! Every step ends with a check: a non-finite state, a current or voltage beyond 1000 pu,
//! or a DC-link energy `<= 0` stops the run with a [`CoreError`], never a NaN.

pub mod circuit;
pub mod control;
pub mod delay;
pub mod dq;
pub mod dual;
pub mod error;
pub mod facts;
pub mod fmi;
pub mod model;
pub mod observer;
pub mod params;
pub mod scenario;
pub mod solver;

pub use error::CoreError;
pub use model::{Hpfc, Inputs, Outputs, Phase};
pub use params::{BranchParams, ControllerKind, ConverterModel, Parameters, SolverKind};

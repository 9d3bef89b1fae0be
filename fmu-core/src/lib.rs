//! # fmu-core: the HPFC model behind `hpfc.fmu`
//!
//! The hybrid power flow controller of Shotorbani et al. (JOAPE 2017) as specified in the
//! project's `MODEL.md`: the 9-state average model of two shunt converters and a series
//! capacitor ([`plant`]), the feed-forward power loop ([`reference`]), the four current
//! controllers FT-C, ECN-C, DFT-C and PI-C ([`control`]), the adaptive observer of the
//! decentralised mode ([`observer`]), the communication delay of the centralised mode
//! ([`delay`]), and the performance measures of the paper's Eq. 32, all stepped by
//! [`Hpfc`]. Pure Rust on nalgebra; this crate knows nothing of FMI (that is `fmi-abi`).
//!
//! ## Solver
//!
//! The states split into two groups with very different speeds.
//!
//! * The plant, the DC-voltage and PI integrators and the performance integrals (24 states)
//!   are integrated by classical fourth-order Runge-Kutta with a fixed step `h`
//!   (`solver_step`, default 5 us). The fastest of their dynamics is the lightly damped
//!   line/series-capacitor resonance near 3.3 kHz (`h w = 0.1` at the default step, well
//!   inside RK4's stability region and accurate to ~1e-7 per period), and the
//!   non-Lipschitz `sig^alpha` and discontinuous sign terms, which RK4 resolves down to an
//!   error band of size `(h beta / 2 L)^(1/(1-alpha))` (below 1e-12 pu at the defaults).
//! * The adaptive observer has time constants near 1 us. Its gain matrices are integrated
//!   with RK4 sub-steps sized to their stiffness until they settle (about 50 us), then
//!   frozen; from then on the observer is linear and is advanced exactly by a matrix
//!   exponential with the measured line current and node voltage taken as linear over the
//!   step (see [`observer`]). Within an RK4 step the filtered estimate v_r^u that the
//!   references use is extrapolated linearly from the step's start.
//!
//! Step control: there is no error-based step adaptation. Internal steps end at every
//! multiple of `h` (the grid is anchored at t = 0), at the bounds of the metrics window and
//! at every communication point. Communication points on the grid therefore give results
//! that do not depend on how the master splits time; an off-grid point adds one shortened
//! step (see [`solver`]). Inputs are held constant over a communication step.
//!
//! Every step ends with a check: a non-finite state, a current or voltage beyond 1000 pu,
//! or a DC-link energy `<= 0` stops the run with a [`CoreError`], never a NaN.

pub mod control;
pub mod delay;
pub mod dq;
pub mod error;
pub mod model;
pub mod observer;
pub mod params;
pub mod plant;
pub mod reference;
pub mod scenario;
pub mod solver;

pub use error::CoreError;
pub use model::{Hpfc, Inputs, Outputs, Phase};
pub use params::{BranchParams, ControllerKind, Parameters};

//! The Model Exchange view of the average model: its continuous states (the closed loop's
//! then the observer's), their derivatives, nominals and time events.

use super::closed_loop::{Frame, measurements, v2};
use super::states::{LOOP_STATES, N};
use super::{Hpfc, N_CONTINUOUS, continuous_state_names};
use crate::dual::Real;
use crate::error::CoreError;
use crate::observer::{
    AdaptiveObserver, N_OBSERVER, PACKED_STATES, PACKED_V_RU, Packed, packed_rate,
};
use crate::params::{ControllerKind, ConverterModel};
use nalgebra::SVector;

impl Hpfc {
    /// Derivatives of the continuous states as of the last [`Hpfc::refresh_derivatives`].
    pub fn derivatives(&self) -> &SVector<f64, N_CONTINUOUS> {
        &self.core.derivatives
    }

    /// Why this configuration has no Model Exchange form, if it has none.
    pub fn model_exchange_support(&self) -> Result<(), CoreError> {
        if self.core.params.converter_model == ConverterModel::ThreeLevel {
            return Err(CoreError::NotInModelExchange {
                reason: "the three-level converters switch at instants set by the PWM carrier and a sampled controller, which is no ODE (converter_model = 2)",
            });
        }
        if self.core.params.controller == ControllerKind::DiscontinuousFiniteTime {
            return Err(CoreError::NotInModelExchange {
                reason: "DFT-C's plain sign makes the continuous-time loop a sliding mode with unbounded switching (controller = 3)",
            });
        }
        if !self.core.params.observer && self.core.params.comm_delay > 0.0 {
            return Err(CoreError::NotInModelExchange {
                reason: "the communication delay (comm_delay > 0) is a delay line, not an ODE",
            });
        }
        Ok(())
    }

    /// The continuous states: the plant solver's, then the observer's.
    pub fn continuous_states(&self) -> SVector<f64, N_CONTINUOUS> {
        let mut x = SVector::<f64, N_CONTINUOUS>::zeros();
        x.fixed_rows_mut::<N>(0).copy_from(&self.core.y);
        x.fixed_rows_mut::<N_OBSERVER>(N)
            .copy_from(&self.core.observer.packed());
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
        self.core.y.copy_from_slice(&x[..N]);
        self.core.observer.set_packed(&observer);
        self.changed();
        Ok(())
    }

    /// Checks states given by an external integrator for the faults a step would report.
    pub fn check_continuous_states(&self) -> Result<(), CoreError> {
        self.core.check(&self.core.y, self.core.time)
    }

    /// Sets the time of the Model Exchange form.
    pub fn set_time(&mut self, t: f64) {
        self.core.time = t;
        self.changed();
    }

    /// The next time at which the right-hand side jumps (the metric window's bounds).
    pub fn next_time_event(&self) -> Option<f64> {
        [
            self.core.params.metric_t_start,
            self.core.params.metric_t_end,
        ]
        .into_iter()
        .find(|&t| t > self.core.time)
    }

    /// Nominal magnitudes of the continuous states.
    pub fn continuous_state_nominals() -> SVector<f64, N_CONTINUOUS> {
        let facts = LOOP_STATES.iter().chain(&PACKED_STATES);
        SVector::from_iterator(facts.map(|f| f.nominal))
    }

    pub(super) fn compute_derivatives(&self) -> SVector<f64, N_CONTINUOUS> {
        self.derivatives_at(&self.core.frame(), &self.continuous_states())
    }

    /// The Model Exchange right-hand side for inputs `f` and continuous states `x` at the
    /// current time.
    pub(super) fn derivatives_at<T: Real>(
        &self,
        f: &Frame<T>,
        x: &SVector<T, N_CONTINUOUS>,
    ) -> SVector<T, N_CONTINUOUS> {
        let y: SVector<T, N> = x.fixed_rows::<N>(0).into();
        let observer: SVector<T, N_OBSERVER> = x.fixed_rows::<N_OBSERVER>(N).into();
        let v_ru = self.core.v_ru_with(f, &v2(&observer, PACKED_V_RU));
        let t = self.core.time;
        let in_window = t >= self.core.params.metric_t_start && t < self.core.params.metric_t_end;
        let mut d = SVector::<T, N_CONTINUOUS>::zeros();
        d.fixed_rows_mut::<N>(0)
            .copy_from(&self.core.rate(f, &y, &v_ru, t, in_window));
        d.fixed_rows_mut::<N_OBSERVER>(N).copy_from(&packed_rate(
            &self.core.obs_gains,
            &observer,
            &measurements(f, &y),
        ));
        d
    }

    /// Time derivative of the plant solver's states at the current state (for tests and linearisation).
    pub fn state_rate(&self) -> SVector<f64, N> {
        let f = self.core.frame();
        let v_ru = self.core.v_ru_now(&f);
        self.core
            .rate(&f, &self.core.y, &v_ru, self.core.time, false)
    }
}

//! [`export_fmi3!`]: the exported `fmi3*` symbols of one FMU's shared library.

/// Emits the `#[no_mangle] extern "C"` functions of FMI 3.0 (every function of the
/// standard's headers: Co-Simulation, Model Exchange, and the Scheduled Execution and clock
/// functions, which answer that they are not supported) for the model type `$model`, each
/// a call of the generic function of the same name in [`crate::fmi3::exports`]. It may be
/// used next to [`crate::export_fmi2!`] in the same library: the two sets of names are
/// disjoint, and one library then serves the FMI 2.0 and the FMI 3.0 FMU.
///
/// ```ignore
/// pub mod exports {
///     fmi_abi::export_fmi2!(my_model::MyModel);
///     fmi_abi::export_fmi3!(my_model::MyModel);
/// }
/// ```
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        use $crate::fmi3::ffi as __fmi3;

        #[unsafe(no_mangle)]
        pub extern "C" fn fmi3GetVersion() -> *const __fmi3::fmi3Char {
            $crate::fmi3::exports::fmi3GetVersion()
        }

        /// # Safety
        /// The FMI 3.0 contract of `fmi3FreeInstance`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3FreeInstance(instance: __fmi3::fmi3Instance) {
            // SAFETY: the master calls fmi3FreeInstance under the FMI 3.0 contract, which
            // is the generic function's `# Safety` requirement.
            unsafe { $crate::fmi3::exports::fmi3FreeInstance::<$model>(instance) }
        }

        $crate::__export_fmi3_functions! {
            $model;
        fmi3SetDebugLogging(instance: __fmi3::fmi3Instance, logging_on: __fmi3::fmi3Boolean, n_categories: usize, categories: *const __fmi3::fmi3String) -> __fmi3::fmi3Status;
        fmi3InstantiateModelExchange(instance_name: __fmi3::fmi3String, token: __fmi3::fmi3String, resource_path: __fmi3::fmi3String, visible: __fmi3::fmi3Boolean, logging_on: __fmi3::fmi3Boolean, env: __fmi3::fmi3InstanceEnvironment, log_message: __fmi3::fmi3LogMessageCallback) -> __fmi3::fmi3Instance;
        fmi3InstantiateCoSimulation(instance_name: __fmi3::fmi3String, token: __fmi3::fmi3String, resource_path: __fmi3::fmi3String, visible: __fmi3::fmi3Boolean, logging_on: __fmi3::fmi3Boolean, event_mode_used: __fmi3::fmi3Boolean, early_return_allowed: __fmi3::fmi3Boolean, required: *const __fmi3::fmi3ValueReference, n_required: usize, env: __fmi3::fmi3InstanceEnvironment, log_message: __fmi3::fmi3LogMessageCallback, intermediate_update: __fmi3::fmi3IntermediateUpdateCallback) -> __fmi3::fmi3Instance;
        fmi3InstantiateScheduledExecution(instance_name: __fmi3::fmi3String, token: __fmi3::fmi3String, resource_path: __fmi3::fmi3String, visible: __fmi3::fmi3Boolean, logging_on: __fmi3::fmi3Boolean, env: __fmi3::fmi3InstanceEnvironment, log_message: __fmi3::fmi3LogMessageCallback, clock_update: __fmi3::fmi3ClockUpdateCallback, lock_preemption: __fmi3::fmi3LockPreemptionCallback, unlock_preemption: __fmi3::fmi3UnlockPreemptionCallback) -> __fmi3::fmi3Instance;
        fmi3EnterInitializationMode(instance: __fmi3::fmi3Instance, tolerance_defined: __fmi3::fmi3Boolean, tolerance: f64, start_time: f64, stop_time_defined: __fmi3::fmi3Boolean, stop_time: f64) -> __fmi3::fmi3Status;
        fmi3ExitInitializationMode(instance: __fmi3::fmi3Instance) -> __fmi3::fmi3Status;
        fmi3EnterEventMode(instance: __fmi3::fmi3Instance) -> __fmi3::fmi3Status;
        fmi3Terminate(instance: __fmi3::fmi3Instance) -> __fmi3::fmi3Status;
        fmi3Reset(instance: __fmi3::fmi3Instance) -> __fmi3::fmi3Status;
        fmi3GetFloat32(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut f32, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetFloat64(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut f64, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetInt8(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut i8, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetUInt8(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut u8, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetInt16(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut i16, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetUInt16(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut u16, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetInt32(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut i32, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetUInt32(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut u32, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetInt64(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut i64, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetUInt64(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut u64, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetBoolean(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut __fmi3::fmi3Boolean, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetString(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut __fmi3::fmi3String, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetFloat32(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const f32, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetFloat64(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const f64, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetInt8(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const i8, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetUInt8(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const u8, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetInt16(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const i16, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetUInt16(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const u16, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetInt32(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const i32, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetUInt32(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const u32, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetInt64(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const i64, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetUInt64(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const u64, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetBoolean(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const __fmi3::fmi3Boolean, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetString(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const __fmi3::fmi3String, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetBinary(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, sizes: *mut usize, values: *mut __fmi3::fmi3Binary, n_values: usize) -> __fmi3::fmi3Status;
        fmi3SetBinary(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, sizes: *const usize, values: *const __fmi3::fmi3Binary, n_values: usize) -> __fmi3::fmi3Status;
        fmi3GetClock(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *mut __fmi3::fmi3Clock) -> __fmi3::fmi3Status;
        fmi3SetClock(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, values: *const __fmi3::fmi3Clock) -> __fmi3::fmi3Status;
        fmi3GetNumberOfVariableDependencies(instance: __fmi3::fmi3Instance, vr: __fmi3::fmi3ValueReference, n: *mut usize) -> __fmi3::fmi3Status;
        fmi3GetVariableDependencies(instance: __fmi3::fmi3Instance, dependent: __fmi3::fmi3ValueReference, element_indices_of_dependent: *mut usize, independents: *mut __fmi3::fmi3ValueReference, element_indices_of_independents: *mut usize, kinds: *mut __fmi3::fmi3DependencyKind, n: usize) -> __fmi3::fmi3Status;
        fmi3GetFMUState(instance: __fmi3::fmi3Instance, state: *mut __fmi3::fmi3FMUState) -> __fmi3::fmi3Status;
        fmi3SetFMUState(instance: __fmi3::fmi3Instance, state: __fmi3::fmi3FMUState) -> __fmi3::fmi3Status;
        fmi3FreeFMUState(instance: __fmi3::fmi3Instance, state: *mut __fmi3::fmi3FMUState) -> __fmi3::fmi3Status;
        fmi3SerializedFMUStateSize(instance: __fmi3::fmi3Instance, state: __fmi3::fmi3FMUState, size: *mut usize) -> __fmi3::fmi3Status;
        fmi3SerializeFMUState(instance: __fmi3::fmi3Instance, state: __fmi3::fmi3FMUState, bytes: *mut u8, size: usize) -> __fmi3::fmi3Status;
        fmi3DeserializeFMUState(instance: __fmi3::fmi3Instance, bytes: *const u8, size: usize, state: *mut __fmi3::fmi3FMUState) -> __fmi3::fmi3Status;
        fmi3GetDirectionalDerivative(instance: __fmi3::fmi3Instance, unknowns: *const __fmi3::fmi3ValueReference, n_unknowns: usize, knowns: *const __fmi3::fmi3ValueReference, n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64, n_sensitivity: usize) -> __fmi3::fmi3Status;
        fmi3GetAdjointDerivative(instance: __fmi3::fmi3Instance, unknowns: *const __fmi3::fmi3ValueReference, n_unknowns: usize, knowns: *const __fmi3::fmi3ValueReference, n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64, n_sensitivity: usize) -> __fmi3::fmi3Status;
        fmi3EnterConfigurationMode(instance: __fmi3::fmi3Instance) -> __fmi3::fmi3Status;
        fmi3ExitConfigurationMode(instance: __fmi3::fmi3Instance) -> __fmi3::fmi3Status;
        fmi3GetIntervalDecimal(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, intervals: *mut f64, qualifiers: *mut __fmi3::fmi3IntervalQualifier) -> __fmi3::fmi3Status;
        fmi3GetIntervalFraction(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, counters: *mut u64, resolutions: *mut u64, qualifiers: *mut __fmi3::fmi3IntervalQualifier) -> __fmi3::fmi3Status;
        fmi3GetShiftDecimal(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, shifts: *mut f64) -> __fmi3::fmi3Status;
        fmi3GetShiftFraction(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, counters: *mut u64, resolutions: *mut u64) -> __fmi3::fmi3Status;
        fmi3SetIntervalDecimal(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, intervals: *const f64) -> __fmi3::fmi3Status;
        fmi3SetIntervalFraction(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, counters: *const u64, resolutions: *const u64) -> __fmi3::fmi3Status;
        fmi3SetShiftDecimal(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, shifts: *const f64) -> __fmi3::fmi3Status;
        fmi3SetShiftFraction(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, counters: *const u64, resolutions: *const u64) -> __fmi3::fmi3Status;
        fmi3EvaluateDiscreteStates(instance: __fmi3::fmi3Instance) -> __fmi3::fmi3Status;
        fmi3UpdateDiscreteStates(instance: __fmi3::fmi3Instance, discrete_states_need_update: *mut __fmi3::fmi3Boolean, terminate_simulation: *mut __fmi3::fmi3Boolean, nominals_changed: *mut __fmi3::fmi3Boolean, values_changed: *mut __fmi3::fmi3Boolean, next_event_time_defined: *mut __fmi3::fmi3Boolean, next_event_time: *mut f64) -> __fmi3::fmi3Status;
        fmi3EnterContinuousTimeMode(instance: __fmi3::fmi3Instance) -> __fmi3::fmi3Status;
        fmi3CompletedIntegratorStep(instance: __fmi3::fmi3Instance, no_set_prior: __fmi3::fmi3Boolean, enter_event_mode: *mut __fmi3::fmi3Boolean, terminate_simulation: *mut __fmi3::fmi3Boolean) -> __fmi3::fmi3Status;
        fmi3SetTime(instance: __fmi3::fmi3Instance, time: f64) -> __fmi3::fmi3Status;
        fmi3SetContinuousStates(instance: __fmi3::fmi3Instance, x: *const f64, nx: usize) -> __fmi3::fmi3Status;
        fmi3GetContinuousStateDerivatives(instance: __fmi3::fmi3Instance, dx: *mut f64, nx: usize) -> __fmi3::fmi3Status;
        fmi3GetEventIndicators(instance: __fmi3::fmi3Instance, indicators: *mut f64, n: usize) -> __fmi3::fmi3Status;
        fmi3GetContinuousStates(instance: __fmi3::fmi3Instance, x: *mut f64, nx: usize) -> __fmi3::fmi3Status;
        fmi3GetNominalsOfContinuousStates(instance: __fmi3::fmi3Instance, x: *mut f64, nx: usize) -> __fmi3::fmi3Status;
        fmi3GetNumberOfEventIndicators(instance: __fmi3::fmi3Instance, n: *mut usize) -> __fmi3::fmi3Status;
        fmi3GetNumberOfContinuousStates(instance: __fmi3::fmi3Instance, n: *mut usize) -> __fmi3::fmi3Status;
        fmi3EnterStepMode(instance: __fmi3::fmi3Instance) -> __fmi3::fmi3Status;
        fmi3GetOutputDerivatives(instance: __fmi3::fmi3Instance, vr: *const __fmi3::fmi3ValueReference, nvr: usize, orders: *const i32, values: *mut f64, n_values: usize) -> __fmi3::fmi3Status;
        fmi3DoStep(instance: __fmi3::fmi3Instance, t: f64, h: f64, no_set_prior: __fmi3::fmi3Boolean, event_handling_needed: *mut __fmi3::fmi3Boolean, terminate_simulation: *mut __fmi3::fmi3Boolean, early_return: *mut __fmi3::fmi3Boolean, last_successful_time: *mut f64) -> __fmi3::fmi3Status;
        fmi3ActivateModelPartition(instance: __fmi3::fmi3Instance, clock: __fmi3::fmi3ValueReference, activation_time: f64) -> __fmi3::fmi3Status;
        }
    };
}

/// One exported function per line of [`export_fmi3!`]'s list.
#[doc(hidden)]
#[macro_export]
macro_rules! __export_fmi3_functions {
    ($model:ty; $($name:ident($($arg:ident: $t:ty),*) -> $ret:ty;)*) => {
        $(
            /// # Safety
            /// The FMI 3.0 contract of the function of this name.
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $name($($arg: $t),*) -> $ret {
                // SAFETY: the master calls the function under the FMI 3.0 contract, which is
                // the generic function's `# Safety` requirement.
                unsafe { $crate::fmi3::exports::$name::<$model>($($arg),*) }
            }
        )*
    };
}

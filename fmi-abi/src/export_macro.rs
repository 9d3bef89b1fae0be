//! [`export_fmi2!`]: the 44 exported `fmi2*` symbols of one FMU's shared library.

/// Emits the 44 `#[no_mangle] extern "C"` functions of FMI 2.0 (the 34 of Co-Simulation and
/// the 10 that Model Exchange adds) for the model type `$model`, each a one-line call of the
/// generic function of the same name in [`crate::exports`]. An FMU's cdylib crate is this
/// macro and nothing else:
///
/// ```ignore
/// pub mod exports {
///     fmi_abi::export_fmi2!(my_model::MyModel);
/// }
/// ```
///
/// A library exports one model: the symbols are unmangled, so the macro may be used once
/// per linked library.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        #[unsafe(no_mangle)]
        pub extern "C" fn fmi2GetTypesPlatform() -> *const $crate::ffi::fmi2Char {
            $crate::exports::fmi2GetTypesPlatform()
        }
        #[unsafe(no_mangle)]
        pub extern "C" fn fmi2GetVersion() -> *const $crate::ffi::fmi2Char {
            $crate::exports::fmi2GetVersion()
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2Instantiate`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2Instantiate(
            instance_name: $crate::ffi::fmi2String,
            fmu_type: $crate::ffi::fmi2Type,
            fmu_guid: $crate::ffi::fmi2String,
            resource_location: $crate::ffi::fmi2String,
            functions: *const $crate::ffi::fmi2CallbackFunctions,
            visible: $crate::ffi::fmi2Boolean,
            logging_on: $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Component {
            // SAFETY: the master calls fmi2Instantiate under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe {
                $crate::exports::fmi2Instantiate::<$model>(
                    instance_name,
                    fmu_type,
                    fmu_guid,
                    resource_location,
                    functions,
                    visible,
                    logging_on,
                )
            }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2FreeInstance`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2FreeInstance(c: $crate::ffi::fmi2Component) {
            // SAFETY: the master calls fmi2FreeInstance under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2FreeInstance::<$model>(c) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SetDebugLogging`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetDebugLogging(
            c: $crate::ffi::fmi2Component,
            logging_on: $crate::ffi::fmi2Boolean,
            n: usize,
            categories: *const $crate::ffi::fmi2String,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SetDebugLogging under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2SetDebugLogging::<$model>(c, logging_on, n, categories) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SetupExperiment`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetupExperiment(
            c: $crate::ffi::fmi2Component,
            tolerance_defined: $crate::ffi::fmi2Boolean,
            tolerance: $crate::ffi::fmi2Real,
            start_time: $crate::ffi::fmi2Real,
            stop_time_defined: $crate::ffi::fmi2Boolean,
            stop_time: $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SetupExperiment under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe {
                $crate::exports::fmi2SetupExperiment::<$model>(
                    c,
                    tolerance_defined,
                    tolerance,
                    start_time,
                    stop_time_defined,
                    stop_time,
                )
            }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2EnterInitializationMode`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2EnterInitializationMode(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2EnterInitializationMode under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2EnterInitializationMode::<$model>(c) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2ExitInitializationMode`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2ExitInitializationMode(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2ExitInitializationMode under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2ExitInitializationMode::<$model>(c) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2Terminate`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2Terminate(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2Terminate under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2Terminate::<$model>(c) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2Reset`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2Reset(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2Reset under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2Reset::<$model>(c) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetString`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetString(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::ffi::fmi2String,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetString under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetString::<$model>(c, vr, nvr, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SetString`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetString(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::ffi::fmi2String,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SetString under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2SetString::<$model>(c, vr, nvr, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetFMUstate`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetFMUstate(
            c: $crate::ffi::fmi2Component,
            state: *mut $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetFMUstate under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetFMUstate::<$model>(c, state) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SetFMUstate`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetFMUstate(
            c: $crate::ffi::fmi2Component,
            state: $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SetFMUstate under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2SetFMUstate::<$model>(c, state) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2FreeFMUstate`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2FreeFMUstate(
            c: $crate::ffi::fmi2Component,
            state: *mut $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2FreeFMUstate under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2FreeFMUstate::<$model>(c, state) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SerializedFMUstateSize`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
            c: $crate::ffi::fmi2Component,
            state: $crate::ffi::fmi2FMUstate,
            size: *mut usize,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SerializedFMUstateSize under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2SerializedFMUstateSize::<$model>(c, state, size) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SerializeFMUstate`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SerializeFMUstate(
            c: $crate::ffi::fmi2Component,
            state: $crate::ffi::fmi2FMUstate,
            bytes: *mut $crate::ffi::fmi2Byte,
            size: usize,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SerializeFMUstate under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2SerializeFMUstate::<$model>(c, state, bytes, size) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2DeSerializeFMUstate`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
            c: $crate::ffi::fmi2Component,
            bytes: *const $crate::ffi::fmi2Byte,
            size: usize,
            state: *mut $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2DeSerializeFMUstate under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2DeSerializeFMUstate::<$model>(c, bytes, size, state) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetDirectionalDerivative`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
            c: $crate::ffi::fmi2Component,
            unknown: *const $crate::ffi::fmi2ValueReference,
            n_unknown: usize,
            known: *const $crate::ffi::fmi2ValueReference,
            n_known: usize,
            dv_known: *const $crate::ffi::fmi2Real,
            dv_unknown: *mut $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetDirectionalDerivative under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe {
                $crate::exports::fmi2GetDirectionalDerivative::<$model>(
                    c, unknown, n_unknown, known, n_known, dv_known, dv_unknown,
                )
            }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SetRealInputDerivatives`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            order: *const $crate::ffi::fmi2Integer,
            value: *const $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SetRealInputDerivatives under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe {
                $crate::exports::fmi2SetRealInputDerivatives::<$model>(c, vr, nvr, order, value)
            }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetRealOutputDerivatives`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            order: *const $crate::ffi::fmi2Integer,
            value: *mut $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetRealOutputDerivatives under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe {
                $crate::exports::fmi2GetRealOutputDerivatives::<$model>(c, vr, nvr, order, value)
            }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2DoStep`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2DoStep(
            c: $crate::ffi::fmi2Component,
            t: $crate::ffi::fmi2Real,
            h: $crate::ffi::fmi2Real,
            no_set_prior: $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2DoStep under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2DoStep::<$model>(c, t, h, no_set_prior) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2CancelStep`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2CancelStep(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2CancelStep under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2CancelStep::<$model>(c) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetStatus`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetStatus(
            c: $crate::ffi::fmi2Component,
            kind: $crate::ffi::fmi2StatusKind,
            value: *mut $crate::ffi::fmi2Status,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetStatus under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetStatus::<$model>(c, kind, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetRealStatus`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetRealStatus(
            c: $crate::ffi::fmi2Component,
            kind: $crate::ffi::fmi2StatusKind,
            value: *mut $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetRealStatus under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetRealStatus::<$model>(c, kind, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetIntegerStatus`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetIntegerStatus(
            c: $crate::ffi::fmi2Component,
            kind: $crate::ffi::fmi2StatusKind,
            value: *mut $crate::ffi::fmi2Integer,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetIntegerStatus under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetIntegerStatus::<$model>(c, kind, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetBooleanStatus`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetBooleanStatus(
            c: $crate::ffi::fmi2Component,
            kind: $crate::ffi::fmi2StatusKind,
            value: *mut $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetBooleanStatus under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetBooleanStatus::<$model>(c, kind, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetStringStatus`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetStringStatus(
            c: $crate::ffi::fmi2Component,
            kind: $crate::ffi::fmi2StatusKind,
            value: *mut $crate::ffi::fmi2String,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetStringStatus under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetStringStatus::<$model>(c, kind, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2EnterEventMode`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2EnterEventMode(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2EnterEventMode under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2EnterEventMode::<$model>(c) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2NewDiscreteStates`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2NewDiscreteStates(
            c: $crate::ffi::fmi2Component,
            info: *mut $crate::model_exchange::fmi2EventInfo,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2NewDiscreteStates under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2NewDiscreteStates::<$model>(c, info) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2EnterContinuousTimeMode`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2EnterContinuousTimeMode under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2EnterContinuousTimeMode::<$model>(c) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2CompletedIntegratorStep`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
            c: $crate::ffi::fmi2Component,
            no_set_prior: $crate::ffi::fmi2Boolean,
            enter_event_mode: *mut $crate::ffi::fmi2Boolean,
            terminate: *mut $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2CompletedIntegratorStep under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe {
                $crate::exports::fmi2CompletedIntegratorStep::<$model>(
                    c,
                    no_set_prior,
                    enter_event_mode,
                    terminate,
                )
            }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SetTime`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetTime(
            c: $crate::ffi::fmi2Component,
            time: $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SetTime under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2SetTime::<$model>(c, time) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SetContinuousStates`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetContinuousStates(
            c: $crate::ffi::fmi2Component,
            x: *const $crate::ffi::fmi2Real,
            nx: usize,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SetContinuousStates under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2SetContinuousStates::<$model>(c, x, nx) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetEventIndicators`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetEventIndicators(
            c: $crate::ffi::fmi2Component,
            indicators: *mut $crate::ffi::fmi2Real,
            ni: usize,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetEventIndicators under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetEventIndicators::<$model>(c, indicators, ni) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetContinuousStates`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetContinuousStates(
            c: $crate::ffi::fmi2Component,
            x: *mut $crate::ffi::fmi2Real,
            nx: usize,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetContinuousStates under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetContinuousStates::<$model>(c, x, nx) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetDerivatives`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetDerivatives(
            c: $crate::ffi::fmi2Component,
            dx: *mut $crate::ffi::fmi2Real,
            nx: usize,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetDerivatives under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetDerivatives::<$model>(c, dx, nx) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetNominalsOfContinuousStates`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
            c: $crate::ffi::fmi2Component,
            x: *mut $crate::ffi::fmi2Real,
            nx: usize,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetNominalsOfContinuousStates under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetNominalsOfContinuousStates::<$model>(c, x, nx) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetReal`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetReal(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetReal under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetReal::<$model>(c, vr, nvr, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetInteger`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetInteger(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::ffi::fmi2Integer,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetInteger under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetInteger::<$model>(c, vr, nvr, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2GetBoolean`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetBoolean(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2GetBoolean under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2GetBoolean::<$model>(c, vr, nvr, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SetReal`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetReal(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SetReal under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2SetReal::<$model>(c, vr, nvr, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SetInteger`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetInteger(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::ffi::fmi2Integer,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SetInteger under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2SetInteger::<$model>(c, vr, nvr, value) }
        }
        /// # Safety
        /// The FMI 2.0 contract of `fmi2SetBoolean`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetBoolean(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: the master calls fmi2SetBoolean under the FMI 2.0 contract, which is
            // the `# Safety` requirement of the generic function.
            unsafe { $crate::exports::fmi2SetBoolean::<$model>(c, vr, nvr, value) }
        }
    };
}

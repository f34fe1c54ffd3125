//! [`export_fmi2!`]: the unmangled `extern "C"` entry points of one FMU binary.

/// Defines the 34 FMI 2.0 Co-Simulation functions (`#[no_mangle] extern "C"`) for the model type
/// `$model` (a [`crate::Model`]) in the calling module; each forwards to the generic function of
/// the same name in this crate. Call it once per `cdylib` (two sets of these symbols cannot be
/// linked into one binary).
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub extern "C" fn fmi2GetTypesPlatform() -> *const ::std::ffi::c_char {
            $crate::fmi2GetTypesPlatform()
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub extern "C" fn fmi2GetVersion() -> *const ::std::ffi::c_char {
            $crate::fmi2GetVersion()
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2SetDebugLogging(
            c: $crate::fmi2Component,
            loggingOn: $crate::fmi2Boolean,
            nCategories: usize,
            categories: *const $crate::fmi2String,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2SetDebugLogging::<$model>(c, loggingOn, nCategories, categories) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2Instantiate(
            instanceName: $crate::fmi2String,
            fmuType: ::std::ffi::c_int,
            fmuGUID: $crate::fmi2String,
            fmuResourceLocation: $crate::fmi2String,
            functions: *const $crate::fmi2CallbackFunctions,
            visible: $crate::fmi2Boolean,
            loggingOn: $crate::fmi2Boolean,
        ) -> $crate::fmi2Component {
            unsafe {
                $crate::fmi2Instantiate::<$model>(
                    instanceName,
                    fmuType,
                    fmuGUID,
                    fmuResourceLocation,
                    functions,
                    visible,
                    loggingOn,
                )
            }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2FreeInstance(c: $crate::fmi2Component) {
            unsafe { $crate::fmi2FreeInstance::<$model>(c) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2SetupExperiment(
            c: $crate::fmi2Component,
            toleranceDefined: $crate::fmi2Boolean,
            tolerance: $crate::fmi2Real,
            startTime: $crate::fmi2Real,
            stopTimeDefined: $crate::fmi2Boolean,
            stopTime: $crate::fmi2Real,
        ) -> $crate::fmi2Status {
            unsafe {
                $crate::fmi2SetupExperiment::<$model>(
                    c,
                    toleranceDefined,
                    tolerance,
                    startTime,
                    stopTimeDefined,
                    stopTime,
                )
            }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2EnterInitializationMode(
            c: $crate::fmi2Component,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2EnterInitializationMode::<$model>(c) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2ExitInitializationMode(
            c: $crate::fmi2Component,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2ExitInitializationMode::<$model>(c) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2Terminate(c: $crate::fmi2Component) -> $crate::fmi2Status {
            unsafe { $crate::fmi2Terminate::<$model>(c) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2Reset(c: $crate::fmi2Component) -> $crate::fmi2Status {
            unsafe { $crate::fmi2Reset::<$model>(c) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetReal(
            c: $crate::fmi2Component,
            vr: *const $crate::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::fmi2Real,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetReal::<$model>(c, vr, nvr, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetInteger(
            c: $crate::fmi2Component,
            vr: *const $crate::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::fmi2Integer,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetInteger::<$model>(c, vr, nvr, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetBoolean(
            c: $crate::fmi2Component,
            vr: *const $crate::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::fmi2Boolean,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetBoolean::<$model>(c, vr, nvr, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetString(
            c: $crate::fmi2Component,
            vr: *const $crate::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::fmi2String,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetString::<$model>(c, vr, nvr, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2SetReal(
            c: $crate::fmi2Component,
            vr: *const $crate::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::fmi2Real,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2SetReal::<$model>(c, vr, nvr, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2SetInteger(
            c: $crate::fmi2Component,
            vr: *const $crate::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::fmi2Integer,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2SetInteger::<$model>(c, vr, nvr, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2SetBoolean(
            c: $crate::fmi2Component,
            vr: *const $crate::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::fmi2Boolean,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2SetBoolean::<$model>(c, vr, nvr, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2SetString(
            c: $crate::fmi2Component,
            vr: *const $crate::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::fmi2String,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2SetString::<$model>(c, vr, nvr, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetFMUstate(
            c: $crate::fmi2Component,
            FMUstate: *mut $crate::fmi2FMUstate,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetFMUstate::<$model>(c, FMUstate) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2SetFMUstate(
            c: $crate::fmi2Component,
            FMUstate: $crate::fmi2FMUstate,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2SetFMUstate::<$model>(c, FMUstate) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2FreeFMUstate(
            c: $crate::fmi2Component,
            FMUstate: *mut $crate::fmi2FMUstate,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2FreeFMUstate::<$model>(c, FMUstate) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
            c: $crate::fmi2Component,
            FMUstate: $crate::fmi2FMUstate,
            size: *mut usize,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2SerializedFMUstateSize::<$model>(c, FMUstate, size) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2SerializeFMUstate(
            c: $crate::fmi2Component,
            FMUstate: $crate::fmi2FMUstate,
            serializedState: *mut $crate::fmi2Byte,
            size: usize,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2SerializeFMUstate::<$model>(c, FMUstate, serializedState, size) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
            c: $crate::fmi2Component,
            serializedState: *const $crate::fmi2Byte,
            size: usize,
            FMUstate: *mut $crate::fmi2FMUstate,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2DeSerializeFMUstate::<$model>(c, serializedState, size, FMUstate) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
            c: $crate::fmi2Component,
            vUnknown_ref: *const $crate::fmi2ValueReference,
            nUnknown: usize,
            vKnown_ref: *const $crate::fmi2ValueReference,
            nKnown: usize,
            dvKnown: *const $crate::fmi2Real,
            dvUnknown: *mut $crate::fmi2Real,
        ) -> $crate::fmi2Status {
            unsafe {
                $crate::fmi2GetDirectionalDerivative::<$model>(
                    c,
                    vUnknown_ref,
                    nUnknown,
                    vKnown_ref,
                    nKnown,
                    dvKnown,
                    dvUnknown,
                )
            }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
            c: $crate::fmi2Component,
            vr: *const $crate::fmi2ValueReference,
            nvr: usize,
            order: *const $crate::fmi2Integer,
            value: *const $crate::fmi2Real,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2SetRealInputDerivatives::<$model>(c, vr, nvr, order, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
            c: $crate::fmi2Component,
            vr: *const $crate::fmi2ValueReference,
            nvr: usize,
            order: *const $crate::fmi2Integer,
            value: *mut $crate::fmi2Real,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetRealOutputDerivatives::<$model>(c, vr, nvr, order, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2DoStep(
            c: $crate::fmi2Component,
            currentCommunicationPoint: $crate::fmi2Real,
            communicationStepSize: $crate::fmi2Real,
            noSetFMUStatePriorToCurrentPoint: $crate::fmi2Boolean,
        ) -> $crate::fmi2Status {
            unsafe {
                $crate::fmi2DoStep::<$model>(
                    c,
                    currentCommunicationPoint,
                    communicationStepSize,
                    noSetFMUStatePriorToCurrentPoint,
                )
            }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2CancelStep(c: $crate::fmi2Component) -> $crate::fmi2Status {
            unsafe { $crate::fmi2CancelStep::<$model>(c) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetStatus(
            c: $crate::fmi2Component,
            s: ::std::ffi::c_int,
            value: *mut $crate::fmi2Status,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetStatus::<$model>(c, s, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetRealStatus(
            c: $crate::fmi2Component,
            s: ::std::ffi::c_int,
            value: *mut $crate::fmi2Real,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetRealStatus::<$model>(c, s, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetIntegerStatus(
            c: $crate::fmi2Component,
            s: ::std::ffi::c_int,
            value: *mut $crate::fmi2Integer,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetIntegerStatus::<$model>(c, s, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetBooleanStatus(
            c: $crate::fmi2Component,
            s: ::std::ffi::c_int,
            value: *mut $crate::fmi2Boolean,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetBooleanStatus::<$model>(c, s, value) }
        }

        #[no_mangle]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn fmi2GetStringStatus(
            c: $crate::fmi2Component,
            s: ::std::ffi::c_int,
            value: *mut $crate::fmi2String,
        ) -> $crate::fmi2Status {
            unsafe { $crate::fmi2GetStringStatus::<$model>(c, s, value) }
        }
    };
}

//! The Co-Simulation state machine (FMI 2.0 section 4.2.4): its states and the mask of states
//! each function may be called in.

/// The states of the Co-Simulation state machine (FMI 2.0 section 4.2.4), as bits for masks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum Machine {
    Instantiated = 1,
    InitializationMode = 1 << 1,
    StepComplete = 1 << 2,
    /// Never entered: fmi2DoStep is synchronous.
    StepInProgress = 1 << 3,
    /// Never entered: fmi2DoStep does not return fmi2Discard.
    StepFailed = 1 << 4,
    /// Never entered: there is no step to cancel.
    StepCanceled = 1 << 5,
    Terminated = 1 << 6,
    Error = 1 << 7,
    Fatal = 1 << 8,
}

impl Machine {
    const ALL: [Machine; 9] = [
        Machine::Instantiated,
        Machine::InitializationMode,
        Machine::StepComplete,
        Machine::StepInProgress,
        Machine::StepFailed,
        Machine::StepCanceled,
        Machine::Terminated,
        Machine::Error,
        Machine::Fatal,
    ];

    pub(crate) fn bit(self) -> u16 {
        self as u16
    }

    pub(crate) fn from_bit(bit: u16) -> Option<Machine> {
        Machine::ALL.into_iter().find(|m| m.bit() == bit)
    }
}

/// Allowed states per function (FMI 2.0 section 4.2.4, the table of the CS state machine).
pub(crate) mod mask {
    use super::Machine::*;
    const I: u16 = Instantiated as u16;
    const N: u16 = InitializationMode as u16;
    const C: u16 = StepComplete as u16;
    const P: u16 = StepInProgress as u16;
    const F: u16 = StepFailed as u16;
    const X: u16 = StepCanceled as u16;
    const T: u16 = Terminated as u16;
    const E: u16 = Error as u16;
    pub const SET_DEBUG_LOGGING: u16 = I | N | C | P | F | X | T | E;
    pub const FREE_INSTANCE: u16 = I | N | C | F | X | T | E;
    pub const RESET: u16 = FREE_INSTANCE;
    pub const FMU_STATE: u16 = FREE_INSTANCE;
    pub const SETUP_EXPERIMENT: u16 = I;
    pub const ENTER_INITIALIZATION_MODE: u16 = I;
    pub const EXIT_INITIALIZATION_MODE: u16 = N;
    pub const TERMINATE: u16 = C | F;
    pub const GET: u16 = N | C | F | X | T | E;
    pub const SET: u16 = I | N | C;
    pub const GET_DIRECTIONAL_DERIVATIVE: u16 = N | C | F | X | T | E;
    pub const SET_REAL_INPUT_DERIVATIVES: u16 = I | N | C;
    pub const GET_REAL_OUTPUT_DERIVATIVES: u16 = C | F | X | T | E;
    pub const DO_STEP: u16 = C;
    pub const CANCEL_STEP: u16 = P;
    pub const GET_STATUS: u16 = C | P | F | T;
}

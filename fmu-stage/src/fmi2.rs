//! The stage's FMI 2.0 Co-Simulation model: [`crate::model::Model`] as an [`fmi2_cs::Model`], for
//! the project's generic wrapper (state machine, logging, get/set, FMU state); the exports are the
//! `fmu-stage-cdylib` crate's.
//!
//! The stage-specific parts: the design point is `resources/design.json` (its GUID must be the
//! importer's), the only Boolean is the fixed parameter `internal_actuation`, and communication
//! points within [`GRID_SNAP`] of the controller sample time count as on the grid.

#![allow(non_camel_case_types, non_snake_case, non_upper_case_globals)] // The C names of the standard.
#![allow(clippy::missing_safety_doc)] // The safety contract of every export is the FMI 2.0 standard's.

use fmi2_cs::{resource_directory, Phase};

use crate::model::Model as StageModel;
use crate::model::{State, GRID_SNAP};
use crate::variables::{guid, DESIGN_FILE};
use design_point::DesignPoint;

/// Reads and validates `design.json` from the resource directory and checks its GUID.
fn load_design(resource_location: &str, expected_guid: &str) -> Result<DesignPoint, String> {
    let file = resource_directory(resource_location)?.join(DESIGN_FILE);
    let text = std::fs::read_to_string(&file)
        .map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    let dp = DesignPoint::from_json(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    let actual = guid(&dp);
    if actual != expected_guid {
        return Err(format!(
            "GUID mismatch: the importer passed {expected_guid:?} but {} has GUID {actual:?} (modelDescription.xml and resources do not belong together)",
            file.display()
        ));
    }
    Ok(dp)
}

impl fmi2_cs::Model for StageModel {
    type State = State;

    fn instantiate(resource_location: Option<&str>, guid: &str) -> Result<StageModel, String> {
        let location = resource_location
            .ok_or("fmuResourceLocation is NULL or not UTF-8 (the design point is read from it)")?;
        Ok(StageModel::new(&load_design(location, guid)?))
    }

    fn describe(&self) -> String {
        format!("design {:?}", self.design_name())
    }

    fn state(&self) -> &State {
        StageModel::state(self)
    }

    fn set_state(&mut self, state: &State) -> Result<(), String> {
        StageModel::set_state(self, state)
    }

    fn state_to_bytes(&self, state: &State) -> Vec<u8> {
        StageModel::state_to_bytes(self, state)
    }

    fn state_from_bytes(&self, bytes: &[u8]) -> Result<State, String> {
        StageModel::state_from_bytes(self, bytes)
    }

    fn restart_at(&mut self, start_time_s: f64) {
        StageModel::restart_at(self, start_time_s)
    }

    fn time_s(&self) -> f64 {
        StageModel::time_s(self)
    }

    fn time_tolerance_s(&self) -> f64 {
        GRID_SNAP * self.sample_time_s()
    }

    fn max_step_size_s(&self) -> f64 {
        crate::model::MAX_TICKS_PER_STEP as f64 * self.sample_time_s()
    }

    fn max_step_reason(&self) -> String {
        format!(
            "{} controller ticks of {} s, MAX_TICKS_PER_STEP",
            crate::model::MAX_TICKS_PER_STEP,
            self.sample_time_s()
        )
    }

    fn do_step(&mut self, t_end_s: f64) -> Result<(), String> {
        StageModel::do_step(self, t_end_s)
    }

    fn get_real(&mut self, vr: u32) -> Result<f64, String> {
        StageModel::get_real(self, vr)
    }

    fn set_real(&mut self, vr: u32, value: f64, _phase: Phase) -> Result<(), String> {
        // Every settable Real is an input, settable in every phase.
        StageModel::set_real(self, vr, value)
    }

    fn get_boolean(&mut self, vr: u32) -> Result<bool, String> {
        self.check_boolean_vr(vr)?;
        Ok(self.internal_actuation())
    }

    fn set_boolean(&mut self, vr: u32, value: bool, phase: Phase) -> Result<(), String> {
        self.check_boolean_vr(vr)?;
        if !phase.before_stepping() {
            return Err(
                "internal_actuation is a fixed parameter: set it before fmi2ExitInitializationMode"
                    .into(),
            );
        }
        self.set_internal_actuation(value);
        Ok(())
    }
}

impl StageModel {
    /// The only Boolean variable is `internal_actuation`.
    fn check_boolean_vr(&self, vr: u32) -> Result<(), String> {
        if vr == self.variables().internal_actuation_vr {
            Ok(())
        } else {
            Err(format!("unknown Boolean value reference {vr}"))
        }
    }
}

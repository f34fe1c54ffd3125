//! `validate-fmu`'s checks of one FMU: archive, model description, design point, GUID, binary,
//! the discrete closed loop and the stepping check.

use super::stepping::{stepping_check, SteppingSettings};
use super::SteppingReport;
use crate::fmu_kind::{self, FmuKind};
use anyhow::Result;
use design_point::DesignPoint;
use fmi_host::Fmu;
use serde::Serialize;

/// One named check of `validate-fmu`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    pub name: &'static str,
    pub passed: bool,
    pub detail: String,
}

/// Everything `validate-fmu` found out about one FMU.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FmuReport {
    pub fmu: String,
    /// Which check groups apply (see `fmu_kind`).
    pub kind: FmuKind,
    pub checks: Vec<Check>,
    pub stepping: Option<SteppingReport>,
}

impl FmuReport {
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }

    /// A readable report, one line per check, then the step table.
    pub fn to_text(&self) -> String {
        let mut text = format!("FMU {} ({})\n", self.fmu, self.kind.label());
        for check in &self.checks {
            let mark = if check.passed { "ok  " } else { "FAIL" };
            text.push_str(&format!("  [{mark}] {:<18} {}\n", check.name, check.detail));
        }
        if let Some(stepping) = &self.stepping {
            text.push_str(&format!(
                "  continuous reference loop: {} (max Re(pole) = {:.4e} 1/s, min damping ratio {:.3}), controller sample time {} s\n",
                if stepping.closed_loop_stable { "stable" } else { "UNSTABLE" },
                stepping.spectral_abscissa,
                stepping.min_damping_ratio,
                stepping.sample_time_s
            ));
            text.push_str("  channel   step       max|err|    allowed     rel.err   overshoot%  settling[ms]  cross-talk\n");
            for c in &stepping.channels {
                let settling = c
                    .fmu
                    .settling_time_s
                    .map_or("not settled".into(), |t| format!("{:.2}", t * 1e3));
                text.push_str(&format!(
                    "  {:<9} {:<10.3e} {:<11.3e} {:<11.3e} {:<9.2e} {:<11.1} {:<13} {:.1e}\n",
                    c.channel,
                    c.amplitude,
                    c.max_abs_error,
                    c.allowed_abs_error,
                    c.relative_error,
                    c.fmu.overshoot_percent,
                    settling,
                    c.cross_talk
                ));
            }
        }
        text.push_str(if self.passed() {
            "result: PASSED\n"
        } else {
            "result: FAILED\n"
        });
        text
    }
}

/// Entries every FMU exported by this tool has (besides its binary).
const REQUIRED_ENTRIES: [&str; 3] = [
    fmi_host::MODEL_DESCRIPTION,
    fmi_host::DESIGN_ENTRY,
    "documentation/index.html",
];

/// The variables the stepping check drives and reads.
const STEPPING_VARIABLES: [&str; 6] = [
    "setpoint.z",
    "setpoint.theta_x",
    "setpoint.theta_y",
    "position.z",
    "position.theta_x",
    "position.theta_y",
];

fn check(name: &'static str, result: Result<String>) -> Check {
    match result {
        Ok(detail) => Check {
            name,
            passed: true,
            detail,
        },
        Err(e) => Check {
            name,
            passed: false,
            detail: format!("{e:#}").trim_end().to_string(),
        },
    }
}

/// Checks the FMU at `path`: archive structure, model description (parse + FMI 2.0 semantic
/// rules, errors and warnings), binary (loads, all 34 functions); then, for a stage FMU
/// ([`FmuKind`]), design point, GUID, the discrete closed loop and the stepping check, for any
/// other FMU a short run. Later checks that need an earlier one's result are skipped when it
/// failed (conformance warnings fail the report without stopping the checks).
pub fn validate_fmu(path: &std::path::Path, settings: &SteppingSettings) -> FmuReport {
    use fmi_host::{binary_entry, Archive};
    let mut report = FmuReport {
        fmu: path.display().to_string(),
        kind: FmuKind::Other,
        checks: Vec::new(),
        stepping: None,
    };
    let mut archive = match Archive::open(path) {
        Ok(a) => a,
        Err(e) => {
            report.checks.push(check("archive", Err(e.into())));
            return report;
        }
    };
    let description = fmi_host::read_model_description(&mut archive);
    let identifier = description
        .as_ref()
        .ok()
        .and_then(|d| d.co_simulation.as_ref())
        .map(|cs| cs.model_identifier.clone());
    report.kind = FmuKind::of(&archive, description.as_ref().ok());
    report.checks.push(check("archive", {
        let mut required: Vec<String> = match report.kind {
            FmuKind::Stage => REQUIRED_ENTRIES.iter().map(|s| s.to_string()).collect(),
            FmuKind::Other => vec![fmi_host::MODEL_DESCRIPTION.to_string()],
        };
        if let Some(id) = &identifier {
            required.push(binary_entry(id));
        }
        let missing: Vec<&String> = required.iter().filter(|e| !archive.contains(e)).collect();
        if missing.is_empty() {
            Ok(format!(
                "{} entries, required ones present",
                archive.entry_names().len()
            ))
        } else {
            Err(anyhow::anyhow!(
                "missing {}",
                missing
                    .iter()
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        }
    }));
    // The check takes the error itself (its source chain kept); the parsed description stays for
    // the GUID check below.
    let mut only_warnings = false;
    let (description, description_check) = match description {
        Err(e) => (None, Err(e.into())),
        Ok(d) => {
            only_warnings = d.validate_for_run(false).is_ok();
            let checked = match (d.validate(), &identifier) {
                (Err(e), _) => Err(e.into()),
                (Ok(()), None) => Err(anyhow::anyhow!(
                    "no CoSimulation element (FMI 2.0 CS required)"
                )),
                (Ok(()), Some(id)) => Ok(format!(
                    "FMI {}, modelIdentifier {id}, {} variables, no problems",
                    d.fmi_version,
                    d.variables().len()
                )),
            };
            (Some(d), checked)
        }
    };
    report
        .checks
        .push(check("modelDescription", description_check));
    let point = match report.kind {
        FmuKind::Stage => design_point_checks(&mut archive, description.as_ref(), &mut report),
        FmuKind::Other => None,
    };
    // Conformance warnings fail the report but do not stop the checks after them: the binary
    // loads and runs as in `simulate` and `cosim`.
    let tolerated = |c: &Check| c.passed || (c.name == "modelDescription" && only_warnings);
    if !report.checks.iter().all(tolerated) {
        return report;
    }
    let fmu = match Fmu::open(path) {
        Ok(fmu) => fmu,
        Err(e) => {
            report.checks.push(check("binary", Err(e.into())));
            return report;
        }
    };
    report.checks.push(check(
        "binary",
        Ok(format!(
            "{} loads, all {} FMI 2.0 CS functions present, fmi2GetVersion = {}",
            binary_entry(fmu.model_identifier()),
            fmi_host::FMI2_CS_FUNCTIONS.len(),
            fmu.binary().version()
        )),
    ));
    match point {
        Some(point) => stage_checks(&fmu, &point, settings, &mut report),
        None => report.checks.push(check("run", fmu_kind::run_check(&fmu))),
    }
    report
}

/// The design point in resources/design.json and the GUID derived from it (stage FMUs).
fn design_point_checks(
    archive: &mut fmi_host::Archive,
    description: Option<&model_description::ModelDescription>,
    report: &mut FmuReport,
) -> Option<DesignPoint> {
    use fmi_host::DESIGN_ENTRY;
    let point = archive
        .read_text(DESIGN_ENTRY)
        .map_err(anyhow::Error::from)
        .and_then(|t| DesignPoint::from_json(&t).map_err(anyhow::Error::from));
    let (point, point_check) = match point {
        Err(e) => (None, Err(e)),
        Ok(p) => {
            let detail = format!(
                "{:?}: {} modes, {} channels",
                p.name,
                p.n_modes(),
                p.n_channels()
            );
            (Some(p), Ok(detail))
        }
    };
    report.checks.push(check("design point", point_check));
    if let (Some(d), Some(p)) = (description, &point) {
        let expected = fmu_stage::variables::guid(p);
        report.checks.push(check(
            "GUID",
            if d.guid == expected {
                Ok(format!("{} matches resources/design.json", d.guid))
            } else {
                Err(anyhow::anyhow!(
                    "modelDescription has {} but resources/design.json gives {expected}",
                    d.guid
                ))
            },
        ));
    }
    point
}

/// The variables, the discrete closed loop and the stepping check against the design point
/// (stage FMUs).
fn stage_checks(
    fmu: &Fmu,
    point: &DesignPoint,
    settings: &SteppingSettings,
    report: &mut FmuReport,
) {
    let missing: Vec<&str> = STEPPING_VARIABLES
        .iter()
        .copied()
        .filter(|n| fmu.variable(n).is_err())
        .collect();
    if !missing.is_empty() {
        report.checks.push(check(
            "variables",
            Err(anyhow::anyhow!("missing {}", missing.join(", "))),
        ));
        return;
    }
    match stepping_check(fmu, point, settings) {
        Ok(stepping) => {
            report.checks.push(check(
                "discrete loop",
                if stepping.discrete.passed() {
                    Ok(stepping.discrete.detail())
                } else {
                    Err(anyhow::anyhow!("{}", stepping.discrete.detail()))
                },
            ));
            report.checks.push(check(
                "continuous ref.",
                if stepping.closed_loop_stable {
                    Ok(format!(
                        "stable, max Re(pole) = {:.4e} 1/s",
                        stepping.spectral_abscissa
                    ))
                } else {
                    Err(anyhow::anyhow!(
                        "unstable: max Re(pole) = {:.4e} 1/s",
                        stepping.spectral_abscissa
                    ))
                },
            ));
            let failed: Vec<&str> = stepping
                .channels
                .iter()
                .filter(|c| !c.passed)
                .map(|c| c.channel.as_str())
                .collect();
            report.checks.push(check("stepping", if failed.is_empty() {
                Ok(format!("{} setpoint steps of {:.3} s agree with the continuous reference within the sample-and-hold bound", stepping.channels.len(), stepping.duration_s))
            } else {
                Err(anyhow::anyhow!("channels {} deviate from the continuous reference beyond the sample-and-hold bound", failed.join(", ")))
            }));
            report.stepping = Some(stepping);
        }
        Err(e) => report.checks.push(check("stepping", Err(e))),
    }
}

//! Writing a simulation's results CSV (`optimizer simulate`, `optimizer cosim`): to a file
//! (atomically) or to standard output, the times in their shortest decimal form.

use anyhow::{Context, Result};
use fmi_host::SimulationResult;
use std::path::Path;

/// Writes `result` as CSV to `output`, or to standard output when absent. The communication
/// points are computed as k h, which is 0.009000000000000001 for k = 9, h = 0.001: each time is
/// written as the shortest decimal within a few ulps of it ([`tidy_time`]).
pub fn write_csv(result: &SimulationResult, output: Option<&Path>) -> Result<()> {
    let mut tidy = result.clone();
    for t in &mut tidy.time_s {
        *t = tidy_time(*t);
    }
    let csv = tidy.to_csv();
    match output {
        Some(path) => Ok(stage_files::write_atomically(path, csv.as_bytes())?),
        None => {
            use std::io::Write;
            std::io::stdout()
                .lock()
                .write_all(csv.as_bytes())
                .context("writing the CSV to standard output")
        }
    }
}

/// The number with the fewest significant digits within 4 ulps of `t` (the rounding of a
/// product k h), or `t` itself.
pub fn tidy_time(t: f64) -> f64 {
    if !t.is_finite() || t == 0.0 {
        return t;
    }
    let ulps = 4.0 * f64::EPSILON * t.abs();
    (1..=17)
        .filter_map(|digits| format!("{t:.*e}", digits - 1).parse::<f64>().ok())
        .find(|v| (v - t).abs() <= ulps)
        .unwrap_or(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_of_the_step_print_as_the_decimal_meant() {
        assert_eq!((9.0 * 0.001_f64).to_string(), "0.009000000000000001");
        assert_eq!(tidy_time(9.0 * 0.001).to_string(), "0.009");
        assert_eq!(tidy_time(3.0 * 0.1).to_string(), "0.3");
        // A time that is not a rounded product keeps its digits.
        assert_eq!(tidy_time(0.012_345_678_9).to_string(), "0.0123456789");
        assert_eq!(tidy_time(1.0 / 3.0), 1.0 / 3.0);
        assert_eq!(tidy_time(0.0), 0.0);
    }
}

//! `optimizer cosim`: co-simulation of an SSP system, or writing the example system.

// The arguments of `optimizer cosim`.
#[derive(clap::Args)]
pub struct CosimArgs {
    /// The .ssp system to run.
    #[arg(required_unless_present = "example")]
    system: Option<std::path::PathBuf>,
    /// Write DIR/system.ssp (stage with external actuation + voice-coil drives) and exit.
    #[arg(long, value_name = "DIR", conflicts_with = "system")]
    example: Option<std::path::PathBuf>,
    /// Design point of the example.
    #[arg(long, default_value = "out/control/design-point.json")]
    design: std::path::PathBuf,
    /// Example: unity drives without lag.
    #[arg(long)]
    ideal_drives: bool,
    /// Example: current-loop bandwidth of the drives, Hz (default 2000).
    #[arg(long, allow_hyphen_values = true)]
    bandwidth: Option<f64>,
    /// Stop time, s (default: the SSD's DefaultExperiment stopTime).
    #[arg(long, allow_hyphen_values = true)]
    stop_time: Option<f64>,
    /// Communication step, s (default: the smallest default step of the FMUs).
    #[arg(long, allow_hyphen_values = true)]
    step: Option<f64>,
    /// Coupling: jacobi (every FMU steps on the previous exchange) or gauss-seidel (one after
    /// the other in --order, each on the latest outputs).
    #[arg(long, value_enum, default_value = "jacobi")]
    scheme: SchemeArg,
    /// Start every signal at 0 and exchange only after the first step (fmpy's simulate_ssp).
    #[arg(long)]
    no_initial_exchange: bool,
    /// Gauss-Seidel order: comma-separated component names (default: SSD order).
    #[arg(long)]
    order: Option<String>,
    /// Also record this output, `<component>.<variable>` (e.g. stage.position.z); repeatable.
    #[arg(long = "record", value_name = "COMPONENT.VARIABLE")]
    record: Vec<String>,
    /// Results CSV (`time,<component.connector>...`); standard output if absent.
    #[arg(long)]
    output: Option<std::path::PathBuf>,
    /// Refuse FMUs whose model descriptions have conformance warnings (by default they are
    /// printed once per FMU and the system runs).
    #[arg(long)]
    strict: bool,
}

/// `--scheme`: the command-line names of [`fmi_host::Scheme`] (the library has no clap).
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum SchemeArg {
    Jacobi,
    GaussSeidel,
}

impl From<SchemeArg> for fmi_host::Scheme {
    fn from(scheme: SchemeArg) -> Self {
        match scheme {
            SchemeArg::Jacobi => fmi_host::Scheme::Jacobi,
            SchemeArg::GaussSeidel => fmi_host::Scheme::GaussSeidel,
        }
    }
}

/// Runs `optimizer cosim`.
pub fn run(a: CosimArgs) -> anyhow::Result<()> {
    optimizer::cosim::run_cli(&optimizer::cosim::CliArgs {
        system: a.system,
        example: a.example,
        design: a.design,
        ideal_drives: a.ideal_drives,
        bandwidth_hz: a.bandwidth,
        stop_time_s: a.stop_time,
        step_s: a.step,
        scheme: a.scheme.into(),
        no_initial_exchange: a.no_initial_exchange,
        order: a.order,
        record: a.record,
        output: a.output,
        strict: a.strict,
    })
}

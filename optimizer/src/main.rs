//! The `optimizer` command line: argument parsing and dispatch only; the work lives in the stage
//! modules of the library.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[global_allocator]
static ALLOCATOR: optimizer::memory::HugePageAllocator = optimizer::memory::HugePageAllocator;

/// Structure-and-control co-design of lightweight precision motion stages.
#[derive(Parser)]
#[command(name = "optimizer", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    // ---- modal analysis ----
    /// Free-free modes of a stage design (MITC4 shell model): mass, frequencies, mode shapes.
    Modes(ModesArgs),
    // ---- placement ----
    /// Place actuators and sensors by modal gramians (paper eqs. 3-5), optionally with the
    /// certified convex bound (--general).
    Place(PlaceArgs),
    // ---- control ----
    /// Placement (the spec's gamma) and control design at one geometry: writes
    /// DIR/design-point.json, DIR/control.json and DIR/loop-gains.png.
    Control {
        /// Stage spec, e.g. optimizer/specs/case1-proposed.toml.
        #[arg(long)]
        spec: std::path::PathBuf,
        /// Design vector t_b,w_e,s,w_i,h_r in mm (default: the spec's theta_p).
        #[arg(long, allow_hyphen_values = true)]
        theta: Option<String>,
        /// Output directory.
        #[arg(long, default_value = "out/control")]
        out: std::path::PathBuf,
        /// Overlay this design point's loop gains (e.g. the baseline's) in DIR/loop-gains-compare.png.
        #[arg(long)]
        compare: Option<std::path::PathBuf>,
    },
    /// Geometry optimization (paper eq. 2): minimum mass under the spec's frequency bounds.
    Optimize {
        /// Stage spec with an [optimization] table, e.g. optimizer/specs/case1-proposed.toml.
        #[arg(long)]
        spec: std::path::PathBuf,
        /// slp (sensitivity-based, default) or cobyla; overrides optimization.method.
        #[arg(long)]
        method: Option<optimizer::optimize::Method>,
        /// Budget of FE evaluations; overrides optimization.max_evaluations.
        #[arg(long)]
        max_evaluations: Option<usize>,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },

    // ---- case studies ----
    /// The paper's case study end to end for a baseline and a proposed design: geometry
    /// optimization -> placement -> control -> design point -> FMU -> validation; writes
    /// study.json, report.md, pictures and both FMUs to --out.
    Study {
        /// case1, case2, or a study TOML file naming two specs (e.g. optimizer/specs/case1-study.toml).
        case: String,
        /// Output directory (default: out/<case>).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// slp or cobyla; overrides both specs' optimization.method.
        #[arg(long)]
        method: Option<optimizer::optimize::Method>,
        /// Mesh element size in mm for both designs (a quicker, coarser study; default: the specs').
        #[arg(long, allow_hyphen_values = true)]
        element_size_mm: Option<f64>,
        /// Print study.json on stdout instead of the summary.
        #[arg(long)]
        json: bool,
    },

    // ---- FMU export / import / validation ----
    /// Package a design point (JSON) as an FMI 2.0 Co-Simulation FMU.
    ExportFmu {
        /// The design point JSON.
        design: std::path::PathBuf,
        /// The FMU to write (must end in .fmu).
        #[arg(short, long)]
        output: std::path::PathBuf,
    },
    /// Simulate an FMU with fixed communication steps; prints every output as CSV.
    Simulate {
        fmu: std::path::PathBuf,
        /// Stop time, seconds (the simulation starts at 0).
        #[arg(long)]
        stop_time: f64,
        /// Communication step, seconds.
        #[arg(long)]
        step: f64,
        /// Input table: header `time,<input names>`, piecewise constant; a repeated time is a step.
        #[arg(long)]
        input: Option<std::path::PathBuf>,
        /// Output CSV (`time,<every output name>`); standard output if absent.
        #[arg(long)]
        output: Option<std::path::PathBuf>,
        /// A parameter, `name=value` (e.g. internal_actuation=false); repeatable.
        #[arg(long = "param", value_name = "NAME=VALUE")]
        params: Vec<String>,
    },
    /// Check an FMU: archive, modelDescription, GUID, binary, and setpoint steps against the
    /// continuous-time closed loop. Exits non-zero on failure.
    ValidateFmu {
        fmu: std::path::PathBuf,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    // ---- sweep ----
    /// The omega_high sweep: the whole design chain per point, warm-started, resumable
    /// (DIR/sweep.jsonl, DIR/sweep.csv, pictures).
    Sweep(SweepArgs),
    /// Combine sweep directories (e.g. Slurm array tasks) into one.
    Merge {
        /// The sweep directories to combine.
        #[arg(required = true)]
        dirs: Vec<std::path::PathBuf>,
        /// The merged directory (must not hold results yet).
        #[arg(long)]
        out: std::path::PathBuf,
        /// Exit non-zero if a point of the grid is missing or failed (after writing the merge
        /// and DIR/merge-report.txt).
        #[arg(long)]
        require_complete: bool,
    },
    // ---- co-simulation ----
    /// Co-simulate an SSP 1.0 system of FMUs (fixed step, Jacobi or Gauss-Seidel): CSV of every
    /// connected signal. With --example DIR: write a stage + one-drive-per-actuator system.
    Cosim(CosimArgs),
}

// ---- sweep ----
#[derive(clap::Args)]
struct SweepArgs {
    /// Stage spec with [optimization] and (optionally) [sweep] tables.
    #[arg(long)]
    spec: std::path::PathBuf,
    /// First (highest) omega_high, Hz (default: sweep.from_hz).
    #[arg(long)]
    from: Option<f64>,
    /// Last (lowest) omega_high, Hz (default: sweep.to_hz).
    #[arg(long)]
    to: Option<f64>,
    /// Decrement of omega_high, Hz (default: sweep.step_hz).
    #[arg(long)]
    step: Option<f64>,
    /// Output directory.
    #[arg(long, default_value = "out/sweep")]
    out: std::path::PathBuf,
    /// Continue the sweep in --out (after a kill); without it, existing results are an error.
    #[arg(long)]
    resume: bool,
    /// With --resume: compute the failed points again.
    #[arg(long, requires = "resume")]
    retry_failed: bool,
    /// Chains computed in parallel.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// This task's index among --tasks (Slurm: $SLURM_ARRAY_TASK_ID); chain i runs in task i mod N.
    #[arg(long, default_value_t = 0)]
    task_index: usize,
    /// Number of tasks the chains are split over.
    #[arg(long, default_value_t = 1)]
    tasks: usize,
    /// Cut each chain into K contiguous omega_high segments, each cold-started at its first point
    /// (work units chains x segments are spread over --tasks and --jobs).
    #[arg(long, default_value_t = 1)]
    segments: usize,
    /// Start every point at the spec's theta_p instead of the previous optimum.
    #[arg(long)]
    no_warm_start: bool,
}

impl SweepArgs {
    fn into_command(self) -> anyhow::Result<optimizer::sweep::SweepCommand> {
        use optimizer::sweep::{plan, SweepCommand, SweepOptions};
        let mut options = SweepOptions::new(self.out);
        options.range = plan::RangeOverride {
            from_hz: self.from,
            to_hz: self.to,
            step_hz: self.step,
        };
        options.resume = self.resume;
        options.retry_failed = self.retry_failed;
        options.jobs = self.jobs;
        options.shard = plan::Shard::new(self.task_index, self.tasks)?;
        options.warm_start = !self.no_warm_start;
        options.segments = self.segments;
        options.progress = true;
        Ok(SweepCommand {
            spec: self.spec,
            options,
        })
    }
}

// ---- co-simulation ----
#[derive(clap::Args)]
struct CosimArgs {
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
    #[arg(long)]
    bandwidth: Option<f64>,
    /// Stop time, s (default: the SSD's DefaultExperiment stopTime).
    #[arg(long)]
    stop_time: Option<f64>,
    /// Communication step, s (default: the smallest default step of the FMUs).
    #[arg(long)]
    step: Option<f64>,
    #[arg(long, value_enum, default_value = "jacobi")]
    scheme: optimizer::cosim::master::Scheme,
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
}

// ---- modal analysis ----
#[derive(clap::Args)]
struct ModesArgs {
    /// Stage spec (TOML), e.g. optimizer/specs/case1-proposed.toml.
    #[arg(long)]
    spec: std::path::PathBuf,
    /// Design t_b,w_e,s,w_i,h_r in mm (default: the spec's geometry.theta_p).
    #[arg(long, allow_hyphen_values = true)]
    theta: Option<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Write the mesh and every mode to this ParaView .vtu file.
    #[arg(long)]
    vtk: Option<std::path::PathBuf>,
    /// Write PNG pictures of the first flexible mode shapes into this directory.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

impl From<ModesArgs> for optimizer::modes::ModesOptions {
    fn from(a: ModesArgs) -> Self {
        optimizer::modes::ModesOptions {
            spec: a.spec,
            theta: a.theta,
            json: a.json,
            vtk: a.vtk,
            plot: a.plot,
        }
    }
}

// ---- placement ----
#[derive(clap::Args)]
struct PlaceArgs {
    /// Stage spec (TOML); its [placement] section gives the settings.
    #[arg(long, required_unless_present = "modes", conflicts_with = "modes")]
    spec: Option<std::path::PathBuf>,
    /// Design t_b,w_e,s,w_i,h_r in mm (default: the spec's geometry.theta_p).
    #[arg(long, requires = "spec")]
    theta: Option<String>,
    /// Or a modal result to place on (SurfaceModes JSON), with default settings.
    #[arg(long)]
    modes: Option<std::path::PathBuf>,
    /// Weight of the uncontrolled modes (default: the settings' gamma, 50).
    #[arg(long)]
    gamma: Option<f64>,
    /// General k-of-N search with the clarabel bound instead of the symmetric search.
    #[arg(long)]
    general: bool,
    /// Also place for each of these gammas (comma separated) and draw the sweep.
    #[arg(long)]
    sweep: Option<String>,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Directory for placement.json and the picture.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
}

impl PlaceArgs {
    fn into_request(self) -> anyhow::Result<optimizer::placement::command::PlaceRequest> {
        use optimizer::placement::command::{parse_gammas, ModesSource, PlaceRequest};
        let source = match (self.spec, self.modes) {
            (Some(path), _) => ModesSource::Spec {
                path,
                theta: self.theta,
            },
            (None, Some(path)) => ModesSource::File(path),
            (None, None) => anyhow::bail!("place needs --spec or --modes"),
        };
        Ok(PlaceRequest {
            source,
            gamma: self.gamma,
            general: self.general,
            sweep: self
                .sweep
                .as_deref()
                .map(parse_gammas)
                .transpose()?
                .unwrap_or_default(),
            json: self.json,
            out: self.out,
        })
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(command: Command) -> anyhow::Result<()> {
    match command {
        // ---- modal analysis ----
        Command::Modes(args) => {
            print!("{}", optimizer::modes::run_modes(&args.into())?);
            Ok(())
        }
        // ---- placement ----
        Command::Place(a) => optimizer::placement::command::run(&a.into_request()?),
        // ---- control ----
        Command::Control {
            spec,
            theta,
            out,
            compare,
        } => {
            let command = optimizer::design::ControlCommand {
                spec,
                theta,
                out_dir: out,
                compare,
            };
            let outcome = optimizer::design::run_control_command(&command)?;
            print!("{}", outcome.report.summary());
            println!("wrote {}", command.out_dir.display());
            Ok(())
        }
        Command::Optimize {
            spec,
            method,
            max_evaluations,
            json,
        } => {
            let opts = optimizer::optimize::OptimizeOptions {
                spec,
                method,
                max_evaluations,
                json,
            };
            print!("{}", optimizer::optimize::run_optimize(&opts)?);
            Ok(())
        }

        // ---- case studies ----
        Command::Study {
            case,
            out,
            method,
            element_size_mm,
            json,
        } => {
            let request = optimizer::study::StudyRequest {
                source: case,
                out_dir: out,
                method,
                element_size_mm,
                progress: !json,
            };
            let report = optimizer::study::run_study(&request)?;
            print!("{}", optimizer::study::summary(&report, json)?);
            Ok(())
        }

        // ---- FMU export / import / validation ----
        Command::ExportFmu { design, output } => {
            optimizer::fmu::export::export_fmu(&design, &output)
        }
        Command::Simulate {
            fmu,
            stop_time,
            step,
            input,
            output,
            params,
        } => optimizer::fmu::simulate::run_cli(&optimizer::fmu::simulate::CliArgs {
            fmu,
            stop_time_s: stop_time,
            step_s: step,
            input,
            output,
            params,
        }),
        Command::ValidateFmu { fmu, json } => optimizer::validation::run_cli(&fmu, json),
        // ---- sweep ----
        Command::Sweep(args) => {
            print!("{}", optimizer::sweep::run_cli(&args.into_command()?)?);
            Ok(())
        }
        Command::Merge {
            dirs,
            out,
            require_complete,
        } => {
            print!(
                "{}",
                optimizer::sweep::run_merge_cli(&dirs, &out, require_complete)?
            );
            Ok(())
        }
        // ---- co-simulation ----
        Command::Cosim(a) => optimizer::cosim::run_cli(&optimizer::cosim::CliArgs {
            system: a.system,
            example: a.example,
            design: a.design,
            ideal_drives: a.ideal_drives,
            bandwidth_hz: a.bandwidth,
            stop_time_s: a.stop_time,
            step_s: a.step,
            scheme: a.scheme,
            no_initial_exchange: a.no_initial_exchange,
            order: a.order,
            record: a.record,
            output: a.output,
        }),
    }
}

//! `optimizer sweep` and `optimizer merge`: the omega_high sweep and the combination of sweep
//! directories.

// The arguments of `optimizer sweep`.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// Stage spec with [optimization] and (optionally) [sweep] tables.
    #[arg(long)]
    spec: std::path::PathBuf,
    /// First (highest) omega_high, Hz (default: sweep.from_hz).
    #[arg(long, allow_hyphen_values = true)]
    from: Option<f64>,
    /// Last (lowest) omega_high, Hz (default: sweep.to_hz).
    #[arg(long, allow_hyphen_values = true)]
    to: Option<f64>,
    /// Decrement of omega_high, Hz (default: sweep.step_hz).
    #[arg(long, allow_hyphen_values = true)]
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

/// Runs `optimizer sweep`; prints the summary.
pub fn run(args: SweepArgs) -> anyhow::Result<()> {
    print!("{}", optimizer::sweep::run_cli(&args.into_command()?)?);
    Ok(())
}

// The arguments of `optimizer merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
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
}

/// Runs `optimizer merge`; prints the summary.
pub fn merge(args: MergeArgs) -> anyhow::Result<()> {
    print!(
        "{}",
        optimizer::sweep::run_merge_cli(&args.dirs, &args.out, args.require_complete)?
    );
    Ok(())
}

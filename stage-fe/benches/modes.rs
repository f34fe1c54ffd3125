//! Benchmark of the modal analysis at the paper's case-1 point, default mesh: DOFs and the time of
//! each stage, cold (new analyzer: topology, pattern, symbolic factorization) and warm (same
//! analyzer, small design change, previous modes as the starting block).
//! Run: `cargo bench -p optimizer --bench modes` (or `bash scripts/bench-modes.sh`).

use stage_fe::modes::{ModalAnalysis, ModalAnalyzer};
use stage_fe::spec::{Spec, ThetaP};
use std::time::Instant;

// The allocator of the `optimizer` binary, so the figures match the CLI.
#[global_allocator]
static ALLOCATOR: stage_fe::memory::HugePageAllocator = stage_fe::memory::HugePageAllocator;

fn report(label: &str, a: &ModalAnalysis, wall_s: f64) {
    let t = a.timings;
    println!(
        "{label:<28} dofs {:>6}  setup {:>7.1} ms  mesh {:>6.1} ms  assembly {:>6.1} ms  \
         factorization {:>6.1} ms  eigen (incl. factorization) {:>7.1} ms  total {:>7.1} ms  f1 {:.3} Hz  f2 {:.3} Hz",
        a.dofs,
        1e3 * t.setup_s,
        1e3 * t.mesh_s,
        1e3 * t.assembly_s,
        1e3 * t.factorization_s,
        1e3 * t.eigen_s,
        1e3 * wall_s,
        a.flexible_hz[0],
        a.flexible_hz[1],
    );
}

fn main() -> anyhow::Result<()> {
    let spec = Spec::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../optimizer/specs/case1-proposed.toml"
    ))?;
    let theta = ThetaP::from_array([1.0, 1.0, 65.87, 1.0, 12.74]);
    let start = Instant::now();
    let mut analyzer = ModalAnalyzer::new(&spec);
    let cold = analyzer.analyze(&theta, None)?;
    report("cold (new analyzer)", &cold, start.elapsed().as_secs_f64());
    let mut previous = cold;
    for (i, ds) in [0.5, -0.3, 0.2].iter().enumerate() {
        let mut t = theta;
        t.s_mm += ds;
        t.h_r_mm += 0.1 * ds;
        let start = Instant::now();
        let again = analyzer.analyze(&t, None)?;
        report(
            &format!("reused pattern, no warm #{}", i + 1),
            &again,
            start.elapsed().as_secs_f64(),
        );
        let start = Instant::now();
        let warm = analyzer.analyze(&t, Some(&previous))?;
        report(
            &format!("reused pattern, warm #{}", i + 1),
            &warm,
            start.elapsed().as_secs_f64(),
        );
        previous = warm;
    }
    Ok(())
}

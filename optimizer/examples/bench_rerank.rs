//! Benchmark of the control re-ranking (issue 16): the pruned evaluation (`rerank`, the default)
//! against the evaluation of every candidate in full (`rerank_exhaustive`, the code before),
//! measured in the same run on the same modal result, and checked equal.
//!
//! ```sh
//! cargo run --release -p optimizer --example bench_rerank -- [SPEC] [THETA] [REPEATS] [TARGETS]
//! ```
//!
//! Defaults: the case-2 proposed spec at its 300 Hz sweep optimum, 3 repeats, targets "120,150"
//! Hz (120: the spec's target, met by a later candidate; 150: met by none, so all 200 candidates
//! are evaluated).

use optimizer::analyze_spec;
use stage_codesign::placement::place;
use stage_codesign::placement::rerank::{rerank, rerank_exhaustive, RerankSettings};
use std::path::PathBuf;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let spec = args
        .first()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("specs/case2-proposed.toml"));
    let theta = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "1,1.0281,76.878,1.0281,11.823".to_string());
    let repeats: usize = args.get(2).map_or(Ok(3), |r| r.parse())?;
    let targets: Vec<f64> = args
        .get(3)
        .map_or("120,150", String::as_str)
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let start = Instant::now();
    let analyzed = analyze_spec(&spec, Some(&theta))?;
    let modes = &analyzed.analysis.surface;
    let settings = &analyzed.placement;
    let gramian = place(modes, settings)?;
    println!(
        "{} at theta {theta} mm: FE + gramian placement {:.2} s",
        spec.display(),
        start.elapsed().as_secs_f64()
    );
    for &target in &targets {
        let rs = RerankSettings::new(settings, target, analyzed.spec.control.sample_time_s);
        let (mut old, mut new) = (Vec::new(), Vec::new());
        let mut verdict = String::new();
        for _ in 0..repeats {
            // Alternated, so both see the same machine load.
            let t = Instant::now();
            let full = rerank_exhaustive(modes, settings, &gramian, &rs)?;
            old.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let fast = rerank(modes, settings, &gramian, &rs)?;
            new.push(t.elapsed().as_secs_f64());
            anyhow::ensure!(
                fast == full,
                "target {target} Hz: the pruned re-ranking differs from the exhaustive one"
            );
            verdict = fast.map(|(r, _)| r.verdict).unwrap_or_default();
        }
        let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (old_min, new_min) = (min(&old), min(&new));
        println!(
            "target {target} Hz: exhaustive {:.3} s (min {old_min:.3}), pruned {:.3} s (min \
             {new_min:.3}), speed-up {:.1}x; results equal\n  {verdict}",
            median(&mut old),
            median(&mut new),
            old_min / new_min
        );
    }
    Ok(())
}

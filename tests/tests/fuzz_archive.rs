//! A fuzz harness of our own over the importer's archive handling (issue 17): mutated FMUs (bit
//! flips, truncations, spliced garbage) and archives of hostile entries (paths leaving the
//! folder, absolute paths, symlinks, directories named like files), fixed seed, bounded in count
//! and time (the seeded generator is `fastrand`'s, as in fmu-stage-cdylib/tests/fuzz.rs). Holds: opening never panics, nothing is ever written outside the extraction folder,
//! no link is ever extracted, and every refusal names its reason.

mod common;

use common::Scratch;
use fmi_host::Archive;
use fmi_host::Fmu;
use std::io::Write;
use std::time::{Duration, Instant};

const MUTATIONS: usize = 150;
const HOSTILE: usize = 150;
const BUDGET: Duration = Duration::from_secs(60);

/// Every path below `dir` (files and links), sorted.
fn listing(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() && !path.is_symlink() {
                stack.push(path.clone());
            }
            out.push(path);
        }
    }
    out.sort();
    out
}

#[test]
fn mutated_fmus_open_or_fail_cleanly() {
    let scratch = Scratch::new();
    let good = std::fs::read(scratch.export(&common::fixture(), "good")).unwrap();
    let mut rng = fastrand::Rng::with_seed(0xa5c1_0017);
    let started = Instant::now();
    let mut opened = 0;
    for k in 0..MUTATIONS {
        let mut bytes = good.clone();
        match rng.u64(..4) {
            0 => {
                for _ in 0..1 + rng.u64(..8) {
                    let i = rng.u64(..bytes.len() as u64) as usize;
                    bytes[i] ^= 1 << rng.u64(..8);
                }
            }
            1 => bytes.truncate(rng.u64(..bytes.len() as u64) as usize),
            2 => {
                // Garbage into the central directory (the archive's tail).
                let tail = bytes.len().saturating_sub(1 + rng.u64(..400) as usize);
                for b in &mut bytes[tail..] {
                    *b = rng.u64(..) as u8;
                }
            }
            _ => {
                let i = rng.u64(..bytes.len() as u64) as usize;
                let junk: Vec<u8> = (0..rng.u64(..64)).map(|_| rng.u64(..) as u8).collect();
                bytes.splice(i..i, junk);
            }
        }
        let path = scratch.dir.path().join(format!("m{k}.fmu"));
        std::fs::write(&path, &bytes).unwrap();
        if let Ok(fmu) = Fmu::open(&path) {
            opened += 1;
            // What opens carries a design point the FMU accepts or refuses by message.
            let _ = fmu.design_point();
            let _ = fmu.instantiate("fuzz");
        }
        std::fs::remove_file(&path).unwrap();
        assert!(started.elapsed() < BUDGET, "took {:?}", started.elapsed());
    }
    assert!(opened < MUTATIONS, "some mutation must be refused");
}

#[test]
fn hostile_entries_never_escape_the_extraction_folder() {
    const NAMES: [&str; 12] = [
        "../escape",
        "../../escape",
        "a/../../escape",
        "/tmp/escape-abs",
        "./../escape",
        "resources/../../escape",
        "resources/ok.txt",
        "resources/",
        "modelDescription.xml",
        "binaries/linux64/stage.so",
        "resources/design.json",
        "documentation/x/y/z.html",
    ];
    let scratch = Scratch::new();
    let outside = scratch.dir.path().join("outside");
    std::fs::create_dir(&outside).unwrap();
    let mut rng = fastrand::Rng::with_seed(0x0bad_f00d);
    let started = Instant::now();
    for k in 0..HOSTILE {
        // Each archive sits two levels below `outside`, so every escape lands inside `outside`.
        let base = outside.join(format!("h{k}"));
        let out = base.join("x").join("out");
        std::fs::create_dir_all(&out).unwrap();
        let path = base.join("hostile.fmu");
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
        let options = zip::write::SimpleFileOptions::default();
        let mut used = Vec::new();
        for _ in 0..1 + rng.u64(..4) {
            let name = NAMES[rng.u64(..NAMES.len() as u64) as usize];
            if used.contains(&name) {
                continue;
            }
            used.push(name);
            if rng.u64(..4) == 0 {
                let _ = zip.add_symlink(name, "/etc/passwd", options);
            } else if name.ends_with('/') {
                let _ = zip.add_directory(name, options);
            } else if zip.start_file(name, options).is_ok() {
                zip.write_all(b"payload").unwrap();
            }
        }
        zip.finish().unwrap();
        let before = listing(&outside);
        let result = Archive::open(&path).and_then(|mut a| a.extract(&out));
        let after = listing(&outside);
        let new: Vec<_> = after
            .iter()
            .filter(|p| !before.contains(p) && !p.starts_with(&out))
            .collect();
        assert!(new.is_empty(), "{used:?} ({result:?}) wrote {new:?}");
        for p in listing(&out) {
            assert!(
                !p.is_symlink(),
                "{used:?}: extracted a link {}",
                p.display()
            );
        }
        if let Err(e) = &result {
            let message = format!("{e:#}");
            assert!(
                message.contains("symbolic link")
                    || message.contains("leaves the extraction folder")
                    || message.contains("duplicate"),
                "{used:?}: {message}"
            );
        }
        assert!(started.elapsed() < BUDGET, "took {:?}", started.elapsed());
    }
}

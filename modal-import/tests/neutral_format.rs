//! The neutral .vtu format and the import's checks: a round trip of the CalculiX fixture through
//! the writer and the reader, normalization from given modal masses, the resampling of a known
//! field on a non-tensor grid and a non-rectangular surface, and clear errors for files without
//! what the import needs.

use modal_import::mesh::{Cell, CellKind, MeshModes, RawMode};
use modal_import::model::{import_mesh, LengthUnit, MassSpec, MassUnit, ModalModelSpec};
use modal_import::surface::Surface;
use modal_import::vtu::{self, ModeOut};
use modal_import::{frd, import, ImportError};
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/ribbed-plate")
        .join(name)
}

struct Scratch(PathBuf);
impl Scratch {
    fn new(tag: &str) -> Self {
        let d = std::env::temp_dir().join(format!("modal-import-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }
    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}
impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn fixture_spec() -> ModalModelSpec {
    ModalModelSpec::load(&fixture("ribbed_plate.toml")).unwrap()
}

/// The fixture's top surface as a neutral file: the surface nodes, their 8-node faces as
/// quadratic-quad cells, every mode (rigid ones included) scaled by `scale[k]` with modal mass
/// `scale[k]^2`.
fn write_top_surface(path: &Path, scale: &dyn Fn(usize) -> f64) -> usize {
    let spec = fixture_spec();
    let mesh = frd::read(&spec.modes_file).unwrap();
    let top: Vec<usize> = (0..mesh.coords.len())
        .filter(|&n| mesh.modes[0].displacement[n].is_some())
        .collect();
    let surface = Surface::new(&mesh, top.clone(), 1e-3, None, 1e-6).unwrap();
    let local: std::collections::HashMap<usize, usize> =
        top.iter().enumerate().map(|(k, &n)| (n, k)).collect();
    let cells: Vec<Cell> = surface
        .faces
        .iter()
        .map(|f| Cell {
            kind: CellKind::QuadraticQuad,
            nodes: f.nodes.iter().map(|n| local[n]).collect(),
        })
        .collect();
    let coords: Vec<[f64; 3]> = top.iter().map(|&n| mesh.coords[n]).collect();
    let shapes: Vec<Vec<[f64; 3]>> = mesh
        .modes
        .iter()
        .enumerate()
        .map(|(k, m)| {
            top.iter()
                .map(|&n| m.displacement[n].unwrap().map(|v| v * scale(k)))
                .collect()
        })
        .collect();
    let modes: Vec<ModeOut> = mesh
        .modes
        .iter()
        .zip(&shapes)
        .enumerate()
        .map(|(k, (m, d))| ModeOut {
            frequency_hz: m.frequency_hz,
            modal_mass: scale(k) * scale(k),
            displacement: d,
        })
        .collect();
    vtu::write(path, &coords, &cells, &modes, &[]).unwrap();
    cells.len()
}

fn close(a: &[f64], b: &[f64], rel: f64) -> bool {
    let s = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= rel * s)
}

#[test]
fn the_calculix_surface_through_the_neutral_format_gives_the_same_model() {
    let scratch = Scratch::new("roundtrip");
    let path = scratch.path("top.vtu");
    let faces = write_top_surface(&path, &|_| 1.0);
    let from_frd = import(&fixture_spec()).unwrap();
    let from_vtu = import(&ModalModelSpec {
        modes_file: path.clone(),
        ..fixture_spec()
    })
    .unwrap();
    assert_eq!(from_vtu.surface_faces, faces);
    assert_eq!(from_vtu.surface.x_m, from_frd.surface.x_m);
    assert_eq!(from_vtu.surface.y_m, from_frd.surface.y_m);
    for (a, b) in from_vtu
        .surface
        .flexible
        .iter()
        .zip(&from_frd.surface.flexible)
    {
        assert_eq!(a.omega_rad_s, b.omega_rad_s);
        assert!(close(&a.w, &b.w, 1e-14), "{}", a.label);
    }
    assert!((from_vtu.mass.mass_kg / from_frd.mass.mass_kg - 1.0).abs() < 1e-12);

    // Modes that are not mass-normalized: scaled by 3, 0.5, 7, ... with modal masses 9, 0.25, 49,
    // ...: normalized by the import to the same model.
    let scaled = scratch.path("scaled.vtu");
    write_top_surface(&scaled, &|k| [3.0, 0.5, 7.0, 1.3][k % 4]);
    let normalized = import(&ModalModelSpec {
        modes_file: scaled,
        ..fixture_spec()
    })
    .unwrap();
    for (a, b) in normalized
        .surface
        .flexible
        .iter()
        .zip(&from_frd.surface.flexible)
    {
        assert!(close(&a.w, &b.w, 1e-14), "{}", a.label);
    }
    for (a, b) in normalized.surface.rigid.iter().zip(&from_frd.surface.rigid) {
        assert!(close(&a.w, &b.w, 1e-12), "{}", a.label);
    }
}

/// A structured 20-node brick mesh of `[0, lx] x [0, ly] x [-lz, 0]`, `nx x ny x 1` cells, minus
/// the cells for which `hole(i, j)` holds; every mode's displacement is (0, 0, f_k(x, y)).
fn brick_mesh(
    nx: usize,
    ny: usize,
    hole: &dyn Fn(usize, usize) -> bool,
    fields: &[&dyn Fn(f64, f64) -> f64],
) -> MeshModes {
    let (lx, ly, lz) = (30.0, 20.0, 2.0);
    const HEX20: [(usize, usize, usize); 20] = [
        (0, 0, 0),
        (2, 0, 0),
        (2, 2, 0),
        (0, 2, 0),
        (0, 0, 2),
        (2, 0, 2),
        (2, 2, 2),
        (0, 2, 2),
        (1, 0, 0),
        (2, 1, 0),
        (1, 2, 0),
        (0, 1, 0),
        (1, 0, 2),
        (2, 1, 2),
        (1, 2, 2),
        (0, 1, 2),
        (0, 0, 1),
        (2, 0, 1),
        (2, 2, 1),
        (0, 2, 1),
    ];
    let mut ids = std::collections::HashMap::new();
    let mut coords = Vec::new();
    let mut cells = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            if hole(i, j) {
                continue;
            }
            let nodes = HEX20
                .iter()
                .map(|&(a, b, c)| {
                    let key = (2 * i + a, 2 * j + b, c);
                    *ids.entry(key).or_insert_with(|| {
                        coords.push([
                            lx * key.0 as f64 / (2 * nx) as f64,
                            ly * key.1 as f64 / (2 * ny) as f64,
                            -lz + lz * key.2 as f64 / 2.0,
                        ]);
                        coords.len() - 1
                    })
                })
                .collect();
            cells.push(Cell {
                kind: CellKind::QuadraticHexahedron,
                nodes,
            });
        }
    }
    let modes = fields
        .iter()
        .enumerate()
        .map(|(k, f)| RawMode {
            frequency_hz: 100.0 * (k + 1) as f64,
            modal_mass: Some(1.0),
            displacement: coords
                .iter()
                .map(|c| Some([0.0, 0.0, f(c[0], c[1])]))
                .collect(),
        })
        .collect();
    MeshModes {
        path: PathBuf::from("bricks.vtu"),
        node_ids: (1..=coords.len() as u64).collect(),
        coords,
        cells,
        modes,
        point_scalars: Vec::new(),
    }
}

fn brick_spec() -> ModalModelSpec {
    let mut spec = ModalModelSpec::for_file(Path::new("bricks.vtu"));
    spec.units.length = LengthUnit::Mm;
    spec.units.mass = MassUnit::Kg;
    spec.placement.retained_flexible = 2;
    spec.mass = Some(MassSpec {
        mass_kg: 1.0,
        com: [15.0, 10.0, -1.0],
        ixx_kg_m2: 1e-3,
        iyy_kg_m2: 2e-3,
    });
    spec
}

#[test]
fn resampling_on_an_arbitrary_grid_reproduces_a_quadratic_field_exactly() {
    // Quadratic fields are in the span of the 8-node faces: the resampled values must be the
    // field itself at every grid node, also between the FE nodes.
    let f1 =
        |x: f64, y: f64| 1.0 + 0.1 * x - 0.2 * y + 0.003 * x * y + 0.002 * x * x - 0.004 * y * y;
    let f2 = |x: f64, y: f64| (x - 15.0) * (y - 10.0) * 1e-2;
    let mesh = brick_mesh(3, 2, &|_, _| false, &[&f1, &f2]);
    let mut spec = brick_spec();
    spec.surface.grid_step = Some(1.7);
    let model = import_mesh(&spec, &mesh).unwrap();
    let s = &model.surface;
    assert!(s.nx() > 10 && s.ny() > 10);
    // The frame's origin is the surface's centre (15, 10) mm.
    assert_eq!(model.origin_m, [0.015, 0.01]);
    for (mode, f) in s
        .flexible
        .iter()
        .zip([&f1 as &dyn Fn(f64, f64) -> f64, &f2])
    {
        for (k, (x, y)) in s.grid_points().into_iter().enumerate() {
            let want = f(x * 1e3 + 15.0, y * 1e3 + 10.0);
            assert!(
                (mode.w[k] - want).abs() < 1e-12,
                "{}: ({x}, {y}) {} vs {want}",
                mode.label,
                mode.w[k]
            );
        }
    }
    // Rigid modes from the mass table about the centre of mass.
    let z = &s.rigid[0];
    assert!(z.w.iter().all(|&w| (w - 1.0).abs() < 1e-15));
    let tx = &s.rigid[1];
    let (x, y) = s.grid_points()[7];
    assert!((tx.w[7] - y / 1e-3f64.sqrt()).abs() < 1e-12, "{x}");
}

#[test]
fn a_surface_with_a_notch_is_not_a_candidate_there() {
    // 3 x 3 cells without the top-right one: an L-shaped top surface.
    let f = |x: f64, y: f64| x + 2.0 * y;
    let mesh = brick_mesh(3, 3, &|i, j| i == 2 && j == 2, &[&f, &f]);
    let model = import_mesh(&brick_spec(), &mesh).unwrap();
    let s = &model.surface;
    let off: Vec<(f64, f64)> = s
        .grid_points()
        .into_iter()
        .zip(&model.on_surface)
        .filter(|(_, &on)| !on)
        .map(|(p, _)| p)
        .collect();
    // Only grid nodes strictly inside the notch (x > 5 mm, y > 10/3 mm from the surface centre)
    // are off the surface; its boundary lines belong to the neighbouring faces.
    assert!(!off.is_empty());
    assert!(off
        .iter()
        .all(|&(x, y)| x > 0.005 - 1e-12 && y > 0.02 / 6.0 - 1e-12));
    assert!(!model.contains(0.012, 0.008));
    assert!(model.contains(-0.012, 0.008));
    assert!(model.admissible(false, -0.012, 0.008));
}

/// The error of importing `text` (a modified neutral file) with the fixture's spec.
fn vtu_error(
    scratch: &Scratch,
    name: &str,
    text: &str,
    spec: impl Fn(&mut ModalModelSpec),
) -> String {
    let path = scratch.path(name);
    std::fs::write(&path, text).unwrap();
    let mut s = ModalModelSpec {
        modes_file: path,
        ..fixture_spec()
    };
    spec(&mut s);
    match import(&s) {
        Ok(_) => panic!("{name}: imported"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn files_without_what_is_needed_are_clear_errors() {
    let scratch = Scratch::new("errors");
    let good = scratch.path("good.vtu");
    write_top_surface(&good, &|_| 1.0);
    let text = std::fs::read_to_string(&good).unwrap();
    let keep = |_: &mut ModalModelSpec| {};
    // The error of the good file with one piece of it replaced.
    let replaced =
        |name: &str, from: &str, to: &str| vtu_error(&scratch, name, &text.replace(from, to), keep);

    let e = replaced("nofreq.vtu", "Name=\"frequency_hz\"", "Name=\"f\"");
    assert!(
        e.contains("no frequencies") && e.contains("frequency_hz"),
        "{e}"
    );

    let e = replaced("nomass.vtu", "Name=\"modal_mass\"", "Name=\"m\"");
    assert!(e.contains("no modal masses"), "{e}");

    // A NaN in mode 9's displacements.
    let at = text.find("Name=\"mode_9\"").unwrap();
    let start = at + text[at..].find('>').unwrap() + 1;
    let mut nan = text.clone();
    let end = start + nan[start..].find(' ').unwrap();
    nan.replace_range(start..end, "NaN");
    let e = vtu_error(&scratch, "nan.vtu", &nan, keep);
    assert!(
        e.contains("not a finite number") && e.contains("mode_9"),
        "{e}"
    );

    let e = replaced("nomode.vtu", "Name=\"mode_4\"", "Name=\"shape_4\"");
    assert!(e.contains("no PointData \"mode_4\""), "{e}");

    let e = replaced(
        "binary.vtu",
        "Name=\"mode_2\" NumberOfComponents=\"3\" format=\"ascii\"",
        "Name=\"mode_2\" NumberOfComponents=\"3\" format=\"binary\"",
    );
    assert!(e.contains("only ASCII"), "{e}");

    // Fewer modes than asked: the file has 12 flexible modes.
    let e = vtu_error(&scratch, "few.vtu", &text, |s| s.flexible_modes = Some(20));
    assert!(
        e.contains("fewer modes than asked")
            && e.contains("12 flexible modes")
            && e.contains("20 asked (flexible_modes)"),
        "{e}"
    );
    let e = vtu_error(&scratch, "few2.vtu", &text, |s| {
        s.placement.retained_flexible = 14
    });
    assert!(e.contains("14 asked (placement.retained_flexible)"), "{e}");

    // Duplicate points: the second point moved onto the first.
    let pts = text.find("<Points>").unwrap();
    let open = pts + text[pts..].find("ascii\">").unwrap() + 7;
    let nums: Vec<&str> = text[open..].split(' ').take(6).collect();
    let first3 = nums[..3].join(" ");
    let dup = format!(
        "{}{} {}{}",
        &text[..open],
        first3,
        first3,
        &text[open + nums.join(" ").len()..]
    );
    let e = vtu_error(&scratch, "dup.vtu", &dup, keep);
    assert!(
        e.contains("duplicate nodes") && e.contains("points 0 and 1"),
        "{e}"
    );

    // No surface at the given height; no rigid modes and no [mass] table.
    let e = vtu_error(&scratch, "high.vtu", &text, |s| s.surface.z_top = Some(5.0));
    assert!(e.contains("no node with mode shapes at z = 5"), "{e}");
    let e = vtu_error(&scratch, "rigid.vtu", &text, |s| s.rigid_limit_hz = 1e-9);
    assert!(
        e.contains("rigid-body modes") && e.contains("[mass]"),
        "{e}"
    );

    // Unknown keys in the modal-model TOML name the key.
    let toml = scratch.path("bad.toml");
    std::fs::write(&toml, "modes_file = \"x.frd\"\n[surface]\nz_tpo = 0.0\n").unwrap();
    let e = ModalModelSpec::load(&toml).unwrap_err().to_string();
    assert!(e.contains("z_tpo"), "{e}");
}

#[test]
fn calculix_files_with_bad_content_are_clear_errors() {
    let text = std::fs::read_to_string(fixture("ribbed_plate.frd")).unwrap();
    let p = Path::new("plate.frd");
    // A NaN displacement.
    let line = text
        .lines()
        .find(|l| l.starts_with(" -1      2665"))
        .unwrap();
    let bad = text.replacen(
        line,
        &format!("{}         NaN{}", &line[..13], &line[25..]),
        1,
    );
    let e = frd::parse(p, &bad).unwrap_err();
    assert!(matches!(e, ImportError::NotFinite { .. }), "{e}");
    assert!(e.to_string().contains("node 2665"), "{e}");
    // Node 2 defined twice.
    let n2 = text
        .lines()
        .find(|l| l.starts_with(" -1         2-"))
        .unwrap();
    let n3 = text
        .lines()
        .find(|l| l.starts_with(" -1         3-"))
        .unwrap();
    let e = frd::parse(p, &text.replacen(n3, n2, 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("duplicate nodes: node 2 is defined twice"),
        "{e}"
    );
    // No mode shapes (a file cut after the geometry).
    let cut = &text[..text.find("    1PSTEP").unwrap()];
    let e = frd::parse(p, cut).unwrap_err().to_string();
    assert!(e.contains("no mode shapes"), "{e}");
    // A truncated block.
    let e = frd::parse(p, &text[..text.len() / 2])
        .unwrap_err()
        .to_string();
    assert!(e.contains("ends inside a block"), "{e}");
    // Not a results file at all.
    let e = frd::parse(p, "hello\n").unwrap_err().to_string();
    assert!(e.contains("no node block"), "{e}");
}

/// meshio writes no FieldData: scripts/external-modes/neutral_vtu.py adds the frequencies and modal
/// masses to such a file, which then imports to the same model.
#[test]
fn the_field_data_script_completes_a_meshio_style_file() {
    let scratch = Scratch::new("script");
    let full = scratch.path("full.vtu");
    write_top_surface(&full, &|_| 1.0);
    let text = std::fs::read_to_string(&full).unwrap();
    let (a, b) = (
        text.find("<FieldData>").unwrap(),
        text.find("</FieldData>").unwrap(),
    );
    let bare = scratch.path("bare.vtu");
    std::fs::write(
        &bare,
        format!("{}{}", &text[..a], &text[b + "</FieldData>".len()..]),
    )
    .unwrap();
    let spec = |p: &Path| ModalModelSpec {
        modes_file: p.to_path_buf(),
        ..fixture_spec()
    };
    let e = import(&spec(&bare)).unwrap_err().to_string();
    assert!(e.contains("no frequencies"), "{e}");
    let mesh = frd::read(&fixture_spec().modes_file).unwrap();
    let freqs: Vec<String> = mesh
        .modes
        .iter()
        .map(|m| format!("{:?}", m.frequency_hz))
        .collect();
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/external-modes/neutral_vtu.py");
    let out = std::process::Command::new("python3")
        .arg(&script)
        .arg(&bare)
        .arg("--frequencies-hz")
        .arg(freqs.join(","))
        .output()
        .expect("python3 runs (the scripts need it)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let completed = import(&spec(&bare)).unwrap();
    let reference = import(&spec(&full)).unwrap();
    assert_eq!(completed.surface, reference.surface);
    // Too few point arrays for the frequencies: the script refuses.
    let out = std::process::Command::new("python3")
        .arg(&script)
        .arg(&bare)
        .arg("--frequencies-hz")
        .arg(format!("{},5000", freqs.join(",")))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no point data mode_19"));
}

/// A shell-like surface of 3-node triangles with jittered nodes (an unstructured surface mesh):
/// a field linear in x and y is reproduced exactly on a uniform grid; a grid too fine is refused.
#[test]
fn scattered_triangles_resample_a_linear_field() {
    let n = 9;
    let jitter = |i: usize, j: usize| {
        if i == 0 || j == 0 || i == n || j == n {
            0.0
        } else {
            0.3 * (((i * 7 + j * 13) % 11) as f64 / 11.0 - 0.5)
        }
    };
    let mut coords = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            coords.push([
                10.0 * (i as f64 + jitter(i, j)),
                6.0 * (j as f64 + jitter(j, i)),
                0.0,
            ]);
        }
    }
    let id = |i: usize, j: usize| j * (n + 1) + i;
    let mut cells = Vec::new();
    for j in 0..n {
        for i in 0..n {
            for tri in [
                [id(i, j), id(i + 1, j), id(i + 1, j + 1)],
                [id(i, j), id(i + 1, j + 1), id(i, j + 1)],
            ] {
                cells.push(Cell {
                    kind: CellKind::Triangle,
                    nodes: tri.to_vec(),
                });
            }
        }
    }
    let f = |x: f64, y: f64| 0.5 + 0.02 * x - 0.03 * y;
    let modes = (0..2)
        .map(|k| RawMode {
            frequency_hz: 50.0 + k as f64,
            modal_mass: Some(1.0),
            displacement: coords
                .iter()
                .map(|c| Some([0.0, 0.0, f(c[0], c[1])]))
                .collect(),
        })
        .collect();
    let mesh = MeshModes {
        path: PathBuf::from("shell.vtu"),
        node_ids: (1..=coords.len() as u64).collect(),
        coords,
        cells,
        modes,
        point_scalars: Vec::new(),
    };
    let mut spec = brick_spec();
    spec.surface.grid_step = Some(2.5);
    let model = import_mesh(&spec, &mesh).unwrap();
    assert_eq!(model.surface_faces, 2 * n * n);
    assert!(model.on_surface.iter().all(|&b| b));
    let (ox, oy) = (model.origin_m[0] * 1e3, model.origin_m[1] * 1e3);
    for (k, (x, y)) in model.surface.grid_points().into_iter().enumerate() {
        let want = f(x * 1e3 + ox, y * 1e3 + oy);
        assert!(
            (model.surface.flexible[0].w[k] - want).abs() < 1e-12,
            "({x}, {y})"
        );
    }
    spec.surface.grid_step = Some(0.01);
    let e = import_mesh(&spec, &mesh).unwrap_err().to_string();
    assert!(e.contains("choose a coarser step"), "{e}");
}

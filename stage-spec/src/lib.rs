//! The stage spec: the TOML file a user writes, the first layer of the pipeline
//! (spec -> geometry -> mesh -> modes -> reduced model -> placement -> control -> design point ->
//! FMU -> validation). Plain serde data and its range checks, nothing else: every later layer
//! reads its own section from here (`stage-fe` the geometry, material, magnets, mesh and modes;
//! `stage-codesign` `[optimization]`, `[placement]` and `[control]`; the `optimizer` tool
//! `[sweep]`), so no layer has to depend on another for its settings.
//!
//! Every table rejects unknown keys and every value is range-checked with a message naming its
//! key:
//!
//! ```
//! let spec = stage_spec::Spec::from_toml_str(
//!     r#"
//!     name = "tiny"
//!     [geometry]
//!     family = "grid"
//!     plate_side_mm = 300.0
//!     theta_p = { t_b_mm = 4.0, w_e_mm = 4.0, s_mm = 70.0, w_i_mm = 4.0, h_r_mm = 20.0 }
//!     [geometry.bounds]
//!     t_b_mm = [1.0, 12.0]
//!     w_e_mm = [1.0, 10.0]
//!     s_mm = [20.0, 130.0]
//!     w_i_mm = [1.0, 10.0]
//!     h_r_mm = [1.0, 60.0]
//!     [material]
//!     e_pa = 68.9e9
//!     nu = 0.33
//!     rho_kg_m3 = 2700.0
//!     "#,
//! )?;
//! assert_eq!(spec.geometry.theta_p.to_array(), [4.0, 4.0, 70.0, 4.0, 20.0]);
//! assert_eq!(spec.mesh.element_size_mm, 4.0); // the default
//! assert_eq!(spec.control.sample_time_s, stage_spec::DEFAULT_SAMPLE_TIME_S);
//!
//! let typo = stage_spec::Spec::from_toml_str("[geometry]\nfamilly = \"grid\"").unwrap_err();
//! assert!(format!("{typo:#}").contains("familly"));
//! # Ok::<(), anyhow::Error>(())
//! ```

// The schema is one namespace: every section type at the crate root. `spec` holds the spec and
// the sections of the FE model, `settings` the sections of the layers after it.
pub use settings::*;
pub use spec::*;

mod affine;
mod ground_structure;
pub mod layout;
mod material_check;
mod settings;
mod spec;

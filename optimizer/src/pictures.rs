//! Shared plotting setup (plotters' bitmap backend with an embedded font, so pictures render on
//! machines without system fonts).

pub mod control;
pub mod mode_shapes;
pub mod placement;

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::{BitMapBackend, DrawingArea, IntoDrawingArea, WHITE};
use std::path::Path;
use std::sync::Once;

/// The font family name every plot uses.
pub const FONT: &str = "sans-serif";

static REGISTER: Once = Once::new();

/// Registers the embedded DejaVu Sans under [`FONT`]; call before drawing any text.
pub fn register_font() {
    REGISTER.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        // Registering a valid embedded TTF cannot fail; a failure would only lose text labels.
        let _ = plotters::style::register_font(FONT, plotters::style::FontStyle::Normal, bytes);
    });
}

/// The white canvas a picture is drawn on.
pub type Canvas<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Writes a `size` (pixels) PNG at `path` atomically: `draw` paints a white canvas backed by a
/// temporary next to `path` (the bitmap backend picks its encoder from the extension, so the
/// temporary ends in ".png"), which is renamed into place; a failed drawing leaves no file.
pub fn write_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Canvas) -> Result<()>,
) -> Result<()> {
    register_font();
    stage_files::check_folder(path)?;
    let temporary = stage_files::sibling_temporary(path).with_extension("png");
    let failed = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", path.display());
    let drawn = (|| -> Result<()> {
        let root = BitMapBackend::new(&temporary, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| failed(&e))?;
        draw(&root)?;
        root.present().map_err(|e| failed(&e))
    })();
    let result = drawn.and_then(|()| {
        std::fs::rename(&temporary, path).with_context(|| format!("writing {}", path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result
}

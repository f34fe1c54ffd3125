//! Shared plotting setup (plotters' bitmap backend with an embedded font, so pictures render on
//! machines without system fonts).

pub mod control;
pub mod mode_shapes;
pub mod placement;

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

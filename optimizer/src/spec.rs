//! The stage spec (TOML): geometry family, design vector bounds, material, magnets, mesh density, and the later stages' settings.

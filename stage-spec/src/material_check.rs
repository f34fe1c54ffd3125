//! Plausibility of material values: the stage's plate, ribs, magnets and blocks are structural
//! metals, technical ceramics, fibre composites or permanent magnets, whose Young's modulus,
//! density and Poisson's ratio lie in narrow bands. A value far outside its band is almost always
//! a unit slip (GPa or N/mm^2 for Pa, g/cm^3 or t/mm^3 for kg/m^3); the error names the unit that
//! was likely meant and the value to write, before a mechanism or a 1.8 Hz stage comes out of the
//! FE model.
//!
//! Bands (room temperature, e.g. Ashby, "Materials Selection in Mechanical Design", 4th ed.,
//! chart 4.3): E from 10 GPa (below magnesium's 45 GPa, fibre composites' 20-150 GPa) to 1000 GPa
//! (tungsten carbide's 700 GPa); rho from 1000 kg/m^3 (below beryllium's 1850 and CFRP's 1550) to
//! 25000 kg/m^3 (tungsten 19300); nu physically in (-1, 0.5).

use anyhow::{bail, Result};

/// One checked quantity: its key suffix, unit, band and the slips worth naming (factor that
/// turns the written value into SI, the unit that factor stands for).
struct Quantity {
    key: &'static str,
    unit: &'static str,
    band: [f64; 2],
    /// The band in the unit people say it in (GPa for E), for the message.
    band_text: &'static str,
    slips: &'static [(f64, &'static str)],
}

const YOUNGS_MODULUS: Quantity = Quantity {
    key: "e_pa",
    unit: "Pa",
    band: [10e9, 1000e9],
    band_text: "10 to 1000 GPa (aluminium 69, steel 210, NdFeB magnets 160)",
    slips: &[
        (1e9, "GPa"),
        (1e6, "MPa = N/mm^2 (the mm-N-t unit system)"),
        (1e3, "kPa, or an exponent slip (e6 for e9)"),
        (1e-3, "an exponent slip (e12 for e9)"),
    ],
};

const DENSITY: Quantity = Quantity {
    key: "rho_kg_m3",
    unit: "kg/m^3",
    band: [1000.0, 25000.0],
    band_text: "1000 to 25000 kg/m^3 (aluminium 2700, steel 7850, NdFeB magnets 7500)",
    slips: &[
        (1e3, "g/cm^3"),
        (1e6, "g/mm^3"),
        (1e9, "kg/mm^3"),
        (1e12, "t/mm^3 (the mm-N-t unit system)"),
    ],
};

/// Checks E and rho of the material at `key` against their bands and nu for a percentage; the
/// error names the key, the band, and the likely slip with the value to write.
pub fn check(key: &str, e_pa: f64, rho_kg_m3: f64, nu: f64) -> Result<()> {
    check_quantity(key, &YOUNGS_MODULUS, e_pa)?;
    check_quantity(key, &DENSITY, rho_kg_m3)?;
    if (1.0..50.0).contains(&nu) {
        bail!(
            "{key}.nu = {nu} must lie in (-1, 0.5); it looks like a percentage: write {key}.nu = {}",
            nu / 100.0
        );
    }
    Ok(())
}

fn check_quantity(key: &str, q: &Quantity, value: f64) -> Result<()> {
    let [lo, hi] = q.band;
    if !value.is_finite() || (lo..=hi).contains(&value) {
        return Ok(());
    }
    let slip = q
        .slips
        .iter()
        .find(|(factor, _)| (lo..=hi).contains(&(value * factor)));
    let advice = match slip {
        Some((factor, unit)) => format!(
            "; it looks like {unit}: {} is in {}, so write {key}.{} = {:e}",
            q.key,
            q.unit,
            q.key,
            value * factor
        ),
        None => String::new(),
    };
    bail!(
        "{key}.{} = {value:e} {} is not a plausible value for a stage material (structural \
         metals, ceramics, composites and magnets span {}){advice}",
        q.key,
        q.unit,
        q.band_text
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(e_pa: f64, rho: f64, nu: f64) -> String {
        format!("{:#}", check("material", e_pa, rho, nu).unwrap_err())
    }

    #[test]
    fn the_materials_of_the_shipped_specs_pass() {
        for (e, rho, nu) in [
            (68.9e9, 2700.0, 0.33),
            (210e9, 7850.0, 0.3),
            (160e9, 7500.0, 0.24),
        ] {
            check("material", e, rho, nu).unwrap();
        }
    }

    #[test]
    fn unit_slips_are_named_with_the_value_to_write() {
        // #29 row 2: 210 meant as GPa, and 210e6 (an exponent slip).
        assert_eq!(
            message(210.0, 7850.0, 0.3),
            "material.e_pa = 2.1e2 Pa is not a plausible value for a stage material (structural \
             metals, ceramics, composites and magnets span 10 to 1000 GPa (aluminium 69, \
             steel 210, NdFeB magnets 160)); it looks like GPa: e_pa is in Pa, so write \
             material.e_pa = 2.1e11"
        );
        assert!(message(210e6, 7850.0, 0.3)
            .contains("it looks like kPa, or an exponent slip (e6 for e9)"));
        assert!(message(210e3, 7850.0, 0.3).contains("MPa = N/mm^2 (the mm-N-t unit system)"));
        assert!(message(210e9, 7.85, 0.3).contains(
            "it looks like g/cm^3: rho_kg_m3 is in kg/m^3, so write material.rho_kg_m3 = 7.85e3"
        ));
        assert!(message(210e9, 7.85e-9, 0.3).contains("t/mm^3"));
        assert!(message(69e9, 2700.0, 33.0)
            .contains("looks like a percentage: write material.nu = 0.33"));
        // Far off with no slip that fits: the band alone.
        assert!(message(3.0e-20, 2700.0, 0.3).ends_with("magnets 160))"));
    }
}

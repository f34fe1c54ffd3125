//! Free-free plates and strips against classical references (DESIGN.md section 4).

mod fe_support;

use fe_support::{rel_err, subspace_modes};
use optimizer::assembly::AssemblyPattern;
use optimizer::mesh::Mesh;
use optimizer::shell::ShellSection;

fn free_plate_omegas(a: f64, h: f64, nu: f64, n: usize) -> Vec<f64> {
    let sec = ShellSection {
        thickness_m: h,
        e_pa: 200e9,
        nu,
        rho_kg_m3: 7800.0,
    };
    let mesh = Mesh::flat_rectangle([0.0; 3], [a, 0.0, 0.0], [0.0, a, 0.0], n, n, sec);
    let pattern = AssemblyPattern::new(&mesh);
    let sys = pattern.assemble(&mesh);
    let d = sec.e_pa * h.powi(3) / (12.0 * (1.0 - nu * nu));
    let (lambdas, _) = subspace_modes(&sys, 20, -1.0);
    let scale = a * a * (sec.rho_kg_m3 * h / d).sqrt();
    lambdas.iter().map(|l| l.max(0.0).sqrt() * scale).collect()
}

#[test]
fn print_plate_convergence() {
    for n in [40] {
        let om = free_plate_omegas(1.0, 1.0 / 200.0, 0.3, n);
        println!(
            "n={n}: {:?}",
            &om[..14]
                .iter()
                .map(|v| (v * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>()
        );
    }
    let _ = rel_err(1.0, 1.0);
}

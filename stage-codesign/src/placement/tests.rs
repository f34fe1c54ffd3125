use super::relaxation::upper_bound;
use super::synthetic::plate_modes;
use super::*;
use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

/// Solves A W + W A^T + Q = 0 for 2x2 A, Q by the Kronecker form (I (x) A + A (x) I) vec W = -vec Q.
fn lyapunov_2x2(a: Matrix2<f64>, q: Matrix2<f64>) -> Matrix2<f64> {
    let i2 = Matrix2::identity();
    let k = i2.kronecker(&a) + a.kronecker(&i2);
    let k = Matrix4::from_iterator(k.iter().copied());
    let rhs = -Vector4::from_iterator(q.iter().copied());
    let w = k.lu().solve(&rhs).expect("stable A gives a unique gramian");
    Matrix2::from_iterator(w.iter().copied())
}

/// Paper eq. 5 vs. the Lyapunov controllability gramian of one mode q'' + 2 zeta w q' + w^2 q = b^T u
/// (Gawronski, Dynamics and Control of Structures, 1998, sec. 4.1): with the state [q, q'] the
/// gramian is exactly diag(|b|^2/(4 zeta w^3), |b|^2/(4 zeta w)): eq. 5 is the velocity entry, and
/// w^2 x the position entry, exactly (both diagonal entries of the gramian of [w q, q']). In
/// Gawronski's modal form A = [[-zeta w, w], [-w, -zeta w]] it is the zeta -> 0 approximation of the
/// diagonal, with relative error zeta^2 / (1 + zeta^2) (1e-4 at zeta = 0.01) and off-diagonal zeta.
#[test]
fn gramian_formula_matches_the_lyapunov_gramian_of_a_lightly_damped_mode() {
    let (zeta, omega) = (0.01, 2.0 * std::f64::consts::PI * 38.0);
    let b = [0.7, -1.3, 0.2, 2.1]; // phi_i at four actuator points
    let formula = modal_gramian(&b, zeta, omega);
    let bb: f64 = b.iter().map(|x| x * x).sum();
    let q = Vector2::new(0.0, 1.0) * Vector2::new(0.0, 1.0).transpose() * bb;

    let second_order = Matrix2::new(0.0, 1.0, -omega * omega, -2.0 * zeta * omega);
    let w = lyapunov_2x2(second_order, q);
    assert!(
        (w[(1, 1)] - formula).abs() < 1e-10 * formula,
        "velocity entry"
    );
    assert!(
        (omega * omega * w[(0, 0)] - formula).abs() < 1e-10 * formula,
        "position entry"
    );
    assert!(
        w[(0, 1)].abs() < 1e-10 * formula,
        "the gramian of [q, q'] is diagonal"
    );

    let modal_form = Matrix2::new(-zeta * omega, omega, -omega, -zeta * omega);
    let wm = lyapunov_2x2(modal_form, q);
    let expected_rel = zeta * zeta / (1.0 + zeta * zeta);
    let rel = (formula - wm[(0, 0)]) / wm[(0, 0)];
    assert!(
        (rel - expected_rel).abs() < 1e-8,
        "modal-form position entry, rel err {rel}"
    );
    assert!(
        rel < 1.01e-4,
        "zeta = 0.01: eq. 5 within 1e-4 of the modal-form gramian"
    );
    assert!(
        (wm[(0, 1)] / wm[(0, 0)] - zeta).abs() < 1e-10,
        "off-diagonal/diagonal = zeta"
    );
}

/// Paper eq. 3 computed directly (per-mode gramians of the whole set) equals the sum of the
/// per-point scores the searches use.
#[test]
fn objective_is_the_sum_of_per_point_scores() {
    let modes = plate_modes(11, 0.3, 0.34, 0.0);
    let s = PlacementSettings {
        gamma: 7.0,
        ..Default::default()
    };
    let pts = [(0.12, 0.09), (-0.03, 0.15), (-0.15, -0.06), (0.06, -0.12)]
        .map(|(x_m, y_m)| Point { x_m, y_m });
    let c = Candidates::at_points(&modes, &s, &pts).unwrap();
    let flex: Vec<_> = modes.flexible[..10].iter().collect();
    let phi = modes.shape_matrix(&flex, &pts).unwrap();
    let j_eq3: f64 = phi
        .iter()
        .zip(&modes.flexible)
        .enumerate()
        .map(|(i, (row, m))| {
            let w = modal_gramian(row, s.zeta, m.omega_rad_s);
            if i == 0 {
                w
            } else {
                -s.gamma * w
            }
        })
        .sum();
    assert!((c.objective(&[0, 1, 2, 3]) - j_eq3).abs() < 1e-12 * j_eq3.abs());
}

#[test]
fn condition_number_of_known_matrices() {
    // diag(1, 10): singular values 10 and 1.
    assert!((condition_number(&[&[1.0, 0.0], &[0.0, 10.0]]) - 10.0).abs() < 1e-12);
    // Two parallel columns: rank deficient.
    assert!(condition_number(&[&[1.0, 2.0], &[2.0, 4.0]]).is_infinite());
}

/// Paper Remark 2, symmetry: the plate's mode shapes are symmetric or antisymmetric about both
/// axes, so the score field is mirror symmetric and the symmetric search returns mirrored points.
#[test]
fn score_field_and_symmetric_optimum_are_mirror_symmetric() {
    let modes = plate_modes(21, 0.3, 0.34, 0.0);
    let s = PlacementSettings::default();
    let c = Candidates::on_grid(&modes, &s, None).unwrap();
    let n = modes.nx();
    let scale = c.score.iter().fold(0.0f64, |a, s| a.max(s.abs()));
    for iy in 0..n {
        for ix in 0..n {
            let here = c.score[iy * n + ix];
            for mirror in [iy * n + (n - 1 - ix), (n - 1 - iy) * n + ix] {
                assert!((c.score[mirror] - here).abs() < 1e-10 * scale);
            }
        }
    }
    let sel = symmetric_search(&modes, &s, None).unwrap();
    let p = sel.points[0];
    for (q, (sx, sy)) in sel
        .points
        .iter()
        .zip([(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)])
    {
        assert_eq!((q.x_m, q.y_m), (sx * p.x_m, sy * p.y_m));
    }
    assert!(sel.condition <= s.max_condition);
}

/// Paper Remark 2, collocation: same domain and gamma for actuators and sensors give the same
/// optimum for both (computed independently here); a different sensor domain breaks it.
#[test]
fn equal_domains_give_collocated_actuators_and_sensors() {
    let modes = plate_modes(15, 0.3, 0.34, 0.0);
    for search in [Search::Symmetric, Search::General] {
        let s = PlacementSettings {
            search,
            ..Default::default()
        };
        let p = place(&modes, &s).unwrap();
        assert!(p.collocated, "{search:?}");
        assert_eq!(p.actuators.selection, p.sensors.selection);
        assert!((p.objective - 2.0 * p.actuators.selection.objective).abs() < 1e-15);
    }
    let inner = Rect {
        x_min_m: -0.1,
        x_max_m: 0.1,
        y_min_m: -0.1,
        y_max_m: 0.1,
    };
    let s = PlacementSettings {
        sensor_domain: Some(inner),
        ..Default::default()
    };
    let p = place(&modes, &s).unwrap();
    assert!(!p.collocated);
    assert!(p
        .sensors
        .selection
        .points
        .iter()
        .all(|q| inner.contains(q.x_m, q.y_m)));
}

/// Brute force over all C(N, k) subsets (independent of the search code) on small instances:
/// the relaxation bound is >= the optimum, and both the exhaustive and the greedy + swap search
/// find it.
#[test]
fn bound_dominates_brute_force_and_searches_find_the_optimum() {
    // The outer ring (16 nodes) of a skewed (asymmetric) 5 x 5 grid.
    let modes = plate_modes(5, 0.3, 0.34, 0.3);
    let mut binding = false;
    for (gamma, flex, k) in [(0.0, 1, 4), (50.0, 1, 4), (5.0, 0, 3), (20.0, 1, 5)] {
        let s = PlacementSettings {
            gamma,
            controlled_flexible: flex,
            ..Default::default()
        };
        let all = Candidates::on_grid(&modes, &s, None).unwrap();
        let ring: Vec<Point> = all
            .points
            .iter()
            .filter(|p| p.x_m.abs() > 0.149 || p.y_m.abs() > 0.149)
            .copied()
            .collect();
        let c = Candidates::at_points(&modes, &s, &ring).unwrap();
        assert_eq!(c.len(), 16);
        let brute = brute_force(&c, k, s.max_condition);
        let (ex, _) = general_search(&c, k, s.max_condition, u64::MAX).unwrap();
        let (gs, method) = general_search(&c, k, s.max_condition, 0).unwrap();
        assert_eq!(method, Method::GreedySwap);
        let tol = 1e-12 * brute.abs();
        assert!(
            (c.objective(&ex) - brute).abs() <= tol,
            "exhaustive, gamma {gamma}"
        );
        assert!(
            (c.objective(&gs) - brute).abs() <= tol,
            "greedy + swap, gamma {gamma}"
        );
        let bound = upper_bound(&c, k, s.max_condition).unwrap();
        let mut sorted = c.score.clone();
        sorted.sort_by(|a, b| b.total_cmp(a));
        binding |= brute < sorted[..k].iter().sum::<f64>() - 1e-9 * brute.abs();
        assert!(
            bound.bound >= brute - tol,
            "bound {} < optimum {brute}",
            bound.bound
        );
        // The certificate is the dual function at clarabel's dual point: it agrees with the
        // relaxed primal optimum to solver tolerance (strong duality).
        let scale = bound.bound.abs().max(1e-300);
        assert!((bound.bound - bound.relaxed_objective).abs() <= 1e-6 * scale);
    }
    assert!(
        binding,
        "at least one instance (gamma 50) must have the condition limit active"
    );
}

/// Every k-subset, feasibility by the condition limit; plain recursion.
fn brute_force(c: &Candidates, k: usize, max_condition: f64) -> f64 {
    fn rec(c: &Candidates, k: usize, start: usize, set: &mut Vec<usize>, lim: f64, best: &mut f64) {
        if set.len() == k {
            if c.condition(set) <= lim {
                *best = best.max(c.objective(set));
            }
            return;
        }
        for j in start..c.len() {
            set.push(j);
            rec(c, k, j + 1, set, lim, best);
            set.pop();
        }
    }
    let mut best = f64::NEG_INFINITY;
    rec(c, k, 0, &mut Vec::new(), max_condition, &mut best);
    best
}

/// Paper case 1 (a): gamma = 0 only rewards the twist mode, largest at the corners (w ~ x y).
#[test]
fn gamma_zero_puts_points_at_the_corners_of_a_twist_dominated_plate() {
    let modes = plate_modes(21, 0.3, 0.34, 0.0);
    let s = PlacementSettings {
        gamma: 0.0,
        ..Default::default()
    };
    let sel = symmetric_search(&modes, &s, None).unwrap();
    for p in &sel.points {
        assert!((p.x_m.abs() - 0.15).abs() < 1e-12 && (p.y_m.abs() - 0.15).abs() < 1e-12);
    }
}

/// Paper case 1 (b): raising gamma moves the points toward the nodal lines of the uncontrolled
/// modes 2-4: their summed squared amplitude at the chosen points drops, monotonically in gamma.
#[test]
fn larger_gamma_moves_points_toward_nodal_lines_of_modes_2_to_4() {
    let modes = plate_modes(31, 0.3, 0.34, 0.0);
    let amplitude = |gamma: f64| {
        let s = PlacementSettings {
            gamma,
            ..Default::default()
        };
        let sel = symmetric_search(&modes, &s, None).unwrap();
        let m: Vec<_> = modes.flexible[1..4].iter().collect();
        let phi = modes.shape_matrix(&m, &sel.points).unwrap();
        phi.iter().flatten().map(|w| w * w).sum::<f64>()
    };
    let a: Vec<f64> = [0.0, 5.0, 50.0].map(amplitude).to_vec();
    assert!(a[1] <= a[0] && a[2] <= a[1], "{a:?}");
    assert!(a[2] < 0.05 * a[0], "gamma 50 sits near nodal lines: {a:?}");
}

/// Case 2: actuators fixed at the magnet centres (docs/design-notes.md section 3), only sensors searched.
#[test]
fn fixed_actuators_are_kept_and_sensors_searched() {
    let modes = plate_modes(21, 0.3, 0.34, 0.0);
    let magnets = [(0.12, 0.12), (-0.12, 0.12), (-0.12, -0.12), (0.12, -0.12)]
        .map(|(x_m, y_m)| Point { x_m, y_m })
        .to_vec();
    let s = PlacementSettings {
        fixed_actuators: Some(magnets.clone()),
        ..Default::default()
    };
    let p = place(&modes, &s).unwrap();
    assert!(p.actuators.fixed && !p.sensors.fixed);
    assert_eq!(p.actuators.selection.points, magnets);
    let free = place(&modes, &PlacementSettings::default()).unwrap();
    assert_eq!(
        p.sensors, free.sensors,
        "sensor search does not depend on the actuators"
    );
}

#[test]
fn bad_settings_and_infeasible_limits_are_clear_errors() {
    let modes = plate_modes(9, 0.3, 0.34, 0.0);
    let neg = PlacementSettings {
        gamma: -1.0,
        ..Default::default()
    };
    assert!(format!("{:#}", place(&modes, &neg).unwrap_err()).contains("gamma"));
    let many = PlacementSettings {
        retained_flexible: 20,
        ..Default::default()
    };
    let err = format!("{:#}", place(&modes, &many).unwrap_err());
    assert!(err.contains("retains 20 flexible modes"), "{err}");
    // cond = 1 is reachable only by an orthogonal, equal-norm B_c: not by any grid set here.
    let tight = PlacementSettings {
        max_condition: 1.0,
        ..Default::default()
    };
    let err = format!("{:#}", place(&modes, &tight).unwrap_err());
    assert!(err.contains("max_condition"), "{err}");
    // Four symmetric points control at most 4 DOFs (3 rigid + 1 flexible)...
    let five = PlacementSettings {
        controlled_flexible: 2,
        retained_flexible: 5,
        ..Default::default()
    };
    let err = format!("{:#}", symmetric_search(&modes, &five, None).unwrap_err());
    assert!(err.contains("at most 3 rigid + 1 flexible"), "{err}");
    // ... and the 3 rigid modes alone over-sensed (the case-2 baseline): 4 points, a 3 x 4 B_c.
    let three = PlacementSettings {
        controlled_flexible: 0,
        ..Default::default()
    };
    let rigid = symmetric_search(&modes, &three, None).unwrap();
    assert_eq!(rigid.points.len(), 4);
    assert!(rigid.condition.is_finite() && rigid.condition <= three.max_condition);
}

//! Actuator and sensor placement from modal gramians (paper eqs. 3-5), with a certified convex bound.
//!
//! The objective of the paper, J_a = sum_{i controlled} W_pi - gamma sum_{i uncontrolled} W_pi with
//! W_pi = ||phi_i(theta_a)^T B_a||^2 / (4 zeta_i omega_i), is a sum over the chosen points of a
//! per-point score s_j = sum_i c_i phi_i(p_j)^2 / (4 zeta omega_i) (c_i = 1 for controlled, -gamma for
//! uncontrolled flexible modes). What makes the choice combinatorial is the decoupling requirement:
//! the controlled-DOF shape matrix B_c (3 rigid + n flexible modes at the chosen points) must be
//! invertible and well conditioned, cond(B_c) <= `max_condition`.
//!
//! Searches: the paper's symmetric direct search (four points (+-x, +-y) from one quarter-domain
//! candidate), and a general k-of-N selection (exhaustive when small, greedy + 1-exchange otherwise)
//! with an upper bound from a Boolean relaxation solved by clarabel (the `relaxation` module).

mod relaxation;
pub mod rerank;
#[cfg(any(test, feature = "fixtures"))]
pub(crate) mod synthetic;

use crate::shapes::ShapeMatrix;
use anyhow::{bail, ensure, Context, Result};
use design_point::Point;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use stage_fe::{SurfaceMode, SurfaceModes};
pub use stage_spec::{PlacementSettings, Rect, Search};

/// Controllability gramian of one flexible mode (paper eq. 5): ||phi_i(points)||^2 / (4 zeta omega).
///
/// `shape_at_points` is phi_i at the actuator points (the row phi_i^T B_a); the same number is the
/// observability gramian with sensor points. It equals exactly the velocity entry of the Lyapunov
/// gramian of the mode's state [q, q'] (see the tests).
pub fn modal_gramian(shape_at_points: &[f64], zeta: f64, omega_rad_s: f64) -> f64 {
    shape_at_points.iter().map(|w| w * w).sum::<f64>() / (4.0 * zeta * omega_rad_s)
}

/// The modes placement works with, split by role.
struct ModeRoles<'a> {
    /// 3 rigid + n controlled flexible modes: the rows of B_c.
    controlled: Vec<&'a SurfaceMode>,
    /// The m retained flexible modes and their objective weights (1 or -gamma).
    flexible: Vec<(&'a SurfaceMode, f64)>,
}

fn mode_roles<'a>(modes: &'a SurfaceModes, settings: &PlacementSettings) -> Result<ModeRoles<'a>> {
    settings.validate()?;
    ensure!(
        modes.rigid.len() == 3,
        "placement needs the 3 out-of-plane rigid modes, the modal result has {}",
        modes.rigid.len()
    );
    ensure!(
        modes.flexible.len() >= settings.retained_flexible,
        "placement retains {} flexible modes, the modal result has only {}",
        settings.retained_flexible,
        modes.flexible.len()
    );
    let flexible: Vec<_> = modes.flexible[..settings.retained_flexible]
        .iter()
        .enumerate()
        .map(|(i, mode)| {
            let weight = if i < settings.controlled_flexible {
                1.0
            } else {
                -settings.gamma
            };
            (mode, weight)
        })
        .collect();
    if let Some((mode, _)) = flexible
        .iter()
        .find(|(m, _)| m.omega_rad_s.is_nan() || m.omega_rad_s <= 0.0)
    {
        bail!(
            "flexible mode {} has omega = {} rad/s (must be > 0)",
            mode.label,
            mode.omega_rad_s
        );
    }
    let controlled = modes
        .rigid
        .iter()
        .chain(&modes.flexible[..settings.controlled_flexible])
        .collect();
    Ok(ModeRoles {
        controlled,
        flexible,
    })
}

/// Placement candidates: points, their controlled-DOF shape vectors and per-point scores.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidates {
    pub points: Vec<Point>,
    /// b_j = [z, theta_x, theta_y, flex_1..flex_n] mode shapes at point j: column j of B_c.
    pub controlled: Vec<Vec<f64>>,
    /// s_j: the point's contribution to J (eq. 3 is the sum of s_j over the chosen points).
    pub score: Vec<f64>,
}

impl Candidates {
    /// Scores and controlled-DOF vectors at given points.
    pub fn at_points(
        modes: &SurfaceModes,
        settings: &PlacementSettings,
        points: &[Point],
    ) -> Result<Self> {
        let roles = mode_roles(modes, settings)?;
        let controlled = transpose(
            &modes
                .shape_matrix(&roles.controlled, points)
                .map_err(anyhow::Error::msg)?,
        );
        let flex_modes: Vec<_> = roles.flexible.iter().map(|(m, _)| *m).collect();
        let flex = transpose(
            &modes
                .shape_matrix(&flex_modes, points)
                .map_err(anyhow::Error::msg)?,
        );
        let score = flex
            .iter()
            .map(|w_at_point| {
                w_at_point
                    .iter()
                    .zip(&roles.flexible)
                    .map(|(w, (mode, weight))| {
                        weight * modal_gramian(&[*w], settings.zeta, mode.omega_rad_s)
                    })
                    .sum()
            })
            .collect();
        Ok(Self {
            points: points.to_vec(),
            controlled,
            score,
        })
    }

    /// All top-surface grid nodes inside `domain` (`None`: the whole surface).
    pub fn on_grid(
        modes: &SurfaceModes,
        settings: &PlacementSettings,
        domain: Option<&Rect>,
    ) -> Result<Self> {
        Self::in_domain(modes, settings, &Domain::rect(domain))
    }

    /// All top-surface grid nodes `domain` admits.
    pub fn in_domain(
        modes: &SurfaceModes,
        settings: &PlacementSettings,
        domain: &Domain<'_>,
    ) -> Result<Self> {
        let points: Vec<Point> = modes
            .grid_points()
            .into_iter()
            .filter(|&(x, y)| domain.contains(x, y))
            .map(|(x_m, y_m)| Point { x_m, y_m })
            .collect();
        ensure!(
            !points.is_empty(),
            "the placement domain {:?} contains no grid node",
            domain.rect
        );
        Self::at_points(modes, settings, &points)
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// J of a subset: the sum of its points' scores.
    pub fn objective(&self, subset: &[usize]) -> f64 {
        subset.iter().map(|&j| self.score[j]).sum()
    }

    /// cond of B_c restricted to `subset` (columns b_j).
    pub fn condition(&self, subset: &[usize]) -> f64 {
        let cols: Vec<&[f64]> = subset
            .iter()
            .map(|&j| self.controlled[j].as_slice())
            .collect();
        condition_number(&cols)
    }
}

fn transpose(rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n_cols = rows.first().map_or(0, Vec::len);
    (0..n_cols)
        .map(|j| rows.iter().map(|r| r[j]).collect())
        .collect()
}

/// sigma_max / sigma_min of the matrix with the given columns (infinite when rank deficient),
/// by the reduced model's own measure of B_c. With fewer columns than rows it measures how
/// independent the columns are.
pub fn condition_number(columns: &[&[f64]]) -> f64 {
    let Some(first) = columns.first() else {
        return f64::INFINITY;
    };
    let m = DMatrix::from_fn(first.len(), columns.len(), |i, j| columns[j][i]);
    crate::reduced::condition_number(&m)
}

/// A chosen set of points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    pub points: Vec<Point>,
    /// J (eq. 3 or 4) of these points.
    pub objective: f64,
    /// cond(B_c) (or cond(C_c)) of these points.
    pub condition: f64,
}

impl Selection {
    fn from_subset(c: &Candidates, subset: &[usize]) -> Self {
        Self {
            points: subset.iter().map(|&j| c.points[j]).collect(),
            objective: c.objective(subset),
            condition: c.condition(subset),
        }
    }
}

/// Where one side's points may go: the settings' rectangle and, for a surface that is not the
/// whole grid (an imported FE model: its outline and polygon domains), a further predicate.
#[derive(Clone, Copy)]
pub struct Domain<'a> {
    pub rect: Option<&'a Rect>,
    pub admits: Option<&'a dyn Fn(f64, f64) -> bool>,
}

impl<'a> Domain<'a> {
    /// The rectangle alone (`None`: the whole surface).
    pub fn rect(rect: Option<&'a Rect>) -> Self {
        Domain { rect, admits: None }
    }

    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        self.rect.is_none_or(|d| d.contains(x_m, y_m)) && self.admits.is_none_or(|f| f(x_m, y_m))
    }
}

/// The paper's symmetric direct search: each quarter-domain grid node (x > 0, y > 0) gives the four
/// points (x, y), (-x, y), (-x, -y), (x, -y); the best J among sets with cond <= limit wins.
/// Exhaustive over the quarter domain. Four points control at most 4 DOFs: 3 rigid + 1 flexible
/// mode (n = 1), or the 3 rigid modes alone, over-actuated / over-sensed (n = 0, the case-2
/// baseline: decoupled by the pseudo-inverses, cond of the 3 x 4 B_c). Needs a centred domain.
pub fn symmetric_search(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    domain: Option<&Rect>,
) -> Result<Selection> {
    symmetric_search_in(modes, settings, &Domain::rect(domain))
}

/// [`symmetric_search`] in a [`Domain`].
pub fn symmetric_search_in(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    domain: &Domain<'_>,
) -> Result<Selection> {
    let set = symmetric_ranking_in(modes, settings, domain)?
        .into_iter()
        .next()
        .with_context(|| {
            format!(
                "no symmetric 4-point set meets cond(B_c) <= {} (raise placement.max_condition)",
                settings.max_condition
            )
        })?;
    Ok(set)
}

/// Every symmetric 4-point set of the domain that meets cond <= `max_condition`, best J first
/// (ties: the earlier quarter-domain node): the candidates of [`symmetric_search`], whose first
/// entry it returns, and of the control re-ranking ([`rerank`]).
pub fn symmetric_ranking(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    domain: Option<&Rect>,
) -> Result<Vec<Selection>> {
    symmetric_ranking_in(modes, settings, &Domain::rect(domain))
}

/// [`symmetric_ranking`] over the quarter-domain nodes whose four mirror images `domain`
/// admits.
pub fn symmetric_ranking_in(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    domain: &Domain<'_>,
) -> Result<Vec<Selection>> {
    ensure!(
        settings.controlled_dofs() <= 4,
        "the symmetric search places 4 points, which control at most 3 rigid + 1 flexible mode; \
         controlled_flexible = {} needs the general search",
        settings.controlled_flexible
    );
    if let Some(d) = domain.rect {
        ensure!(
            d.is_centred(),
            "the symmetric search needs a domain centred on the plate, got {d:?}"
        );
    }
    let tol = 1e-12;
    let quarter: Vec<Point> = modes
        .grid_points()
        .into_iter()
        .filter(|&(x, y)| x > tol && y > tol)
        .map(|(x_m, y_m)| {
            [(x_m, y_m), (-x_m, y_m), (-x_m, -y_m), (x_m, -y_m)]
                .map(|(x_m, y_m)| Point { x_m, y_m })
        })
        .filter(|images| images.iter().all(|p| domain.contains(p.x_m, p.y_m)))
        .flatten()
        .collect();
    ensure!(
        !quarter.is_empty(),
        "the placement domain has no grid node with x > 0, y > 0"
    );
    let c = Candidates::at_points(modes, settings, &quarter)
        .context("mirrored candidates must lie on the plate")?;
    let mut sets: Vec<Selection> = (0..c.len() / 4)
        .map(|q| [4 * q, 4 * q + 1, 4 * q + 2, 4 * q + 3])
        .filter(|set| c.condition(set) <= settings.max_condition)
        .map(|set| Selection::from_subset(&c, &set))
        .collect();
    // Stable sort, best J first; among equal J the later node used to win (max_by keeps the
    // last maximum), so equal objectives keep that order reversed.
    sets.reverse();
    sets.sort_by(|a, b| b.objective.total_cmp(&a.objective));
    Ok(sets)
}

/// How the general search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// All C(N, k) subsets enumerated: the result is the optimum over the candidates.
    Exhaustive,
    /// Greedy construction then 1-exchange until no improving feasible swap: a local optimum.
    GreedySwap,
}

/// Number of k-subsets of n, saturating.
fn binomial(n: usize, k: usize) -> u64 {
    if k > n {
        return 0;
    }
    let k = k.min(n - k);
    let mut c: u128 = 1;
    for i in 0..k {
        c = c * (n - i) as u128 / (i + 1) as u128;
        if c > u64::MAX as u128 {
            return u64::MAX;
        }
    }
    c as u64
}

/// General k-of-N selection maximizing the sum of scores subject to cond <= `max_condition`:
/// exhaustive when C(N, k) <= `exhaustive_limit`, greedy + swap otherwise.
pub fn general_search(
    c: &Candidates,
    k: usize,
    max_condition: f64,
    exhaustive_limit: u64,
) -> Result<(Vec<usize>, Method)> {
    let dofs = c.controlled.first().map_or(0, Vec::len);
    ensure!(
        k >= dofs,
        "{k} points cannot decouple {dofs} controlled DOFs"
    );
    ensure!(k <= c.len(), "cannot choose {k} of {} candidates", c.len());
    if binomial(c.len(), k) <= exhaustive_limit {
        exhaustive(c, k, max_condition).map(|s| (s, Method::Exhaustive))
    } else {
        greedy_swap(c, k, max_condition).map(|s| (s, Method::GreedySwap))
    }
}

/// Best feasible subset by enumeration in lexicographic order; subsets whose score sum cannot beat
/// the incumbent skip the SVD.
fn exhaustive(c: &Candidates, k: usize, max_condition: f64) -> Result<Vec<usize>> {
    let n = c.len();
    let mut idx: Vec<usize> = (0..k).collect();
    let mut best: Option<(f64, Vec<usize>, f64)> = None;
    loop {
        let j = c.objective(&idx);
        let tol = |b: f64| 1e-9 * b.abs().max(f64::MIN_POSITIVE);
        let may_win = best.as_ref().is_none_or(|(b, _, _)| j >= *b - tol(*b));
        if may_win {
            let cond = c.condition(&idx);
            // Higher J wins; at equal J (symmetric ties) the better-conditioned set wins.
            let wins = best.as_ref().is_none_or(|(b, _, bc)| {
                j > *b + tol(*b) || ((j - *b).abs() <= tol(*b) && cond < 0.99 * *bc)
            });
            if wins && cond <= max_condition {
                best = Some((j, idx.clone(), cond));
            }
        }
        // Next combination: bump the rightmost index that can move.
        let Some(i) = (0..k).rev().find(|&i| idx[i] < n - k + i) else {
            break;
        };
        idx[i] += 1;
        for t in i + 1..k {
            idx[t] = idx[t - 1] + 1;
        }
    }
    best.map(|(_, s, _)| s).with_context(|| {
        format!("no {k}-point set of the {n} candidates meets cond <= {max_condition}")
    })
}

/// Greedy: add, in score order, the best point keeping the columns independent within the limit
/// (falling back to the most independent point); then first-improvement 1-exchange.
fn greedy_swap(c: &Candidates, k: usize, max_condition: f64) -> Result<Vec<usize>> {
    let mut order: Vec<usize> = (0..c.len()).collect();
    order.sort_by(|&a, &b| c.score[b].total_cmp(&c.score[a]));
    let mut chosen: Vec<usize> = Vec::with_capacity(k);
    while chosen.len() < k {
        let with = |j: usize| {
            let mut s = chosen.clone();
            s.push(j);
            s
        };
        let free = order.iter().copied().filter(|j| !chosen.contains(j));
        let pick = free
            .clone()
            .find(|&j| c.condition(&with(j)) <= max_condition)
            .or_else(|| {
                free.min_by(|&a, &b| c.condition(&with(a)).total_cmp(&c.condition(&with(b))))
            });
        chosen.push(pick.expect("k <= N leaves a free candidate"));
    }
    // 1-exchange: an infeasible set accepts swaps lowering cond, a feasible one swaps raising J;
    // at equal J (symmetric stages have many ties: mirrored points score alike) a swap that lowers
    // cond by more than 1% is taken, so ties resolve to the best-conditioned decoupling.
    // Every accepted swap strictly improves (feasible, J, -cond) lexicographically: no cycling.
    let rank = |s: &[usize]| {
        let cond = c.condition(s);
        (cond <= max_condition, c.objective(s), cond)
    };
    let better = |a: (bool, f64, f64), b: (bool, f64, f64)| {
        let tol = 1e-9 * b.1.abs().max(f64::MIN_POSITIVE);
        match (a.0, b.0) {
            (true, false) => true,
            (false, true) => false,
            (false, false) => a.2 < b.2,
            (true, true) => a.1 > b.1 + tol || ((a.1 - b.1).abs() <= tol && a.2 < 0.99 * b.2),
        }
    };
    let mut current = rank(&chosen);
    'improve: loop {
        for slot in 0..k {
            for &j in &order {
                if chosen.contains(&j) {
                    continue;
                }
                let mut trial = chosen.clone();
                trial[slot] = j;
                let r = rank(&trial);
                if better(r, current) {
                    chosen = trial;
                    current = r;
                    continue 'improve;
                }
            }
        }
        break;
    }
    ensure!(
        current.0,
        "greedy + swap found no {k}-point set meeting cond <= {max_condition} (best cond {})",
        current.2
    );
    chosen.sort_unstable();
    Ok(chosen)
}

/// The general search's certificate: upper bound from the convex relaxation and the gap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    pub method: Method,
    /// Upper bound on J over all feasible k-subsets of the candidate set it was solved on.
    pub bound: f64,
    /// bound - objective of the best feasible set found (>= 0).
    pub gap: f64,
    /// Number of candidates the relaxation was solved on (the bound holds for exactly this set).
    pub candidates: usize,
}

/// One side (actuators or sensors) of a placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Side {
    #[serde(flatten)]
    pub selection: Selection,
    /// Whether the points were given (case 2's actuators) rather than searched.
    pub fixed: bool,
    pub certificate: Option<Certificate>,
}

/// The placement result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub gamma: f64,
    pub actuators: Side,
    pub sensors: Side,
    /// J_a + J_o.
    pub objective: f64,
    /// Whether actuators and sensors ended at the same points (paper Remark 2).
    pub collocated: bool,
}

impl Placement {
    /// Upper bound on J_a + J_o when every searched side carries a certificate (general search);
    /// a fixed side contributes its own objective.
    pub fn bound(&self) -> Option<f64> {
        let side = |s: &Side| match (&s.certificate, s.fixed) {
            (Some(c), _) => Some(c.bound),
            (None, true) => Some(s.selection.objective),
            (None, false) => None,
        };
        Some(side(&self.actuators)? + side(&self.sensors)?)
    }
}

/// Placements for each gamma, the other settings as given (the paper's case-1 sweep).
pub fn gamma_sweep(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    gammas: &[f64],
) -> Result<Vec<Placement>> {
    gammas
        .iter()
        .map(|&gamma| {
            place(
                modes,
                &PlacementSettings {
                    gamma,
                    ..settings.clone()
                },
            )
            .with_context(|| format!("placement at gamma = {gamma}"))
        })
        .collect()
}

/// Places actuators and sensors for a modal result with the given settings.
pub fn place(modes: &SurfaceModes, settings: &PlacementSettings) -> Result<Placement> {
    place_in(modes, settings, None, None)
}

/// [`place`] where, beyond the settings' rectangles, actuators may go only where `actuator_admits`
/// and sensors only where `sensor_admits` says (a surface that is not the whole grid, e.g. an
/// imported FE model's outline and polygon domains). Fixed actuators are taken as given.
pub fn place_in(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    actuator_admits: Option<&dyn Fn(f64, f64) -> bool>,
    sensor_admits: Option<&dyn Fn(f64, f64) -> bool>,
) -> Result<Placement> {
    ensure!(
        !settings.actuators_at_magnets || settings.fixed_actuators.is_some(),
        "placement.actuators_at_magnets needs the magnet centres: place from a spec with [magnets]"
    );
    let actuator_domain = Domain {
        rect: settings.actuator_domain.as_ref(),
        admits: actuator_admits,
    };
    let sensor_domain = Domain {
        rect: settings.sensor_domain.as_ref(),
        admits: sensor_admits,
    };
    let actuators = match &settings.fixed_actuators {
        Some(points) => fixed_side(modes, settings, points).context("fixed actuators")?,
        None => search_side(modes, settings, &actuator_domain).context("actuator placement")?,
    };
    let sensors = if settings.collocated {
        collocated_side(modes, settings, &actuators, &sensor_domain)?
    } else {
        search_side(modes, settings, &sensor_domain).context("sensor placement")?
    };
    let collocated = same_points(&actuators.selection.points, &sensors.selection.points);
    Ok(Placement {
        gamma: settings.gamma,
        objective: actuators.selection.objective + sensors.selection.objective,
        actuators,
        sensors,
        collocated,
    })
}

/// Sensors at the actuator points, no search. The per-point score of a sensor equals that of an
/// actuator (eq. 5 is symmetric in B and C^T), so J_o = J_a for every set and the actuators'
/// certificate bounds the sensors too.
fn collocated_side(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    actuators: &Side,
    sensor_domain: &Domain<'_>,
) -> Result<Side> {
    let points = &actuators.selection.points;
    if let Some(p) = points
        .iter()
        .find(|p| !sensor_domain.contains(p.x_m, p.y_m))
    {
        bail!(
            "collocated sensor at ({} m, {} m) lies outside the sensor domain",
            p.x_m,
            p.y_m
        );
    }
    let side = fixed_side(modes, settings, points).context("collocated sensors")?;
    Ok(Side {
        certificate: actuators.certificate.clone(),
        fixed: actuators.fixed,
        ..side
    })
}

fn fixed_side(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    points: &[Point],
) -> Result<Side> {
    ensure!(
        points.len() >= settings.controlled_dofs(),
        "{} fixed points cannot decouple {} controlled DOFs",
        points.len(),
        settings.controlled_dofs()
    );
    let c = Candidates::at_points(modes, settings, points)?;
    let all: Vec<usize> = (0..c.len()).collect();
    let selection = Selection::from_subset(&c, &all);
    ensure!(
        selection.condition <= settings.max_condition,
        "the fixed points give cond = {:.3e} > max_condition {}",
        selection.condition,
        settings.max_condition
    );
    Ok(Side {
        selection,
        fixed: true,
        certificate: None,
    })
}

fn search_side(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    domain: &Domain<'_>,
) -> Result<Side> {
    match settings.search {
        Search::Symmetric => Ok(Side {
            selection: symmetric_search_in(modes, settings, domain)?,
            fixed: false,
            certificate: None,
        }),
        Search::General => {
            let c = Candidates::in_domain(modes, settings, domain)?;
            let k = settings.controlled_dofs();
            let (subset, method) =
                general_search(&c, k, settings.max_condition, settings.exhaustive_limit)?;
            let selection = Selection::from_subset(&c, &subset);
            let bound = relaxation::upper_bound(&c, k, settings.max_condition)?;
            let certificate = Certificate {
                method,
                gap: (bound.bound - selection.objective).max(0.0),
                bound: bound.bound,
                candidates: c.len(),
            };
            Ok(Side {
                selection,
                fixed: false,
                certificate: Some(certificate),
            })
        }
    }
}

/// Same set of points regardless of order.
fn same_points(a: &[Point], b: &[Point]) -> bool {
    let key = |p: &Point| (p.x_m.to_bits(), p.y_m.to_bits());
    let mut ka: Vec<_> = a.iter().map(key).collect();
    let mut kb: Vec<_> = b.iter().map(key).collect();
    ka.sort_unstable();
    kb.sort_unstable();
    ka == kb
}

#[cfg(test)]
mod tests;

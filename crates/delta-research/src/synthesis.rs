//! Dimensional synthesis (section 3.9): maximise an objective (the
//! isotropy index η (3.9.2) by default) over a_1, a_2, L_P, L_B within the
//! `[design]` bounds and constraints, report the optimum, its active
//! constraints, the dissertation's design evaluated the same way and the
//! objective's grid noise. Offline.

use crate::design::{Constraint, Design};
use crate::evaluate::{Evaluator, Metrics, Objective};
use crate::noise::{grid_noise, GridNoise};
use crate::optimise::{
    maximise_coarse_to_fine, LinearConstraint, Problem, Scored, SearchError, SearchOptions,
};

/// A design's metrics with the objective's score (`None` when infeasible).
#[derive(Debug, Clone)]
pub struct Scoring {
    /// Everything computed for the design.
    pub metrics: Metrics,
    /// Score (maximised) or `None`.
    pub score: Option<f64>,
    /// The objective's value regardless of feasibility.
    pub value: Option<f64>,
}

impl Scored for Scoring {
    fn score(&self) -> Option<f64> {
        self.score
    }
}

/// Result of [`synthesise`].
#[derive(Debug, Clone)]
pub struct Synthesis {
    /// The objective.
    pub objective: Objective,
    /// The optimum.
    pub optimum: Metrics,
    /// Constraints active at the optimum (see [`synthesise`]).
    pub active: Vec<Constraint>,
    /// Bounds and the arm sum that are not active but where the objective
    /// is flat to within the grid noise: the optimum moved onto them is
    /// feasible and scores within one noise standard deviation of it.
    pub nearly_active: Vec<Constraint>,
    /// The dissertation's design (a_1 = 0.063, a_2 = 0.087, L_P = 0.07,
    /// L_B = 0.12 m) evaluated the same way.
    pub dissertation: Metrics,
    /// Objective evaluations of the search (both grids).
    pub evaluations: usize,
    /// Of which on the coarse grid ([`coarse_grid`]).
    pub coarse_evaluations: usize,
    /// Lattice points of the coarse stage.
    pub coarse_points: usize,
    /// Final pattern-search step per variable, m.
    pub final_step_m: [f64; 4],
    /// Grid noise of the objective (or of η for a haptic objective) at the optimum.
    pub noise: GridNoise,
}

/// Grid of the coarse lattice stage: half the cells per axis (an eighth of
/// the cost), at least 16, at most `grid`.
pub fn coarse_grid(grid: usize) -> usize {
    (grid / 2).max(16).min(grid)
}

/// The optimiser's box and linear constraint (a_1 + a_2 ≤ max) of `ev`.
pub fn problem(ev: &Evaluator) -> Problem {
    let b = ev.config.bounds();
    Problem {
        lower: b.iter().map(|b| b[0]).collect(),
        upper: b.iter().map(|b| b[1]).collect(),
        linear: vec![LinearConstraint {
            coefficients: vec![1.0, 1.0, 0.0, 0.0],
            max: ev.config.max_arm_sum_m,
        }],
    }
}

/// Scores one design for `objective`.
pub fn score(ev: &Evaluator, objective: Objective, design: &Design) -> Scoring {
    let metrics = ev.evaluate(design);
    let value = objective.value(&metrics);
    let score = if metrics.feasible() {
        objective.score(&metrics)
    } else {
        None
    };
    Scoring {
        metrics,
        score,
        value,
    }
}

fn design_of(x: &[f64]) -> Design {
    Design::from_array([x[0], x[1], x[2], x[3]])
}

/// The optimum moved onto bound or arm-sum constraint `c` (the arm sum by
/// lengthening both arms equally), if that stays inside the bounds.
fn onto(ev: &Evaluator, c: &Constraint, d: &Design) -> Option<Design> {
    let mut x = d.to_array();
    match *c {
        Constraint::Lower { index, value } | Constraint::Upper { index, value } => x[index] = value,
        Constraint::ArmSum { max_m } => {
            let half = (max_m - x[0] - x[1]) / 2.0;
            x[0] += half;
            x[1] += half;
        }
        _ => return None,
    }
    let inside = ev
        .config
        .bounds()
        .iter()
        .zip(x)
        .all(|([lo, hi], v)| v >= *lo - 1e-12 && v <= *hi + 1e-12);
    inside.then(|| Design::from_array(x))
}

fn nearly_active(
    ev: &Evaluator,
    objective: Objective,
    opt: &Scoring,
    active: &[Constraint],
    sigma: f64,
) -> Vec<Constraint> {
    let Some(best) = opt.score else {
        return Vec::new();
    };
    ev.constraints()
        .into_iter()
        .filter(|c| !active.contains(c))
        .filter(|c| {
            onto(ev, c, &opt.metrics.design)
                .and_then(|d| score(ev, objective, &d).score)
                .is_some_and(|s| s >= best - sigma)
        })
        .collect()
}

/// Maximises `objective` (see [`crate::optimise`]; the lattice stage on
/// [`coarse_grid`], the pattern search on the full grid) and reports the
/// optimum. A bound or the arm-sum constraint is active when the optimum
/// lies on it (within 1e-9 m: the search truncates its steps at these, so it
/// lands on them exactly); a nonlinear constraint (W, the required sphere,
/// the haptic limits) is active when a design the search evaluated within
/// [`crate::optimise::NEIGHBOURHOOD_STEPS`] final steps of the optimum (in
/// every variable) violates it while its objective value is undefined or
/// better than the optimum's less one standard deviation of the grid noise
/// (zero for the haptic objectives): the constraint is what stopped the
/// search there, to within the noise.
/// `progress(evaluations)` is called after each batch. Offline.
///
/// ```
/// use delta_research::workspace::Estimator;
/// use delta_research::design::{Design, DesignConfig};
/// use delta_research::evaluate::{Evaluator, Objective};
/// use delta_research::optimise::SearchOptions;
/// use delta_research::synthesis::synthesise;
/// use delta_research::haptic::HapticModel;
///
/// // Maximise η on a coarse grid with a short search.
/// let ev = Evaluator::new(DesignConfig::default(), Estimator::Midpoint, 16, 0.03, HapticModel::default());
/// let o = SearchOptions { coarse_levels: 3, starts: 1, min_step: 1.0 / 16.0, ..Default::default() };
/// let s = synthesise(&ev, Objective::Isotropy, &o, |_| {}).unwrap();
/// assert!(s.optimum.feasible());
/// assert!(s.optimum.isotropy_index_m3 >= s.dissertation.isotropy_index_m3 * 0.9);
/// ```
pub fn synthesise(
    ev: &Evaluator,
    objective: Objective,
    options: &SearchOptions,
    progress: impl FnMut(usize),
) -> Result<Synthesis, SearchError> {
    let p = problem(ev);
    let coarse_ev = ev.with_grid(coarse_grid(ev.grid));
    let r = maximise_coarse_to_fine(
        &p,
        options,
        &|x: &[f64]| score(&coarse_ev, objective, &design_of(x)),
        &|x: &[f64]| score(ev, objective, &design_of(x)),
        progress,
    )?;
    let opt = r.best.value;
    let opt_score = opt.score.unwrap_or(f64::NEG_INFINITY);
    let noise = grid_noise(ev, &opt.metrics.design, objective);
    // Grid noise is only known (and only present) for the grid objectives.
    let sigma = match objective {
        Objective::Isotropy | Objective::Dexterity | Objective::Workspace => noise.std_m3,
        _ => 0.0,
    };
    let mut active = Vec::new();
    for c in ev.constraints() {
        let is_active = match c {
            Constraint::Lower { .. } | Constraint::Upper { .. } | Constraint::ArmSum { .. } => {
                ev.slack(&c, &opt.metrics) <= 1e-9
            }
            _ => r.neighbours.iter().any(|poll| {
                let better = match (poll.value.value, objective.maximised()) {
                    (None, _) => true,
                    (Some(v), true) => v > opt_score - sigma,
                    (Some(v), false) => -v > opt_score - sigma,
                };
                better && poll.value.metrics.violated.contains(&c)
            }),
        };
        if is_active {
            active.push(c);
        }
    }
    let nearly_active = nearly_active(ev, objective, &opt, &active, sigma);
    let step = r.final_step;
    Ok(Synthesis {
        objective,
        optimum: opt.metrics,
        active,
        nearly_active,
        dissertation: ev.evaluate(&Design::dissertation()),
        evaluations: r.evaluations,
        coarse_evaluations: r.coarse_evaluations,
        coarse_points: r.coarse_points,
        final_step_m: [step[0], step[1], step[2], step[3]],
        noise,
    })
}

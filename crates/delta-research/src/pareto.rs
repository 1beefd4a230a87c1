//! The Pareto sweep: designs sampled over a_1, a_2 and L_B − L_P, evaluated
//! in parallel, and the non-dominated set of the feasible ones under the
//! isotropy index (3.9.2) and the haptic metrics. Offline.
//!
//! Only L_B − L_P is sampled because the kinematics contain L_B and L_P
//! only through L_B − L_P (the IK polynomials of `funcaocineinversa` contain
//! L_B²/12 − L_B L_P/6 + L_P²/12 = (L_B − L_P)²/12 and (L_B − L_P) terms; the
//! test `metrics_depend_on_lb_minus_lp_only` checks it), and so do the
//! haptic metrics (the platform mass does not change with L_P, see
//! [`crate::haptic::MassModel`]). Each difference is realised with the
//! smallest L_P the bounds allow.

use rayon::prelude::*;

use crate::design::{Constraint, Design, DesignConfig};
use crate::evaluate::{Evaluator, Metrics, Objective};

/// The objectives of the front (senses from [`Objective::maximised`]).
pub const PARETO_OBJECTIVES: [Objective; 5] = [
    Objective::Isotropy,
    Objective::Force,
    Objective::Inertia,
    Objective::Friction,
    Objective::Wall,
];

/// True when `a` dominates `b` (all scores ≥, one >; scores are maximised).
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x >= y) && a.iter().zip(b).any(|(x, y)| x > y)
}

/// For each score vector (maximised), whether no other vector dominates it.
pub fn non_dominated(scores: &[Vec<f64>]) -> Vec<bool> {
    scores
        .iter()
        .map(|s| !scores.iter().any(|o| dominates(o, s)))
        .collect()
}

/// The designs of the sweep: `pareto_levels` values of a_1, of a_2 and of
/// L_B − L_P across their bounds, the (a_1, a_2) pairs with a_1 + a_2 ≤
/// max_arm_sum_m plus `pareto_levels` pairs evenly along the line a_1 + a_2
/// = max_arm_sum_m (where the largest mechanisms are).
pub fn sweep_designs(c: &DesignConfig) -> Vec<Design> {
    let n = c.pareto_levels.max(2);
    let lin = |[lo, hi]: [f64; 2], k: usize| lo + (hi - lo) * k as f64 / (n - 1) as f64;
    let [lp_lo, lp_hi] = c.platform_side_bounds_m;
    let [lb_lo, lb_hi] = c.base_side_bounds_m;
    let diff = [lb_lo - lp_hi, lb_hi - lp_lo];
    let mut pairs: Vec<(f64, f64)> = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (a1, a2) = (lin(c.lower_arm_bounds_m, i), lin(c.rod_bounds_m, j));
            if a1 + a2 <= c.max_arm_sum_m + 1e-12 {
                pairs.push((a1, a2));
            }
        }
    }
    // The line: a_1 from max(a1_lo, max − a2_hi) to min(a1_hi, max − a2_lo).
    let s = c.max_arm_sum_m;
    let a1_range = [
        c.lower_arm_bounds_m[0].max(s - c.rod_bounds_m[1]),
        c.lower_arm_bounds_m[1].min(s - c.rod_bounds_m[0]),
    ];
    if a1_range[0] <= a1_range[1] {
        for k in 0..n {
            let a1 = lin(a1_range, k);
            pairs.push((a1, s - a1));
        }
    }
    let mut v = Vec::new();
    for (a1, a2) in pairs {
        for k in 0..n {
            let d = lin(diff, k);
            let lp = lp_lo.max(lb_lo - d);
            let design = Design {
                lower_arm_m: a1,
                rod_m: a2,
                platform_side_m: lp,
                base_side_m: (lp + d).clamp(lb_lo, lb_hi),
            };
            if !v.contains(&design) {
                v.push(design);
            }
        }
    }
    v
}

/// Scores (maximised) of a feasible design under [`PARETO_OBJECTIVES`].
pub fn scores(m: &Metrics) -> Option<Vec<f64>> {
    PARETO_OBJECTIVES.iter().map(|o| o.score(m)).collect()
}

/// Result of [`pareto_sweep`].
#[derive(Debug, Clone)]
pub struct ParetoSweep {
    /// Feasible designs with their metrics.
    pub designs: Vec<Metrics>,
    /// Whether each of `designs` is on the front.
    pub on_front: Vec<bool>,
    /// Designs evaluated (feasible or not).
    pub evaluated: usize,
    /// How many designs violate each violated constraint.
    pub violations: Vec<(Constraint, usize)>,
}

/// Evaluates the sweep in parallel and marks the front; `progress(done,
/// total)` is called as designs finish. Offline.
pub fn pareto_sweep(ev: &Evaluator, progress: impl Fn(usize, usize) + Sync) -> ParetoSweep {
    let designs = sweep_designs(&ev.config);
    let total = designs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let all: Vec<Metrics> = designs
        .par_iter()
        .map(|d| {
            let m = ev.evaluate(d);
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(k, total);
            m
        })
        .collect();
    let mut violations: Vec<(Constraint, usize)> = Vec::new();
    for c in all.iter().flat_map(|m| &m.violated) {
        match violations.iter_mut().find(|(k, _)| k == c) {
            Some((_, n)) => *n += 1,
            None => violations.push((*c, 1)),
        }
    }
    let feasible: Vec<Metrics> = all
        .into_iter()
        .filter(|m| m.feasible() && scores(m).is_some())
        .collect();
    let s: Vec<Vec<f64>> = feasible.iter().filter_map(scores).collect();
    ParetoSweep {
        on_front: non_dominated(&s),
        designs: feasible,
        evaluated: total,
        violations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn sweep_covers_the_box_and_keeps_the_arm_sum() {
        let c = DesignConfig {
            pareto_levels: 5,
            ..Default::default()
        };
        let v = sweep_designs(&c);
        assert!(v.iter().all(|d| d.lower_arm_m + d.rod_m <= 0.15 + 1e-12));
        // The arm-sum line is sampled.
        assert!(
            v.iter()
                .filter(|d| (d.lower_arm_m + d.rod_m - 0.15).abs() < 1e-12)
                .count()
                >= 5
        );
        assert!(v
            .iter()
            .all(|d| (0.07..=0.12).contains(&d.platform_side_m) && (0.07..=0.12).contains(&d.base_side_m)));
        // The dissertation's L_P = 0.07, L_B = 0.12 and the opposite corner are in.
        assert!(v
            .iter()
            .any(|d| d.platform_side_m == 0.07 && d.base_side_m == 0.12));
        assert!(v
            .iter()
            .any(|d| d.platform_side_m == 0.12 && d.base_side_m == 0.07));
    }

    proptest! {
        /// No front member is dominated; every other point is dominated by a
        /// front member.
        #[test]
        fn front_is_exactly_the_non_dominated_set(
            pts in proptest::collection::vec(proptest::collection::vec(0i32..6, 3), 1..40)
        ) {
            let s: Vec<Vec<f64>> = pts.iter().map(|p| p.iter().map(|&v| f64::from(v)).collect()).collect();
            let front = non_dominated(&s);
            prop_assert!(front.iter().any(|&f| f));
            for (i, a) in s.iter().enumerate() {
                if front[i] {
                    prop_assert!(!s.iter().any(|b| dominates(b, a)));
                } else {
                    prop_assert!(s.iter().zip(&front).any(|(b, &f)| f && dominates(b, a)));
                }
            }
        }
    }
}

//! One evaluation of a design: the grid integrals of sections 3.8-3.9 with
//! the chosen estimator, the haptic metrics over the required sphere, and
//! the constraints it violates. Offline.

use crate::workspace::{sweep, Estimator, WorkspaceOptions};
use delta_core::nalgebra::Vector3;

use crate::design::{Constraint, Design, DesignConfig};
use crate::grid::{integrate, GridOptions};
use crate::haptic::{place_sphere, unit_ball_samples, HapticMetrics, HapticModel};

/// What a design is optimised for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// Global isotropy index η (3.9.2), maximised (section 3.9).
    Isotropy,
    /// Global dexterity index (3.9.1), maximised.
    Dexterity,
    /// Workspace volume W (3.8.1), maximised.
    Workspace,
    /// Continuous force in every direction over the required sphere, maximised.
    Force,
    /// Apparent inertia over the required sphere, minimised.
    Inertia,
    /// Dry friction at the handle over the required sphere, minimised.
    Friction,
    /// Stable wall stiffness 2b/T over the required sphere, maximised.
    Wall,
}

impl Objective {
    /// Every objective, in the order of their names.
    pub const ALL: [Objective; 7] = [
        Self::Isotropy,
        Self::Dexterity,
        Self::Workspace,
        Self::Force,
        Self::Inertia,
        Self::Friction,
        Self::Wall,
    ];

    /// CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Isotropy => "isotropy",
            Self::Dexterity => "dexterity",
            Self::Workspace => "workspace",
            Self::Force => "force",
            Self::Inertia => "inertia",
            Self::Friction => "friction",
            Self::Wall => "wall",
        }
    }

    /// Parses a CLI name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.name() == s)
    }

    /// JSON key of the metric.
    pub fn key(self) -> &'static str {
        match self {
            Self::Isotropy => "isotropy_index_m3",
            Self::Dexterity => "dexterity_index_m3",
            Self::Workspace => "workspace_m3",
            Self::Force => "continuous_force_n",
            Self::Inertia => "apparent_inertia_kg",
            Self::Friction => "friction_n",
            Self::Wall => "wall_stiffness_n_per_m",
        }
    }

    /// True when larger is better.
    pub fn maximised(self) -> bool {
        !matches!(self, Self::Inertia | Self::Friction)
    }

    /// The metric's value (`None` for a haptic metric of a design whose
    /// required sphere does not fit).
    pub fn value(self, m: &Metrics) -> Option<f64> {
        let h = m.haptic.as_ref();
        match self {
            Self::Isotropy => Some(m.isotropy_index_m3),
            Self::Dexterity => Some(m.dexterity_index_m3),
            Self::Workspace => Some(m.workspace_m3),
            Self::Force => h.map(|h| h.continuous_force_n),
            Self::Inertia => h.map(|h| h.apparent_inertia_kg),
            Self::Friction => h.map(|h| h.friction_n),
            Self::Wall => h.map(|h| h.wall_stiffness_n_per_m),
        }
    }

    /// The value to maximise (negated for minimised metrics).
    pub fn score(self, m: &Metrics) -> Option<f64> {
        self.value(m).map(|v| if self.maximised() { v } else { -v })
    }
}

/// Everything computed for one design.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// The design.
    pub design: Design,
    /// W (3.8.1) by the chosen estimator, m³.
    pub workspace_m3: f64,
    /// Part of W in the working assembly mode, m³.
    pub working_mode_volume_m3: f64,
    /// η (3.9.2) by the chosen estimator, m³.
    pub isotropy_index_m3: f64,
    /// Dexterity index (3.9.1), m³.
    pub dexterity_index_m3: f64,
    /// Haptic metrics over the required sphere; `None` when it does not fit.
    pub haptic: Option<HapticMetrics>,
    /// Constraints this design violates (empty: feasible).
    pub violated: Vec<Constraint>,
}

impl Metrics {
    /// True when no constraint is violated.
    pub fn feasible(&self) -> bool {
        self.violated.is_empty()
    }
}

/// Evaluates designs; shared by the optimiser and the Pareto sweep (all
/// methods take `&self` and may run in parallel).
#[derive(Debug, Clone)]
pub struct Evaluator {
    /// Bounds, constraints and haptic parameters (`[design]`).
    pub config: DesignConfig,
    /// Grid estimator of W and η.
    pub estimator: Estimator,
    /// Cells per axis, n.
    pub grid: usize,
    /// Rod spacing e of `[geometry]`, m (no effect on the results).
    pub rod_spacing_m: f64,
    /// Motors, masses, loop period.
    pub haptic: HapticModel,
    samples: Vec<Vector3<f64>>,
}

impl Evaluator {
    /// An evaluator; `config` must have passed [`DesignConfig::validate`].
    pub fn new(
        config: DesignConfig,
        estimator: Estimator,
        grid: usize,
        rod_spacing_m: f64,
        haptic: HapticModel,
    ) -> Self {
        Self {
            config,
            estimator,
            grid: grid.max(2),
            rod_spacing_m,
            haptic,
            samples: unit_ball_samples(),
        }
    }

    /// The same evaluator on another grid.
    pub fn with_grid(&self, grid: usize) -> Self {
        Self {
            grid: grid.max(2),
            ..self.clone()
        }
    }

    /// The unit-ball sample offsets of the required sphere.
    pub fn sphere_samples(&self) -> &[Vector3<f64>] {
        &self.samples
    }

    /// W, η and the dexterity index of `design` on the estimator's aligned
    /// lattice: (W, working-mode W, η, dexterity), m³.
    pub fn integrals(&self, design: &Design) -> (f64, f64, f64, f64) {
        let g = design.geometry(self.rod_spacing_m);
        if g.validate().is_err() {
            return (0.0, 0.0, 0.0, 0.0);
        }
        match self.estimator {
            Estimator::Midpoint => {
                let r = integrate(&g, &GridOptions::aligned(self.grid, self.config.z_positive));
                (
                    r.volume_m3,
                    r.working_mode_volume_m3,
                    r.isotropy_index_m3,
                    r.dexterity_index_m3,
                )
            }
            Estimator::Matlab => {
                let r = sweep(
                    &g,
                    &WorkspaceOptions {
                        grid: self.grid,
                        z_positive: self.config.z_positive,
                        passive_limits: None,
                        estimator: Estimator::Matlab,
                    },
                );
                (
                    r.volume_m3,
                    r.working_mode_volume_m3,
                    r.isotropy_index_m3,
                    r.dexterity_index_m3,
                )
            }
        }
    }

    /// The haptic metrics of `design` over the required sphere (placed by
    /// [`place_sphere`]), or `None` when it fits nowhere.
    pub fn haptic_metrics(&self, design: &Design) -> Option<HapticMetrics> {
        let g = design.geometry(self.rod_spacing_m);
        g.validate().ok()?;
        let r = self.config.required_workspace_radius_m;
        let (z, _) = place_sphere(
            &g,
            &self.samples,
            r,
            self.config.z_positive,
            self.config.required_workspace_centre_z_m,
        )?;
        self.haptic.metrics(design, &g, &self.samples, r, z)
    }

    /// Every constraint of the problem, bounds first.
    pub fn constraints(&self) -> Vec<Constraint> {
        let c = &self.config;
        let mut v = Vec::new();
        for (index, [lo, hi]) in c.bounds().into_iter().enumerate() {
            v.push(Constraint::Lower { index, value: lo });
            v.push(Constraint::Upper { index, value: hi });
        }
        v.push(Constraint::ArmSum {
            max_m: c.max_arm_sum_m,
        });
        v.push(Constraint::MinWorkspace {
            min_m3: c.min_workspace_m3,
        });
        v.push(Constraint::RequiredWorkspace {
            radius_m: c.required_workspace_radius_m,
        });
        if let Some(min_n) = c.min_force_n {
            v.push(Constraint::MinForce { min_n });
        }
        if let Some(max_kg) = c.max_inertia_kg {
            v.push(Constraint::MaxInertia { max_kg });
        }
        if let Some(max_n) = c.max_friction_n {
            v.push(Constraint::MaxFriction { max_n });
        }
        if let Some(min_n_per_m) = c.min_wall_stiffness_n_per_m {
            v.push(Constraint::MinWallStiffness { min_n_per_m });
        }
        v
    }

    /// Slack of constraint `c` at `m` (≥ 0 satisfied; in the constraint's
    /// unit; −∞ for an unreachable required sphere).
    pub fn slack(&self, c: &Constraint, m: &Metrics) -> f64 {
        let x = m.design.to_array();
        let h = m.haptic.as_ref();
        let haptic = |f: &dyn Fn(&HapticMetrics) -> f64| h.map_or(f64::NEG_INFINITY, f);
        match *c {
            Constraint::Lower { index, value } => x[index] - value,
            Constraint::Upper { index, value } => value - x[index],
            Constraint::ArmSum { max_m } => max_m - (x[0] + x[1]),
            Constraint::MinWorkspace { min_m3 } => m.workspace_m3 - min_m3,
            Constraint::RequiredWorkspace { .. } => haptic(&|_| 0.0),
            Constraint::MinForce { min_n } => haptic(&|h| h.continuous_force_n - min_n),
            Constraint::MaxInertia { max_kg } => haptic(&|h| max_kg - h.apparent_inertia_kg),
            Constraint::MaxFriction { max_n } => haptic(&|h| max_n - h.friction_n),
            Constraint::MinWallStiffness { min_n_per_m } => {
                haptic(&|h| h.wall_stiffness_n_per_m - min_n_per_m)
            }
        }
    }

    /// Evaluates `design`: grid integrals, haptic metrics, violated
    /// constraints. Offline; parallel inside (rayon).
    pub fn evaluate(&self, design: &Design) -> Metrics {
        let (w, wm, iso, dex) = self.integrals(design);
        let mut m = Metrics {
            design: *design,
            workspace_m3: w,
            working_mode_volume_m3: wm,
            isotropy_index_m3: iso,
            dexterity_index_m3: dex,
            haptic: self.haptic_metrics(design),
            violated: Vec::new(),
        };
        // Bounds and the arm sum are met by construction in the searches;
        // a tolerance of 1e-12 m keeps rounding of a point on them feasible.
        m.violated = self
            .constraints()
            .into_iter()
            .filter(|c| !(self.slack(c, &m) >= -1e-12))
            .collect();
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn evaluator(estimator: Estimator) -> Evaluator {
        Evaluator::new(
            DesignConfig::default(),
            estimator,
            24,
            0.03,
            HapticModel::default(),
        )
    }

    /// The kinematics contain L_B and L_P only through L_B − L_P (the IK
    /// polynomials of `funcaocineinversa`: (L_B − L_P)²/12 and (L_B − L_P)
    /// terms), and the masses do not depend on L_P: moving both sides by the
    /// same amount changes no metric of the midpoint estimator.
    #[test]
    fn metrics_depend_on_lb_minus_lp_only() {
        let ev = evaluator(Estimator::Midpoint);
        let a = ev.evaluate(&Design::dissertation());
        for shift in [-0.03, 0.011, 0.04] {
            let b = ev.evaluate(&Design {
                platform_side_m: 0.07 + shift,
                base_side_m: 0.12 + shift,
                ..Design::dissertation()
            });
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * y.abs();
            assert!(close(a.workspace_m3, b.workspace_m3), "{shift}");
            assert!(close(a.isotropy_index_m3, b.isotropy_index_m3), "{shift}");
            assert!(close(a.dexterity_index_m3, b.dexterity_index_m3), "{shift}");
            let (ha, hb) = (a.haptic.unwrap(), b.haptic.unwrap());
            assert!(close(ha.centre_z_m, hb.centre_z_m), "{ha:?} {hb:?}");
            assert!(close(ha.continuous_force_n, hb.continuous_force_n));
            assert!(close(ha.apparent_inertia_kg, hb.apparent_inertia_kg));
            assert!(close(ha.friction_n, hb.friction_n));
            assert!(close(ha.wall_stiffness_n_per_m, hb.wall_stiffness_n_per_m));
        }
        // The MATLAB port's boxes scale with L_P + L_B: only its grid moves.
        let m = evaluator(Estimator::Matlab);
        let a = m.evaluate(&Design::dissertation());
        let b = m.evaluate(&Design {
            platform_side_m: 0.08,
            base_side_m: 0.13,
            ..Design::dissertation()
        });
        assert_ne!(a.isotropy_index_m3, b.isotropy_index_m3);
        assert!(((a.isotropy_index_m3 - b.isotropy_index_m3) / a.isotropy_index_m3).abs() < 0.02);
    }

    #[test]
    fn violations_and_objectives() {
        let ev = evaluator(Estimator::Midpoint);
        let m = ev.evaluate(&Design::dissertation());
        assert!(m.feasible(), "{:?}", m.violated);
        let long = ev.evaluate(&Design {
            lower_arm_m: 0.1,
            ..Design::dissertation()
        });
        assert_eq!(long.violated, vec![Constraint::ArmSum { max_m: 0.15 }]);
        let tiny = ev.evaluate(&Design {
            lower_arm_m: 0.04,
            rod_m: 0.04,
            ..Design::dissertation()
        });
        assert!(tiny.violated.contains(&Constraint::MinWorkspace { min_m3: 1e-3 }));
        for o in Objective::ALL {
            assert_eq!(Objective::from_name(o.name()), Some(o));
            let v = o.value(&m).unwrap();
            assert_eq!(o.score(&m), Some(if o.maximised() { v } else { -v }));
        }
        assert_eq!(Objective::from_name("beauty"), None);
    }
}

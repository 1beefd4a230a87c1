//! Grid noise of the estimates W (3.8.1), η (3.9.2) and (3.9.1): the spread
//! of one design's estimate over lattices that sit differently on the same
//! mechanism. When the optimiser moves a design a little, the lattice moves
//! relative to the workspace boundary in just this way, so this spread is
//! the noise the optimiser sees on top of the true change. Offline.

use crate::workspace::Estimator;

use crate::design::Design;
use crate::evaluate::{Evaluator, Objective};
use crate::grid::{integrate, GridIntegrals, GridOptions};

/// Lattices per noise estimate.
pub const NOISE_SAMPLES: usize = 16;

/// Spread of a grid estimate over re-placed lattices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridNoise {
    /// The metric (an `Objective` whose value is a grid integral).
    pub metric: Objective,
    /// Lattices evaluated.
    pub samples: usize,
    /// Mean estimate, m³.
    pub mean_m3: f64,
    /// Sample standard deviation, m³.
    pub std_m3: f64,
    /// std / mean.
    pub relative_std: f64,
}

fn pick(metric: Objective, r: &GridIntegrals) -> f64 {
    match metric {
        Objective::Workspace => r.volume_m3,
        Objective::Dexterity => r.dexterity_index_m3,
        _ => r.isotropy_index_m3,
    }
}

/// Fractional part of k·α: a low-discrepancy sequence in [0, 1).
fn weyl(k: usize, alpha: f64) -> f64 {
    (k as f64 * alpha).fract()
}

/// Grid noise of `metric` (isotropy, dexterity or workspace; any other
/// objective measures the isotropy index) at `design`, from
/// [`NOISE_SAMPLES`] lattices:
///
/// * midpoint estimator: the box half-width scaled by 1 + u·2/n (u ∈ [0, 1),
///   which moves the workspace boundary by up to one cell relative to the
///   lattice) and the X/Y lattice shifted by up to half a cell;
/// * MATLAB estimator: L_P and L_B moved together by δ ∈ [−Ext/n, Ext/n]
///   (Ext = a_1 + a_2 + L_P + L_B). The kinematics depend on L_B − L_P only,
///   so the mechanism is unchanged, but the routine's boxes scale with Ext.
///
/// Offline.
pub fn grid_noise(ev: &Evaluator, design: &Design, metric: Objective) -> GridNoise {
    let metric = match metric {
        Objective::Workspace | Objective::Dexterity => metric,
        _ => Objective::Isotropy,
    };
    let n = ev.grid;
    let values: Vec<f64> = (0..NOISE_SAMPLES)
        .map(|k| {
            let u = (k as f64 + 0.5) / NOISE_SAMPLES as f64;
            match ev.estimator {
                Estimator::Midpoint => {
                    let o = GridOptions {
                        grid: n,
                        z_positive: ev.config.z_positive,
                        box_scale: 1.0 + u * 2.0 / n as f64,
                        xy_shift_cells: [weyl(k, 0.618_034) - 0.5, weyl(k, 0.414_214) - 0.5],
                    };
                    pick(metric, &integrate(&design.geometry(ev.rod_spacing_m), &o))
                }
                Estimator::Matlab => {
                    let ext = design.to_array().iter().sum::<f64>();
                    let room = design.platform_side_m - ev.rod_spacing_m - 1e-3;
                    let span = ext / n as f64;
                    let delta = (2.0 * u - 1.0) * span;
                    // Keep the platform wider than the rods: shift up only when needed.
                    let delta = if -delta > room { delta + span } else { delta };
                    let moved = Design {
                        platform_side_m: design.platform_side_m + delta,
                        base_side_m: design.base_side_m + delta,
                        ..*design
                    };
                    let (w, _, iso, dex) = ev.integrals(&moved);
                    match metric {
                        Objective::Workspace => w,
                        Objective::Dexterity => dex,
                        _ => iso,
                    }
                }
            }
        })
        .collect();
    let k = values.len() as f64;
    let mean = values.iter().sum::<f64>() / k;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0);
    let std = var.sqrt();
    GridNoise {
        metric,
        samples: values.len(),
        mean_m3: mean,
        std_m3: std,
        relative_std: if mean > 0.0 { std / mean } else { 0.0 },
    }
}

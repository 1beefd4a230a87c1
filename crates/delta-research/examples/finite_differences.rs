//! What a gradient-based optimiser such as MATLAB's `fmincon` sees of the
//! grid-estimated isotropy index η (3.9.2): forward differences along the
//! active-constraint line a_1 + a_2 = 0.15 (a_1 up, a_2 down) at the
//! dissertation's design, for steps from fmincon's default √ε ≈ 1.5e-8 m to
//! 1 mm, against a reference slope (central difference over ±2 mm on a fine
//! grid). Run: `cargo run --release -p delta-research --example finite_differences`.

use delta_research::design::{Design, DesignConfig};
use delta_research::evaluate::Evaluator;
use delta_research::haptic::HapticModel;
use delta_research::workspace::Estimator;

fn eta(ev: &Evaluator, a1: f64) -> f64 {
    let d = Design {
        lower_arm_m: a1,
        rod_m: 0.15 - a1,
        ..Design::dissertation()
    };
    ev.integrals(&d).2
}

fn main() {
    let a1 = 0.063;
    for (name, estimator, grid, fine) in [
        ("midpoint", Estimator::Midpoint, 60, 240),
        ("matlab", Estimator::Matlab, 42, 168),
    ] {
        let ev = |n| {
            Evaluator::new(
                DesignConfig::default(),
                estimator,
                n,
                0.03,
                HapticModel::default(),
            )
        };
        let (coarse, fine_ev) = (ev(grid), ev(fine));
        let reference = (eta(&fine_ev, a1 + 2e-3) - eta(&fine_ev, a1 - 2e-3)) / 4e-3;
        println!("{name} estimator, grid {grid}: reference slope dη/da_1 = {reference:.4e} m³/m (grid {fine}, ±2 mm)");
        let base = eta(&coarse, a1);
        for h in [1.5e-8, 1e-6, 1e-5, 1e-4, 1e-3] {
            let fd = (eta(&coarse, a1 + h) - base) / h;
            println!(
                "  step {h:>7.1e} m: forward difference {fd:>11.4e} m³/m ({:>+9.1} % of the reference)",
                (fd / reference - 1.0) * 100.0
            );
        }
    }
}

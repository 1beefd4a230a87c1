//! The stability sweep of `host-sim stability`: how stiff a wall the device
//! renders before it buzzes, next to the theoretical bounds of our plant.
//! host-sim builds the [`Rig`] from its parameters and prints, plots and
//! writes what [`sweep`] returns.
//!
//! Every point of the sweep is a short closed-loop simulation (the plant of
//! `delta-sim`, the device's controller in-process): the impedance law
//! renders one horizontal wall at z = 0.086 m with stiffness K (N/m) and
//! damping B (N·s/m) at the loop rate f; the platform starts at rest 0.5 mm
//! above it and is pressed on it by
//!
//! * `free`: a constant 1.5 N push (no hand impedance: the dissertation's
//!   user model, the hardest case);
//! * `light`, `firm`: the hand model ([`HandParams::light`],
//!   [`HandParams::firm`]) whose set point lies behind the wall so that it
//!   presses with about 1.5 N (light) or 3 N (firm).
//!
//! A point is **stable** when, over the last [`WINDOW_S`] of the run, the
//! platform stays on the wall with a peak-to-peak height of at most
//! [`MAX_LIMIT_CYCLE_M`] (0.1 mm: a limit cycle of a few 15 µm encoder
//! counts is allowed, a growing oscillation or a bouncing contact is not),
//! and the device never faulted. The largest stable stiffness of a rate,
//! grip and passivity setting is the largest grid value below which every
//! grid value is stable, refined by bisection in log K between it and the
//! next (unstable) grid value; over the wall dampings swept, the best.
//!
//! Bounds from the plant at the contact point (0, 0, 0.086) m along the wall
//! normal n = +Z, with β the joint damping (back-EMF and viscous friction,
//! [`MotorParams::beta_nm_s_per_rad`]), n c the joint dry friction and Δθ
//! the joint angle of one encoder count:
//!
//! * b = β |J⁻¹ n|² (the power β Σ θ̇ᵢ² of a motion along n), f_c = n c Σ
//!   |(J⁻¹ n)ᵢ|, Δ = Δθ / maxᵢ |(J⁻¹ n)ᵢ| (the platform travel until the
//!   first count);
//! * Colgate and Schenkel (1997): K < 2 (b − B)/T, given with B = 0;
//! * Abbott and Okamura (2005): K < min(2b/T, 2 f_c/Δ) (Coulomb friction
//!   must dissipate what a count of quantisation generates).
//!
//! Points run in parallel on all cores (rayon).

use std::sync::atomic::{AtomicUsize, Ordering};

use delta_controller::{App, HomingMode, State};
use delta_core::control::{ControlParams, Strategy};
use delta_core::environment::WallScene;
use delta_core::jacobian::jacobian;
use delta_core::kinematics::inverse_kinematics;
use delta_core::motor::MotorParams;
use delta_core::nalgebra::Vector3;
use delta_core::Geometry;
use delta_proto::DeviceSpec;
use delta_sim::{HandModel, HandParams, PlantSim, ScriptedPush, SimConfig, User, Waypoints};
use rayon::prelude::*;

pub use crate::closed_loop::LoopError as StabilityError;
use crate::closed_loop::{enable, LoopError};
use crate::signal::{high_pass, RIPPLE_CUTOFF_HZ};

/// The result of the sweep's functions.
pub type Result<T, E = LoopError> = std::result::Result<T, E>;

/// The device the sweep presses on. Each point sets the loop rate of both,
/// the noise seed of the plant and the wall and passivity of the
/// controller's [`ControlParams`].
#[derive(Debug, Clone, Copy)]
pub struct Rig {
    /// The plant (host-sim: `--plant`/`--as-built`, else the controller's
    /// model).
    pub sim: SimConfig,
    /// The controller (heartbeat off: a lockstep run sends none).
    pub device: delta_controller::Config,
    /// The controller's device spec in f64: α (the wall's N/m → V/m) and
    /// the encoder of the bounds.
    pub spec: DeviceSpec<f64>,
    /// The controller's mechanism (the bounds' Jacobian).
    pub geometry: Geometry<f64>,
}

/// Height of the wall, m (the horizontal wall of section 7.1).
pub const WALL_Z_M: f64 = 0.086;
/// Start height: at rest this far above the wall, m.
const START_GAP_M: f64 = 0.0005;
/// The evaluation window at the end of each run, s.
pub const WINDOW_S: f64 = 0.1;
/// Largest peak-to-peak platform height in steady contact, m (0.1 mm).
pub const MAX_LIMIT_CYCLE_M: f64 = 1e-4;
/// Largest handle-force ripple above 50 Hz in steady contact, N rms (the
/// rendering goal of the walls scenario): a count-level limit cycle within
/// 0.1 mm can still buzz with newtons at a stiff wall.
pub const MAX_RIPPLE_N_RMS: f64 = 0.05;
/// Push of the `free` grip, N.
const FREE_PUSH_N: f64 = 1.5;
/// Bisection steps between the last stable and the first unstable grid value.
pub const BISECTIONS: u32 = 3;

/// Who presses on the wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Grip {
    /// A constant force, no hand impedance.
    Free,
    /// [`HandParams::light`], pressing with about 1.5 N.
    Light,
    /// [`HandParams::firm`], pressing with about 3 N.
    Firm,
}

impl Grip {
    /// All grips.
    pub const ALL: [Grip; 3] = [Grip::Free, Grip::Light, Grip::Firm];

    /// "free", "light", "firm".
    pub fn name(self) -> &'static str {
        match self {
            Self::Free => "free",
            Self::Light => "light",
            Self::Firm => "firm",
        }
    }

    /// The press force, N.
    pub fn press_n(self) -> f64 {
        match self {
            Self::Free | Self::Light => FREE_PUSH_N,
            Self::Firm => 2.0 * FREE_PUSH_N,
        }
    }

    fn user(self) -> Result<Box<dyn User>> {
        let hand = |p: HandParams| -> Result<Box<dyn User>> {
            // Arm and grip springs in series carry the press force.
            let f = self.press_n();
            let z = WALL_Z_M - f / p.stiffness_n_per_m - f / p.grip_stiffness_n_per_m;
            let path = Waypoints::new(vec![(0.0, Vector3::new(0.0, 0.0, z))])?;
            Ok(Box::new(HandModel::new(p, path)?))
        };
        match self {
            Self::Free => Ok(Box::new(ScriptedPush {
                force_n: Vector3::new(0.0, 0.0, -FREE_PUSH_N),
                on_time_s: Vector3::zeros(),
            })),
            Self::Light => hand(HandParams::light()),
            Self::Firm => hand(HandParams::firm()),
        }
    }
}

/// One simulated point of the sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Loop rate, Hz.
    pub rate_hz: f64,
    /// Who presses.
    pub grip: Grip,
    /// Passivity controller on.
    pub passivity: bool,
    /// Wall damping B, N·s/m.
    pub damping_n_s_per_m: f64,
    /// Wall stiffness K, N/m.
    pub stiffness_n_per_m: f64,
}

/// What a point's run showed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// The point.
    pub point: Point,
    /// Stable by the criterion of the module documentation.
    pub stable: bool,
    /// Peak-to-peak platform height over the window, m.
    pub peak_to_peak_m: f64,
    /// Mean penetration below the wall over the window, m.
    pub penetration_m: f64,
    /// Mean handle force along +Z over the window, N.
    pub force_n: f64,
    /// Peak-to-peak handle force along Z over the window, N.
    pub force_peak_to_peak_n: f64,
    /// RMS of the handle force above 50 Hz over the window, N (the ripple
    /// metric of `summary.json`).
    pub force_ripple_n_rms: f64,
    /// Energy the passivity controller dissipated, J.
    pub dissipated_j: f64,
    /// The device faulted (or the plant failed).
    pub faulted: bool,
}

impl Outcome {
    /// Measured force/penetration slope, N/m (the stiffness the hand feels),
    /// when the penetration is at least one micrometre.
    pub fn slope_n_per_m(&self) -> Option<f64> {
        (self.penetration_m > 1e-6).then(|| self.force_n / self.penetration_m)
    }
}

/// The plant's side of the bounds at the contact point along +Z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformLosses {
    /// b: physical damping at the platform, N·s/m.
    pub damping_n_s_per_m: f64,
    /// f_c: Coulomb friction at the platform, N.
    pub coulomb_n: f64,
    /// Δ: platform travel per encoder count, m.
    pub quantum_m: f64,
}

impl PlatformLosses {
    /// From the geometry `geometry`, the motors and the encoder of `spec`
    /// at the contact point (0, 0, [`WALL_Z_M`]): J⁻¹ n with n = +Z, b =
    /// β |J⁻¹ n|², f_c = n c Σ |(J⁻¹ n)ᵢ|, Δ = Δθ / maxᵢ |(J⁻¹ n)ᵢ|.
    pub fn of(geometry: &Geometry<f64>, spec: &DeviceSpec<f64>) -> Result<Self> {
        let x = Vector3::new(0.0, 0.0, WALL_Z_M);
        let theta = inverse_kinematics(geometry, &x)?;
        let j = jacobian(geometry, &x, &theta)?;
        let dq = j.lu().solve(&Vector3::z()).ok_or(LoopError::SingularJacobian)?;
        let motor: &MotorParams<f64> = &spec.motor;
        let max_rate = dq.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        Ok(Self {
            damping_n_s_per_m: motor.beta_nm_s_per_rad() * dq.norm_squared(),
            coulomb_n: motor.gear_ratio * motor.dry_friction_nm * dq.iter().map(|v| v.abs()).sum::<f64>(),
            quantum_m: spec.rad_per_count() / max_rate,
        })
    }

    /// Colgate and Schenkel's K < 2(b − B)/T at `rate_hz` with B = 0, N/m.
    pub fn colgate_n_per_m(&self, rate_hz: f64) -> f64 {
        2.0 * self.damping_n_s_per_m * rate_hz
    }

    /// Abbott and Okamura's K < min(2b/T, 2 f_c/Δ) at `rate_hz`, N/m.
    pub fn abbott_okamura_n_per_m(&self, rate_hz: f64) -> f64 {
        self.colgate_n_per_m(rate_hz)
            .min(2.0 * self.coulomb_n / self.quantum_m)
    }
}

/// What one press run measured over its window.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Measured {
    peak_to_peak_m: f64,
    highest_z_m: f64,
    penetration_m: f64,
    force_n: f64,
    force_peak_to_peak_n: f64,
    force_ripple_n_rms: f64,
    dissipated_j: f64,
    faulted: bool,
    samples: usize,
}

impl Measured {
    /// The criterion of the module documentation (`on_wall`: the platform
    /// must also stay on the wall).
    fn stable(&self, on_wall: bool) -> bool {
        !self.faulted
            && self.samples > 0
            && (!on_wall || self.highest_z_m <= WALL_Z_M + MAX_LIMIT_CYCLE_M)
            && self.peak_to_peak_m <= MAX_LIMIT_CYCLE_M
            && self.force_ripple_n_rms <= MAX_RIPPLE_N_RMS
    }
}

/// The integration step of the map's runs, s (the first round's 50
/// sub-steps per 1 ms tick).
const STABILITY_STEP_S: f64 = 20e-6;

/// `strategy` with the controller parameters `control` on `rig` at `rate`
/// Hz, the platform starting at rest 0.5 mm above the wall and `grip`
/// pressing on it for `duration_s`.
fn press(
    rig: &Rig,
    control: ControlParams<f32>,
    strategy: Strategy,
    grip: Grip,
    rate: f64,
    duration_s: f64,
    seed: u64,
) -> Result<Measured> {
    let mut sim_cfg = SimConfig {
        control_rate_hz: rate,
        seed,
        ..rig.sim
    };
    // A fine step at every rate: at the edge of stability the wall rings
    // near the loop's Nyquist frequency, where the runs' 0.5 ms step would
    // add its own phase error to what is measured.
    sim_cfg.max_step_s = STABILITY_STEP_S;
    let start = Vector3::new(0.0, 0.0, WALL_Z_M + START_GAP_M);
    let (mut sim, _) = PlantSim::at_rest(sim_cfg, &start)?;
    let theta0 = sim.truth().theta_rad;
    let mut config = delta_controller::Config {
        tick_rate_hz: rate as f32,
        control,
        ..rig.device
    };
    config.homing.mode = HomingMode::AssumeAtPower {
        theta_rad: [theta0.x as f32, theta0.y as f32, theta0.z as f32],
    };
    config.homing.home_on_boot = true;
    let mut app = App::new(config)?;
    let mut user = grip.user()?;
    let period_us = (1e6 / rate).round() as u64;
    let ticks = (duration_s * rate).round() as u64;
    let window_start = ticks.saturating_sub((WINDOW_S * rate).round() as u64);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut f_lo, mut f_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut depth_sum, mut force_sum, mut n) = (0.0, 0.0, 0usize);
    let mut enabled = false;
    let mut faulted = false;
    let mut dissipated_j = 0.0;
    let mut handle_force = Vec::with_capacity(ticks as usize);
    for k in 0..ticks {
        let out = app.tick(k * period_us, &sim.sensors());
        match app.state() {
            State::Idle if !enabled => {
                enable(&mut app, strategy)?;
                enabled = true;
            }
            State::Fault(_) => {
                faulted = true;
                break;
            }
            _ => {}
        }
        dissipated_j = f64::from(out.telemetry.passivity_dissipated_j);
        let t = sim.truth();
        handle_force.push(t.measured_force_n.z);
        if k >= window_start {
            lo = lo.min(t.x_m.z);
            hi = hi.max(t.x_m.z);
            depth_sum += WALL_Z_M - t.x_m.z;
            force_sum += t.measured_force_n.z.abs();
            f_lo = f_lo.min(t.measured_force_n.z);
            f_hi = f_hi.max(t.measured_force_n.z);
            n += 1;
        }
        if sim.step(&out.actuation, user.as_mut()).is_err() {
            faulted = true;
            break;
        }
    }
    let hp = high_pass(&handle_force, 1.0 / rate, RIPPLE_CUTOFF_HZ);
    let tail = &hp[hp.len().saturating_sub(n)..];
    let nf = n.max(1) as f64;
    Ok(Measured {
        peak_to_peak_m: if n > 0 { hi - lo } else { f64::INFINITY },
        highest_z_m: hi,
        penetration_m: depth_sum / nf,
        force_n: force_sum / nf,
        force_peak_to_peak_n: f_hi - f_lo,
        force_ripple_n_rms: if tail.is_empty() {
            f64::INFINITY
        } else {
            (tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt()
        },
        dissipated_j,
        faulted,
        samples: n,
    })
}

/// Simulates one point of the sweep on `rig`. Offline (≈ 0.1-0.3 s of CPU per 0.3 s
/// simulated).
pub fn run_point(rig: &Rig, point: &Point, duration_s: f64, seed: u64) -> Result<Outcome> {
    let alpha = rig.spec.motor.alpha_nm_per_v();
    let mut control = rig.device.control;
    control.impedance.walls = WallScene {
        horizontal_wall_z_m: WALL_Z_M as f32,
        vertical_wall_y_m: 1.0,
        stiffness_per_m: (point.stiffness_n_per_m / alpha) as f32,
        damping_s_per_m: (point.damping_n_s_per_m / alpha) as f32,
        unilateral: true,
    };
    control.passivity.enabled = point.passivity;
    let m = press(
        rig,
        control,
        Strategy::Impedance,
        point.grip,
        point.rate_hz,
        duration_s,
        seed,
    )?;
    Ok(Outcome {
        point: *point,
        stable: m.stable(true),
        peak_to_peak_m: m.peak_to_peak_m,
        penetration_m: m.penetration_m,
        force_n: m.force_n,
        force_peak_to_peak_n: m.force_peak_to_peak_n,
        force_ripple_n_rms: m.force_ripple_n_rms,
        dissipated_j: m.dissipated_j,
        faulted: m.faulted,
    })
}

/// Simulated time of a [`hand_check`], s (the hand's 6 Hz arm mode settles).
pub const HAND_CHECK_S: f64 = 1.0;

/// One strategy coupled to the hand model, pressing on the horizontal wall
/// of section 7.1 with the project's default parameters at 1 kHz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandCheck {
    /// The strategy.
    pub strategy: Strategy,
    /// The grip.
    pub grip: Grip,
    /// Passivity control on.
    pub passivity: bool,
    /// The criterion of the module documentation (the joint-space laws,
    /// which render no wall, need not stay on it).
    pub stable: bool,
    /// Peak-to-peak platform height over the last 0.1 s, m.
    pub peak_to_peak_m: f64,
    /// Handle-force ripple above 50 Hz over the last 0.1 s, N rms.
    pub force_ripple_n_rms: f64,
    /// Mean handle force, N.
    pub force_n: f64,
    /// Mean penetration below the wall, m.
    pub penetration_m: f64,
    /// The device faulted.
    pub faulted: bool,
}

/// [`HandCheck`] of `strategy` with `grip`. Offline.
pub fn hand_check(
    rig: &Rig,
    strategy: Strategy,
    grip: Grip,
    passivity: bool,
    seed: u64,
) -> Result<HandCheck> {
    let mut control = rig.device.control;
    control.passivity.enabled = passivity;
    let m = press(rig, control, strategy, grip, 1000.0, HAND_CHECK_S, seed)?;
    let renders_wall = !matches!(strategy, Strategy::ComputedTorque | Strategy::PdGravity);
    Ok(HandCheck {
        strategy,
        grip,
        passivity,
        stable: m.stable(renders_wall),
        peak_to_peak_m: m.peak_to_peak_m,
        force_ripple_n_rms: m.force_ripple_n_rms,
        force_n: m.force_n,
        penetration_m: m.penetration_m,
        faulted: m.faulted,
    })
}

/// The sweep's settings (host-sim: the `stability` arguments, checked).
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Loop rates, Hz.
    pub rates_hz: Vec<f64>,
    /// Wall dampings, N·s/m.
    pub dampings_n_s_per_m: Vec<f64>,
    /// The stiffness grid (log-spaced), N/m.
    pub stiffnesses_n_per_m: Vec<f64>,
    /// Simulated time per point, s.
    pub duration_s: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Run the [`hand_check`] of every strategy too.
    pub hand_checks: bool,
}

/// One (rate, grip, passivity, damping) series of the sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Series {
    rate_hz: f64,
    grip: Grip,
    passivity: bool,
    damping_n_s_per_m: f64,
}

impl Series {
    fn at(&self, k: f64) -> Point {
        Point {
            rate_hz: self.rate_hz,
            grip: self.grip,
            passivity: self.passivity,
            damping_n_s_per_m: self.damping_n_s_per_m,
            stiffness_n_per_m: k,
        }
    }
}

/// The sweep's result.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Every simulated point (grid and bisection).
    pub outcomes: Vec<Outcome>,
    /// Largest stable stiffness per (rate, grip, passivity), best over the
    /// dampings, with the outcome at it.
    pub rows: Vec<(f64, Grip, bool, f64, Option<Outcome>)>,
    /// The plant's losses.
    pub losses: PlatformLosses,
    /// Every strategy coupled to the light and firm hands.
    pub hands: Vec<HandCheck>,
}

/// Runs the sweep on `rig` (in parallel, rayon); `progress(done, total)`
/// after each simulated point.
pub fn sweep(rig: &Rig, s: &Settings, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Sweep> {
    let losses = PlatformLosses::of(&rig.geometry, &rig.spec)?;
    let mut series = Vec::new();
    for &rate_hz in &s.rates_hz {
        for grip in Grip::ALL {
            for passivity in [false, true] {
                for &damping_n_s_per_m in &s.dampings_n_s_per_m {
                    series.push(Series {
                        rate_hz,
                        grip,
                        passivity,
                        damping_n_s_per_m,
                    });
                }
            }
        }
    }
    let grid: Vec<Point> = series
        .iter()
        .flat_map(|sr| s.stiffnesses_n_per_m.iter().map(move |&k| sr.at(k)))
        .collect();
    let hand_strategies: &[Strategy] = if s.hand_checks { &Strategy::ALL } else { &[] };
    let hand_cases: Vec<(Strategy, Grip, bool)> = hand_strategies
        .iter()
        .flat_map(|&st| {
            [Grip::Light, Grip::Firm]
                .into_iter()
                .flat_map(move |g| [(st, g, false), (st, g, true)])
        })
        .collect();
    let total = grid.len() + series.len() * BISECTIONS as usize + hand_cases.len();
    let done = AtomicUsize::new(0);
    let tick = || {
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        progress(d, total);
    };
    let grid_out: Vec<Outcome> = grid
        .par_iter()
        .map(|p| {
            let o = run_point(rig, p, s.duration_s, s.seed);
            tick();
            o
        })
        .collect::<Result<_>>()?;
    // Per series: the last grid value below which all are stable, then
    // bisection towards the next one.
    let refined: Vec<(Series, f64, Option<Outcome>, Vec<Outcome>)> = series
        .par_iter()
        .map(|sr| {
            let mine: Vec<&Outcome> = grid_out
                .iter()
                .filter(|o| sr.at(o.point.stiffness_n_per_m) == o.point)
                .collect();
            let first_bad = mine.iter().position(|o| !o.stable);
            let last_good = match first_bad {
                Some(0) => None,
                Some(i) => Some(i - 1),
                None => Some(mine.len() - 1),
            };
            let mut extra = Vec::new();
            let (mut best_k, mut best) = match last_good {
                Some(i) => (mine[i].point.stiffness_n_per_m, Some(*mine[i])),
                None => (0.0, None),
            };
            if let (Some(good), Some(bad)) = (last_good, first_bad) {
                let (mut lo, mut hi) = (
                    mine[good].point.stiffness_n_per_m,
                    mine[bad].point.stiffness_n_per_m,
                );
                for _ in 0..BISECTIONS {
                    let mid = (lo * hi).sqrt();
                    let o = run_point(rig, &sr.at(mid), s.duration_s, s.seed)?;
                    tick();
                    extra.push(o);
                    if o.stable {
                        lo = mid;
                        best_k = mid;
                        best = Some(o);
                    } else {
                        hi = mid;
                    }
                }
            } else {
                for _ in 0..BISECTIONS {
                    tick();
                }
            }
            Ok((*sr, best_k, best, extra))
        })
        .collect::<Result<_>>()?;
    let hands: Vec<HandCheck> = hand_cases
        .par_iter()
        .map(|&(st, g, pc)| {
            let h = hand_check(rig, st, g, pc, s.seed);
            tick();
            h
        })
        .collect::<Result<_>>()?;
    let mut outcomes = grid_out;
    let mut rows = Vec::new();
    for &rate_hz in &s.rates_hz {
        for grip in Grip::ALL {
            for passivity in [false, true] {
                let best = refined
                    .iter()
                    .filter(|(sr, ..)| sr.rate_hz == rate_hz && sr.grip == grip && sr.passivity == passivity)
                    .max_by(|a, b| a.1.total_cmp(&b.1));
                if let Some((_, k, o, _)) = best {
                    rows.push((rate_hz, grip, passivity, *k, *o));
                }
            }
        }
    }
    for (_, _, _, extra) in refined {
        outcomes.extend(extra);
    }
    Ok(Sweep {
        outcomes,
        rows,
        losses,
        hands,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use delta_sim::PlantParams;

    /// The nominal device at 1 kHz (heartbeat off, as host-sim's runs).
    fn rig() -> Rig {
        let p = PlantParams::default();
        let device = delta_controller::Config {
            require_heartbeat: false,
            ..delta_controller::Config::from_spec(
                p.device_spec().cast(),
                p.model().cast(),
                ControlParams::default(),
            )
        };
        Rig {
            sim: p.sim_config(1000.0, 1),
            device,
            spec: p.device_spec(),
            geometry: p.geometry,
        }
    }

    #[test]
    fn the_bounds_follow_the_platform_losses() {
        let l = PlatformLosses::of(&rig().geometry, &rig().spec).unwrap();
        assert!(
            l.damping_n_s_per_m > 0.0 && l.coulomb_n > 0.0 && l.quantum_m > 0.0,
            "{l:?}"
        );
        // Colgate: K < 2 b / T.
        assert_eq!(l.colgate_n_per_m(2000.0), 2.0 * l.damping_n_s_per_m * 2000.0);
        let c = l.colgate_n_per_m(1000.0);
        // 2b/T with b from back-EMF and viscous friction: a few N·s/m → kN/m.
        assert!(c > 1000.0 && c < 10_000.0, "{c}");
        let ao = l.abbott_okamura_n_per_m(1000.0);
        assert!(
            ao <= c && ao == c.min(2.0 * l.coulomb_n / l.quantum_m),
            "{ao} {c}"
        );
    }

    #[test]
    fn a_soft_wall_is_stable_an_absurdly_stiff_one_is_not() {
        let rig = rig();
        let point = |k: f64| Point {
            rate_hz: 1000.0,
            grip: Grip::Free,
            passivity: false,
            damping_n_s_per_m: 0.0,
            stiffness_n_per_m: k,
        };
        // 1 kN/m (a third of the Colgate bound) holds; 1 MN/m (a 46 N step
        // per encoder count) cannot.
        let soft = run_point(&rig, &point(1000.0), 0.3, 1).unwrap();
        assert!(soft.stable && !soft.faulted, "{soft:?}");
        assert!(soft.penetration_m > 0.0 && soft.force_n > 1.0, "{soft:?}");
        let stiff = run_point(&rig, &point(1e6), 0.3, 1).unwrap();
        assert!(!stiff.stable, "{stiff:?}");
    }
}

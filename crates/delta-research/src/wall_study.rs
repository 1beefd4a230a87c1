//! The wall comparison of issue 13, in the simulator, deterministically
//! (lockstep, no real time): one horizontal wall 1 mm below the handle,
//! a user pushing down with a constant force, rendered three ways:
//!
//! * [`Rendering::OnDevice`]: the controller's own impedance wall
//!   (`Strategy::Impedance`, the wall of section 7.1 with K, B converted to
//!   its V/m, V·s/m: E = F/α);
//! * [`Rendering::LocalModel`]: a plane of the local-model scene, the host
//!   re-uploading the scene every `update_ticks` ticks (1 = 1 kHz);
//! * [`Rendering::HostSide`]: force-command mode, the host computing the
//!   same spring-damper from the state it received `round_trip_ticks / 2`
//!   ticks late, its command arriving the other half later (the link's
//!   round trip).
//!
//! The user is a pure force (no hand damping), the harshest case for
//! stability. Each run lasts [`RUN_TICKS`] ticks; the push starts at
//! 100 ms. Metrics over the last 500 ms: mean penetration (→ the stiffness
//! the user feels, F/d) and peak-to-peak oscillation. A run is stable when
//! it did not fault, its last 500 ms oscillate less than [`STABLE_P2P_M`]
//! or 10 % of the penetration (a slow settle at a soft wall is not an
//! instability), and not more than the 500 ms before (not growing).
//!
//! Behind the example `wall_comparison` (`cargo run --release -p
//! delta-research --example wall_comparison`, table in
//! docs/applications.md); it needs no device API (the controller app and
//! the plant run here in lockstep).

use std::collections::VecDeque;

use delta_controller::session::pil_config;
use delta_controller::{App, HomingMode};
use delta_core::environment::WallScene;
use delta_core::kinematics::inverse_kinematics;
use delta_core::nalgebra::Vector3;
use delta_core::scene::{Material, Object, Shape};
use delta_proto::{SensorFrame, StateId, Strategy};
use delta_sim::{PlantSim, ScriptedPush, SimConfig};

pub use crate::closed_loop::LoopError as WallStudyError;
use crate::closed_loop::{enable, LoopError};

/// Ticks of one run (1 kHz: 2 s).
pub const RUN_TICKS: usize = 2000;
/// Peak-to-peak oscillation over the last 500 ms below which a run is
/// stable, m (0.05 mm).
pub const STABLE_P2P_M: f64 = 5e-5;
/// The wall is this far below the handle's start, m.
pub const WALL_BELOW_M: f64 = 1e-3;

/// How the wall is rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rendering {
    /// The controller's impedance wall.
    OnDevice,
    /// The local model, updated by the host every `update_ticks` ticks.
    LocalModel {
        /// Ticks between two scene uploads (1: 1 kHz).
        update_ticks: u32,
    },
    /// The host renders it over a link with this round trip.
    HostSide {
        /// Host → device → host latency, ticks (ms at 1 kHz).
        round_trip_ticks: u32,
    },
}

impl std::fmt::Display for Rendering {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::OnDevice => f.write_str("on-device wall"),
            Self::LocalModel { update_ticks } => {
                write!(
                    f,
                    "local model, {:.0} Hz updates",
                    1000.0 / f64::from(*update_ticks)
                )
            }
            Self::HostSide { round_trip_ticks } => {
                write!(f, "host-side, {round_trip_ticks} ms round trip")
            }
        }
    }
}

/// The outcome of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallRun {
    /// How it was rendered.
    pub rendering: Rendering,
    /// Wall stiffness asked for, N/m.
    pub stiffness_n_per_m: f64,
    /// Wall damping asked for, N·s/m.
    pub damping_n_s_per_m: f64,
    /// Mean penetration over the last 500 ms, m.
    pub penetration_m: f64,
    /// The user's force over that penetration, N/m (the stiffness felt).
    pub felt_stiffness_n_per_m: f64,
    /// Peak-to-peak height over the last 500 ms, m.
    pub oscillation_m: f64,
    /// Peak-to-peak height over the 500 ms before, m.
    pub earlier_oscillation_m: f64,
    /// Deepest penetration, m.
    pub max_penetration_m: f64,
    /// The device faulted (e.g. over the velocity threshold).
    pub faulted: bool,
}

impl WallRun {
    /// Did not fault; the last 500 ms oscillate less than
    /// [`STABLE_P2P_M`] or 10 % of the penetration, and no more than the
    /// 500 ms before (plus 1 µm).
    pub fn stable(&self) -> bool {
        let small = self.oscillation_m < STABLE_P2P_M.max(0.1 * self.penetration_m);
        let not_growing = self.oscillation_m <= self.earlier_oscillation_m + 1e-6;
        !self.faulted && small && (not_growing || self.oscillation_m < STABLE_P2P_M)
    }
}

/// Runs one wall of stiffness `k` (N/m) and damping `b` (N·s/m) against a
/// user pushing with `push_n` (N) down, rendered as `rendering`.
pub fn run_wall(rendering: Rendering, k: f64, b: f64, push_n: f64) -> Result<WallRun, LoopError> {
    if !(k.is_finite() && k >= 0.0 && b.is_finite() && b >= 0.0 && push_n.is_finite()) {
        return Err(LoopError::Input {
            stiffness_n_per_m: k,
            damping_n_s_per_m: b,
            push_n,
        });
    }
    let home = [0.0f64, 0.0, 0.091];
    let wall_z = home[2] - WALL_BELOW_M;
    let mut config = pil_config();
    let alpha = f64::from(config.spec.motor.alpha_nm_per_v());
    config.control.impedance.walls = WallScene {
        horizontal_wall_z_m: wall_z as f32,
        vertical_wall_y_m: 1.0,
        stiffness_per_m: (k / alpha) as f32,
        damping_s_per_m: (b / alpha) as f32,
        unilateral: true,
    };
    let home32 = Vector3::new(home[0] as f32, home[1] as f32, home[2] as f32);
    let q = inverse_kinematics(&config.model.geometry, &home32)?;
    config.homing.mode = HomingMode::AssumeAtPower {
        theta_rad: [q.x, q.y, q.z],
    };
    config.homing.home_on_boot = true;
    let mut app = App::new(config)?;
    let (mut plant, _) = PlantSim::at_rest(SimConfig::default(), &Vector3::from(home))?;
    let boot = app.tick(0, &SensorFrame::default());
    if boot.telemetry.state != StateId::Idle {
        return Err(LoopError::Boot {
            fault_flags: boot.telemetry.fault_flags,
        });
    }
    let mut user = ScriptedPush {
        force_n: Vector3::new(0.0, 0.0, -push_n),
        on_time_s: Vector3::new(f64::INFINITY, f64::INFINITY, 0.1),
    };
    let floor = Object {
        shape: Shape::Plane {
            point_m: [0.0, 0.0, wall_z as f32],
            normal: [0.0, 0.0, 1.0],
        },
        material: Material {
            stiffness_n_per_m: k as f32,
            damping_n_s_per_m: b as f32,
            friction: 0.0,
        },
    };
    let strategy = match rendering {
        Rendering::OnDevice => Strategy::Impedance,
        Rendering::LocalModel { .. } => {
            app.scene_object(1, 0, floor)
                .and_then(|()| app.commit_scene(1, 1))
                .map_err(|reason| LoopError::SceneRefused {
                    generation: 1,
                    reason,
                })?;
            Strategy::LocalModel
        }
        Rendering::HostSide { .. } => Strategy::ForceCommand,
    };
    enable(&mut app, strategy)?;
    // Host side: the states on their way up, the commands on their way down.
    let mut up: VecDeque<(usize, [f32; 3], [f32; 3])> = VecDeque::new();
    let mut down: VecDeque<(usize, u32, [f32; 3])> = VecDeque::new();
    let mut generation = 1u32;
    let mut z = Vec::with_capacity(RUN_TICKS);
    let mut faulted = false;
    for tick in 1..=RUN_TICKS {
        match rendering {
            Rendering::LocalModel { update_ticks } if tick as u32 % update_ticks.max(1) == 0 => {
                generation += 1;
                app.scene_object(generation, 0, floor)
                    .and_then(|()| app.commit_scene(generation, 1))
                    .map_err(|reason| LoopError::SceneRefused { generation, reason })?;
            }
            Rendering::HostSide { .. } => {
                while down.front().is_some_and(|(at, _, _)| *at <= tick) {
                    if let Some((_, seq, f)) = down.pop_front() {
                        app.force_command(seq, f);
                    }
                }
            }
            _ => {}
        }
        let out = app.tick(tick as u64 * 1000, &plant.sensors());
        faulted |= out.telemetry.state == StateId::Fault;
        if let Rendering::HostSide { round_trip_ticks } = rendering {
            let half_up = (round_trip_ticks / 2) as usize;
            let half_down = (round_trip_ticks as usize).saturating_sub(half_up).max(1);
            let s = app.haptic_state();
            up.push_back((tick + half_up, s.x_m, s.x_dot_m_per_s));
            while up.front().is_some_and(|(at, _, _)| *at <= tick) {
                if let Some((_, x, v)) = up.pop_front() {
                    let depth = wall_z as f32 - x[2];
                    let fz = if depth > 0.0 {
                        (k as f32 * depth - b as f32 * v[2]).max(0.0)
                    } else {
                        0.0
                    };
                    // Arrives for the tick `half_down` ticks after this one.
                    down.push_back((tick + half_down, tick as u32, [0.0, 0.0, fz]));
                }
            }
        }
        plant.step(&out.actuation, &mut user)?;
        z.push(plant.truth().x_m.z);
    }
    let p2p = |w: &[f64]| {
        let (lo, hi) = w
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, c), v| (a.min(*v), c.max(*v)));
        hi - lo
    };
    let tail = &z[RUN_TICKS - 500..];
    let before = &z[RUN_TICKS - 1000..RUN_TICKS - 500];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let penetration = wall_z - mean;
    let deepest = z.iter().fold(f64::MIN, |m, v| m.max(wall_z - v));
    Ok(WallRun {
        rendering,
        stiffness_n_per_m: k,
        damping_n_s_per_m: b,
        penetration_m: penetration,
        felt_stiffness_n_per_m: if penetration > 0.0 {
            push_n / penetration
        } else {
            f64::INFINITY
        },
        oscillation_m: p2p(tail),
        earlier_oscillation_m: p2p(before),
        max_penetration_m: deepest,
        faulted,
    })
}

/// The largest of `stiffnesses_n_per_m` (ascending) at which `rendering`
/// is stable, with every run; `None` when none is.
pub fn max_stable(
    rendering: Rendering,
    stiffnesses_n_per_m: &[f64],
    damping_n_s_per_m: f64,
    push_n: f64,
) -> Result<(Option<WallRun>, Vec<WallRun>), LoopError> {
    let mut best = None;
    let mut runs = Vec::new();
    for &k in stiffnesses_n_per_m {
        let r = run_wall(rendering, k, damping_n_s_per_m, push_n)?;
        if r.stable() {
            best = Some(r);
        }
        runs.push(r);
    }
    Ok((best, runs))
}

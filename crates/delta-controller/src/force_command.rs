//! Force command mode (host-rendered haptics, [`Strategy::ForceCommand`]):
//! the host streams Cartesian forces with sequence numbers
//! ([`delta_proto::HostMsg::ForceCommand`]); every tick the device applies
//! gravity compensation plus the Jᵀ-mapped force of the newest command,
//! scaled down (direction kept) to what the motors can give at this
//! configuration. A command older than [`ForceCommandConfig::max_age_ms`]
//! ramps to zero over [`ForceCommandConfig::ramp_ms`] and counts as stale.
//!
//! The output stage here ([`render_force`]) is shared with the local model
//! ([`crate::local_model`]).
//!
//! [`Strategy::ForceCommand`]: delta_core::control::Strategy::ForceCommand

use delta_core::configuration::Configuration;
use delta_core::dynamics::DeltaModel;
use delta_core::nalgebra::Vector3;
use delta_core::validate::{self, Invalid};

use crate::limits::Limits;
use delta_proto::DeviceSpec;

/// Settings of the force command mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceCommandConfig {
    /// A command older than this ramps to zero and counts as stale, ms (10;
    /// [`delta_proto::ParamId::ForceCommandMaxAgeMs`]).
    pub max_age_ms: f32,
    /// Duration of the ramp from the stale command's force to zero, ms (10).
    pub ramp_ms: f32,
}

impl Default for ForceCommandConfig {
    fn default() -> Self {
        Self {
            max_age_ms: 10.0,
            ramp_ms: 10.0,
        }
    }
}

impl ForceCommandConfig {
    /// Checks the ranges: 1 ≤ max age ≤ 1000 ms, 0 < ramp ≤ 1000 ms.
    pub fn validate(&self) -> Result<(), Invalid> {
        validate::in_range("force_command.max_age_ms", self.max_age_ms, 1.0, 1000.0)?;
        validate::in_range("force_command.ramp_ms", self.ramp_ms, 1.0e-3, 1000.0)?;
        Ok(())
    }
}

/// The newest force command and its age (fixed size).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceInput {
    seq: u32,
    force_n: Vector3<f32>,
    /// A command arrived since the last tick (its age starts at the next).
    fresh: bool,
    /// `now_us` of the first tick that had it.
    since_us: Option<u64>,
    stale: bool,
    stale_count: u32,
}

/// The force one tick renders from the command input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Commanded {
    /// The command's force times the stale ramp's gain, N.
    pub force_n: Vector3<f32>,
    /// True while the command is older than the allowed age.
    pub stale: bool,
}

impl ForceInput {
    /// Takes a command: a newer `seq` (wrapping comparison) replaces the
    /// held one, an older or repeated one is ignored; a non-finite force is
    /// ignored too (returns false). Cheap; between ticks.
    pub fn accept(&mut self, seq: u32, force_n: [f32; 3]) -> bool {
        let newer = self.since_us.is_none() && !self.fresh || {
            let ahead = seq.wrapping_sub(self.seq);
            ahead != 0 && ahead < 1 << 31
        };
        if !newer || !force_n.iter().all(|f| f.is_finite()) {
            return false;
        }
        self.seq = seq;
        self.force_n = Vector3::from(force_n);
        self.fresh = true;
        true
    }

    /// The newest command's sequence number (0: none yet).
    pub fn seq(&self) -> u32 {
        self.seq
    }

    /// Times a command went stale since boot.
    pub fn stale_count(&self) -> u32 {
        self.stale_count
    }

    /// Age of the newest command at `now_us`, µs (0 before its first tick,
    /// `u32::MAX` when there is none; saturating).
    pub fn age_us(&self, now_us: u64) -> u32 {
        match self.since_us {
            Some(t) => u32::try_from(now_us.saturating_sub(t)).unwrap_or(u32::MAX),
            None if self.fresh => 0,
            None => u32::MAX,
        }
    }

    /// The force of the tick at `now_us`: the command, or, once it is older
    /// than the allowed age, its force ramping linearly to zero (a
    /// staleness episode counts once). Zero before any command. Control
    /// tick.
    pub fn tick(&mut self, now_us: u64, config: &ForceCommandConfig) -> Commanded {
        if self.fresh {
            self.fresh = false;
            self.since_us = Some(now_us);
            self.stale = false;
        }
        let Some(since) = self.since_us else {
            return Commanded {
                force_n: Vector3::zeros(),
                stale: false,
            };
        };
        let age_ms = now_us.saturating_sub(since) as f32 * 1.0e-3;
        let over_ms = age_ms - config.max_age_ms;
        if over_ms <= 0.0 {
            return Commanded {
                force_n: self.force_n,
                stale: false,
            };
        }
        if !self.stale {
            self.stale = true;
            self.stale_count = self.stale_count.saturating_add(1);
        }
        let gain = (1.0 - over_ms / config.ramp_ms).max(0.0);
        Commanded {
            force_n: self.force_n * gain,
            stale: true,
        }
    }
}

/// What [`render_force`] gives the motors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rendered {
    /// Motor voltages: (Jᵀ s F + G)/α, V.
    pub voltage_v: Vector3<f32>,
    /// s F: the force actually rendered, N.
    pub force_n: Vector3<f32>,
    /// True when s < 1 (the motors could not give all of F).
    pub saturated: bool,
}

/// The application modes' output stage: U = (Jᵀ s F + G(θ))/α with the
/// largest s ∈ [0, 1] that keeps every motor within its voltage limit and
/// its current limit |U − K_v n θ̇| ≤ i_max R (the limits of
/// [`crate::Monitor::limit_output`]), so the force keeps its direction and is
/// limited to what the motors can give at this configuration. G is added
/// when `gravity_compensation`; when G alone exceeds a limit, s = 0 (and the
/// monitor clamps the rest). Control tick; no allocation.
pub fn render_force(
    cfg: &Configuration<f32>,
    theta_dot_rad_per_s: &Vector3<f32>,
    force_n: &Vector3<f32>,
    gravity_compensation: bool,
    model: &DeltaModel<f32>,
    spec: &DeviceSpec<f32>,
    limits: &Limits,
) -> Result<Rendered, delta_core::dynamics::DynamicsError> {
    let motor = &spec.motor;
    let alpha = motor.alpha_nm_per_v();
    let g_v = if gravity_compensation {
        model.gravity_at(cfg)? / alpha
    } else {
        Vector3::zeros()
    };
    let f_v = cfg.jacobian.transpose() * force_n / alpha;
    let i_r = limits.max_current_a * motor.resistance_ohm;
    let emf_per_rad_s = motor.back_emf_v_s_per_rad * motor.gear_ratio;
    let mut s = 1.0f32;
    for k in 0..3 {
        let emf = emf_per_rad_s * theta_dot_rad_per_s[k];
        let upper = (emf + i_r).min(limits.max_voltage_v);
        let lower = (emf - i_r).max(-limits.max_voltage_v);
        let room = if f_v[k] > 0.0 {
            (upper - g_v[k]) / f_v[k]
        } else if f_v[k] < 0.0 {
            (lower - g_v[k]) / f_v[k]
        } else {
            continue;
        };
        // NaN room (a NaN force) gives s = 0 through max/min.
        s = s.min(room.max(0.0));
    }
    let s = if s.is_finite() { s.clamp(0.0, 1.0) } else { 0.0 };
    Ok(Rendered {
        voltage_v: g_v + f_v * s,
        force_n: force_n * s,
        saturated: s < 1.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newest_command_wins_and_goes_stale_once() {
        let cfg = ForceCommandConfig::default();
        let mut input = ForceInput::default();
        assert_eq!(input.tick(0, &cfg).force_n, Vector3::zeros());
        assert_eq!(input.age_us(0), u32::MAX);
        assert!(input.accept(5, [1.0, 0.0, 0.0]));
        assert!(!input.accept(4, [9.0, 0.0, 0.0]), "older ignored");
        assert!(!input.accept(6, [f32::NAN, 0.0, 0.0]), "non-finite ignored");
        assert_eq!(input.age_us(0), 0);
        assert_eq!(input.tick(1000, &cfg).force_n.x, 1.0);
        // 10 ms old: still whole; 15 ms: half way down the 10 ms ramp.
        assert_eq!(input.tick(11_000, &cfg).force_n.x, 1.0);
        let c = input.tick(16_000, &cfg);
        assert!(c.stale && (c.force_n.x - 0.5).abs() < 1e-6, "{c:?}");
        assert_eq!(input.tick(30_000, &cfg).force_n.x, 0.0);
        assert_eq!(input.stale_count(), 1);
        assert_eq!(input.age_us(30_000), 29_000);
        // A fresh command restores it; the next episode counts again.
        assert!(input.accept(7, [0.0, 2.0, 0.0]));
        assert_eq!(input.tick(31_000, &cfg).force_n.y, 2.0);
        input.tick(60_000, &cfg);
        assert_eq!((input.stale_count(), input.seq()), (2, 7));
        // Wrapping sequence numbers: 7 → u32::MAX is backwards, 2 after
        // u32::MAX − 1 is forwards.
        assert!(!input.accept(u32::MAX, [0.0; 3]));
        let mut wrap = ForceInput::default();
        assert!(wrap.accept(u32::MAX - 1, [0.0; 3]));
        assert!(wrap.accept(2, [1.0; 3]));
        assert_eq!(wrap.seq(), 2);
    }
}

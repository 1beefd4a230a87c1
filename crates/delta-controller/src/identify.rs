//! The identification mode (issue 20, item 3; `docs/bring-up.md`): the
//! device moves its platform along an excitation trajectory inside a box
//! around the home position, bounded in speed, force and voltage, and
//! streams what the host's least-squares fit needs (raw encoder counts, raw
//! force counts, applied volts: [`delta_proto::IdentSample`]).
//!
//! # The run
//!
//! [`delta_proto::Command::Identify`] from Idle starts it (state
//! [`delta_proto::StateId::Identifying`]); it has four phases
//! ([`IdentPhase`]):
//!
//! 1. **Tare** ([`IdentifyConfig::tare_s`]): hold the start still, hands
//!    off: the host tares the force sensor on these ticks.
//! 2. **Approach**: a cosine blend from where the platform was to the box
//!    centre, slow enough for the speed bound.
//! 3. **Excite** ([`IdentifyConfig::excite_s`]): the trajectory of
//!    [`Excitation`].
//! 4. **Done**: one last sample, then Idle (motors off).
//!
//! Every check of the other states runs (sensors, motor temperature,
//! overrun, speed and workspace limits); any fault ends the run in the safe
//! state (Fault, motors braked). Disable stops it (Idle). The model check
//! (the force residual) does not run: the model is what is being measured.
//!
//! # The excitation (Swevers et al., 1997)
//!
//! A finite Fourier series per Cartesian axis, period 1/`fundamental_hz`,
//! [`HARMONICS`] harmonics, coefficients from a seed (a 32-bit xorshift,
//! uniform in ±1, harmonic k weighted 1/k), each axis scaled so that the
//! position stays inside [`IdentifyConfig::box_half_extents_m`] and the
//! speed below [`IdentifyConfig::max_speed_m_per_s`] (bounds from the sums
//! of the coefficients' magnitudes, so they hold at every instant, the
//! fade-in and fade-out windows included). Swevers optimises the
//! coefficients for the condition number of the regressor; here the host
//! evaluates the condition number of candidate seeds on the nominal model
//! and sends the best one (`delta_research::identification`), so the
//! device only has to rebuild the series from a seed.
//!
//! # Tracking
//!
//! F = k (x_ref − x) + c (ẋ_ref − ẋ), |F| ≤ `max_force_n`, rendered with
//! gravity compensation by the application modes' output stage
//! ([`crate::force_command::render_force`]), each voltage then clamped to
//! ±`max_voltage_v`. The tracking need not be exact: the fit uses the
//! measured motion and the applied volts, not the reference.

use delta_core::nalgebra::Vector3;
use delta_core::trig::sin_cos_f32;
use delta_proto::IdentPhase;

/// Harmonics of the excitation per axis.
pub const HARMONICS: usize = 5;

/// Settings of the identification run (defaults documented per field; not
/// in the dissertation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifyConfig {
    /// Hold before moving (the force tare), s (0.5).
    pub tare_s: f32,
    /// Duration of the excitation, s (20: five periods).
    pub excite_s: f32,
    /// Fundamental frequency of the Fourier series, Hz (0.25: a 4 s
    /// period, harmonics up to 1.25 Hz, well inside the tracking loop's
    /// bandwidth).
    pub fundamental_hz: f32,
    /// Fade-in and fade-out of the series, s (1.0).
    pub fade_s: f32,
    /// Half extents of the box around the home position the trajectory
    /// stays in, m ([0.045, 0.045, 0.035]: inside the workspace sphere and
    /// clear of the stops for the dissertation's mechanism; the ±30 × ±30 ×
    /// ±20 mm box before it left the per-leg gravity terms up to 22 % off
    /// in volts on 20 as-built devices, this one 12 %, a ±60 × ±60 × ±45 mm
    /// box no better: docs/bring-up.md).
    pub box_half_extents_m: [f32; 3],
    /// Bound of the reference speed, m/s (0.25).
    pub max_speed_m_per_s: f32,
    /// Bound of the tracking force, N (4.0).
    pub max_force_n: f32,
    /// Bound of each motor voltage, V (8.0 of the 12 V supply).
    pub max_voltage_v: f32,
    /// Tracking stiffness k, N/m (400).
    pub stiffness_n_per_m: f32,
    /// Tracking damping c, N·s/m (12).
    pub damping_n_s_per_m: f32,
}

impl Default for IdentifyConfig {
    fn default() -> Self {
        Self {
            tare_s: 0.5,
            excite_s: 20.0,
            fundamental_hz: 0.25,
            fade_s: 1.0,
            box_half_extents_m: [0.045, 0.045, 0.035],
            max_speed_m_per_s: 0.25,
            max_force_n: 4.0,
            max_voltage_v: 8.0,
            stiffness_n_per_m: 400.0,
            damping_n_s_per_m: 12.0,
        }
    }
}

impl IdentifyConfig {
    /// True when every value is finite and positive (durations may be
    /// zero except the excitation's). Offline / at configuration.
    pub fn is_valid(&self) -> bool {
        let positive = [
            self.excite_s,
            self.fundamental_hz,
            self.fade_s,
            self.max_speed_m_per_s,
            self.max_force_n,
            self.max_voltage_v,
            self.stiffness_n_per_m,
            self.damping_n_s_per_m,
        ];
        positive
            .iter()
            .chain(self.box_half_extents_m.iter())
            .all(|v| *v > 0.0 && v.is_finite())
            && self.tare_s >= 0.0
            && self.tare_s.is_finite()
            && 2.0 * self.fade_s <= self.excite_s
    }
}

/// The excitation: x(t) = c + w(t) Σ_k a_k sin(k ω t) + b_k (cos(k ω t) − 1)
/// per axis, w the fade window, so that it starts and ends at the centre c
/// at rest. Offline-built, evaluated in the tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excitation {
    /// The box centre c, m.
    pub centre_m: [f32; 3],
    /// (a_k, b_k) per axis and harmonic, m.
    pub coefficients_m: [[[f32; 2]; HARMONICS]; 3],
    /// ω = 2π f_0, rad/s.
    pub omega_rad_per_s: f32,
    /// Fade-in/out duration, s.
    pub fade_s: f32,
    /// Duration, s.
    pub duration_s: f32,
}

/// xorshift32 (Marsaglia 2003): the seed's coefficients, the same on the
/// device and the host.
fn xorshift32(state: &mut u32) -> u32 {
    let mut x = *state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    *state = x;
    x
}

impl Excitation {
    /// The trajectory of `seed` around `centre_m` within `cfg`'s bounds
    /// (see the module documentation). Offline (at the command).
    pub fn from_seed(seed: u32, centre_m: [f32; 3], cfg: &IdentifyConfig) -> Self {
        // A zero state would stay zero.
        let mut state = seed ^ 0x9E37_79B9;
        if state == 0 {
            state = 1;
        }
        let omega = 2.0 * core::f32::consts::PI * cfg.fundamental_hz;
        let mut coefficients_m = [[[0.0f32; 2]; HARMONICS]; 3];
        let axis_speed = cfg.max_speed_m_per_s / 1.732_050_8; // √3: the vector's norm
        let fade_rate = core::f32::consts::FRAC_PI_2 / cfg.fade_s;
        for (axis, coeffs) in coefficients_m.iter_mut().enumerate() {
            let (mut position, mut speed) = (0.0f32, 0.0f32);
            for (k, c) in coeffs.iter_mut().enumerate() {
                let weight = 1.0 / (k as f32 + 1.0);
                for v in c.iter_mut() {
                    let u = (xorshift32(&mut state) >> 8) as f32 / (1u32 << 24) as f32;
                    *v = (2.0 * u - 1.0) * weight;
                }
                position += c[0].abs() + 2.0 * c[1].abs();
                speed += (k as f32 + 1.0) * omega * (c[0].abs() + c[1].abs());
            }
            // |w f| ≤ P, |d(w f)/dt| ≤ |w'| P + V with |w'| ≤ π/(2 T_fade).
            let scale =
                (cfg.box_half_extents_m[axis] / position).min(axis_speed / (fade_rate * position + speed));
            for c in coeffs.iter_mut() {
                c[0] *= scale;
                c[1] *= scale;
            }
        }
        Self {
            centre_m,
            coefficients_m,
            omega_rad_per_s: omega,
            fade_s: cfg.fade_s,
            duration_s: cfg.excite_s,
        }
    }

    /// Reference position, m, and velocity, m/s, at `t_s` into the
    /// excitation (the centre at rest outside [0, duration]). Tick.
    pub fn reference(&self, t_s: f32) -> (Vector3<f32>, Vector3<f32>) {
        let c = Vector3::from(self.centre_m);
        if !(t_s > 0.0 && t_s < self.duration_s) {
            return (c, Vector3::zeros());
        }
        // Window w = (1 − cos(π τ/T))/2 over the first and last T.
        let (w, w_dot) = if t_s < self.fade_s {
            let (s, co) = sin_cos_f32(core::f32::consts::PI * t_s / self.fade_s);
            (0.5 * (1.0 - co), 0.5 * core::f32::consts::PI / self.fade_s * s)
        } else if t_s > self.duration_s - self.fade_s {
            let tau = self.duration_s - t_s;
            let (s, co) = sin_cos_f32(core::f32::consts::PI * tau / self.fade_s);
            (0.5 * (1.0 - co), -0.5 * core::f32::consts::PI / self.fade_s * s)
        } else {
            (1.0, 0.0)
        };
        let mut f = Vector3::zeros();
        let mut f_dot = Vector3::zeros();
        for k in 0..HARMONICS {
            let kw = (k as f32 + 1.0) * self.omega_rad_per_s;
            let (s, co) = sin_cos_f32(kw * t_s);
            for axis in 0..3 {
                let [a, b] = self.coefficients_m[axis][k];
                f[axis] += a * s + b * (co - 1.0);
                f_dot[axis] += kw * (a * co - b * s);
            }
        }
        (c + f * w, f_dot * w + f * w_dot)
    }
}

/// An identification run in progress (the state's data).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentRun {
    excitation: Excitation,
    start_m: Vector3<f32>,
    approach_s: f32,
    tare_s: f32,
    tick: u32,
}

/// What one tick of the run asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentTarget {
    /// The phase of this tick.
    pub phase: IdentPhase,
    /// Reference position, m.
    pub x_m: Vector3<f32>,
    /// Reference velocity, m/s.
    pub x_dot_m_per_s: Vector3<f32>,
}

impl IdentRun {
    /// A run of `seed` starting at `start_m` towards the box centre
    /// `centre_m`. Offline (at the command).
    pub fn new(seed: u32, start_m: Vector3<f32>, centre_m: [f32; 3], cfg: &IdentifyConfig) -> Self {
        let excitation = Excitation::from_seed(seed, centre_m, cfg);
        // The cosine blend's peak speed is π d/(2 T): T for half the bound.
        let distance = (Vector3::from(centre_m) - start_m).norm();
        let approach_s = (core::f32::consts::PI * distance / cfg.max_speed_m_per_s).max(1.0);
        Self {
            excitation,
            start_m,
            approach_s,
            tare_s: cfg.tare_s,
            tick: 0,
        }
    }

    /// Ticks since the run started.
    pub fn tick(&self) -> u32 {
        self.tick
    }

    /// The excitation this run follows.
    pub fn excitation(&self) -> &Excitation {
        &self.excitation
    }

    /// The reference of the current tick and the phase; advances the tick
    /// counter. `period_s` is the control period. Tick.
    pub fn advance(&mut self, period_s: f32) -> IdentTarget {
        let t = self.tick as f32 * period_s;
        self.tick = self.tick.saturating_add(1);
        let centre = Vector3::from(self.excitation.centre_m);
        if t < self.tare_s {
            return IdentTarget {
                phase: IdentPhase::Tare,
                x_m: self.start_m,
                x_dot_m_per_s: Vector3::zeros(),
            };
        }
        let t = t - self.tare_s;
        if t < self.approach_s {
            let (s, c) = sin_cos_f32(core::f32::consts::PI * t / self.approach_s);
            let d = centre - self.start_m;
            return IdentTarget {
                phase: IdentPhase::Approach,
                x_m: self.start_m + d * (0.5 * (1.0 - c)),
                x_dot_m_per_s: d * (0.5 * core::f32::consts::PI / self.approach_s * s),
            };
        }
        let t = t - self.approach_s;
        let (x_m, x_dot_m_per_s) = self.excitation.reference(t);
        IdentTarget {
            phase: if t < self.excitation.duration_s {
                IdentPhase::Excite
            } else {
                IdentPhase::Done
            },
            x_m,
            x_dot_m_per_s,
        }
    }
}

/// The tracking force F = k (x_ref − x) + c (ẋ_ref − ẋ) limited to
/// |F| ≤ `max_force_n` (direction kept), N. Tick.
pub fn tracking_force_n(
    target: &IdentTarget,
    x_m: &Vector3<f32>,
    x_dot_m_per_s: &Vector3<f32>,
    cfg: &IdentifyConfig,
) -> Vector3<f32> {
    let f = (target.x_m - x_m) * cfg.stiffness_n_per_m
        + (target.x_dot_m_per_s - x_dot_m_per_s) * cfg.damping_n_s_per_m;
    let n = f.norm();
    if n > cfg.max_force_n {
        f * (cfg.max_force_n / n)
    } else if n.is_finite() {
        f
    } else {
        Vector3::zeros()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trajectory_stays_in_its_box_and_under_its_speed() {
        let cfg = IdentifyConfig::default();
        let centre = [0.0, 0.0, 0.091];
        for seed in 0..20u32 {
            let e = Excitation::from_seed(seed, centre, &cfg);
            let (mut peak_speed, mut peak_offset) = (0.0f32, [0.0f32; 3]);
            let dt = 1e-3;
            let mut prev = e.reference(0.0).0;
            for k in 0..=(cfg.excite_s / dt) as u32 {
                let (x, v) = e.reference(k as f32 * dt);
                peak_speed = peak_speed.max(v.norm());
                for a in 0..3 {
                    peak_offset[a] = peak_offset[a].max((x[a] - centre[a]).abs());
                }
                // The velocity is the derivative of the position.
                if k > 0 {
                    let fd = (x - prev) / dt;
                    assert!((fd - v).norm() < 2e-3 + 0.01 * v.norm(), "seed {seed} t {k}");
                }
                prev = x;
            }
            assert!(peak_speed <= cfg.max_speed_m_per_s * 1.0001, "{peak_speed}");
            for a in 0..3 {
                assert!(
                    peak_offset[a] <= cfg.box_half_extents_m[a] * 1.0001,
                    "{peak_offset:?}"
                );
            }
            // Not a trivial trajectory: it uses a good part of the box or the speed.
            assert!(peak_speed > 0.3 * cfg.max_speed_m_per_s || peak_offset[0] > 0.01);
            // Starts and ends at the centre at rest.
            assert_eq!(e.reference(0.0), (Vector3::from(centre), Vector3::zeros()));
            let (x, v) = e.reference(cfg.excite_s - 1e-4);
            assert!((x - Vector3::from(centre)).norm() < 1e-6 && v.norm() < 1e-3);
        }
        // Seeds differ.
        assert_ne!(
            Excitation::from_seed(1, centre, &cfg).coefficients_m,
            Excitation::from_seed(2, centre, &cfg).coefficients_m
        );
    }

    #[test]
    fn phases_follow_in_order_and_the_force_is_bounded() {
        let cfg = IdentifyConfig::default();
        let start = Vector3::new(0.0, 0.0, 0.06);
        let mut run = IdentRun::new(7, start, [0.0, 0.0, 0.091], &cfg);
        let mut phases = [0u32; 4];
        let mut last = IdentPhase::Tare;
        loop {
            let t = run.advance(1e-3);
            assert!(t.phase as u8 >= last as u8);
            last = t.phase;
            phases[t.phase as usize] += 1;
            let f = tracking_force_n(
                &t,
                &Vector3::new(0.05, -0.05, 0.02),
                &Vector3::new(1.0, 0.0, 0.0),
                &cfg,
            );
            assert!(f.norm() <= cfg.max_force_n * 1.0001);
            if t.phase == IdentPhase::Done {
                break;
            }
        }
        assert_eq!(phases[0], 500);
        assert!(phases[1] >= 1000);
        assert!((19_999..=20_001).contains(&phases[2]), "{phases:?}");
        assert!(tracking_force_n(
            &run.advance(1e-3),
            &Vector3::new(f32::NAN, 0.0, 0.0),
            &Vector3::zeros(),
            &cfg
        )
        .iter()
        .all(|v| *v == 0.0));
    }
}

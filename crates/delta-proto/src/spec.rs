//! [`DeviceSpec`]: the device's electrical interface, described once and
//! shared by the controller (which turns counts into SI units and volts
//! into duty) and the plant simulator (which turns SI units into counts and
//! duty into volts), so the two cannot disagree.

use delta_core::cast::Cast;
use delta_core::motor::MotorParams;
use delta_core::validate::{self, Invalid, Requirement};
use delta_core::{real, Real};

/// Everything the firmware and the simulator must agree on: encoders,
/// gearbox and motors, force ADC, PWM, supply, mechanical stops, home.
///
/// TOML: the `[device]` table holds every field but `motor`, which is the
/// `[motor]` table (serde skips it here).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
#[serde(bound(
    deserialize = "T: Real + serde::Deserialize<'de>",
    serialize = "T: Real + serde::Serialize"
))]
pub struct DeviceSpec<T: Real> {
    /// Motor + gearbox: the gear ratio n (encoder counts → joint angle, torque
    /// and friction reflection) and the supply voltage (duty → volts) among
    /// them (Table 3: Pittman GM8724S008, 6.3:1, 12 V).
    #[serde(skip)]
    pub motor: MotorParams<T>,
    /// Encoder counts per MOTOR revolution: 512 lines × 4 (quadrature) =
    /// 2048 (section 8; the encoder sits before the gearbox).
    pub encoder_counts_per_motor_rev: u32,
    /// Force sensor scale, N per ADC count (0.01: a 12-bit ADC over about
    /// ±20 N; our choice, the dissertation gives none).
    pub force_n_per_count: T,
    /// ADC reading at zero force (tare) of the X, Y, Z channels, counts (0).
    pub force_zero_counts: [i16; 3],
    /// Largest |reading| of a force channel, counts: the ADC saturates
    /// there (32767, the range of the frame's `i16`).
    pub force_saturation_counts: i16,
    /// Full scale of a signed duty: ±this = ±100 % of the supply (10000).
    pub duty_full_scale: i16,
    /// Lower mechanical stop of every actuated joint, rad (0: the lower link
    /// straight up along +Z).
    pub lower_stop_rad: T,
    /// Upper mechanical stop, rad (1.45 rad, 83°: the link nearly
    /// horizontal, where the platform rests with the motors off; homing
    /// references the encoders there).
    pub upper_stop_rad: T,
    /// Home position of the platform, m ((0, 0, 0.091): the rest position of
    /// chapter 7).
    pub home_m: [T; 3],
}

impl<T: Real> Default for DeviceSpec<T> {
    fn default() -> Self {
        Self {
            motor: MotorParams::default(),
            encoder_counts_per_motor_rev: 2048,
            force_n_per_count: real(0.01),
            force_zero_counts: [0; 3],
            force_saturation_counts: i16::MAX,
            duty_full_scale: 10_000,
            lower_stop_rad: T::zero(),
            upper_stop_rad: real(1.45),
            home_m: [T::zero(), T::zero(), real(0.091)],
        }
    }
}

/// Why a [`DeviceSpec`] was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum SpecError {
    /// A field of the spec (or of its motor) is out of range; named.
    Invalid(Invalid),
}

impl core::fmt::Display for SpecError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Invalid(e) => write!(f, "device spec: {e}"),
        }
    }
}

impl core::error::Error for SpecError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Invalid(e) => Some(e),
        }
    }
}

impl From<Invalid> for SpecError {
    fn from(e: Invalid) -> Self {
        Self::Invalid(e)
    }
}

fn at_least_one(field: &'static str, ok: bool) -> Result<(), Invalid> {
    if ok {
        Ok(())
    } else {
        Err(Invalid::new(field, Requirement::Positive))
    }
}

impl<T: Real> DeviceSpec<T> {
    /// Checks every field. Offline / at start-up.
    pub fn validate(&self) -> Result<(), SpecError> {
        self.motor.validate()?;
        at_least_one(
            "encoder_counts_per_motor_rev",
            self.encoder_counts_per_motor_rev > 0,
        )?;
        validate::positive("force_n_per_count", self.force_n_per_count)?;
        at_least_one("force_saturation_counts", self.force_saturation_counts > 0)?;
        at_least_one("duty_full_scale", self.duty_full_scale > 0)?;
        validate::finite("lower_stop_rad", self.lower_stop_rad)?;
        validate::finite("upper_stop_rad", self.upper_stop_rad)?;
        if !(self.lower_stop_rad < self.upper_stop_rad) {
            return Err(Invalid::new("upper_stop_rad", Requirement::InRange).into());
        }
        for v in self.home_m {
            validate::finite("home_m", v)?;
        }
        Ok(())
    }

    /// Joint angle per encoder count, rad: 2π/(counts per motor rev · n).
    /// Computed in `T` only. Control tick.
    pub fn rad_per_count(&self) -> T {
        T::two_pi() / (from_u32::<T>(self.encoder_counts_per_motor_rev) * self.motor.gear_ratio)
    }

    /// Encoder counts per joint radian: counts per motor rev · n / 2π.
    pub fn counts_per_rad(&self) -> T {
        from_u32::<T>(self.encoder_counts_per_motor_rev) * self.motor.gear_ratio / T::two_pi()
    }

    /// The force of ADC reading `counts` on one channel with tare
    /// `zero_counts`, N: (counts − zero) · N per count. Computed in `T`
    /// only (no `f64` on a single-precision FPU). Control tick.
    pub fn force_n(&self, counts: i16, zero_counts: i16) -> T {
        from_i32::<T>(i32::from(counts) - i32::from(zero_counts)) * self.force_n_per_count
    }

    /// The signed duty of voltage `voltage_v`: round(U/supply · full scale)
    /// (half away from zero), clamped to ±full scale; NaN gives 0. Computed
    /// in `T` only (no `f64` on a single-precision FPU), no panic path.
    /// Control tick.
    ///
    /// ```
    /// use delta_proto::DeviceSpec;
    /// let spec = DeviceSpec::<f32>::default(); // 12 V, ±10000
    /// assert_eq!(spec.voltage_to_duty(-6.0), -5000);
    /// assert_eq!(spec.voltage_to_duty(0.0006), 1); // 0.5 rounds away from 0
    /// assert_eq!(spec.voltage_to_duty(1.0e9), 10000);
    /// assert_eq!(spec.voltage_to_duty(f32::NAN), 0);
    /// ```
    pub fn voltage_to_duty(&self, voltage_v: T) -> i16 {
        let full = from_i32::<T>(i32::from(self.duty_full_scale));
        let scaled = voltage_v / self.motor.supply_v * full;
        let half = real::<T>(0.5);
        let rounded = if scaled >= T::zero() {
            scaled + half
        } else if scaled < T::zero() {
            scaled - half
        } else {
            // NaN (neither comparison holds).
            return 0;
        };
        // `as` truncates, saturates, NaN → 0 (in T's precision: no f64 on
        // the MCU); max/min, not `clamp` (no panic path).
        let full_counts = i32::from(self.duty_full_scale);
        let r = rounded.truncate_i32().max(-full_counts).min(full_counts);
        // |r| ≤ full scale ≤ i16::MAX.
        r as i16
    }

    /// The voltage of a signed duty (clamped to ±full scale), V.
    pub fn duty_to_voltage(&self, duty: i16) -> T {
        let full = self.duty_full_scale;
        from_i32::<T>(i32::from(duty.max(-full).min(full))) / from_i32::<T>(i32::from(full))
            * self.motor.supply_v
    }

    /// The same spec with scalar `U`. Offline.
    pub fn cast<U: Real>(&self) -> DeviceSpec<U>
    where
        T: Cast<U, Output = U>,
    {
        DeviceSpec {
            motor: self.motor.cast(),
            encoder_counts_per_motor_rev: self.encoder_counts_per_motor_rev,
            force_n_per_count: self.force_n_per_count.cast_to(),
            force_zero_counts: self.force_zero_counts,
            force_saturation_counts: self.force_saturation_counts,
            duty_full_scale: self.duty_full_scale,
            lower_stop_rad: self.lower_stop_rad.cast_to(),
            upper_stop_rad: self.upper_stop_rad.cast_to(),
            home_m: self.home_m.cast_to(),
        }
    }
}

/// An integer as the scalar, converted directly (an `i32 → f32`
/// conversion on the device: exact for |n| < 2²⁴; never `f64`).
fn from_i32<T: Real>(n: i32) -> T {
    T::from_i32(n).unwrap_or_else(T::zero)
}

/// [`from_i32`] for an unsigned count.
fn from_u32<T: Real>(n: u32) -> T {
    T::from_u32(n).unwrap_or_else(T::zero)
}

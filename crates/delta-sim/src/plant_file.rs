//! The simulated device when it is not the nominal model: a plant file
//! (the tables of a `host-sim --params` file that describe the plant:
//! `[geometry]`, `[inertia]`, `[world]`, `[motor]`, `[device]`, `[sensor]`,
//! `[[legs]]`, `[as_built]`; a key left out takes the default) or a device
//! drawn from the documented build tolerances ([`Tolerances`], `as-built:SEED`).
//! See `docs/as-built.md`.
//!
//! Below the host API: `delta_api::Device::open("sim")` (and `libdhd`) read
//! the plant from the environment variable [`PLANT_ENV`]
//! (`DELTA_HAPTICS_PLANT=FILE.toml` or `DELTA_HAPTICS_PLANT=as-built:SEED`,
//! [`plant_from_env`]); `host-sim --plant FILE --as-built SEED` reads the
//! same tables over its `--params` file and draws with the same
//! [`PlantParams::draw_as_built`].

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use delta_core::dynamics::{DeltaModel, DynamicsError, Inertia, GRAVITY_M_S2};
use delta_core::legs::{self, LegParams};
use delta_core::motor::MotorParams;
use delta_core::sensor::SensorParams;
use delta_core::validate::Invalid;
use delta_core::{Geometry, LEGS};
use delta_proto::{DeviceSpec, SpecError};
use serde::Deserialize;

use crate::{AsBuilt, SimConfig, Tolerances, WindingHeating};

/// The environment variable the host API reads the simulated plant from:
/// `FILE.toml` (a plant file) or `as-built:SEED` (device `SEED` drawn from
/// the build tolerances around the nominal model); unset or empty: the
/// nominal plant.
pub const PLANT_ENV: &str = "DELTA_HAPTICS_PLANT";

/// `[world]`: the environment the device sits in.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct World {
    /// Gravitational acceleration along −Z, m/s² (the dissertation uses 9.8).
    pub gravity_m_per_s2: f64,
}

impl Default for World {
    fn default() -> Self {
        Self {
            gravity_m_per_s2: GRAVITY_M_S2,
        }
    }
}

/// `[as_built]`: what a plant has that the nominal model lacks (the
/// per-leg motors, backlash and stop offsets are in `[[legs]]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AsBuiltTable {
    /// Winding heating (R rises with the I²R losses through the I²t
    /// network, [`WindingHeating`] defaults); false: R constant.
    pub winding_heating: bool,
    /// Force-sensor gain per axis (1).
    pub force_gain: [f64; 3],
    /// Force-sensor offset per axis after the tare, N (0).
    pub force_offset_n: [f64; 3],
}

impl Default for AsBuiltTable {
    fn default() -> Self {
        Self {
            winding_heating: false,
            force_gain: [1.0; 3],
            force_offset_n: [0.0; 3],
        }
    }
}

/// The plant's tables of a parameter file; every table and key is
/// optional (the dissertation's defaults), an unknown key is an error that
/// names it. `[control]` and `[design]` (the controller's and `host-sim
/// design`'s tables of the same files) are accepted and ignored: they do
/// not describe the plant.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantParams {
    /// `[geometry]`: base_side_m, platform_side_m, lower_arm_m, rod_m, rod_spacing_m.
    #[serde(default)]
    pub geometry: Geometry<f64>,
    /// `[inertia]`: masses, centres of mass and inertias (Table 3).
    #[serde(default)]
    pub inertia: Inertia<f64>,
    /// `[world]`: gravity_m_per_s2.
    #[serde(default)]
    pub world: World,
    /// `[motor]`: the DC motors and gearboxes (Table 3).
    #[serde(default)]
    pub motor: MotorParams<f64>,
    /// `[device]`: encoder counts, force ADC, duty full scale, stops, home
    /// (its motor is `[motor]`).
    #[serde(default)]
    pub device: DeviceSpec<f64>,
    /// `[sensor]`: the force sensor's mechanics and noise.
    #[serde(default)]
    pub sensor: SensorParams<f64>,
    /// `[[legs]]`: none, or three tables in leg order (a key left out takes
    /// the shared value); [`PlantParams::checked`] writes their lengths and
    /// masses into `geometry` and `inertia`.
    #[serde(default)]
    pub legs: Vec<LegParams<f64>>,
    /// `[as_built]`: winding_heating, force_gain, force_offset_n.
    #[serde(default)]
    pub as_built: AsBuiltTable,
    /// `[control]`: the controller's table; the plant ignores it.
    #[serde(default)]
    pub control: Option<toml::Table>,
    /// `[design]`: `host-sim design`'s table; the plant ignores it.
    #[serde(default)]
    pub design: Option<toml::Table>,
}

/// What is wrong with a plant's values.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum PlantInvalid {
    /// `[[legs]]` must be absent or three tables.
    LegCount {
        /// Tables given.
        tables: usize,
    },
    /// A `[[legs]]` table has an invalid value.
    Leg {
        /// The table, 1-based.
        table: usize,
        /// The key and its requirement.
        source: Invalid,
    },
    /// The geometry or the mass model is invalid.
    Model(DynamicsError),
    /// A `[motor]` value is invalid.
    Motor(Invalid),
    /// The device spec (`[device]` with `[motor]`) is invalid.
    Spec(SpecError),
}

impl fmt::Display for PlantInvalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::LegCount { tables } => write!(
                f,
                "[[legs]]: give none or exactly {LEGS} tables (one per leg, in leg order), got {tables}"
            ),
            Self::Leg { table, source } => write!(f, "[[legs]] table {table}: {source}"),
            Self::Model(e) => e.fmt(f),
            Self::Motor(e) => write!(f, "motor: {e}"),
            Self::Spec(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for PlantInvalid {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Leg { source, .. } => Some(source),
            Self::Model(e) => Some(e),
            Self::Motor(e) => Some(e),
            Self::Spec(e) => Some(e),
            Self::LegCount { .. } => None,
        }
    }
}

/// Why a plant could not be loaded. The message is one line that names
/// the file (or the variable) and the key.
#[derive(Debug)]
#[non_exhaustive]
pub enum PlantFileError {
    /// The value of [`PLANT_ENV`] is neither `FILE.toml` nor `as-built:SEED`.
    Source {
        /// The value given.
        value: String,
    },
    /// [`PLANT_ENV`] is not valid Unicode.
    NotUnicode,
    /// The file could not be read.
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// The file is not TOML of the plant's schema (unknown key, wrong type).
    Parse {
        /// The file.
        path: PathBuf,
        /// The line of the error, when toml gives one.
        line: Option<usize>,
        /// toml's error.
        source: Box<toml::de::Error>,
    },
    /// A value is out of range.
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        source: PlantInvalid,
    },
}

impl fmt::Display for PlantFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Source { value } => write!(
                f,
                "{PLANT_ENV}='{value}': expected FILE.toml (a plant file) or as-built:SEED (SEED a non-negative integer)"
            ),
            Self::NotUnicode => write!(f, "{PLANT_ENV} is not valid Unicode"),
            Self::Io { path, source } => write!(f, "plant file {}: {source}", path.display()),
            Self::Parse { path, line, source } => {
                write!(f, "plant file {}: {}", path.display(), source.message().trim())?;
                match line {
                    Some(l) => write!(f, " (line {l})"),
                    None => Ok(()),
                }
            }
            Self::Invalid { path, source } => write!(f, "plant file {}: {source}", path.display()),
        }
    }
}

impl std::error::Error for PlantFileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::Parse { source, .. } => Some(source.as_ref()),
            Self::Invalid { source, .. } => Some(source),
            Self::Source { .. } | Self::NotUnicode => None,
        }
    }
}

impl PlantParams {
    /// Checks the `[[legs]]` tables (none or three, each valid), writes
    /// their lengths and masses into `geometry` and `inertia`, and checks
    /// the geometry, the mass model, the motor and the device spec.
    pub fn checked(mut self) -> Result<Self, PlantInvalid> {
        if !(self.legs.is_empty() || self.legs.len() == LEGS) {
            return Err(PlantInvalid::LegCount {
                tables: self.legs.len(),
            });
        }
        for (i, leg) in self.legs.iter().enumerate() {
            leg.validate()
                .map_err(|source| PlantInvalid::Leg { table: i + 1, source })?;
        }
        let legs = self.leg_params();
        self.set_leg_params(legs);
        self.model().validate().map_err(PlantInvalid::Model)?;
        self.motor.validate().map_err(PlantInvalid::Motor)?;
        self.device_spec().validate().map_err(PlantInvalid::Spec)?;
        Ok(self)
    }

    /// Parses the plant file `path`'s text `text` and checks it
    /// ([`PlantParams::checked`]).
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, PlantFileError> {
        let parsed: Self = toml::from_str(text).map_err(|source| PlantFileError::Parse {
            path: path.to_path_buf(),
            line: source
                .span()
                .map(|span| 1 + text[..span.start.min(text.len())].matches('\n').count()),
            source: Box::new(source),
        })?;
        parsed.checked().map_err(|source| PlantFileError::Invalid {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads and checks the plant file `path`.
    pub fn read(path: &Path) -> Result<Self, PlantFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| PlantFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// The three legs' overrides (all empty without `[[legs]]`).
    pub fn leg_params(&self) -> [LegParams<f64>; LEGS] {
        match self.legs.as_slice() {
            [a, b, c] => [*a, *b, *c],
            _ => [LegParams::default(); LEGS],
        }
    }

    /// Replaces the `[[legs]]` overrides (three tables) and writes their
    /// lengths and masses into `geometry` and `inertia`, as a file would.
    pub fn set_leg_params(&mut self, legs: [LegParams<f64>; LEGS]) {
        self.legs = legs.to_vec();
        let mut model = self.model();
        legs::apply_to_model(&legs, &mut model);
        self.geometry = model.geometry;
        self.inertia = model.inertia;
    }

    /// The device spec: `[device]` with the `[motor]` table.
    pub fn device_spec(&self) -> DeviceSpec<f64> {
        DeviceSpec {
            motor: self.motor,
            ..self.device
        }
    }

    /// The mechanism's dynamic model (section 4).
    pub fn model(&self) -> DeltaModel<f64> {
        DeltaModel {
            geometry: self.geometry,
            inertia: self.inertia,
            gravity_m_per_s2: self.world.gravity_m_per_s2,
        }
    }

    /// The plant physics the nominal model lacks: `[[legs]]` (motors,
    /// backlash, stops) and `[as_built]`.
    pub fn as_built(&self) -> AsBuilt {
        let t = &self.as_built;
        AsBuilt {
            legs: self.leg_params(),
            heating: t.winding_heating.then(WindingHeating::default),
            force_gain: t.force_gain,
            force_offset_n: t.force_offset_n,
        }
    }

    /// The simulator of this device (its spec, mechanism, sensor and
    /// as-built physics) at `rate_hz` with noise seed `seed`. Without
    /// `[[legs]]` or `[as_built]` this is the nominal simulator.
    pub fn sim_config(&self, rate_hz: f64, seed: u64) -> SimConfig {
        SimConfig {
            control_rate_hz: rate_hz,
            seed,
            as_built: self.as_built(),
            ..SimConfig::from_spec(self.device_spec(), self.model(), self.sensor)
        }
    }

    /// Device `seed` drawn from the default [`Tolerances`] around this one:
    /// per-leg lengths, masses, motors, friction, backlash and stops, the
    /// platform mass, winding heating on, force-sensor gain and offset.
    pub fn draw_as_built(&self, seed: u64) -> Self {
        let d = Tolerances::default().draw(seed, &self.model(), &self.motor);
        let mut p = self.clone();
        p.inertia.platform_mass_kg = d.model.inertia.platform_mass_kg;
        p.set_leg_params(d.as_built.legs);
        p.as_built = AsBuiltTable {
            winding_heating: true,
            force_gain: d.as_built.force_gain,
            force_offset_n: d.as_built.force_offset_n,
        };
        p
    }
}

/// Where a plant comes from: the value of [`PLANT_ENV`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PlantSource {
    /// `FILE.toml`: a plant file.
    File(PathBuf),
    /// `as-built:SEED`: device `SEED` drawn around the nominal model.
    AsBuilt(u64),
}

impl FromStr for PlantSource {
    type Err = PlantFileError;

    fn from_str(value: &str) -> Result<Self, Self::Err> {
        let bad = || PlantFileError::Source {
            value: value.to_owned(),
        };
        match value.strip_prefix("as-built:") {
            Some(seed) => seed.trim().parse().map(Self::AsBuilt).map_err(|_| bad()),
            None if value.trim().is_empty() => Err(bad()),
            None => Ok(Self::File(PathBuf::from(value))),
        }
    }
}

impl PlantSource {
    /// The plant: the file read and checked, or the drawn device.
    pub fn load(&self) -> Result<PlantParams, PlantFileError> {
        match self {
            Self::File(path) => PlantParams::read(path),
            Self::AsBuilt(seed) => Ok(PlantParams::default().draw_as_built(*seed)),
        }
    }
}

/// The plant [`PLANT_ENV`] names (`None`: unset or empty, the nominal
/// plant). Offline: reads the file.
pub fn plant_from_env() -> Result<Option<PlantParams>, PlantFileError> {
    match std::env::var(PLANT_ENV) {
        Err(std::env::VarError::NotPresent) => Ok(None),
        Err(std::env::VarError::NotUnicode(_)) => Err(PlantFileError::NotUnicode),
        Ok(v) if v.is_empty() => Ok(None),
        Ok(v) => v.parse::<PlantSource>()?.load().map(Some),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<PlantParams, PlantFileError> {
        PlantParams::from_toml(text, Path::new("plant.toml"))
    }

    #[test]
    fn an_empty_file_is_the_nominal_simulator() {
        let p = parse("").unwrap();
        assert!(p.as_built().is_nominal());
        assert_eq!(
            p.sim_config(1000.0, 1),
            SimConfig {
                seed: 1,
                ..SimConfig::default()
            }
        );
    }

    #[test]
    fn legs_and_as_built_tables_reach_the_simulator() {
        let p = parse(
            "[motor]\nresistance_ohm = 5.0\n[[legs]]\nlower_arm_m = 0.064\n[[legs]]\n[[legs]]\nbacklash_rad = 0.001\n[as_built]\nforce_gain = [1.05, 1.0, 1.0]\n[control]\ngravity_compensation = false\n",
        )
        .unwrap();
        assert_eq!(p.motor.resistance_ohm, 5.0);
        assert_eq!(p.model().geometry.lower_arm_of(0), 0.064);
        let cfg = p.sim_config(1000.0, 1);
        assert_eq!(cfg.as_built.legs[2].backlash_rad, Some(0.001));
        assert_eq!(cfg.as_built.force_gain, [1.05, 1.0, 1.0]);
        assert!(cfg.as_built.heating.is_none());
    }

    #[test]
    fn errors_name_the_file_the_key_and_the_line() {
        let e = parse("[[legs]]\n[[legs]]\n[[legs]]\nrod = 0.1\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("plant.toml") && e.contains("rod") && e.contains("line 4"),
            "{e}"
        );
        assert!(!e.contains('\n'), "one line: {e}");
        // A wrong type: toml names the line (the key's).
        let e = parse("[as_built]\nforce_gain = 1.0\n").unwrap_err().to_string();
        assert!(e.contains("array of length 3") && e.contains("line 2"), "{e}");
        let e = parse("[[legs]]\nrod_m = 0.09\n").unwrap_err().to_string();
        assert!(e.contains("exactly 3"), "{e}");
        let e = parse("[[legs]]\n[[legs]]\nrod_m = -0.09\n[[legs]]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("table 2") && e.contains("rod_m"), "{e}");
        let e = parse("[motor]\nresistance_ohm = 0.0\n").unwrap_err().to_string();
        assert!(e.contains("resistance_ohm"), "{e}");
        let e = PlantParams::read(Path::new("/no/such/plant.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/no/such/plant.toml"), "{e}");
    }

    #[test]
    fn sources_parse() {
        assert_eq!(
            "as-built:7".parse::<PlantSource>().unwrap(),
            PlantSource::AsBuilt(7)
        );
        assert_eq!(
            "dev.toml".parse::<PlantSource>().unwrap(),
            PlantSource::File("dev.toml".into())
        );
        for bad in ["as-built:", "as-built:x", "as-built:-1", " "] {
            let e = bad.parse::<PlantSource>().unwrap_err().to_string();
            assert!(e.contains(PLANT_ENV) && e.contains("as-built:SEED"), "{bad}: {e}");
        }
    }

    #[test]
    fn as_built_devices_repeat_and_differ() {
        let nominal = PlantParams::default();
        let a = PlantSource::AsBuilt(3).load().unwrap();
        assert_eq!(a, nominal.draw_as_built(3));
        assert_ne!(
            a.sim_config(1000.0, 1),
            nominal.draw_as_built(4).sim_config(1000.0, 1)
        );
        assert!(a.as_built.winding_heating);
        assert!(!a.model().geometry.is_symmetric());
    }
}

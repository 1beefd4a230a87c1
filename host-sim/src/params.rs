//! Parameter files (`--params FILE.toml`): every table and key is optional,
//! missing values take the dissertation's defaults, unknown keys are an error
//! that names the key.

use std::path::Path;

use delta_core::control::ControlParams;
use delta_core::dynamics::{DeltaModel, Inertia};
use delta_core::legs::LegParams;
use delta_core::motor::MotorParams;
use delta_core::sensor::SensorParams;
use delta_core::{Geometry, LEGS};
use delta_proto::DeviceSpec;
use delta_research::design::DesignConfig;
pub use delta_sim::plant_file::{AsBuiltTable, World};
use delta_sim::PlantParams;
use serde::Deserialize;

use crate::error::HostError;

/// Everything a `--params` file may override.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// `[geometry]`: base_side_m, platform_side_m, lower_arm_m, rod_m, rod_spacing_m.
    #[serde(default)]
    pub geometry: Geometry<f64>,
    /// `[inertia]`: masses, centres of mass and inertias (Table 3), plus
    /// platform_mass_kg and actuator_inertia_kgm2.
    #[serde(default)]
    pub inertia: Inertia<f64>,
    /// `[world]`: gravity_m_per_s2.
    #[serde(default)]
    pub world: World,
    /// `[motor]`: the DC motors and gearboxes (Table 3), for the plant and
    /// the controller (`delta_core::motor::MotorParams`; part of the device
    /// spec).
    #[serde(default)]
    pub motor: MotorParams<f64>,
    /// `[device]`: the device's electrical interface shared by the plant
    /// and the controller (`delta_proto::DeviceSpec`: encoder counts, force
    /// ADC scale/tare/saturation, duty full scale, stops, home; its motor
    /// is `[motor]`).
    #[serde(default)]
    pub device: DeviceSpec<f64>,
    /// `[sensor]`: the force sensor's mechanics and noise in the simulated
    /// plant (`delta_core::sensor::SensorParams`).
    #[serde(default)]
    pub sensor: SensorParams<f64>,
    /// `[control]`: gains, compensators, walls and virtual environment of the
    /// control laws (`delta_core::control::ControlParams`), in the
    /// controller's own f32.
    #[serde(default)]
    pub control: ControlParams<f32>,
    /// `[design]`: bounds, constraints and haptic parameters of `host-sim
    /// design` (`delta_research::design::DesignConfig`).
    #[serde(default)]
    pub design: DesignConfig,
    /// `[[legs]]`: none, or three tables in leg order, each with any of
    /// lower_arm_m, rod_m, lower_link_mass_kg, rod_mass_kg,
    /// torque_constant_nm_per_a, back_emf_v_s_per_rad, resistance_ohm,
    /// dry_friction_nm, viscous_friction_nm_s_per_rad, backlash_rad,
    /// stop_offset_rad (`delta_core::legs::LegParams`; a key left out takes
    /// the shared value). [`Params::from_toml`] writes the lengths and masses
    /// into `geometry` and `inertia`; see [`Params::leg_params`].
    #[serde(default)]
    pub legs: Vec<LegParams<f64>>,
    /// `[as_built]`: the plant's physics a nominal model lacks
    /// (winding_heating, force_gain, force_offset_n; see
    /// [`AsBuiltTable`]). Read by the simulated plant only; the
    /// controller ignores it.
    #[serde(default)]
    pub as_built: AsBuiltTable,
    /// The simulated device when it is not this model (`--plant FILE`,
    /// `--as-built SEED`, [`crate::as_built::load_plant`]); `None`: the
    /// plant is the controller's model. Not a file key.
    #[serde(skip)]
    pub plant: Option<Box<Params>>,
}

impl Params {
    /// Parses TOML text and validates the values; the error names the key
    /// (and the line).
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let mut p: Params = toml::from_str(text).map_err(|e| {
            // toml's message spans several lines (with a source excerpt); keep it on one.
            let msg = e.message().trim().to_string();
            match e.span() {
                Some(span) => {
                    // 1 + the newlines before the span (a key at a line's start is on that line).
                    let line = 1 + text[..span.start.min(text.len())].matches('\n').count();
                    format!("{msg} (line {line})")
                }
                None => msg,
            }
        })?;
        let plant = p.plant_params().checked().map_err(|e| e.to_string())?;
        p.geometry = plant.geometry;
        p.inertia = plant.inertia;
        p.control.validate().map_err(|e| e.to_string())?;
        p.design
            .validate(p.geometry.rod_spacing_m)
            .map_err(|e| e.to_string())?;
        Ok(p)
    }

    /// The plant's tables of these parameters (`delta_sim`'s schema of a
    /// plant file: everything but `[control]` and `[design]`).
    pub fn plant_params(&self) -> PlantParams {
        PlantParams {
            geometry: self.geometry,
            inertia: self.inertia,
            world: self.world,
            motor: self.motor,
            device: self.device,
            sensor: self.sensor,
            legs: self.legs.clone(),
            as_built: self.as_built,
            ..PlantParams::default()
        }
    }

    /// Replaces the plant's tables by `plant`'s (keeps `[control]`,
    /// `[design]` and [`Params::plant`]).
    pub fn set_plant_params(&mut self, plant: PlantParams) {
        self.geometry = plant.geometry;
        self.inertia = plant.inertia;
        self.world = plant.world;
        self.motor = plant.motor;
        self.device = plant.device;
        self.sensor = plant.sensor;
        self.legs = plant.legs;
        self.as_built = plant.as_built;
    }

    /// The three legs' overrides (all empty without `[[legs]]`).
    pub fn leg_params(&self) -> [LegParams<f64>; LEGS] {
        self.plant_params().leg_params()
    }

    /// Replaces the `[[legs]]` overrides (three tables) and writes their
    /// lengths and masses into `geometry` and `inertia`, as a file would.
    pub fn set_leg_params(&mut self, legs: [LegParams<f64>; LEGS]) {
        let mut plant = self.plant_params();
        plant.set_leg_params(legs);
        self.set_plant_params(plant);
    }

    /// The device spec: `[device]` with the `[motor]` table.
    pub fn device_spec(&self) -> DeviceSpec<f64> {
        DeviceSpec {
            motor: self.motor,
            ..self.device
        }
    }

    /// The mechanism's dynamic model (section 4) from these parameters.
    pub fn model(&self) -> DeltaModel<f64> {
        DeltaModel {
            geometry: self.geometry,
            inertia: self.inertia,
            gravity_m_per_s2: self.world.gravity_m_per_s2,
        }
    }

    /// Loads `path`, or the defaults when `path` is `None`.
    pub fn load(path: Option<&Path>) -> Result<Self, HostError> {
        match path {
            None => Ok(Self::default()),
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| HostError::io(p, e))?;
                Self::from_toml(&text).map_err(|reason| HostError::Params {
                    path: p.to_path_buf(),
                    reason,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_gives_defaults() {
        let p = Params::from_toml("").unwrap();
        assert_eq!(p.geometry, Geometry::default());
    }

    #[test]
    fn partial_geometry_overrides_only_named_keys() {
        let p = Params::from_toml("[geometry]\nrod_m = 0.09\n").unwrap();
        assert_eq!(p.geometry.rod_m, 0.09);
        assert_eq!(p.geometry.lower_arm_m, 0.063);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Params::from_toml("[geometry]\nrod_length = 0.09\n").unwrap_err();
        assert!(e.contains("rod_length"), "{e}");
        let e = Params::from_toml("[geometri]\n").unwrap_err();
        assert!(e.contains("geometri"), "{e}");
    }

    #[test]
    fn inertia_and_world_keys() {
        let p = Params::from_toml(
            "[inertia]\nplatform_mass_kg = 0.1\nactuator_inertia_kgm2 = 0.0\n[world]\ngravity_m_per_s2 = 9.81\n",
        )
        .unwrap();
        assert_eq!(p.model().inertia.platform_mass_kg, 0.1);
        assert_eq!(p.model().gravity_m_per_s2, 9.81);
        assert!(Params::from_toml("[inertia]\nplatform_mass = 0.1\n")
            .unwrap_err()
            .contains("platform_mass"));
        assert!(Params::from_toml("[inertia]\nplatform_mass_kg = -0.1\n")
            .unwrap_err()
            .contains("platform_mass_kg"));
    }

    #[test]
    fn motor_sensor_and_control_tables() {
        let p = Params::from_toml(
            "[motor]\nsupply_v = 24.0\n[sensor]\nmass_kg = 0.03\n[control]\ngravity_compensation = false\n[device]\nforce_n_per_count = 0.02\nhome_m = [0.0, 0.0, 0.09]\n",
        )
        .unwrap();
        assert_eq!(p.motor.supply_v, 24.0);
        assert_eq!(p.sensor.mass_kg, 0.03);
        assert_eq!(p.device_spec().force_n_per_count, 0.02);
        assert_eq!(p.device_spec().motor.supply_v, 24.0);
        assert_eq!(p.device_spec().home_m, [0.0, 0.0, 0.09]);
        assert!(Params::from_toml("[sensor]\nresolution_n = 0.02\n")
            .unwrap_err()
            .contains("resolution_n"));
        assert!(Params::from_toml("[device]\nforce_n_per_count = 0.0\n")
            .unwrap_err()
            .contains("force_n_per_count"));
        assert!(Params::from_toml("[device]\nupper_stop_rad = -1.0\n")
            .unwrap_err()
            .contains("upper_stop_rad"));
        assert!(!p.control.gravity_compensation);
        assert!(Params::from_toml("[control]\nno_such_gain = 1.0\n")
            .unwrap_err()
            .contains("no_such_gain"));
        assert!(Params::from_toml("[motor]\nresistance_ohm = 0.0\n")
            .unwrap_err()
            .contains("resistance_ohm"));
    }

    #[test]
    fn design_table() {
        let p = Params::from_toml("[design]\nmax_arm_sum_m = 0.16\nmin_force_n = 1.0\n").unwrap();
        assert_eq!(p.design.max_arm_sum_m, 0.16);
        assert_eq!(p.design.min_force_n, Some(1.0));
        assert_eq!(p.design.rod_bounds_m, [0.04, 0.12]);
        assert!(Params::from_toml("[design]\nmax_arm_sum = 0.16\n")
            .unwrap_err()
            .contains("max_arm_sum"));
        assert!(Params::from_toml("[design]\nrod_bounds_m = [0.1, 0.05]\n")
            .unwrap_err()
            .contains("rod_bounds_m"));
    }

    #[test]
    fn legs_tables_override_one_leg_each() {
        let p = Params::from_toml(
            "[geometry]\nrod_m = 0.09\n[[legs]]\nlower_arm_m = 0.064\n[[legs]]\n[[legs]]\nrod_m = 0.086\nresistance_ohm = 4.5\nbacklash_rad = 0.001\n",
        )
        .unwrap();
        let g = p.model().geometry;
        assert_eq!(g.lower_arm_of(0), 0.064);
        assert_eq!(g.lower_arm_of(1), 0.063);
        assert_eq!(g.rod_of(0), 0.09);
        assert_eq!(g.rod_of(2), 0.086);
        let legs = p.leg_params();
        assert_eq!(legs[2].motor(&p.motor).resistance_ohm, 4.5);
        assert_eq!(legs[0].motor(&p.motor).resistance_ohm, p.motor.resistance_ohm);
        assert_eq!(legs[2].backlash_rad, Some(0.001));
        // Without [[legs]] nothing changes.
        let plain = Params::from_toml("[geometry]\nrod_m = 0.09\n").unwrap();
        assert!(plain.model().geometry.is_symmetric());
        assert!(plain.leg_params().iter().all(|l| l.is_empty()));
    }

    #[test]
    fn legs_tables_are_checked() {
        let e = Params::from_toml("[[legs]]\nrod_m = 0.09\n").unwrap_err();
        assert!(e.contains("exactly 3"), "{e}");
        let e = Params::from_toml("[[legs]]\n[[legs]]\nrod = 0.09\n[[legs]]\n").unwrap_err();
        assert!(e.contains("rod"), "{e}");
        let e = Params::from_toml("[[legs]]\n[[legs]]\nrod_m = -0.09\n[[legs]]\n").unwrap_err();
        assert!(e.contains("table 2") && e.contains("legs.rod_m"), "{e}");
    }

    #[test]
    fn invalid_values_are_rejected() {
        let e = Params::from_toml("[geometry]\nrod_m = -0.09\n").unwrap_err();
        assert!(e.contains("rod_m"), "{e}");
    }

    /// The fenced blocks of `lang` in a Markdown text, with the line each
    /// starts on.
    fn fenced(text: &str, lang: &str) -> Vec<(usize, String)> {
        let mut blocks = Vec::new();
        let mut open: Option<(usize, bool, String)> = None;
        for (n, line) in text.lines().enumerate() {
            let fence = line.trim_start().strip_prefix("```");
            match (&mut open, fence) {
                (None, Some(info)) => open = Some((n + 1, info.trim() == lang, String::new())),
                (Some((start, wanted, body)), Some(_)) => {
                    if *wanted {
                        blocks.push((*start, std::mem::take(body)));
                    }
                    open = None;
                }
                (Some((_, _, body)), None) => {
                    body.push_str(line);
                    body.push('\n');
                }
                (None, None) => {}
            }
        }
        blocks
    }

    /// README.md and every Markdown file of the book under docs/.
    fn documents() -> Vec<(std::path::PathBuf, String)> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut paths = vec![root.join("README.md")];
        let mut dirs = vec![root.join("docs")];
        while let Some(dir) = dirs.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    dirs.push(path);
                } else if path.extension().is_some_and(|e| e == "md") {
                    paths.push(path);
                }
            }
        }
        paths
            .into_iter()
            .map(|p| {
                let text = std::fs::read_to_string(&p).unwrap();
                (p, text)
            })
            .collect()
    }

    #[test]
    fn fenced_blocks_are_found() {
        let text = "a\n```toml\n[world]\n```\n```text\nnot = [\n```\n";
        assert_eq!(fenced(text, "toml"), [(2, "[world]\n".to_string())]);
    }

    /// Every ```toml block of the README and the book is a parameter file
    /// that `--params` accepts (an illustrative one is marked ```text).
    #[test]
    fn every_toml_block_of_the_docs_is_accepted_by_the_params_loader() {
        let mut checked = 0;
        for (path, text) in documents() {
            for (line, block) in fenced(&text, "toml") {
                if let Err(e) = Params::from_toml(&block) {
                    panic!("{}:{line}: the toml block is refused: {e}", path.display());
                }
                checked += 1;
            }
        }
        assert!(checked >= 2, "only {checked} toml blocks found");
    }

    /// Every `host-sim SUBCOMMAND` (or `cargo run ... -p host-sim --
    /// SUBCOMMAND`) in a ```sh block of the README and the book is a
    /// subcommand of the binary.
    #[test]
    fn every_host_sim_subcommand_in_the_docs_exists() {
        use clap::Parser;
        let mut checked = 0;
        for (path, text) in documents() {
            for (line, block) in fenced(&text, "sh") {
                for command in block.lines() {
                    let words: Vec<&str> = command.split_whitespace().collect();
                    let after = if let Some(i) = words
                        .iter()
                        .position(|w| *w == "host-sim" || w.ends_with("/host-sim"))
                    {
                        match words.get(i + 1) {
                            Some(&"--") => i + 2,
                            _ => i + 1,
                        }
                    } else {
                        continue;
                    };
                    let Some(sub) = words.get(after).filter(|w| {
                        w.chars().all(|c| c.is_ascii_lowercase() || c == '-') && !w.starts_with('-')
                    }) else {
                        continue;
                    };
                    let e = crate::cli::Cli::try_parse_from(["host-sim", sub, "--help"]).unwrap_err();
                    assert_eq!(
                        e.kind(),
                        clap::error::ErrorKind::DisplayHelp,
                        "{}:{line}: `host-sim {sub}` is not a subcommand",
                        path.display()
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked >= 5, "only {checked} host-sim commands found");
    }
}

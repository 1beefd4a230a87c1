//! The simulated device when it is not the controller's model: `--plant
//! FILE.toml` (the `--params` schema with `[[legs]]` and `[as_built]`; a key
//! the plant file leaves out takes the controller's `--params` value, then
//! the default) and `--as-built SEED` (a device drawn from the documented
//! build tolerances, [`delta_sim::Tolerances`], around the `--plant` device
//! or the controller's model). The plant's schema, its simulator and the
//! draw are `delta_sim::plant_file`'s (the host API reads the same plants
//! from `DELTA_HAPTICS_PLANT`); here the plant file is read over the
//! `--params` file. See `docs/as-built.md`.

use std::path::Path;

pub use delta_sim::plant_file::AsBuiltTable;
use delta_sim::{AsBuilt, SimConfig};

use crate::error::{HostError, Result};
use crate::params::Params;

/// The plant physics of `params`: its `[[legs]]` (motors, backlash, stops)
/// and its `[as_built]` table ([`delta_sim::PlantParams::as_built`]).
pub fn as_built_of(params: &Params) -> AsBuilt {
    params.plant_params().as_built()
}

/// The simulator of the device `plant` describes (its spec, mechanism,
/// sensor and as-built physics) at `rate_hz` with noise seed `seed`
/// ([`delta_sim::PlantParams::sim_config`]). Without `[[legs]]` or
/// `[as_built]` this is the nominal simulator.
pub fn sim_config_of(plant: &Params, rate_hz: f64, seed: u64) -> SimConfig {
    plant.plant_params().sim_config(rate_hz, seed)
}

/// Merges TOML `over` into `base`: tables key by key, anything else
/// (values, arrays such as `[[legs]]`) replaced.
fn merge(base: &mut toml::Value, over: toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| HostError::io(path, e))
}

fn parse_error(path: &Path, reason: String) -> HostError {
    HostError::Params {
        path: path.to_path_buf(),
        reason,
    }
}

/// The plant file `plant` read over the controller's file `controller`
/// (the same schema: a key `plant` leaves out takes the controller's value).
fn plant_from_file(plant: &Path, controller: Option<&Path>) -> Result<Params> {
    let text = read(plant)?;
    // The plant file alone must be valid: its errors name its own lines.
    Params::from_toml(&text).map_err(|reason| parse_error(plant, reason))?;
    let over: toml::Value =
        toml::from_str(&text).map_err(|e| parse_error(plant, e.message().trim().to_string()))?;
    let mut merged = match controller {
        Some(c) => toml::from_str::<toml::Value>(&read(c)?)
            .map_err(|e| parse_error(c, e.message().trim().to_string()))?,
        None => toml::Value::Table(toml::map::Map::new()),
    };
    merge(&mut merged, over);
    let text = toml::to_string(&merged)
        .map_err(|e| parse_error(plant, format!("cannot merge with --params: {e}")))?;
    Params::from_toml(&text).map_err(|reason| parse_error(plant, format!("merged with --params: {reason}")))
}

/// Device `seed` drawn from the default build tolerances around
/// `nominal` ([`delta_sim::PlantParams::draw_as_built`]: per-leg lengths,
/// masses, motors, friction, backlash and stops, the platform mass, winding
/// heating on, force-sensor gain and offset); its `[control]` and
/// `[design]` are `nominal`'s.
pub fn draw_as_built(nominal: &Params, seed: u64) -> Params {
    let mut p = nominal.clone();
    p.plant = None;
    p.set_plant_params(nominal.plant_params().draw_as_built(seed));
    p
}

/// The simulated device of `--plant FILE` and/or `--as-built SEED`
/// (`controller_file`: the `--params` file the plant file is read over),
/// or `None` for the controller's model. `--as-built SEED` draws around
/// the plant file's device, else around the built-in nominal device, never
/// around `--params` alone: device SEED is the same device whatever the
/// controller runs (its identified file, for one). Errors name the file and
/// the key. Offline, before any run starts.
pub fn load_plant(
    file: Option<&Path>,
    as_built_seed: Option<u64>,
    controller_file: Option<&Path>,
) -> Result<Option<Params>> {
    let base = match file {
        Some(f) => Some(plant_from_file(f, controller_file)?),
        None => None,
    };
    Ok(match as_built_seed {
        Some(seed) => Some(draw_as_built(&base.unwrap_or_default(), seed)),
        None => base,
    })
}

/// A short description of `params`' plant for reports: "the controller's
/// model" or what differs.
pub fn describe(params: &Params) -> String {
    match &params.plant {
        None => "the controller's model".into(),
        Some(p) => {
            let legs = p.leg_params();
            let set = legs.iter().filter(|l| !l.is_empty()).count();
            format!(
                "a plant with {set} per-leg table(s), winding heating {}, force gain {:?}",
                if p.as_built.winding_heating { "on" } else { "off" },
                p.as_built.force_gain
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn tmp(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("host-sim-as-built-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn a_plant_file_reads_over_the_controller_file() {
        let controller = tmp("c.toml", "[geometry]\nrod_m = 0.09\n[motor]\nsupply_v = 24.0\n");
        let plant = tmp(
            "p.toml",
            "[motor]\nresistance_ohm = 5.0\n[[legs]]\nlower_arm_m = 0.064\n[[legs]]\n[[legs]]\nbacklash_rad = 0.001\n[as_built]\nforce_gain = [1.05, 1.0, 1.0]\n",
        );
        let p = load_plant(Some(&plant), None, Some(&controller))
            .unwrap()
            .unwrap();
        assert_eq!(p.geometry.rod_m, 0.09, "from the controller's file");
        assert_eq!(p.motor.supply_v, 24.0);
        assert_eq!(p.motor.resistance_ohm, 5.0, "from the plant file");
        assert_eq!(p.model().geometry.lower_arm_of(0), 0.064);
        let cfg = sim_config_of(&p, 1000.0, 1);
        assert_eq!(cfg.as_built.legs[2].backlash_rad, Some(0.001));
        assert_eq!(cfg.as_built.force_gain, [1.05, 1.0, 1.0]);
        assert!(cfg.as_built.heating.is_none());
        // Errors name the plant file's key.
        let bad = tmp("bad.toml", "[[legs]]\n[[legs]]\n[[legs]]\nrod = 0.1\n");
        let e = load_plant(Some(&bad), None, None).unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("rod"), "{e}");
        let bad = tmp("bad2.toml", "[as_built]\nforce_gain = 1.0\n");
        assert!(load_plant(Some(&bad), None, None).is_err());
    }

    #[test]
    fn as_built_devices_repeat_and_differ() {
        let a = load_plant(None, Some(3), None).unwrap().unwrap();
        let b = load_plant(None, Some(3), None).unwrap().unwrap();
        let c = load_plant(None, Some(4), None).unwrap().unwrap();
        assert_eq!(sim_config_of(&a, 1000.0, 1), sim_config_of(&b, 1000.0, 1));
        assert_ne!(sim_config_of(&a, 1000.0, 1), sim_config_of(&c, 1000.0, 1));
        assert!(a.as_built.winding_heating);
        assert!(!a.model().geometry.is_symmetric());
        assert_eq!(load_plant(None, None, None).unwrap().map(|p| p.motor), None);
    }

    #[test]
    fn a_seed_is_the_same_device_whatever_the_controller_runs() {
        // An identified file (other masses, frictions, legs) as --params.
        let controller = tmp(
            "identified.toml",
            "[inertia]\nplatform_mass_kg = 0.5\n[motor]\ndry_friction_nm = 0.01\n[[legs]]\nrod_m = 0.0905\n[[legs]]\n[[legs]]\n",
        );
        let alone = load_plant(None, Some(7), None).unwrap().unwrap();
        let beside = load_plant(None, Some(7), Some(&controller)).unwrap().unwrap();
        assert_eq!(
            sim_config_of(&alone, 1000.0, 1),
            sim_config_of(&beside, 1000.0, 1)
        );
        // With a plant file, around that file's device (read over --params).
        let plant = tmp("design.toml", "[inertia]\nplatform_mass_kg = 0.2\n");
        let around = load_plant(Some(&plant), Some(7), Some(&controller))
            .unwrap()
            .unwrap();
        assert_ne!(
            sim_config_of(&around, 1000.0, 1),
            sim_config_of(&alone, 1000.0, 1)
        );
    }

    #[test]
    fn without_a_plant_the_simulator_is_the_nominal_one() {
        let p = Params::default();
        let cfg = crate::run::sim_config(&p, 1000.0, 1);
        assert!(cfg.as_built.is_nominal());
        assert_eq!(
            cfg,
            SimConfig {
                seed: 1,
                ..SimConfig::default()
            }
        );
    }
}

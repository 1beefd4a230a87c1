//! The devices [`crate::Device::open`] drives, each a [`Clocked`] device
//! of `delta-link`: the controller app in this process in lockstep with
//! the plant simulator ([`sim`]), the firmware in QEMU in lockstep with it
//! ([`qemu`]), or a device on a serial port ([`serial`]: lockstep for the
//! QEMU firmware on a pty, streaming for a free-running board or the
//! emulator). The simulated plant is the same `delta_sim::PlantSim`
//! everywhere, powered up with the arms on their upper stops (the device
//! must home): the nominal device, or the as-built plant the environment
//! variable `DELTA_HAPTICS_PLANT` names ([`plant`]: `FILE.toml`, a plant
//! file, or `as-built:SEED`, a device drawn from the build tolerances; see
//! docs/as-built.md). The controller stays the nominal one.

use delta_controller::session::pil_config;
use delta_link::serial::{self, SerialSpec};
use delta_link::{
    power_up_plant, ClientOptions, Clocked, InProcess, LinkError, LinkSpec, SimUser, SpecError,
};
use delta_sim::{NoUser, PlantParams, PlantSim};

use crate::error::ApiError;

/// The rate of the simulated device and of the plant on the host, Hz.
const SIM_RATE_HZ: f64 = 1000.0;

/// The host's plant of a lockstep device at power-up: `plant`'s simulator
/// (`None`: the nominal device) at 1 kHz, noise seed 1.
pub fn power_up(plant: Option<&PlantParams>) -> Result<PlantSim, ApiError> {
    let sim = match plant {
        Some(p) => PlantSim::power_up(p.sim_config(SIM_RATE_HZ, 1)),
        None => power_up_plant(SIM_RATE_HZ, 1),
    };
    Ok(sim.map_err(LinkError::from)?)
}

/// The plant `DELTA_HAPTICS_PLANT` names (`delta_sim::PLANT_ENV`; unset
/// or empty: `None`, the nominal device). An invalid value or file is a
/// one-line [`LinkError::Plant`].
pub fn plant() -> Result<Option<PlantParams>, ApiError> {
    Ok(delta_sim::plant_from_env().map_err(LinkError::from)?)
}

/// Opens the device named by `spec` (`sim`, `sim:hand`, `qemu`,
/// `vboard`, `serial:PATH[@BAUD]`; `in-process` is `sim`).
pub fn open(spec: &str) -> Result<Clocked, ApiError> {
    match parse(spec)? {
        LinkSpec::InProcess { user } => sim(user),
        LinkSpec::Qemu => qemu(),
        LinkSpec::Serial(s) => serial(&s),
        LinkSpec::Vboard => vboard(),
        LinkSpec::Pty => Err(pty_refused(spec)),
    }
}

/// The link of a device spec (`delta_link::LinkSpec`'s parser, with the
/// API's messages; a `pty` is not a device the API opens).
pub fn parse(spec: &str) -> Result<LinkSpec, ApiError> {
    let link = spec.parse().map_err(|e| ApiError::Spec {
        spec: spec.to_owned(),
        reason: match e {
            SpecError::Unknown => "unknown device".into(),
            SpecError::UnknownSimUser => "unknown simulated user (none or hand)".into(),
            SpecError::Serial(reason) => reason,
        },
    })?;
    match link {
        LinkSpec::Pty => Err(pty_refused(spec)),
        link => Ok(link),
    }
}

fn pty_refused(spec: &str) -> ApiError {
    ApiError::Spec {
        spec: spec.to_owned(),
        reason: "unknown device (a pty waits for a device to connect: open the device's own port)".into(),
    }
}

/// Refuses a device older than protocol 1.2 (the application modes).
fn checked(device: Clocked) -> Result<Clocked, ApiError> {
    let version = device.info().protocol_version;
    if version.minor < 2 {
        return Err(ApiError::Protocol { device: version });
    }
    Ok(device)
}

/// The controller app in this process (the device the QEMU firmware runs,
/// `pil_config`, at 1 kHz) with the plant ([`plant`]) and `user` on the
/// handle.
pub fn sim(user: SimUser) -> Result<Clocked, ApiError> {
    let device = InProcess::new(pil_config())?;
    let plant = power_up(plant()?.as_ref())?;
    let user = user.user().map_err(LinkError::from)?;
    checked(Clocked::lockstep(Box::new(device), "sim", plant, user))
}

/// Starts QEMU with the firmware (built first when missing or stale), in
/// lockstep with the plant ([`plant`]) on the host.
pub fn qemu() -> Result<Clocked, ApiError> {
    let plant = power_up(plant()?.as_ref())?;
    let link = delta_link::qemu::QemuLink::start(&delta_link::qemu::QemuOptions::default())?;
    checked(Clocked::lockstep(Box::new(link), "qemu", plant, Box::new(NoUser)))
}

/// Starts the stm32f407 image on the virtual board with the plant in the
/// loop (a separate process, both built first when stale) and streams as
/// the board streams (every 20th tick on its UART).
pub fn vboard() -> Result<Clocked, ApiError> {
    let client = delta_link::vboard::VboardStream::connect(&delta_link::vboard::VboardOptions::default())?;
    checked(Clocked::streaming(Box::new(client), delta_link::vboard::LINK))
}

/// Opens the serial port and the session: the clocking the device's board
/// calls for (lockstep for QEMU on a pty with the plant [`plant`] on the
/// host, streaming for a free-running board or the emulator).
pub fn serial(spec: &SerialSpec) -> Result<Clocked, ApiError> {
    let options = ClientOptions {
        reply_timeout: std::time::Duration::from_secs(2),
        ..serial::serial_client_options()
    };
    let client = serial::open(spec, options)?;
    let name = format!("serial:{}", spec.path);
    let device = if client.info().board.is_free_running() {
        Clocked::streaming(Box::new(client), &name)
    } else {
        let plant = power_up(plant()?.as_ref())?;
        Clocked::lockstep(Box::new(client), &name, plant, Box::new(NoUser))
    };
    checked(device)
}

#[cfg(test)]
mod tests {
    use super::*;
    use delta_proto::Command;

    /// The estimated positions of `DELTA_HAPTICS_PLANT=value`'s simulated
    /// device homing from power-up, one a tick for 1500 ticks.
    fn homing_positions(value: Option<&str>) -> Vec<[f32; 3]> {
        match value {
            Some(v) => std::env::set_var(delta_sim::PLANT_ENV, v),
            None => std::env::remove_var(delta_sim::PLANT_ENV),
        }
        let mut dev = open("sim").unwrap();
        dev.command(Command::Home).unwrap();
        (0..1500).map(|_| dev.tick().unwrap().telemetry.x_m).collect()
    }

    /// The only test of this binary that sets the variable (and the only
    /// one that opens a device): no other test sees it.
    #[test]
    fn the_plant_variable_changes_the_simulated_device() {
        let nominal = homing_positions(None);
        assert_eq!(nominal, homing_positions(Some("")), "empty: the nominal device");
        assert_eq!(nominal, homing_positions(None), "the simulator is deterministic");
        let as_built = homing_positions(Some("as-built:3"));
        let largest_m = nominal
            .iter()
            .zip(&as_built)
            .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
            .fold(0.0f32, f32::max);
        assert!(
            largest_m > 1e-4,
            "as-built 3 reads like the nominal device ({largest_m} m)"
        );
        let file = std::env::temp_dir().join(format!("delta-api-plant-{}.toml", std::process::id()));
        std::fs::write(&file, "[[legs]]\nlower_arm_m = 0.066\n[[legs]]\n[[legs]]\n").unwrap();
        let from_file = homing_positions(Some(file.to_str().unwrap()));
        assert_ne!(nominal, from_file, "a longer arm on leg 1 reads differently");
        for bad in ["as-built:x", "/no/such/plant.toml"] {
            std::env::set_var(delta_sim::PLANT_ENV, bad);
            let e = open("sim").map(|_| ()).unwrap_err().to_string();
            assert!(e.contains(bad) && !e.contains('\n'), "{bad}: {e}");
        }
        std::fs::write(&file, "[[legs]]\nrod = 0.1\n[[legs]]\n[[legs]]\n").unwrap();
        std::env::set_var(delta_sim::PLANT_ENV, &file);
        let e = open("sim").map(|_| ()).unwrap_err().to_string();
        assert!(e.contains("rod") && e.contains("line 2"), "{e}");
        std::env::remove_var(delta_sim::PLANT_ENV);
        let _ = std::fs::remove_file(&file);
    }

    #[test]
    fn specs_parse() {
        assert_eq!(parse("sim").unwrap(), LinkSpec::IN_PROCESS);
        assert_eq!(
            parse("sim:hand").unwrap(),
            LinkSpec::InProcess { user: SimUser::Hand }
        );
        assert_eq!(parse("qemu").unwrap(), LinkSpec::Qemu);
        assert_eq!(parse("vboard").unwrap(), LinkSpec::Vboard);
        let s = parse("serial:/dev/ttyACM0@921600").unwrap();
        assert_eq!(s.to_string(), "serial:/dev/ttyACM0@921600");
        let e = parse("usb").unwrap_err().to_string();
        assert!(e.contains("'usb'") && e.contains("serial:PATH"), "{e}");
        let e = parse("sim:robot").unwrap_err().to_string();
        assert!(e.contains("none or hand"), "{e}");
        assert!(parse("serial:").is_err());
        let e = parse("pty").unwrap_err().to_string();
        assert!(e.contains("'pty'") && e.contains("unknown device"), "{e}");
    }
}

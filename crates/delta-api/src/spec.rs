//! [`DeviceSpec`]: which device [`crate::Device::open`] talks to.

use std::fmt;
use std::str::FromStr;

use host_sim::link::serial::{parse_link_spec, SerialSpec};

use crate::error::ApiError;

/// Who holds the simulated handle (`sim` backend).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimUser {
    /// Nobody touches the handle (`sim`).
    None,
    /// A hand (mass-spring-damper grip, `delta_sim::HandModel`) tracing the
    /// circles with Z strokes of section 9.1 once forces are on
    /// (`sim:hand`).
    Hand,
}

/// A device to open: `sim`, `sim:hand`, `qemu` or `serial:PATH[@BAUD]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DeviceSpec {
    /// The plant simulator and the controller app in this process, in real
    /// time on the API's own thread.
    Sim(SimUser),
    /// The firmware in `qemu-system-arm` (processor in the loop: the plant
    /// simulator on the host, in real time).
    Qemu,
    /// A device on a serial port, e.g. the QEMU firmware on a
    /// pseudo-terminal (processor in the loop).
    Serial(SerialSpec),
}

impl FromStr for DeviceSpec {
    type Err = ApiError;

    fn from_str(s: &str) -> Result<Self, ApiError> {
        let spec = s.trim();
        match spec {
            "sim" | "sim:none" => Ok(Self::Sim(SimUser::None)),
            "sim:hand" => Ok(Self::Sim(SimUser::Hand)),
            "qemu" => Ok(Self::Qemu),
            _ if spec.starts_with("serial:") => {
                parse_link_spec(spec)
                    .map(Self::Serial)
                    .map_err(|reason| ApiError::Spec {
                        spec: s.to_owned(),
                        reason,
                    })
            }
            _ if spec.starts_with("sim:") => Err(ApiError::Spec {
                spec: s.to_owned(),
                reason: "unknown simulated user (none or hand)".into(),
            }),
            _ => Err(ApiError::Spec {
                spec: s.to_owned(),
                reason: "unknown device".into(),
            }),
        }
    }
}

impl fmt::Display for DeviceSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Sim(SimUser::None) => f.write_str("sim"),
            Self::Sim(SimUser::Hand) => f.write_str("sim:hand"),
            Self::Qemu => f.write_str("qemu"),
            Self::Serial(s) => write!(f, "serial:{}@{}", s.path, s.baud),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        assert_eq!(
            "sim".parse::<DeviceSpec>().unwrap(),
            DeviceSpec::Sim(SimUser::None)
        );
        assert_eq!(
            "sim:hand".parse::<DeviceSpec>().unwrap(),
            DeviceSpec::Sim(SimUser::Hand)
        );
        assert_eq!("qemu".parse::<DeviceSpec>().unwrap(), DeviceSpec::Qemu);
        let s: DeviceSpec = "serial:/dev/ttyACM0@921600".parse().unwrap();
        assert_eq!(s.to_string(), "serial:/dev/ttyACM0@921600");
        let e = "usb".parse::<DeviceSpec>().unwrap_err().to_string();
        assert!(e.contains("'usb'") && e.contains("serial:PATH"), "{e}");
        assert!("sim:robot".parse::<DeviceSpec>().is_err());
        assert!("serial:".parse::<DeviceSpec>().is_err());
    }
}

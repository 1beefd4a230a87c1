//! `host-sim device --link serial:PATH[@BAUD] <action>`: talks to a
//! connected device (a board, or QEMU on a pty) with the protocol directly,
//! not in lockstep.
//!
//! Every action starts with the handshake (`Hello` every 500 ms until a
//! `HelloReply`, at most `--timeout` s). Commands are followed by a `Hello`
//! barrier: a `FaultReport { Internal, REFUSED_FLAG | .. }` before its
//! `HelloReply` is the device refusing the command.

use std::io::{self, Read, Write};
use std::time::{Duration, Instant};

use delta_controller::wire::{self, REFUSED_FLAG};
use delta_proto::{
    encode_host, BoardId, DeviceDecoder, DeviceMsg, FaultKind, HostMsg, ProtoError, MAX_FRAME,
    PROTOCOL_VERSION,
};
use serde_json::{json, Value};

use crate::cli::{DeviceAction, DeviceArgs};
use crate::link::serial::{self, Port};
use crate::Report;

/// How long `status` waits for a streamed telemetry frame.
const STATUS_WINDOW: Duration = Duration::from_millis(1000);
/// Interval of the handshake's `Hello`s.
const HELLO_INTERVAL: Duration = Duration::from_millis(500);

fn board_name(b: BoardId) -> &'static str {
    match b {
        BoardId::Stm32f407 => "stm32f407",
        BoardId::Qemu => "qemu",
        BoardId::Host => "host",
    }
}

fn fault_name(k: FaultKind) -> String {
    format!("{k:?}")
}

struct Device {
    port: Port,
    decoder: DeviceDecoder<MAX_FRAME>,
    path: String,
    timeout: Duration,
}

impl Device {
    fn no_answer(&self) -> String {
        format!(
            "no answer from {} within {} s (is the device connected and running the delta-haptics firmware?)",
            self.path,
            self.timeout.as_secs_f64()
        )
    }

    fn send(&mut self, msg: &HostMsg) -> Result<(), String> {
        let mut buf = [0u8; MAX_FRAME];
        let frame = encode_host(msg, &mut buf).map_err(|e| format!("encode {msg:?}: {e}"))?;
        self.port
            .write_all(frame)
            .and_then(|()| self.port.flush())
            .map_err(|e| format!("{}: write: {e}", self.path))
    }

    /// The next decoded message, `None` at the deadline. Undecodable frames
    /// are skipped; a device of another major version is an error.
    fn next(&mut self, deadline: Instant) -> Result<Option<DeviceMsg>, String> {
        let mut byte = [0u8; 1];
        while Instant::now() < deadline {
            match self.port.read(&mut byte) {
                Ok(0) => return Err(format!("{}: the device closed the port", self.path)),
                Ok(_) => match self.decoder.feed(byte[0]) {
                    Some(Ok(m)) => return Ok(Some(m)),
                    Some(Err(ProtoError::VersionMismatch { peer })) => {
                        return Err(format!(
                            "{}: protocol version mismatch: the device speaks {}.{}, this host {}.{}",
                            self.path, peer.major, peer.minor, PROTOCOL_VERSION.major, PROTOCOL_VERSION.minor
                        ))
                    }
                    Some(Err(_)) | None => {}
                },
                Err(e) if matches!(e.kind(), io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock) => {}
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(format!("{}: read: {e}", self.path)),
            }
        }
        self.decoder.abort_partial();
        Ok(None)
    }

    fn hello_msg() -> HostMsg {
        HostMsg::Hello {
            protocol_version: PROTOCOL_VERSION,
            host_seq: 0,
        }
    }

    /// The handshake, then 200 ms of draining duplicate replies.
    fn hello(&mut self) -> Result<Value, String> {
        let deadline = Instant::now() + self.timeout;
        let info = 'outer: loop {
            if Instant::now() >= deadline {
                return Err(self.no_answer());
            }
            self.send(&Self::hello_msg())?;
            let next_hello = (Instant::now() + HELLO_INTERVAL).min(deadline);
            while let Some(m) = self.next(next_hello)? {
                if let DeviceMsg::HelloReply {
                    protocol_version: v,
                    firmware_version: f,
                    board,
                    tick_rate_hz,
                } = m
                {
                    break 'outer json!({
                        "link": format!("serial:{}", self.path),
                        "protocol_version": format!("{}.{}", v.major, v.minor),
                        "firmware_version": format!("{}.{}.{}", f[0], f[1], f[2]),
                        "board": board_name(board),
                        "tick_rate_hz": tick_rate_hz,
                    });
                }
            }
        };
        let drain = Instant::now() + Duration::from_millis(200);
        while self.next(drain)?.is_some() {}
        Ok(info)
    }

    /// Sends `msg`, then a `Hello` barrier; returns the fault reports that
    /// came before the barrier's reply.
    fn command(&mut self, msg: &HostMsg) -> Result<Vec<(FaultKind, u16)>, String> {
        self.send(msg)?;
        self.send(&Self::hello_msg())?;
        let deadline = Instant::now() + self.timeout;
        let mut faults = Vec::new();
        loop {
            match self.next(deadline)? {
                None => return Err(self.no_answer()),
                Some(DeviceMsg::HelloReply { .. }) => return Ok(faults),
                Some(DeviceMsg::FaultReport { kind, detail }) => faults.push((kind, detail)),
                Some(_) => {}
            }
        }
    }

    /// The next streamed telemetry frame, `None` after `window`.
    fn telemetry(&mut self, window: Duration) -> Result<Option<DeviceMsg>, String> {
        let deadline = Instant::now() + window;
        while let Some(m) = self.next(deadline)? {
            if matches!(m, DeviceMsg::Telemetry { .. }) {
                return Ok(Some(m));
            }
        }
        Ok(None)
    }
}

fn telemetry_json(m: &DeviceMsg) -> Value {
    let Some(t) = wire::telemetry_from_wire(m) else {
        return Value::Null;
    };
    json!({
        "seq": t.seq,
        "time_us": t.time_us,
        "theta_rad": t.theta_rad,
        "x_m": t.x_m,
        "force_n": t.force_n,
        "voltage_v": t.voltage_v,
        "reference_x_m": t.reference_x_m,
        "reference_force_n": t.reference_force_n,
        "state": t.state.code(),
        "state_name": format!("{:?}", t.state),
        "fault_flags": t.fault_flags,
        "overruns": t.overruns,
    })
}

fn telemetry_text(v: &Value) -> String {
    format!(
        "telemetry seq={} t={} us state={} x_m={} force_n={} voltage_v={} faults={:#06x}",
        v["seq"],
        v["time_us"],
        v["state_name"]
            .as_str()
            .map_or_else(|| v["state"].to_string(), str::to_owned),
        v["x_m"],
        v["force_n"],
        v["voltage_v"],
        v["fault_flags"].as_u64().unwrap_or(0)
    )
}

fn info_text(info: &Value) -> String {
    format!(
        "device on {}: board {}, firmware {}, protocol {}, tick rate {} Hz\n",
        info["link"].as_str().unwrap_or("?"),
        info["board"].as_str().unwrap_or("?"),
        info["firmware_version"].as_str().unwrap_or("?"),
        info["protocol_version"].as_str().unwrap_or("?"),
        info["tick_rate_hz"]
    )
}

/// Runs `host-sim device`. Telemetry frames are printed as they arrive; the
/// returned report is the summary.
pub fn run(args: &DeviceArgs, json_out: bool) -> Result<Report, String> {
    if !(args.timeout.is_finite() && args.timeout > 0.0 && args.timeout < 1e6) {
        return Err(format!(
            "--timeout {} is not a positive number of seconds",
            args.timeout
        ));
    }
    if !args.link.starts_with("serial:") {
        return Err(format!(
            "device: --link '{}' is not serial:PATH[@BAUD] (e.g. serial:/dev/ttyACM0)",
            args.link
        ));
    }
    let spec = serial::parse_link_spec(&args.link)?;
    let mut dev = Device {
        port: serial::open_port(&spec)?,
        decoder: DeviceDecoder::new(),
        path: spec.path.clone(),
        timeout: Duration::from_secs_f64(args.timeout),
    };
    let mut info = dev.hello()?;
    let mut text = info_text(&info);
    let (name, msgs): (&str, Vec<HostMsg>) = match args.action {
        DeviceAction::Hello => return Ok(Report { json: info, text }),
        DeviceAction::Status => {
            match dev.telemetry(STATUS_WINDOW)? {
                Some(m) => {
                    let t = telemetry_json(&m);
                    text.push_str(&telemetry_text(&t));
                    text.push('\n');
                    info["telemetry"] = t;
                }
                None => {
                    text.push_str(&format!(
                        "no telemetry streamed within {} s (a lockstep PIL firmware only answers sensor frames)\n",
                        STATUS_WINDOW.as_secs_f64()
                    ));
                    info["telemetry"] = Value::Null;
                }
            }
            return Ok(Report { json: info, text });
        }
        DeviceAction::Telemetry { count } => {
            for k in 0..count {
                let Some(m) = dev.telemetry(dev.timeout)? else {
                    return Err(format!(
                        "no telemetry from {} within {} s after {k} frame(s) (the device answers the handshake \
                         but streams no telemetry; a lockstep PIL firmware only answers sensor frames)",
                        dev.path,
                        dev.timeout.as_secs_f64()
                    ));
                };
                let t = telemetry_json(&m);
                if json_out {
                    println!("{t}");
                } else {
                    println!("{}", telemetry_text(&t));
                }
            }
            return Ok(Report {
                json: json!({ "link": info["link"], "telemetry_frames": count }),
                text: format!("{count} telemetry frame(s) from {}\n", dev.path),
            });
        }
        DeviceAction::Enable { strategy } => {
            let mut msgs = Vec::new();
            if let Some(s) = strategy {
                msgs.push(HostMsg::SelectStrategy(wire::strategy_to_wire(s)));
            }
            msgs.push(HostMsg::Enable);
            ("enable", msgs)
        }
        DeviceAction::Disable => ("disable", vec![HostMsg::Disable]),
        DeviceAction::Estop => ("estop", vec![HostMsg::EmergencyStop]),
    };
    let mut faults = Vec::new();
    for msg in &msgs {
        for (kind, detail) in dev.command(msg)? {
            if kind == FaultKind::Internal && detail & REFUSED_FLAG != 0 {
                return Err(format!(
                    "the device on {} refused {msg:?} (detail {detail:#06x})",
                    dev.path
                ));
            }
            faults.push(json!({ "kind": fault_name(kind), "detail": detail }));
        }
    }
    text.push_str(&format!("{name}: accepted\n"));
    for f in &faults {
        text.push_str(&format!("fault report: {} detail {}\n", f["kind"], f["detail"]));
    }
    info["command"] = json!(name);
    info["accepted"] = json!(true);
    info["faults"] = Value::Array(faults);
    Ok(Report { json: info, text })
}

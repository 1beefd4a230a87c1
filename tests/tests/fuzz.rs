//! A bounded, seeded fuzz run of the device's input path: more than a
//! million random and mutated frames through the decoder AND the command
//! handler (`delta_controller::session::Session`: decode, acknowledge,
//! apply, tick), as the firmware runs them. Zero panics (the test would
//! fail), every frame accounted for: each one either decodes or is counted
//! under its own rejection, and the device answers every decoded command.
//! The same seed gives the same run. (The coverage-guided cargo-fuzz target
//! is `crates/delta-proto/fuzz`, see the README.)

use delta_controller::session::{pil_config, Port, Session};
use delta_proto::{
    encode_host, BoardId, Command, DecoderStats, DeviceDecoder, DeviceMsg, HostMsg, ParamId, ProtocolVersion,
    SensorFrame, Strategy, MAX_FRAME, PROTOCOL_VERSION,
};

/// SplitMix64: a tiny, fixed generator (no crate: the sequence never changes).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }

    fn f32(&mut self) -> f32 {
        match self.below(8) {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => -1.0e30,
            3 => 0.0,
            _ => (self.below(2_000_001) as f32 - 1.0e6) * 1e-3,
        }
    }
}

fn command(r: &mut Rng) -> Command {
    match r.below(7) {
        0 => Command::SelectStrategy(Strategy::ALL[r.below(Strategy::ALL.len() as u64) as usize]),
        1 => Command::SetParameter {
            id: ParamId::ALL[r.below(ParamId::ALL.len() as u64) as usize],
            value: r.f32(),
        },
        2 => Command::Enable,
        3 => Command::Disable,
        4 => Command::EmergencyStop,
        5 => Command::ClearFault,
        _ => Command::Home,
    }
}

fn message(r: &mut Rng, tick: &mut u32) -> HostMsg {
    match r.below(10) {
        0 => HostMsg::Hello {
            protocol_version: if r.below(4) == 0 {
                ProtocolVersion {
                    major: r.below(3) as u8,
                    minor: r.below(3) as u8,
                }
            } else {
                PROTOCOL_VERSION
            },
            host_seq: r.next() as u32,
        },
        1..=3 => HostMsg::Command {
            seq: r.below(64) as u32,
            command: command(r),
        },
        4 => HostMsg::Heartbeat,
        _ => {
            // Mostly consecutive ticks, sometimes repeated or wild.
            *tick = match r.below(10) {
                0 => *tick,
                1 => r.next() as u32,
                _ => tick.wrapping_add(1),
            };
            let wild = r.below(5) == 0;
            let c = |r: &mut Rng| {
                if wild {
                    r.next() as i32
                } else {
                    r.below(200) as i32 - 100
                }
            };
            HostMsg::Sensors {
                seq: *tick,
                frame: SensorFrame {
                    encoder_counts: [c(r), c(r), c(r)],
                    force_counts: [r.next() as i16, r.below(100) as i16, 0],
                },
            }
        }
    }
}

/// CRC-32/ISO-HDLC, bitwise (an independent implementation of delta-proto's).
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// COBS-encodes `payload` and appends the delimiter.
fn cobs_frame(payload: &[u8], out: &mut Vec<u8>) {
    out.clear();
    let mut code_at = 0;
    out.push(0);
    for &b in payload {
        if b != 0 {
            out.push(b);
        }
        if b == 0 || out.len() - code_at == 0xFF {
            out[code_at] = (out.len() - code_at) as u8;
            code_at = out.len();
            out.push(0);
        }
    }
    out[code_at] = (out.len() - code_at) as u8;
    out.push(0);
}

/// A frame as sent, or mangled: a flipped bit, a cut, inserted or random
/// bytes, or a well-framed payload (right CRC) with a random tag and body.
fn mutate(r: &mut Rng, frame: &mut Vec<u8>) {
    match r.below(9) {
        0 => {
            let k = r.below(frame.len() as u64) as usize;
            frame[k] ^= 1 << r.below(8);
        }
        1 => {
            let keep = r.below(frame.len() as u64) as usize;
            frame.truncate(keep);
            frame.push(0);
        }
        2 => {
            let k = r.below(frame.len() as u64) as usize;
            frame.insert(k, r.next() as u8);
        }
        3 => {
            let n = 1 + r.below(2 * MAX_FRAME as u64) as usize;
            frame.clear();
            frame.extend((0..n).map(|_| r.next() as u8));
            frame.push(0);
        }
        4 => {
            let mut payload: Vec<u8> = (0..1 + r.below(24)).map(|_| r.next() as u8).collect();
            payload[0] = r.below(12) as u8;
            let crc = crc32(&payload).to_le_bytes();
            payload.extend_from_slice(&crc);
            cobs_frame(&payload, frame);
        }
        _ => {}
    }
}

/// Counts the device's replies (decoded by a host decoder).
struct Replies {
    decoder: DeviceDecoder<MAX_FRAME>,
    acks: u64,
    link_errors: u64,
}

impl Port for Replies {
    fn send(&mut self, bytes: &[u8]) {
        for &b in bytes {
            match self.decoder.feed(b) {
                Some(Ok(DeviceMsg::Applied { .. } | DeviceMsg::Refused { .. })) => self.acks += 1,
                Some(Ok(DeviceMsg::LinkError { .. })) => self.link_errors += 1,
                _ => {}
            }
        }
    }
}

fn run(
    seed: u64,
    frames: u64,
) -> (
    DecoderStats,
    u64,
    u64,
    u64,
    delta_controller::session::SessionStats,
) {
    let mut r = Rng(seed);
    let mut session = Session::new(pil_config(), BoardId::Host).unwrap();
    let mut port = Replies {
        decoder: DeviceDecoder::new(),
        acks: 0,
        link_errors: 0,
    };
    let mut tick = 0u32;
    let mut sent_nonempty = 0u64;
    let mut buf = [0u8; MAX_FRAME];
    let mut frame = Vec::with_capacity(2 * MAX_FRAME + 2);
    for _ in 0..frames {
        let msg = message(&mut r, &mut tick);
        frame.clear();
        frame.extend_from_slice(encode_host(&msg, &mut buf).unwrap());
        mutate(&mut r, &mut frame);
        // Frames that end in the delimiter and are not empty are outcomes.
        sent_nonempty += u64::from(frame.len() > 1);
        for &b in &frame {
            // An Exit ends nothing here: the fuzz run goes on.
            let _ = session.feed(b, &mut port);
        }
    }
    (
        session.decoder_stats(),
        sent_nonempty,
        port.acks,
        port.link_errors,
        session.stats(),
    )
}

#[test]
fn a_million_random_and_mutated_frames_never_panic_and_are_all_counted() {
    const FRAMES: u64 = 1_100_000;
    let (d, sent, acks, link_errors, s) = run(0x5EED, FRAMES);
    println!("decoder: {d:?}");
    println!("session: {s:?}; replies: {acks} acknowledgements, {link_errors} link-error reports");
    // Every non-empty frame has exactly one outcome in the decoder's
    // counters (inserted zero bytes split a frame into more, never fewer).
    let outcomes = u64::from(d.frames_ok) + u64::from(d.errors());
    assert!(outcomes >= sent, "{outcomes} outcomes for {sent} frames");
    const { assert!(FRAMES >= 1_000_000) };
    // Each rejection class was exercised.
    for (name, n) in [
        ("cobs", d.cobs_errors),
        ("crc", d.crc_errors),
        ("truncated", d.truncated),
        ("oversized", d.oversized),
        ("unknown", d.unknown_message),
        ("deserialize", d.deserialize_errors),
        ("version", d.version_mismatch),
        ("ok", d.frames_ok),
    ] {
        assert!(n > 0, "no {name} outcome in the run");
    }
    // The device answered every undecodable frame with a link-error report,
    // and every decoded command with an acknowledgement.
    assert_eq!(s.link_errors, d.errors() - d.version_mismatch);
    assert_eq!(link_errors, u64::from(s.link_errors));
    assert_eq!(
        acks,
        u64::from(s.applied) + u64::from(s.refused) + u64::from(s.command_repeats)
    );
    assert!(s.ticks > 100_000, "{s:?}");
    // Deterministic: the same seed, the same run.
    assert_eq!(run(0x5EED, 20_000).0, run(0x5EED, 20_000).0);
}

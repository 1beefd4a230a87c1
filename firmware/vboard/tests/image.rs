//! The board's release image on the virtual board, over its USART2: the
//! protocol dispatch it runs (`delta_controller::session::Dispatcher`), the
//! streaming, and the output gate. Counts events in virtual time only.
//!
//! Needs the release image: `cargo build --release` in
//! `firmware/stm32f407` (`cargo xtask test` builds it first).

use std::path::PathBuf;

use delta_proto::{
    encode_host, BoardId, Command, DeviceDecoder, DeviceMsg, HostMsg, StateId, MAX_FRAME, PROTOCOL_VERSION,
};
use delta_vboard::periph::CORE_HZ;
use delta_vboard::Board;

fn image() -> PathBuf {
    delta_vboard::release_image().unwrap_or_else(|e| panic!("{e}"))
}

/// The board and a decoder of what it sends.
struct Rig {
    board: Board,
    decoder: DeviceDecoder<MAX_FRAME>,
}

impl Rig {
    fn boot() -> Self {
        let mut rig = Self {
            board: Board::load(&image()).expect("the image loads"),
            decoder: DeviceDecoder::new(),
        };
        rig.run_ms(200);
        rig
    }

    /// Runs `ms` of virtual time; the messages the board sent meanwhile.
    fn run_ms(&mut self, ms: u64) -> Vec<DeviceMsg> {
        let until = self.board.cycles() + ms * CORE_HZ / 1000;
        self.board.run_until(until).expect("no lockup");
        let bytes = self.board.take_sent();
        bytes
            .iter()
            .filter_map(|&b| self.decoder.feed(b))
            .map(|m| m.expect("every frame the board sends decodes"))
            .collect()
    }

    fn send(&mut self, msg: &HostMsg) {
        let mut buf = [0u8; MAX_FRAME];
        let frame = encode_host(msg, &mut buf).expect("encodes").to_vec();
        self.board.send(&frame);
    }

    /// Sends `msg` and returns what came back within `ms`, telemetry and
    /// state left out.
    fn ask(&mut self, msg: &HostMsg, ms: u64) -> Vec<DeviceMsg> {
        self.send(msg);
        self.run_ms(ms)
            .into_iter()
            .filter(|m| !matches!(m, DeviceMsg::Telemetry(_) | DeviceMsg::State(_)))
            .collect()
    }
}

#[test]
fn the_image_boots_streams_telemetry_and_ticks_at_1_khz() {
    let mut rig = Rig::boot();
    let ticks0 = rig.board.exceptions[16 + 55];
    let msgs = rig.run_ms(1000);
    let ticks = rig.board.exceptions[16 + 55] - ticks0;
    assert!((999..=1001).contains(&ticks), "TIM7 ticks in 1 s: {ticks}");
    let telemetry: Vec<_> = msgs
        .iter()
        .filter_map(|m| match m {
            DeviceMsg::Telemetry(t) => Some(*t),
            _ => None,
        })
        .collect();
    // The UART's decimation: one record every 20 ticks.
    assert!(
        (49..=51).contains(&telemetry.len()),
        "records in 1 s: {}",
        telemetry.len()
    );
    assert!(
        telemetry.iter().all(|t| t.state == StateId::Boot),
        "waits for Home in Boot"
    );
    let seqs: Vec<u32> = telemetry.iter().map(|t| t.seq).collect();
    assert!(
        seqs.windows(2).all(|w| w[1] - w[0] == 20),
        "every 20th tick: {seqs:?}"
    );
    assert_eq!(rig.board.resets, (0, 0), "no watchdog or software reset");
}

#[test]
fn the_image_answers_as_the_dispatcher_does() {
    let mut rig = Rig::boot();
    let hello = rig.ask(
        &HostMsg::Hello {
            protocol_version: PROTOCOL_VERSION,
            host_seq: 0,
        },
        20,
    );
    assert!(
        matches!(
            hello[..],
            [DeviceMsg::HelloReply {
                board: BoardId::Stm32f407,
                tick_rate_hz: 1000,
                ..
            }]
        ),
        "{hello:?}"
    );
    let specs = rig.ask(&HostMsg::SpecsRequest, 20);
    assert!(matches!(specs[..], [DeviceMsg::Specs(_)]), "{specs:?}");
    let home = HostMsg::Command {
        seq: 1,
        command: Command::Home,
    };
    let applied = rig.ask(&home, 20);
    assert!(
        matches!(
            applied[..],
            [DeviceMsg::Applied {
                seq: 1,
                command: Command::Home
            }]
        ),
        "{applied:?}"
    );
    // A repeat is answered from the cache; an older command is not applied.
    assert_eq!(rig.ask(&home, 20), applied);
    let old = rig.ask(
        &HostMsg::Command {
            seq: 0,
            command: Command::EmergencyStop,
        },
        20,
    );
    // Not acknowledged (the dispatcher's rule), but the receive side's
    // urgent path still stops on any emergency-stop frame
    // (`delta_board_logic::frame`): safety before the sequence rule.
    assert!(
        matches!(
            old[..],
            [DeviceMsg::Fault {
                code: delta_proto::FaultCode::EmergencyStop,
                ..
            }]
        ),
        "{old:?}"
    );
    // A frame that does not decode.
    rig.board.send(&[0x11, 0x22, 0x33, 0x00]);
    let errors = rig.run_ms(20);
    assert!(
        errors
            .iter()
            .any(|m| matches!(m, DeviceMsg::LinkError { errors: 1 })),
        "{errors:?}"
    );
}

#[test]
fn an_emergency_stop_gates_the_outputs_on_the_image() {
    let mut rig = Rig::boot();
    let out = rig.board.periph().outputs();
    assert!(
        out.drivers_enabled && out.moe,
        "drivers on and MOE set after init: {out:?}"
    );
    let reply = rig.ask(
        &HostMsg::Command {
            seq: 1,
            command: Command::EmergencyStop,
        },
        50,
    );
    // The acknowledgement (the `commands` task) and the `Fault` event (the
    // tick, through the receive interrupt's urgent path) in either order:
    // which comes first depends on where in the period the frame lands.
    assert!(
        reply
            .iter()
            .any(|m| matches!(m, DeviceMsg::Applied { seq: 1, .. })),
        "{reply:?}"
    );
    assert!(
        reply.iter().any(|m| matches!(m, DeviceMsg::Fault { .. })),
        "a Fault event: {reply:?}"
    );
    let out = rig.board.periph().outputs();
    assert_eq!(out.compare, [0; 3], "every leg's channel forced low");
    assert!(out.drivers_enabled, "drivers braking (BRAKE_IN_FAULT)");
}

#[test]
fn the_break_input_stops_the_pwm_and_faults_the_controller() {
    let mut rig = Rig::boot();
    rig.board.periph().inputs.break_active = true;
    let msgs = rig.run_ms(30);
    let out = rig.board.periph().outputs();
    assert!(!out.moe, "the break cleared MOE");
    assert_eq!(out.compare, [0; 3]);
    assert!(
        msgs.iter().any(|m| matches!(m, DeviceMsg::Fault { .. })),
        "{msgs:?}"
    );
}

#[test]
fn a_tick_that_never_returns_is_ended_by_the_iwdg_within_its_window() {
    let mut rig = Rig::boot();
    let ticks0 = rig.board.exceptions[16 + 55];
    rig.board.inject = Some(delta_vboard::Injection::Hang);
    // The run timeout is 20 ms at the LSI's nominal 32 kHz.
    let msgs = rig.run_ms(19);
    assert_eq!(rig.board.resets, (0, 0), "no reset before the IWDG window");
    assert_eq!(
        rig.board.exceptions[16 + 55],
        ticks0 + 1,
        "the hung tick is the last"
    );
    assert!(
        msgs.iter().all(|m| !matches!(m, DeviceMsg::Telemetry(_))),
        "{msgs:?}"
    );
    rig.run_ms(3);
    assert_eq!(rig.board.resets, (1, 0), "one watchdog reset");
    // Until the reset the hung tick's outputs stay as they were (in Boot:
    // zero duty, drivers braking); the reset turns the drivers off and
    // init keeps them off until its end.
    let hung = rig.board.outputs_at_reset.expect("outputs seen at the reset");
    assert_eq!(hung.compare, [0; 3], "{hung:?}");
    let out = rig.board.periph().outputs();
    assert!(
        !out.drivers_enabled && out.compare == [0; 3],
        "after the reset: {out:?}"
    );
    // The image boots again and streams (in Boot: homing needs a new Home).
    let msgs = rig.run_ms(300);
    assert!(msgs
        .iter()
        .any(|m| matches!(m, DeviceMsg::Telemetry(t) if t.state == StateId::Boot)));
}

#[test]
fn a_fault_in_the_tick_turns_the_outputs_off_before_the_reset() {
    let mut rig = Rig::boot();
    let out = rig.board.periph().outputs();
    assert!(out.drivers_enabled && out.moe, "{out:?}");
    rig.board.inject = Some(delta_vboard::Injection::Fault);
    rig.run_ms(5);
    assert_eq!(rig.board.exceptions[3], 1, "one HardFault");
    assert_eq!(rig.board.resets, (0, 1), "the handler's software reset");
    let at_reset = rig.board.outputs_at_reset.expect("outputs seen at the reset");
    assert!(
        !at_reset.drivers_enabled && !at_reset.moe && at_reset.compare == [0; 3],
        "outputs off before the reset: {at_reset:?}"
    );
    let msgs = rig.run_ms(300);
    assert!(
        msgs.iter().any(|m| matches!(m, DeviceMsg::Telemetry(_))),
        "boots again"
    );
}

#[test]
fn the_defmt_log_comes_out_of_rtt() {
    let mut rig = Rig::boot();
    let boot = rig.board.take_defmt();
    assert!(
        boot.len() > 20,
        "init logs its reset cause, clocks and tare: {} bytes",
        boot.len()
    );
    assert!(rig.board.take_defmt().is_empty(), "consumed");
    // The status line each second.
    rig.run_ms(1100);
    assert!(!rig.board.take_defmt().is_empty());
}

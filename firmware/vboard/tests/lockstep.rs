//! The release image as a lockstep device (`delta_vboard::lockstep`, the
//! host's `host-sim run --link vboard`): one control period per step,
//! every tick's telemetry, the timers held while the host's frames are
//! answered. Counts steps and the board's own clock only.

use delta_proto::{
    encode_host, Command, DeviceDecoder, DeviceMsg, HostMsg, Telemetry, MAX_FRAME, PROTOCOL_VERSION,
};
use delta_sim::NoUser;
use delta_vboard::lockstep::Lockstep;
use delta_vboard::plant::power_up_plant;
use delta_vboard::Board;

fn frame(msg: &HostMsg) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    encode_host(msg, &mut buf).expect("fits").to_vec()
}

fn decode(decoder: &mut DeviceDecoder<MAX_FRAME>, bytes: &[u8]) -> Vec<DeviceMsg> {
    bytes
        .iter()
        .filter_map(|&b| decoder.feed(b))
        .map(|m| m.expect("the board's frames decode"))
        .collect()
}

fn telemetry(msgs: &[DeviceMsg]) -> Vec<Telemetry> {
    msgs.iter()
        .filter_map(|m| match m {
            DeviceMsg::Telemetry(t) => Some(*t),
            _ => None,
        })
        .collect()
}

#[test]
fn each_step_is_one_tick_with_its_telemetry_and_commands_land_between_ticks() {
    let elf = delta_vboard::release_image().unwrap_or_else(|e| panic!("{e}"));
    let mut plant = power_up_plant().expect("plant");
    let (mut ls, _) = Lockstep::boot(Board::load(&elf).expect("loads"), &plant.sensors()).expect("boots");
    let mut dec = DeviceDecoder::new();
    let hello = ls
        .uart(&frame(&HostMsg::Hello {
            protocol_version: PROTOCOL_VERSION,
            host_seq: 0,
        }))
        .expect("runs");
    let msgs = decode(&mut dec, &hello);
    assert!(
        msgs.iter().any(|m| matches!(m, DeviceMsg::HelloReply { .. })),
        "{msgs:?}"
    );
    assert!(telemetry(&msgs).is_empty(), "no tick while the timers are held");
    let beat = frame(&HostMsg::Heartbeat);
    let mut last: Option<Telemetry> = None;
    for k in 0..60u32 {
        if k == 30 {
            // A command between two ticks: answered before the next one.
            let sent = ls
                .uart(&frame(&HostMsg::Command {
                    seq: 1,
                    command: Command::Home,
                }))
                .expect("runs");
            let msgs = decode(&mut dec, &sent);
            assert!(
                msgs.iter()
                    .any(|m| matches!(m, DeviceMsg::Applied { seq: 1, .. })),
                "{msgs:?}"
            );
            assert!(telemetry(&msgs).is_empty(), "{msgs:?}");
        }
        let step = ls.step(&plant.sensors(), &beat).expect("runs");
        plant.step(&step.actuation, &mut NoUser).expect("plant");
        let t = telemetry(&decode(&mut dec, &step.sent));
        assert_eq!(t.len(), 1, "step {k}: one telemetry record per tick: {t:?}");
        if let Some(prev) = last {
            assert_eq!(t[0].seq, prev.seq.wrapping_add(1), "step {k}");
            // The board's monotonic advanced one period, whatever the UART
            // carried between the ticks (held timers).
            assert_eq!(t[0].time_us - prev.time_us, 1000, "step {k}");
        }
        if k > 30 {
            assert_ne!(
                t[0].state,
                delta_proto::StateId::Boot,
                "step {k}: homing after the Home"
            );
        }
        last = Some(t[0]);
    }
    // The break input: the very next tick's outputs are off.
    ls.inject(3);
    let step = ls.step(&plant.sensors(), &beat).expect("runs");
    assert!(!step.moe, "the break cleared MOE");
    assert_eq!(step.actuation.duty, [0; 3]);
    let msgs = decode(&mut dec, &step.sent);
    assert!(
        msgs.iter().any(|m| matches!(m, DeviceMsg::Fault { .. })),
        "a Fault event in the same step: {msgs:?}"
    );
}

/// Boots the image in lockstep with the plant, says Hello and runs
/// `steps` steps.
fn booted(steps: u32) -> (Lockstep, delta_sim::PlantSim) {
    let elf = delta_vboard::release_image().unwrap_or_else(|e| panic!("{e}"));
    let mut plant = power_up_plant().expect("plant");
    let (mut ls, _) = Lockstep::boot(Board::load(&elf).expect("loads"), &plant.sensors()).expect("boots");
    ls.uart(&frame(&HostMsg::Hello {
        protocol_version: PROTOCOL_VERSION,
        host_seq: 0,
    }))
    .expect("runs");
    for _ in 0..steps {
        let s = ls
            .step(&plant.sensors(), &frame(&HostMsg::Heartbeat))
            .expect("runs");
        plant.step(&s.actuation, &mut NoUser).expect("plant");
    }
    (ls, plant)
}

/// A tick that never returns (`board-hang`), in lockstep: the tick's stall
/// monitor (SysTick, `delta_board_logic::stall`) takes the outputs off
/// (duty 0, MOE off, drivers disabled) within three steps, they stay off
/// while the tick hangs, and the IWDG resets the board within its window
/// (the run timeout is 20 ms: reset by the 22nd step).
#[test]
fn a_hung_tick_in_lockstep_has_its_outputs_off_and_is_reset_by_the_iwdg_within_its_window() {
    let (mut ls, mut plant) = booted(20);
    let before = ls.step(&plant.sensors(), &[]).expect("runs");
    assert!(
        before.drivers_enabled && before.moe,
        "outputs on before: {before:?}"
    );
    ls.inject(1);
    let mut off_from = None;
    let mut reset_at = None;
    for k in 1..=30u32 {
        let s = ls.step(&plant.sensors(), &[]).expect("runs");
        plant.step(&s.actuation, &mut NoUser).expect("plant");
        let off = !s.drivers_enabled && !s.moe && s.actuation.duty == [0; 3];
        if s.reset {
            reset_at = Some(k);
            assert!(!s.drivers_enabled, "drivers off after the reset: {s:?}");
            let out = s.at_reset.expect("outputs at the reset");
            assert!(
                out.compare == [0; 3] && !out.moe && !out.drivers_enabled,
                "outputs off at the reset: {out:?}"
            );
            break;
        }
        match off_from {
            None if off => off_from = Some(k),
            Some(from) => assert!(
                off,
                "step {k}: outputs back on after going off in step {from}: {s:?}"
            ),
            None => {}
        }
    }
    println!("hung tick: outputs off from step {off_from:?}, IWDG reset in step {reset_at:?}");
    let from = off_from.expect("the stall monitor took the outputs off");
    assert!(from <= 3, "outputs off only in step {from}");
    let at = reset_at.expect("the IWDG reset the board");
    assert!((19..=22).contains(&at), "reset in step {at}");
}

/// A tick that faults (`board-panic`), in lockstep: by the end of that
/// step the HardFault handler has turned the outputs off (duty 0, MOE off,
/// drivers disabled) and reset the board.
#[test]
fn a_faulting_tick_in_lockstep_turns_the_outputs_off_and_resets() {
    let (mut ls, plant) = booted(20);
    ls.inject(2);
    let s = ls.step(&plant.sensors(), &[]).expect("runs");
    assert!(s.reset, "the handler's reset came in the same step: {s:?}");
    let out = s.at_reset.expect("outputs at the reset");
    assert_eq!(out.compare, [0; 3], "{out:?}");
    assert!(!out.moe && !out.drivers_enabled, "{out:?}");
}

//! The same application code against a free-running device: the
//! emulated board (`host-sim emulate`: controller and plant ticking on
//! their own clock, the board's streaming protocol) on a pseudo-terminal,
//! opened as `serial:/dev/pts/N` exactly as a board on `/dev/ttyACM0`.
//!
//! Phases are counted in device ticks. The device runs on its own clock,
//! so the host's loop may lag it on a loaded machine: the tests first give
//! the device generous link deadlines (`streaming-watchdog-timeout`,
//! `force-command-max-age`: 1 s instead of 10 ms), which a lag cannot
//! exceed, and then check only what holds at any lag.

use delta_api::{Device, Material, Mode, Object, Shape};
use delta_proto::{BoardId, Command, ParamId};
use host_sim::link::emulator::{Emulator, EmulatorOptions};

mod common;
use common::{each_tick, offset_mm};

fn generous_deadlines(dev: &Device) {
    for id in [ParamId::StreamingWatchdogTimeoutMs, ParamId::ForceCommandMaxAgeMs] {
        dev.command(Command::SetParameter { id, value: 1000.0 })
            .unwrap_or_else(|e| panic!("{id:?}: {e}"));
    }
}

#[test]
fn the_api_drives_a_free_running_device() {
    let emulator = Emulator::start(EmulatorOptions::default()).unwrap();
    let mut dev = Device::open(&emulator.spec()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(dev.info().board, BoardId::Emulator);
    assert_eq!(dev.info().period_us, 1000);
    let expected = delta_controller::specs::specs(&delta_controller::Config::default());
    assert_eq!(*dev.specs(), expected, "the device's specs record");
    generous_deadlines(&dev);
    dev.calibrate().unwrap();
    dev.set_mode(Mode::ForceCommand).unwrap();
    each_tick(&dev, 150, |d| {
        d.set_force([0.5, 0.0, 0.0]).unwrap();
    });
    let pushed = offset_mm(&dev);
    let c = dev.specs().workspace_centre_m.map(f64::from);
    let mut nearest = f64::MAX;
    each_tick(&dev, 800, |d| {
        let x = d.position();
        let v = d.velocity();
        d.set_force([0, 1, 2].map(|k| -200.0 * (x[k] - c[k]) - 5.0 * v[k]))
            .unwrap();
        nearest = nearest.min(offset_mm(d));
    });
    let status = dev.status();
    println!(
        "emulator: pushed {pushed:.2} mm, nearest {nearest:.2} mm, loop {:.0} Hz, latency {:?}, stale {}",
        dev.loop_frequency_hz(),
        dev.latency(),
        status.stale_count
    );
    assert!(pushed > 2.0, "the push moved the handle: {pushed} mm");
    assert!(
        nearest < 0.3 * pushed,
        "the spring pulled it back: {nearest} of {pushed} mm"
    );
    let lat = dev.latency().expect("commands echoed by the device");
    assert!(lat.count > 100, "{lat:?}");
    let floor = Object {
        shape: Shape::Plane {
            point_m: [0.0, 0.0, c[2] as f32 + 0.002],
            normal: [0.0, 0.0, 1.0],
        },
        material: Material {
            stiffness_n_per_m: 800.0,
            damping_n_s_per_m: 2.0,
            friction: 0.0,
        },
    };
    let g = dev.set_scene(&[floor]).unwrap();
    dev.set_mode(Mode::LocalModel).unwrap();
    dev.wait_scene(g).unwrap();
    each_tick(&dev, 400, |_| {});
    assert!(
        dev.position()[2] > c[2] + 0.0015,
        "the device's floor lifted the handle"
    );
    dev.close().unwrap();
    let stats = emulator.stop().unwrap();
    println!("emulator: {stats:?}");
    assert_eq!(stats.session.link_errors, 0, "{stats:?}");
    assert!(stats.session.applied >= 8, "{stats:?}");
    // At most the closing Exit (a free-running device ignores it); never a
    // lockstep Sensors frame.
    assert!(stats.session.ignored <= 1, "{stats:?}");
}

/// The board's UART sends State and Telemetry every 20th tick: the API
/// counts device ticks, not samples.
#[test]
fn decimated_telemetry_counts_device_ticks() {
    let emulator = Emulator::start(EmulatorOptions {
        telemetry_every: 20,
        ..EmulatorOptions::default()
    })
    .unwrap();
    let dev = Device::open(&emulator.spec()).unwrap_or_else(|e| panic!("{e}"));
    generous_deadlines(&dev);
    dev.calibrate().unwrap();
    dev.enable_force(true).unwrap();
    let first = dev.wait_tick().unwrap();
    let second = dev.wait_tick().unwrap();
    assert_eq!(second.ticks - first.ticks, 20);
    assert_eq!(second.state.seq - first.state.seq, 20);
    assert!(dev.is_active());
    each_tick(&dev, 400, |d| {
        d.set_force([0.0; 3]).unwrap();
    });
    assert!(dev.is_active(), "{:?}", dev.status());
    dev.close().unwrap();
    let stats = emulator.stop().unwrap();
    assert_eq!(stats.session.link_errors, 0, "{stats:?}");
}

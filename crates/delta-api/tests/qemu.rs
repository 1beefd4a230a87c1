//! The same application code against the firmware in QEMU (processor in
//! the loop): the specifications record comes from the firmware, homing,
//! a push then a spring in force-command mode, a scene in local-model mode.
//! Needs `qemu-system-arm` (the test FAILS without it, like the PIL tests)
//! and builds the firmware when it is missing or stale, before any wait.
//! Phases are counted in device ticks.

use delta_api::{Device, Material, Mode, Object, Shape};
use delta_proto::BoardId;

mod common;
use common::{each_tick as for_ticks, offset_mm};

#[test]
fn the_api_drives_the_firmware_in_qemu() {
    let mut dev = Device::open("qemu").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(dev.info().board, BoardId::Qemu);
    let expected = delta_controller::specs::specs(&delta_controller::session::pil_config());
    assert_eq!(*dev.specs(), expected, "the firmware's specs record");
    dev.calibrate().unwrap();
    dev.set_mode(Mode::ForceCommand).unwrap();
    for_ticks(&dev, 150, |d| {
        d.set_force([0.5, 0.0, 0.0]).unwrap();
    });
    let pushed = offset_mm(&dev);
    let c = dev.specs().workspace_centre_m.map(f64::from);
    let mut nearest = f64::MAX;
    for_ticks(&dev, 600, |d| {
        let x = d.position();
        d.set_force([0, 1, 2].map(|k| -200.0 * (x[k] - c[k]))).unwrap();
        nearest = nearest.min(offset_mm(d));
    });
    println!(
        "qemu: pushed {pushed:.2} mm, nearest {nearest:.2} mm, loop {:.0} Hz, latency {:?}",
        dev.loop_frequency_hz(),
        dev.latency()
    );
    assert!(pushed > 2.0, "{pushed}");
    assert!(nearest < 0.3 * pushed, "{nearest} of {pushed}");
    let lat = dev.latency().expect("commands echoed by the firmware");
    assert!(lat.count > 100);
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
    for_ticks(&dev, 400, |_| {});
    assert!(
        dev.position()[2] > c[2] + 0.0015,
        "the firmware's floor lifted the handle"
    );
    dev.close().unwrap();
}

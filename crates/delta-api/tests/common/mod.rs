//! Helpers shared by the API's integration tests.

use delta_api::Device;
use delta_proto::StateId;

/// Distance of the handle from the workspace centre of the device's
/// specifications record, mm.
pub fn offset_mm(dev: &Device) -> f64 {
    let c = dev.specs().workspace_centre_m;
    let x = dev.position();
    (0..3)
        .map(|k| (x[k] - f64::from(c[k])).powi(2))
        .sum::<f64>()
        .sqrt()
        * 1e3
}

/// Runs `step`, then waits for the device's next sample, until `ticks`
/// device ticks have passed; a fault fails the test.
pub fn each_tick(dev: &Device, ticks: u64, mut step: impl FnMut(&Device)) {
    let start = dev.sample().ticks;
    while dev.sample().ticks < start + ticks {
        step(dev);
        let s = dev.wait_tick().unwrap();
        assert_ne!(s.state.state, StateId::Fault, "{:?}", dev.status());
    }
}

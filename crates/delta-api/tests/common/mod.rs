//! Helpers shared by the API's integration tests.

use delta_api::Device;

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

//! A virtual spring (F = −k x, k = 200 N/m, to the centre of the
//! workspace), host-rendered, with the scripted hand of `sim:hand` pulling
//! the handle around for 5 s of device time; prints the spring's force,
//! the loop rate and the round-trip latency.
//!
//! `cargo run --release -p delta-api --example spring [-- DEVICE]`

use delta_api::{Device, Mode};

fn main() -> Result<(), delta_api::ApiError> {
    let spec = std::env::args().nth(1).unwrap_or_else(|| "sim:hand".into());
    let dev = Device::open(&spec)?;
    dev.calibrate()?;
    dev.set_mode(Mode::ForceCommand)?;
    let c = dev.specs().workspace_centre_m.map(f64::from);
    let t0 = dev.sample().time_s();
    let (mut n, mut f_max) = (0u64, 0.0f64);
    while dev.sample().time_s() - t0 < 5.0 {
        let x = dev.position();
        let f = [0, 1, 2].map(|k| -200.0 * (x[k] - c[k]));
        f_max = f_max.max(f.iter().map(|v| v * v).sum::<f64>().sqrt());
        dev.set_force(f)?;
        n += 1;
        dev.wait_tick()?;
    }
    println!(
        "{n} loop iterations, largest spring force {f_max:.2} N, device loop {:.0} Hz, latency {:?}",
        dev.loop_frequency_hz(),
        dev.latency()
    );
    dev.close()
}

//! "Hello world": open the simulated device, calibrate, and hold the handle
//! weightless (gravity compensation, zero force) for 2 s of device time,
//! printing where it is.
//!
//! `cargo run --release -p delta-api --example hello_gravity [-- DEVICE]`
//! (DEVICE: sim, sim:hand, qemu, serial:PATH[@BAUD]; default sim).

use delta_api::{Device, Mode};

fn main() -> Result<(), delta_api::ApiError> {
    let spec = std::env::args().nth(1).unwrap_or_else(|| "sim".into());
    let dev = Device::open(&spec)?;
    println!("{} on {}", dev.specs().model_name(), dev.info().name);
    dev.calibrate()?;
    dev.set_mode(Mode::ForceCommand)?;
    let t0 = dev.sample().time_s();
    let mut next_print = t0;
    while dev.sample().time_s() - t0 < 2.0 {
        dev.set_force([0.0; 3])?;
        let s = dev.wait_tick()?;
        if s.time_s() >= next_print {
            let x = s.state.x_m;
            println!(
                "t = {:.2} s  x = ({:+.4}, {:+.4}, {:+.4}) m  loop {:.0} Hz",
                s.time_s() - t0,
                x[0],
                x[1],
                x[2],
                dev.loop_frequency_hz()
            );
            next_print += 0.25;
        }
    }
    dev.close()
}

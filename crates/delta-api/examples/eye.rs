//! An eye model: a 12 mm-radius globe below the centre of the workspace,
//! touched by the handle (a user pushing down), rendered host-side
//! (force-command mode: the application computes the contact force every
//! loop) and then as a local model (the device renders the sphere; the
//! application only uploads it). Prints how deep the tool sinks into the
//! globe, and where it rests once the device renders the globe.
//!
//! `cargo run --release -p delta-api --example eye [-- DEVICE]`

use delta_api::{Device, Material, Mode, Object, Shape};

const RADIUS_M: f64 = 0.012;
const STIFFNESS_N_PER_M: f64 = 600.0;
const DAMPING_N_S_PER_M: f64 = 2.0;

fn main() -> Result<(), delta_api::ApiError> {
    let spec = std::env::args().nth(1).unwrap_or_else(|| "sim".into());
    let mut dev = Device::open(&spec)?;
    dev.calibrate()?;
    let c = dev.specs().workspace_centre_m.map(f64::from);
    // The globe's top 1 mm below the centre.
    let centre = [c[0], c[1], c[2] - 0.001 - RADIUS_M];
    // Host-side: the contact force of the sphere from the newest state,
    // plus 1 N of push from the "user" (the application presses down).
    dev.set_mode(Mode::ForceCommand)?;
    let t0 = dev.sample().time_s();
    let mut depth_host = 0.0f64;
    while dev.sample().time_s() - t0 < 1.5 {
        let (x, v) = (dev.position(), dev.velocity());
        let r = [0, 1, 2].map(|k| x[k] - centre[k]);
        let dist = r.iter().map(|a| a * a).sum::<f64>().sqrt();
        let mut f = [0.0, 0.0, -1.0];
        if dist < RADIUS_M && dist > 0.0 {
            let n = r.map(|a| a / dist);
            let vn: f64 = (0..3).map(|k| v[k] * n[k]).sum();
            let fn_ = (STIFFNESS_N_PER_M * (RADIUS_M - dist) - DAMPING_N_S_PER_M * vn).max(0.0);
            for k in 0..3 {
                f[k] += fn_ * n[k];
            }
            depth_host = RADIUS_M - dist;
        }
        dev.set_force(f)?;
        dev.wait_tick()?;
    }
    println!(
        "host-rendered globe: the tool rests {:.2} mm deep",
        depth_host * 1e3
    );
    // Local model: the device renders the globe itself. Nobody presses now
    // (the application's push was a force command), so the globe pushes
    // the tool out and it rests on the surface.
    let globe = Object {
        shape: Shape::Sphere {
            centre_m: centre.map(|v| v as f32),
            radius_m: RADIUS_M as f32,
        },
        material: Material {
            stiffness_n_per_m: STIFFNESS_N_PER_M as f32,
            damping_n_s_per_m: DAMPING_N_S_PER_M as f32,
            friction: 0.2,
        },
    };
    let g = dev.set_scene(&[globe])?;
    dev.set_mode(Mode::LocalModel)?;
    dev.wait_scene(g)?;
    let t0 = dev.sample().time_s();
    while dev.sample().time_s() - t0 < 1.0 {
        dev.wait_tick()?;
    }
    let x = dev.position();
    let dist = (0..3).map(|k| (x[k] - centre[k]).powi(2)).sum::<f64>().sqrt();
    println!(
        "device-rendered globe (scene {g}): the handle rests {:.2} mm from the surface ({})",
        (dist - RADIUS_M).abs() * 1e3,
        if dist < RADIUS_M { "inside" } else { "outside" }
    );
    dev.close()
}

//! The application modes on the simulated plant: force command (the
//! command moves the handle, goes stale and ramps to zero, saturates
//! keeping its direction) and the local model (a floor of the uploaded
//! scene holds a pushing user at the penetration K predicts).

use delta_controller::App;
use delta_core::nalgebra::Vector3;
use delta_core::scene::{Material, Object, Shape};
use delta_proto::haptic::{FLAG_SATURATED, FLAG_STALE};
use delta_proto::{Command, SceneRefusal, StateId, Strategy};
use delta_sim::{NoUser, PlantSim, ScriptedPush, User};

use crate::common::{homed_at, plant_at_rest};

const HOME: [f32; 3] = [0.0, 0.0, 0.091];

fn enable(app: &mut App, strategy: Strategy) {
    app.handle(&Command::SelectStrategy(strategy)).unwrap();
    app.handle(&Command::Enable).unwrap();
}

/// Ticks `app` and the plant `n` times from `*t_us` (1 ms each), calling
/// `before` ahead of each tick.
fn run(
    app: &mut App,
    plant: &mut PlantSim,
    user: &mut dyn User,
    t_us: &mut u64,
    n: usize,
    mut before: impl FnMut(&mut App, u64),
) {
    for _ in 0..n {
        before(app, *t_us);
        let out = app.tick(*t_us, &plant.sensors());
        plant.step(&out.actuation, user).unwrap();
        *t_us += 1000;
    }
}

#[test]
fn force_commands_move_the_handle_then_go_stale() {
    let (mut app, _) = homed_at(HOME);
    let mut plant = plant_at_rest([0.0, 0.0, 0.091]);
    enable(&mut app, Strategy::ForceCommand);
    let mut t = 1000;
    // No command yet: gravity compensation only, the handle stays put.
    run(&mut app, &mut plant, &mut NoUser, &mut t, 100, |_, _| {});
    let x0 = plant.truth().x_m;
    assert!((x0 - Vector3::new(0.0, 0.0, 0.091)).norm() < 1e-3, "{x0}");
    assert_eq!(app.haptic_state().command_seq, 0);
    // 1 N along +X, refreshed every tick, for 100 ms.
    let mut seq = 0;
    run(&mut app, &mut plant, &mut NoUser, &mut t, 100, |app, _| {
        seq += 1;
        assert!(app.force_command(seq, [1.0, 0.0, 0.0]));
    });
    let x1 = plant.truth().x_m;
    let s = app.haptic_state();
    assert!(x1.x - x0.x > 2e-3, "moved {} m", x1.x - x0.x);
    assert_eq!((s.command_seq, s.state), (100, StateId::Active));
    assert_eq!(s.applied_force_n, [1.0, 0.0, 0.0]);
    assert_eq!(s.flags & (FLAG_STALE | FLAG_SATURATED), 0);
    assert!(s.x_dot_m_per_s[0] > 0.0);
    // Silence: 10 ms at full force, then the ramp, then nothing.
    run(&mut app, &mut plant, &mut NoUser, &mut t, 10, |_, _| {});
    assert_eq!(app.haptic_state().applied_force_n[0], 1.0);
    run(&mut app, &mut plant, &mut NoUser, &mut t, 5, |_, _| {});
    let s = app.haptic_state();
    assert!(s.applied_force_n[0] > 0.0 && s.applied_force_n[0] < 1.0, "{s:?}");
    assert!(s.flags & FLAG_STALE != 0);
    run(&mut app, &mut plant, &mut NoUser, &mut t, 10, |_, _| {});
    let s = app.haptic_state();
    assert_eq!((s.applied_force_n, s.stale_count), ([0.0; 3], 1));
    assert!(s.command_age_us >= 24_000, "{s:?}");
    // A force the motors cannot give keeps its direction, scaled down.
    run(&mut app, &mut plant, &mut NoUser, &mut t, 1, |app, _| {
        assert!(app.force_command(1000, [0.0, -60.0, 80.0]));
    });
    let s = app.haptic_state();
    assert!(s.flags & FLAG_SATURATED != 0, "{s:?}");
    let f = Vector3::from(s.applied_force_n);
    assert!(f.norm() < 100.0 && f.norm() > 1.0, "{f}");
    assert!(
        (f.normalize() - Vector3::new(0.0, -0.6, 0.8)).norm() < 1e-5,
        "{f}"
    );
}

#[test]
fn a_local_model_floor_holds_a_pushing_user() {
    let (mut app, _) = homed_at(HOME);
    let mut plant = plant_at_rest([0.0, 0.0, 0.091]);
    let floor = Object {
        shape: Shape::Plane {
            point_m: [0.0, 0.0, 0.089],
            normal: [0.0, 0.0, 1.0],
        },
        material: Material {
            stiffness_n_per_m: 1000.0,
            damping_n_s_per_m: 5.0,
            friction: 0.0,
        },
    };
    // An incomplete upload is refused; the whole one is rendered from the
    // next tick on.
    assert_eq!(app.scene_object(1, 0, floor), Ok(()));
    assert_eq!(app.commit_scene(1, 2), Err(SceneRefusal::Missing { slot: 1 }));
    assert_eq!(app.commit_scene(1, 1), Ok(()));
    enable(&mut app, Strategy::LocalModel);
    let mut user = ScriptedPush {
        force_n: delta_core::nalgebra::Vector3::new(0.0, 0.0, -1.0),
        on_time_s: delta_core::nalgebra::Vector3::new(0.0, 0.0, 0.0),
    };
    let mut t = 1000;
    let mut zs = Vec::new();
    for _ in 0..1000 {
        run(&mut app, &mut plant, &mut user, &mut t, 1, |_, _| {});
        zs.push(plant.truth().x_m.z);
    }
    assert_eq!(app.haptic_state().scene_generation, 1);
    // Settled in the last 200 ms, about F/K = 1 mm into the floor (1.04 mm
    // measured: friction and the filtered velocity's damping leave a few %).
    let tail = &zs[800..];
    let (lo, hi) = tail
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), z| (a.min(*z), b.max(*z)));
    let depth_mm = (0.089 - tail.last().unwrap()) * 1e3;
    println!(
        "floor depth {depth_mm:.3} mm, tail range {:.4} mm",
        (hi - lo) * 1e3
    );
    assert!(hi - lo < 1e-4, "not settled: {:.4} mm", (hi - lo) * 1e3);
    assert!(depth_mm > 0.5 && depth_mm < 1.2, "{depth_mm} mm");
}

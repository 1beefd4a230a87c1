//! `host-sim identify` in process: the device's identification run on
//! simulated devices, the fit against the truth, and the controller's
//! parameter file it writes (issue 20, item 3; docs/bring-up.md).

use delta_link::{Client, ClientOptions};
use delta_proto::IdentPhase;
use delta_research::identification::identify;
use delta_research::identification::{LegParam, Param};
use host_sim::as_built::draw_as_built;
use host_sim::identify::{
    collect_link, gravity_check, identify_device, plant_of, prior_of, record_of, to_toml, truth_of,
};
use host_sim::params::Params;
use host_sim::run::device_config;

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn the_nominal_device_is_recovered() {
    let measured = Params::default();
    let plant = plant_of(&measured, 0);
    let (params, fit, _) = identify_device(&measured, &plant, 4).unwrap();
    assert!(fit.residual_rms_nm < 0.01 * fit.torque_rms_nm, "{fit:?}");
    assert!(fit.condition_number < 200.0, "{}", fit.condition_number);
    // Its true α is the nominal one: the common scale is exact here.
    for leg in 0..3 {
        for p in [
            LegParam::JointGravity,
            LegParam::Coulomb,
            LegParam::Viscous,
            LegParam::TorquePerVolt,
        ] {
            let e = fit.get(Param::Leg(leg, p));
            let t = truth_of(&plant, Param::Leg(leg, p));
            assert!(rel(e.value, t) < 0.05, "leg {leg} {p:?}: {} vs {t}", e.value);
            assert!(e.std > 0.0 && e.std < 0.05 * e.value.abs(), "{e:?}");
        }
    }
    // No heating on the nominal device: no drift found.
    assert!(
        fit.heating_drift_fraction.iter().all(|d| d.abs() < 0.005),
        "{:?}",
        fit.heating_drift_fraction
    );
    assert!(gravity_check(&measured, &plant, &fit).iter().all(|e| *e < 0.05));
    // The file parses back as a --params file with the identified legs.
    let back = Params::from_toml(&to_toml(&params)).unwrap();
    assert_eq!(back.leg_params(), params.leg_params());
    assert_eq!(back.device.force_zero_counts, params.device.force_zero_counts);
}

#[test]
fn as_built_devices_friction_in_volts_and_gravity_compensation() {
    let measured = Params::default();
    for seed in [1u64, 2] {
        let plant_params = draw_as_built(&measured, seed);
        let plant = plant_of(&plant_params, seed);
        let (_, fit, _) = identify_device(&measured, &plant, 4).unwrap();
        for leg in 0..3 {
            let alpha = |v: &dyn Fn(Param) -> f64| v(Param::Leg(leg, LegParam::TorquePerVolt));
            let est = |p| fit.get(p).value;
            let truth = |p| truth_of(&plant, p);
            // What the controller uses: f/α, the Coulomb friction in volts.
            let c = Param::Leg(leg, LegParam::Coulomb);
            let e = rel(est(c) / alpha(&est), truth(c) / alpha(&truth));
            assert!(e < 0.05, "device {seed} leg {leg}: Coulomb in volts off by {e}");
        }
        let g = gravity_check(&measured, &plant, &fit);
        assert!(
            g.iter().all(|e| *e < 0.15),
            "device {seed}: gravity compensation off by {g:?}"
        );
        // The windings warm during the run (heating on in every as-built
        // device): the fit sees α fall, and takes it out of the others.
        assert!(
            fit.heating_drift_fraction.iter().all(|d| *d > 0.0 && *d < 0.2),
            "device {seed}: {:?}",
            fit.heating_drift_fraction
        );
        for leg in 0..3 {
            let a = Param::Leg(leg, LegParam::TorquePerVolt);
            let p = Param::Leg(leg, LegParam::JointGravity);
            let e = rel(
                fit.get(p).value / fit.get(a).value,
                truth_of(&plant, p) / truth_of(&plant, a),
            );
            assert!(
                e < 0.05,
                "device {seed} leg {leg}: joint gravity in volts off by {e}"
            );
        }
    }
}

/// `identify --link`: through the protocol client on the device's own
/// session code (the loopback link), from power-up and homing, the samples
/// arrive in the lockstep replies and the fit recovers the nominal device.
#[test]
fn identification_over_a_link_homes_then_recovers_the_device() {
    let measured = Params::default();
    let plant = plant_of(&measured, 0);
    let session = delta_link::loopback::Loopback::new(device_config(&measured, 1000.0)).unwrap();
    let mut link = Client::connect(session, ClientOptions::default(), "loopback").unwrap();
    let c = collect_link(&mut link, &plant, 3).unwrap();
    let phases: Vec<IdentPhase> = c.samples.iter().map(|s| s.phase).collect();
    assert_eq!(phases.first(), Some(&IdentPhase::Tare));
    assert_eq!(phases.last(), Some(&IdentPhase::Done));
    // One sample per tick, none lost: their tick counters are consecutive.
    assert!(c.samples.windows(2).all(|w| w[1].tick == w[0].tick + 1));
    let (record, _) = record_of(&measured, &c, 1e-3).unwrap();
    let fit = identify(&prior_of(&measured), &record).unwrap();
    for leg in 0..3 {
        for p in [LegParam::JointGravity, LegParam::Coulomb] {
            let e = fit.get(Param::Leg(leg, p));
            let t = truth_of(&plant, Param::Leg(leg, p));
            assert!(rel(e.value, t) < 0.05, "leg {leg} {p:?}: {} vs {t}", e.value);
        }
    }
}

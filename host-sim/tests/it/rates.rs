//! The loop rate is a parameter: the walls scenario at 1, 2, 4 and 8 kHz
//! gives the same physical behaviour (contact times within 2 ms,
//! penetrations within 10 %), with the compensators and filters
//! re-discretised at each rate and the plant's integration step bounded in
//! time (not per tick).

use delta_core::control::Strategy;
use delta_link::{DeviceLink, InProcess};
use host_sim::params::Params;
use host_sim::record::Summary;
use host_sim::run::{device_config, sim_config, simulate, RunSpec};

const RATES_HZ: [f64; 4] = [1000.0, 2000.0, 4000.0, 8000.0];

fn walls(strategy: Strategy, rate_hz: f64) -> Summary {
    let params = Params::default();
    let spec = RunSpec {
        rate_hz,
        ..RunSpec::walls(strategy, 1.5, std::env::temp_dir())
    };
    let mut link = InProcess::new(device_config(&params, rate_hz)).expect("config");
    // The controller discretises its laws at the tick rate.
    assert_eq!(link.app().control_params().sample_rate_hz, rate_hz as f32);
    let sim = sim_config(&params, rate_hz, 1);
    assert!(sim.step_s() <= delta_sim::DEFAULT_MAX_STEP_S);
    let r = simulate(&spec, &params, &mut link as &mut dyn DeviceLink, sim, None).expect("run");
    r.summary
}

#[test]
fn walls_scenario_behaves_the_same_at_every_rate() {
    let runs: Vec<(f64, Summary)> = RATES_HZ
        .iter()
        .map(|&r| (r, walls(Strategy::Impedance, r)))
        .collect();
    let (_, base) = &runs[0];
    for (rate, m) in &runs {
        println!(
            "{rate:>5} Hz: contact {:?} / {:?} s, penetration {:.4} / {:.4} mm, max |U| {:.2} V, fault {:?}",
            m.contact_horizontal_s,
            m.contact_vertical_s,
            m.max_penetration_horizontal_m * 1e3,
            m.max_penetration_vertical_m * 1e3,
            m.max_abs_voltage_v,
            m.fault_time_s
        );
        assert_eq!(m.fault_time_s, None, "{rate} Hz faulted");
        for (t, t0) in [
            (m.contact_horizontal_s, base.contact_horizontal_s),
            (m.contact_vertical_s, base.contact_vertical_s),
        ] {
            let (t, t0) = (t.expect("contact"), t0.expect("contact"));
            assert!(
                (t - t0).abs() <= 2e-3,
                "{rate} Hz: contact at {t} s vs {t0} s at 1 kHz"
            );
        }
        for (p, p0) in [
            (m.max_penetration_horizontal_m, base.max_penetration_horizontal_m),
            (m.max_penetration_vertical_m, base.max_penetration_vertical_m),
        ] {
            assert!(p0 > 0.0);
            assert!(
                (p - p0).abs() <= 0.1 * p0,
                "{rate} Hz: penetration {p} m vs {p0} m at 1 kHz"
            );
        }
    }
}

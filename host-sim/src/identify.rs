//! `host-sim identify`: the identification run on the simulated device and
//! the fit (issue 20, item 3; `docs/bring-up.md`).
//!
//! 1. The excitation: candidate seeds of the device's Fourier trajectory
//!    ([`delta_controller::identify::Excitation`]) are ranked by the
//!    condition number of the regressor along their reference on the
//!    measured model ([`delta_research::identification::excitation_condition_number`],
//!    Swevers et al.); the best is run.
//! 2. The run: the controller (configured from the measured `--params`)
//!    and the plant (`--plant FILE`, `--as-built SEED` or the measured
//!    model) in process; [`delta_proto::Command::Identify`]; the device's
//!    [`delta_proto::IdentSample`]s are collected.
//! 3. The record: θ from the raw counts (the encoder reference read off the
//!    first sample's telemetry), the force from the raw counts tared on the
//!    Tare phase, the applied volts.
//! 4. The fit ([`delta_research::identification::identify`]) and the
//!    controller's parameters from it ([`controller_params`]): per-leg
//!    masses, motor constants and frictions in `[[legs]]`, the tare in
//!    `[device] force_zero_counts`.
//!
//! Outputs under `--out DIR`: `identified.toml` (a `--params` file),
//! `identification.json` (every parameter with its standard deviation, the
//! truth when the plant is simulated), `residuals.csv`, `residuals.png`,
//! `params.png` (simulated plants: identified over true) and `report.md`.
//! In process the simulated device is referenced at its true power-up
//! angles (no homing run): a stop offset's encoder error is not part of
//! what it measures. With `--link` ([`collect_link`]) the controller
//! behind the link homes first, from power-up, in lockstep with the plant.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::Report;

use clap::Args;
use delta_controller::identify::{Excitation, IdentifyConfig};
use delta_controller::HomingMode;
use delta_core::kinematics::inverse_kinematics;
use delta_core::legs::LegParams;
use delta_core::nalgebra::Vector3;
use delta_core::LEGS;
use delta_proto::{Command, IdentPhase, IdentSample, StateId};
use delta_research::identification::{self, Identified, LegParam, Param, Prior, Record};
use delta_sim::{NoUser, PlantSim, SimConfig};
use serde_json::json;

use crate::error::{HostError, IdentifyRunError, Result};
use crate::params::Params;
use crate::robustness::{Calibration, ParamError};
use crate::run::device_config;
use delta_link::{DeviceLink, InProcess, LinkSpec};

/// `identify` arguments.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// Output directory (created; existing files in it are not overwritten).
    #[arg(long)]
    pub out: PathBuf,
    /// Candidate excitation seeds ranked by condition number.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub candidates: u32,
    /// Run the identification on the controller behind this link (in
    /// lockstep with the simulated plant, from power-up and homing):
    /// in-process, qemu, pty or serial:PATH[@BAUD]. Without it the
    /// controller runs in process, referenced at the plant's true angles.
    #[arg(long, value_parser = crate::cli::parse_link)]
    pub link: Option<LinkSpec>,
}

/// The simulated device: its configuration (with its as-built physics) and
/// the parameters that describe it (the truth to compare with).
#[derive(Debug, Clone)]
pub struct Plant {
    /// The simulator's configuration.
    pub sim: SimConfig,
    /// Its true per-leg parameters (motors, frictions, lengths, masses).
    pub legs: [LegParams<f64>; LEGS],
}

/// The simulated device described by `plant` (the global `--plant` /
/// `--as-built`, else the controller's own parameters).
pub fn plant_of(plant: &Params, seed: u64) -> Plant {
    Plant {
        sim: crate::as_built::sim_config_of(plant, 1000.0, seed),
        legs: plant.leg_params(),
    }
}

/// The measured model's prior for the fit.
pub fn prior_of(measured: &Params) -> Prior {
    let alpha = measured.motor.alpha_nm_per_v();
    Prior {
        geometry: measured.model().geometry,
        gravity_m_per_s2: measured.world.gravity_m_per_s2,
        torque_per_volt_nm_per_v: [alpha; 3],
        dead_zone_rad_per_s: 0.05,
        cutoff_hz: 15.0,
    }
}

/// The excitation chosen by [`choose_excitation`].
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// The best seed.
    pub seed: u32,
    /// Its condition number.
    pub condition_number: f64,
    /// Every candidate: (seed, condition number).
    pub ranked: Vec<(u32, f64)>,
}

/// Ranks `candidates` seeds by the condition number of the regressor along
/// their reference trajectory (100 Hz, nominal voltages of the measured
/// model).
pub fn choose_excitation(measured: &Params, candidates: u32) -> Result<Choice> {
    let cfg = IdentifyConfig::default();
    let prior = prior_of(measured);
    let model = measured.model();
    let motor = measured.motor;
    let dt = 0.01;
    let home = measured.device_spec().home_m;
    let mut ranked = Vec::new();
    for seed in 1..=candidates {
        let e = Excitation::from_seed(seed, home.map(|v| v as f32), &cfg);
        let n = (f64::from(cfg.excite_s) / dt) as usize;
        let mut theta = Vec::with_capacity(n);
        for k in 0..n {
            let (x, _) = e.reference((k as f64 * dt) as f32);
            let x = Vector3::new(f64::from(x.x), f64::from(x.y), f64::from(x.z));
            let t = inverse_kinematics(&model.geometry, &x).map_err(HostError::Kinematics)?;
            theta.push([t.x, t.y, t.z]);
        }
        // Nominal voltages: U = (M θ̈ + C + G + β θ̇ + n c sgn θ̇)/α.
        let d: Vec<[Vec<f64>; 2]> = (0..3)
            .map(|j| {
                let s: Vec<f64> = theta.iter().map(|t| t[j]).collect();
                let v = identification::derivative(&s, dt);
                let a = identification::derivative(&v, dt);
                [v, a]
            })
            .collect();
        let mut volts = Vec::with_capacity(n);
        for (k, th) in theta.iter().enumerate() {
            let th = Vector3::from(*th);
            let v = Vector3::new(d[0][0][k], d[1][0][k], d[2][0][k]);
            let a = Vector3::new(d[0][1][k], d[1][1][k], d[2][1][k]);
            let terms = model.equation_terms(&th, &v).map_err(HostError::Dynamics)?;
            let tau = terms.mass * a + terms.bias_nm + terms.gravity_nm;
            let u = (0..3).map(|j| {
                (tau[j]
                    + motor.beta_nm_s_per_rad() * v[j]
                    + motor.gear_ratio * motor.dry_friction_nm * v[j].signum())
                    / motor.alpha_nm_per_v()
            });
            let mut out = [0.0; 3];
            for (o, u) in out.iter_mut().zip(u) {
                *o = u;
            }
            volts.push(out);
        }
        let c = identification::excitation_condition_number(&prior, &theta, &volts, dt)
            .map_err(HostError::Identification)?;
        ranked.push((seed, c));
    }
    let best = ranked
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(|| HostError::input("--candidates: at least one"))?;
    Ok(Choice {
        seed: best.0,
        condition_number: best.1,
        ranked,
    })
}

/// What the device streamed in one identification run.
#[derive(Debug, Clone)]
pub struct Collected {
    /// The samples, in tick order.
    pub samples: Vec<IdentSample>,
    /// θ of the first sample as the controller estimated it, rad (the
    /// encoder reference).
    pub first_theta_rad: [f64; 3],
}

/// Runs the identification mode of a controller configured from
/// `measured` on `plant` with excitation `seed`, in process (referenced at
/// the plant's true power-up angles: no homing run).
pub fn collect(measured: &Params, plant: &Plant, seed: u32) -> Result<Collected> {
    let home = Vector3::from(measured.device_spec().home_m);
    let (sim, _) = PlantSim::at_rest(plant.sim, &home)?;
    let theta0 = sim.truth().theta_rad;
    let mut config = device_config(measured, plant.sim.control_rate_hz);
    config.homing.mode = HomingMode::AssumeAtPower {
        theta_rad: [theta0.x as f32, theta0.y as f32, theta0.z as f32],
    };
    let mut link = InProcess::new(config)?;
    collect_on(&mut link, sim, seed)
}

/// Runs the identification mode of the controller behind `link` in
/// lockstep with the simulated `plant`, from power-up: Home, then
/// `Command::Identify { seed }` once the device is Idle; collects the
/// [`IdentSample`]s of the replies (`--link`).
pub fn collect_link(link: &mut dyn DeviceLink, plant: &Plant, seed: u32) -> Result<Collected> {
    let sim = PlantSim::power_up(plant.sim)?;
    collect_on(link, sim, seed)
}

fn collect_on(link: &mut dyn DeviceLink, mut sim: PlantSim, seed: u32) -> Result<Collected> {
    link.command(Command::Home)?;
    let period_us = link.period_us();
    let mut samples = Vec::new();
    let mut first_theta_rad = [0.0; 3];
    let mut started = false;
    let mut idle_ticks = 0u32;
    // Homing (≤ 20 s) and the run (≈ 25 s) at 1 kHz fit well inside this.
    let max_ticks = 120_000_000 / period_us.max(1);
    for k in 0..max_ticks {
        let reply = link.tick(k * period_us, &sim.sensors())?;
        let state = reply.telemetry.state;
        if let Some(s) = reply.ident {
            if samples.is_empty() {
                first_theta_rad = reply.telemetry.theta_rad.map(f64::from);
            }
            samples.push(s);
            if s.phase == IdentPhase::Done {
                return Ok(Collected {
                    samples,
                    first_theta_rad,
                });
            }
        }
        if state == StateId::Identifying && reply.ident.is_none() {
            return Err(HostError::Identify(IdentifyRunError::NoSamplesOnLink {
                link: link.name(),
            }));
        }
        if state == StateId::Fault {
            return Err(HostError::Identify(IdentifyRunError::Fault {
                samples: samples.len(),
                fault_flags: reply.telemetry.fault_flags,
            }));
        }
        // The second Idle tick: the first one gave the position estimate
        // the command needs.
        idle_ticks = if state == StateId::Idle { idle_ticks + 1 } else { 0 };
        if !started && idle_ticks >= 2 {
            link.command(Command::Identify { seed })?;
            started = true;
        }
        sim.step(&reply.actuation, &mut NoUser)?;
    }
    Err(HostError::Identify(IdentifyRunError::DidNotEnd))
}

/// The fit's record (Excite phase) and the tare (mean force counts of the
/// Tare phase) from the streamed samples.
pub fn record_of(measured: &Params, c: &Collected, period_s: f64) -> Result<(Record, [i32; 3])> {
    let spec = measured.device_spec();
    let rad_per_count = spec.rad_per_count();
    let first = c
        .samples
        .first()
        .ok_or(HostError::Identify(IdentifyRunError::NoSamples))?;
    let offset: [f64; 3] =
        std::array::from_fn(|j| c.first_theta_rad[j] - f64::from(first.encoder_counts[j]) * rad_per_count);
    let tare_samples: Vec<&IdentSample> = c.samples.iter().filter(|s| s.phase == IdentPhase::Tare).collect();
    if tare_samples.is_empty() {
        return Err(HostError::Identify(IdentifyRunError::NoTareSamples));
    }
    let tare: [i32; 3] = std::array::from_fn(|j| {
        let sum: f64 = tare_samples.iter().map(|s| f64::from(s.force_counts[j])).sum();
        (sum / tare_samples.len() as f64).round() as i32
    });
    let mut record = Record {
        period_s,
        ..Record::default()
    };
    for s in c.samples.iter().filter(|s| s.phase == IdentPhase::Excite) {
        record.theta_rad.push(std::array::from_fn(|j| {
            offset[j] + f64::from(s.encoder_counts[j]) * rad_per_count
        }));
        record.voltage_v.push(s.voltage_v.map(f64::from));
        record.force_n.push(std::array::from_fn(|j| {
            f64::from(i32::from(s.force_counts[j]) - tare[j]) * spec.force_n_per_count
        }));
    }
    Ok((record, tare))
}

/// The controller's parameters from the fit: the measured file with
/// per-leg masses, motor constants and frictions (`[[legs]]`), the
/// platform mass and the tare. A value the fit cannot give a physical
/// meaning (a negative mass or friction) keeps the measured one. Offline.
pub fn controller_params(measured: &Params, fit: &Identified, tare_counts: [i32; 3]) -> Params {
    let mut out = measured.clone();
    let model = measured.model();
    let g = &model.geometry;
    let inertia = &model.inertia;
    let motor = measured.motor;
    let n = motor.gear_ratio;
    let grav = measured.world.gravity_m_per_s2;
    let mut legs = measured.leg_params();
    let mut rods_share = 0.0;
    for (i, leg) in legs.iter_mut().enumerate() {
        let v = |p| fit.get(Param::Leg(i, p)).value;
        let (a1, a2) = (g.lower_arm_of(i), g.rod_of(i));
        // The model's centres of mass are shared (delta_core::dynamics).
        let (d, d1) = (inertia.rod_com_m, inertia.lower_link_com_m);
        // The rods' masses are not identifiable apart (module
        // documentation of delta_research::identification): the measured
        // file's; γ_i then gives the lower link's mass.
        let mr = 2.0 * inertia.rod_mass_of(i);
        let m1 = (v(LegParam::JointGravity) / grav - mr * a1 * (1.0 - d / a2)) / d1;
        if m1 > 0.0 {
            leg.lower_link_mass_kg = Some(m1);
        }
        rods_share += mr * d / a2;
        // α = n K_T/R with the datasheet R; K_v = K_T in SI.
        let r = leg.resistance_ohm.unwrap_or(motor.resistance_ohm);
        let kt = v(LegParam::TorquePerVolt) * r / n;
        leg.torque_constant_nm_per_a = Some(kt);
        leg.back_emf_v_s_per_rad = Some(kt);
        let b = (v(LegParam::Viscous) - n * n * kt * kt / r) / (n * n);
        leg.viscous_friction_nm_s_per_rad = Some(b.max(0.0));
        let c = v(LegParam::Coulomb) / n;
        if c > 0.0 {
            leg.dry_friction_nm = Some(c);
        }
        // The plant-only keys are not the controller's.
        leg.backlash_rad = None;
        leg.stop_offset_rad = None;
    }
    // The controller's output stage has one motor model for the three legs
    // (DeviceSpec::motor): it gets the legs' mean friction; their mean α is
    // the nominal one by construction (the common scale).
    let mean = |f: &dyn Fn(&LegParams<f64>) -> Option<f64>, shared: f64| {
        let v: Vec<f64> = legs.iter().filter_map(f).collect();
        if v.is_empty() {
            shared
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    out.motor.dry_friction_nm = mean(&|l| l.dry_friction_nm, motor.dry_friction_nm);
    out.motor.viscous_friction_nm_s_per_rad = mean(
        &|l| l.viscous_friction_nm_s_per_rad,
        motor.viscous_friction_nm_s_per_rad,
    );
    let mp = fit.get(Param::PlatformGravity).value / grav - rods_share;
    if mp > 0.0 {
        out.inertia.platform_mass_kg = mp;
    }
    out.device.force_zero_counts =
        tare_counts.map(|c| c.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16);
    out.set_leg_params(legs);
    out
}

/// The whole in-process pipeline for one device: choose the excitation,
/// run it, fit, and the controller's parameters (`robustness` calls this
/// for its calibrated rows).
pub fn identify_device(
    measured: &Params,
    plant: &Plant,
    candidates: u32,
) -> Result<(Params, Identified, u32)> {
    let seed = choose_excitation(measured, candidates)?.seed;
    let c = collect(measured, plant, seed)?;
    let (record, tare) = record_of(measured, &c, 1.0 / plant.sim.control_rate_hz)?;
    let fit = identification::identify(&prior_of(measured), &record).map_err(HostError::Identification)?;
    Ok((controller_params(measured, &fit, tare), fit, seed))
}

/// The true value of `param` on `plant` (the simulated device), in the
/// fit's units (its base parameters, `delta_research::identification::base_parameters`).
pub fn truth_of(plant: &Plant, param: Param) -> f64 {
    let motors = std::array::from_fn(|i| plant.legs[i].motor(&plant.sim.spec.motor));
    identification::base_parameters(&plant.sim.model, &motors)[param.index()]
}

/// The gravity-compensation voltages G_i(θ)/α_i the fit implies against
/// the truth's, at home and the eight corners of the identification box:
/// per leg the largest error relative to the largest true voltage of that
/// leg over those points (a leg's gravity torque crosses zero inside the
/// box, where a pointwise relative error means nothing): what the
/// controller's gravity compensation gets wrong. Offline.
pub fn gravity_check(measured: &Params, plant: &Plant, fit: &Identified) -> [f64; LEGS] {
    let cfg = IdentifyConfig::default();
    let home = Vector3::from(measured.device_spec().home_m);
    let motors = std::array::from_fn(|i| plant.legs[i].motor(&plant.sim.spec.motor));
    let truth = identification::base_parameters(&plant.sim.model, &motors);
    let est: Vec<f64> = fit.params.iter().map(|e| e.value).collect();
    let volts = |pi: &[f64], geometry: &delta_core::Geometry<f64>, x: &Vector3<f64>| -> Option<[f64; LEGS]> {
        let theta = inverse_kinematics(geometry, x).ok()?;
        let c = delta_core::configuration::Configuration::of(geometry, &theta).ok()?;
        Some(std::array::from_fn(|i| {
            let g = pi[Param::Leg(i, LegParam::JointGravity).index()] * -theta[i].sin()
                + pi[Param::PlatformGravity.index()] * c.jacobian[(2, i)];
            g / pi[Param::Leg(i, LegParam::TorquePerVolt).index()]
        }))
    };
    let mut worst = [0.0f64; LEGS];
    let mut scale = [0.0f64; LEGS];
    let h = cfg.box_half_extents_m.map(f64::from);
    for corner in 0..9u32 {
        let offset = if corner == 8 {
            Vector3::zeros()
        } else {
            Vector3::new(
                if corner & 1 == 0 { -h[0] } else { h[0] },
                if corner & 2 == 0 { -h[1] } else { h[1] },
                if corner & 4 == 0 { -h[2] } else { h[2] },
            )
        };
        let x = home + offset;
        if let (Some(a), Some(b)) = (
            volts(&est, &measured.model().geometry, &x),
            volts(&truth, &plant.sim.model.geometry, &x),
        ) {
            for i in 0..LEGS {
                worst[i] = worst[i].max((a[i] - b[i]).abs());
                scale[i] = scale[i].max(b[i].abs());
            }
        }
    }
    std::array::from_fn(|i| worst[i] / scale[i])
}

/// The calibration hook of `host-sim robustness`
/// ([`crate::robustness::Calibrate`]): identify device `seed` described by
/// `plant` with the controller's `controller` parameters (the measured
/// lengths) and return the controller parameters of the fit.
pub fn calibrate(controller: &Params, plant: &Params, seed: u64) -> Result<Calibration> {
    let measured = measured_lengths(controller, plant);
    let device = plant_of(plant, seed);
    let (params, fit, _) = identify_device(&measured, &device, 8)?;
    Ok(Calibration {
        params,
        errors: accuracy(&measured, &device, &fit),
    })
}

/// Caliper resolution the simulated builder reads lengths to, m (0.01 mm).
pub const CALIPER_RESOLUTION_M: f64 = 1e-5;

/// What a builder measures of the device `plant` with calipers: the
/// controller's file `controller` with each leg's a_1 and a_2 set to the
/// plant's, rounded to [`CALIPER_RESOLUTION_M`] (step 1 of
/// docs/bring-up.md). The rest (masses, motors, friction) stays nominal.
pub fn measured_lengths(controller: &Params, plant: &Params) -> Params {
    let mut measured = controller.clone();
    measured.plant = None;
    let round = |v: f64| (v / CALIPER_RESOLUTION_M).round() * CALIPER_RESOLUTION_M;
    let truth = plant.model().geometry;
    let mut legs = measured.leg_params();
    for (i, leg) in legs.iter_mut().enumerate() {
        leg.lower_arm_m = Some(round(truth.lower_arm_of(i)));
        leg.rod_m = Some(round(truth.rod_of(i)));
    }
    measured.set_leg_params(legs);
    measured
}

/// The fit against the simulated device's truth, per base parameter
/// ([`ParamError`]) and the gravity-compensation check
/// ([`gravity_check`], as `legs[i].gravity_voltage`).
pub fn accuracy(measured: &Params, plant: &Plant, fit: &Identified) -> Vec<ParamError> {
    let truth: Vec<f64> = Param::all().iter().map(|p| truth_of(plant, *p)).collect();
    let est: Vec<f64> = fit.params.iter().map(|e| e.value).collect();
    // What the controller uses is the parameter in volts: ÷ the leg's α
    // (the platform terms: ÷ the mean α). Independent of the common scale.
    let alpha = |pi: &[f64], p: Param| match p {
        Param::Leg(i, _) => pi[Param::Leg(i, LegParam::TorquePerVolt).index()],
        _ => {
            (0..LEGS)
                .map(|i| pi[Param::Leg(i, LegParam::TorquePerVolt).index()])
                .sum::<f64>()
                / LEGS as f64
        }
    };
    let mut out: Vec<ParamError> = Param::all()
        .iter()
        .map(|&p| {
            let (e, t) = (est[p.index()], truth[p.index()]);
            let volts = match p {
                Param::Leg(_, LegParam::TorquePerVolt) => None,
                _ => Some(((e / alpha(&est, p)) / (t / alpha(&truth, p)) - 1.0).abs()),
            };
            ParamError {
                name: p.name(),
                kind: kind_of(p),
                si: ((e - t) / t).abs(),
                volts,
            }
        })
        .collect();
    for (i, g) in gravity_check(measured, plant, fit).iter().enumerate() {
        out.push(ParamError {
            name: format!("legs[{i}].gravity_voltage"),
            kind: "gravity_voltage",
            si: *g,
            volts: Some(*g),
        });
    }
    out
}

/// The group a parameter's error is summarised in.
fn kind_of(p: Param) -> &'static str {
    match p {
        Param::Leg(_, LegParam::JointGravity) => "joint_gravity",
        Param::Leg(_, LegParam::Coulomb) => "coulomb",
        Param::Leg(_, LegParam::Viscous) => "viscous",
        Param::Leg(_, LegParam::TorquePerVolt) => "torque_per_volt",
        Param::Leg(_, _) => "inertia",
        Param::PlatformMass => "inertia",
        Param::PlatformGravity => "platform_gravity",
    }
}

/// `host-sim identify`.
pub fn run(params: &Params, args: &IdentifyArgs, json_out: bool) -> Result<Report> {
    let mut measured = params.clone();
    let simulated = params.plant.is_some();
    let plant_params = measured.plant.take().map_or_else(|| params.clone(), |p| *p);
    // On the simulator, lengths the measured file leaves out are read off
    // the simulated device as calipers would (docs/bring-up.md, step 1).
    let lengths_given = measured
        .leg_params()
        .iter()
        .all(|l| l.lower_arm_m.is_some() && l.rod_m.is_some());
    if simulated && !lengths_given {
        measured = measured_lengths(&measured, &plant_params);
    }
    let measured = &measured;
    if args.out.join("identified.toml").exists() {
        return Err(HostError::input(format!(
            "--out {}: identified.toml exists (not overwritten)",
            args.out.display()
        )));
    }
    let mut plant_params = plant_params;
    plant_params.plant = None;
    let plant = plant_of(&plant_params, 0);
    std::fs::create_dir_all(&args.out).map_err(|e| HostError::io(&args.out, e))?;
    if !json_out {
        eprintln!(
            "identify: ranking {} excitations by condition number …",
            args.candidates
        );
    }
    let Choice {
        seed,
        condition_number: cond,
        ranked,
    } = choose_excitation(measured, args.candidates)?;
    if !json_out {
        eprintln!("identify: excitation seed {seed} (condition number {cond:.1}); running it …");
    }
    let (c, link_name) = match &args.link {
        None => (collect(measured, &plant, seed)?, "none (in process)".to_string()),
        Some(spec) => {
            let mut link = crate::run::open_link(spec, measured, plant.sim.control_rate_hz)?;
            let c = collect_link(link.as_mut(), &plant, seed)?;
            let _ = link.finish()?;
            (c, link.name())
        }
    };
    let (record, tare) = record_of(measured, &c, 1.0 / plant.sim.control_rate_hz)?;
    let fit = identification::identify(&prior_of(measured), &record).map_err(HostError::Identification)?;
    let params = controller_params(measured, &fit, tare);
    let rows: Vec<serde_json::Value> = fit
        .params
        .iter()
        .map(|e| {
            let truth = truth_of(&plant, e.param);
            json!({
                "name": e.param.name(),
                "value": e.value,
                "std": e.std,
                "truth": if simulated && truth.is_finite() { json!(truth) } else { json!(null) },
                "error_fraction": if simulated && truth.is_finite() && truth != 0.0 { json!((e.value - truth) / truth) } else { json!(null) },
            })
        })
        .collect();
    let gravity = gravity_check(measured, &plant, &fit);
    let summary = json!({
        "excitation_seed": seed,
        "link": link_name,
        "gravity_voltage_error_fraction": if simulated { json!(gravity) } else { json!(null) },
        "condition_number": fit.condition_number,
        "candidates": ranked.iter().map(|(s, c)| json!({"seed": s, "condition_number": c})).collect::<Vec<_>>(),
        "rows": fit.rows,
        "residual_rms_nm": fit.residual_rms_nm,
        "torque_rms_nm": fit.torque_rms_nm,
        "heating_drift_fraction": fit.heating_drift_fraction,
        "tare_counts": tare,
        "params": rows,
        "measured_lengths_m": measured.leg_params().map(|l| [l.lower_arm_m, l.rod_m]),
    });
    write_new(&args.out.join("identified.toml"), &to_toml(&params))?;
    write_new(
        &args.out.join("identification.json"),
        &serde_json::to_string_pretty(&summary).unwrap_or_default(),
    )?;
    let mut csv = String::from("t_s,joint,residual_nm\n");
    for (t, j, r) in &fit.residuals {
        let _ = writeln!(csv, "{t:.4},{j},{r:.6e}");
    }
    write_new(&args.out.join("residuals.csv"), &csv)?;
    let residuals_png = args.out.join("residuals.png");
    plot_residuals(&fit, &residuals_png)?;
    let mut plots = vec!["residuals.png"];
    if simulated {
        let truth: Vec<f64> = Param::all().iter().map(|p| truth_of(&plant, *p)).collect();
        plot_against_truth(&fit, &truth, &args.out.join("params.png"))?;
        plots.push("params.png");
    }
    let mut page = report(&fit, &summary);
    for p in &plots {
        let _ = writeln!(page, "\n![{p}]({p})");
    }
    write_new(&args.out.join("report.md"), &page)?;
    let text = format!(
        "{}\nwrote {}\n",
        report(&fit, &summary),
        args.out.join("identified.toml").display()
    );
    Ok(Report { json: summary, text })
}

fn write_new(path: &Path, text: &str) -> Result<()> {
    if path.exists() {
        return Err(HostError::input(format!(
            "{}: exists (not overwritten)",
            path.display()
        )));
    }
    std::fs::write(path, text).map_err(|e| HostError::io(path, e))
}

/// The report page: the fit's quality and every parameter.
fn report(fit: &Identified, summary: &serde_json::Value) -> String {
    let mut s = String::from("# Identification\n\n");
    let _ = writeln!(
        s,
        "Excitation seed {} (condition number {:.1} of the scaled regressor); {} joint equations; residual {:.4} N·m RMS against {:.4} N·m RMS measured torque ({:.1} %).\n",
        summary["excitation_seed"],
        fit.condition_number,
        fit.rows,
        fit.residual_rms_nm,
        fit.torque_rms_nm,
        100.0 * fit.residual_rms_nm / fit.torque_rms_nm.max(1e-12)
    );
    // Residual per joint and per second: where the model misses.
    let mut per_joint = [(0.0, 0usize); 3];
    for (_, j, r) in &fit.residuals {
        per_joint[*j].0 += r * r;
        per_joint[*j].1 += 1;
    }
    for (j, (ss, n)) in per_joint.iter().enumerate() {
        let _ = writeln!(
            s,
            "- joint {j}: residual {:.4} N·m RMS over {n} rows; torque per volt fell {:.2} % during the run (winding heating)",
            (ss / (*n).max(1) as f64).sqrt(),
            100.0 * fit.heating_drift_fraction[j]
        );
    }
    s.push_str("\n| parameter | value | std | truth | error |\n|---|---|---|---|---|\n");
    if let Some(rows) = summary["params"].as_array() {
        for r in rows {
            let f = |k: &str| r[k].as_f64().map_or("–".into(), |v| format!("{v:.4e}"));
            let e = r["error_fraction"]
                .as_f64()
                .map_or("–".into(), |v| format!("{:+.1} %", 100.0 * v));
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} |",
                r["name"].as_str().unwrap_or(""),
                f("value"),
                f("std"),
                f("truth"),
                e
            );
        }
    }
    s
}

/// `identified.toml`: the tables the controller reads.
pub fn to_toml(p: &Params) -> String {
    let mut s = String::from("# Written by `host-sim identify` (docs/bring-up.md): the measured lengths,\n# the identified masses, motor constants, frictions and force tare.\n");
    let g = &p.geometry;
    let _ = writeln!(
        s,
        "[geometry]\nbase_side_m = {:e}\nplatform_side_m = {:e}\nlower_arm_m = {:e}\nrod_m = {:e}\nrod_spacing_m = {:e}\n",
        g.base_side_m, g.platform_side_m, g.lower_arm_m, g.rod_m, g.rod_spacing_m
    );
    let i = &p.inertia;
    let _ = writeln!(
        s,
        "[inertia]\nlower_link_mass_kg = {:e}\nrod_mass_kg = {:e}\nlower_link_com_m = {:e}\nrod_com_m = {:e}\nlower_link_inertia_x_kgm2 = {:e}\nrod_inertia_x_kgm2 = {:e}\nrod_inertia_y_kgm2 = {:e}\nrod_inertia_z_kgm2 = {:e}\nplatform_mass_kg = {:e}\nactuator_inertia_kgm2 = {:e}\n",
        i.lower_link_mass_kg,
        i.rod_mass_kg,
        i.lower_link_com_m,
        i.rod_com_m,
        i.lower_link_inertia_x_kgm2,
        i.rod_inertia_x_kgm2,
        i.rod_inertia_y_kgm2,
        i.rod_inertia_z_kgm2,
        i.platform_mass_kg,
        i.actuator_inertia_kgm2
    );
    let m = &p.motor;
    let _ = writeln!(
        s,
        "[motor]\ngear_ratio = {:e}\nresistance_ohm = {:e}\nback_emf_v_s_per_rad = {:e}\ntorque_constant_nm_per_a = {:e}\nviscous_friction_nm_s_per_rad = {:e}\nrotor_inertia_kgm2 = {:e}\ndry_friction_nm = {:e}\nsupply_v = {:e}\nfriction_smoothing_rad_per_s = {:e}\n",
        m.gear_ratio,
        m.resistance_ohm,
        m.back_emf_v_s_per_rad,
        m.torque_constant_nm_per_a,
        m.viscous_friction_nm_s_per_rad,
        m.rotor_inertia_kgm2,
        m.dry_friction_nm,
        m.supply_v,
        m.friction_smoothing_rad_per_s
    );
    let _ = writeln!(s, "[world]\ngravity_m_per_s2 = {:e}\n", p.world.gravity_m_per_s2);
    let z = p.device.force_zero_counts;
    let _ = writeln!(
        s,
        "[device]\nforce_zero_counts = [{}, {}, {}]\n",
        z[0], z[1], z[2]
    );
    for leg in p.leg_params() {
        s.push_str("[[legs]]\n");
        for (k, v) in [
            ("lower_arm_m", leg.lower_arm_m),
            ("rod_m", leg.rod_m),
            ("lower_link_mass_kg", leg.lower_link_mass_kg),
            ("rod_mass_kg", leg.rod_mass_kg),
            ("torque_constant_nm_per_a", leg.torque_constant_nm_per_a),
            ("back_emf_v_s_per_rad", leg.back_emf_v_s_per_rad),
            ("resistance_ohm", leg.resistance_ohm),
            ("dry_friction_nm", leg.dry_friction_nm),
            ("viscous_friction_nm_s_per_rad", leg.viscous_friction_nm_s_per_rad),
        ] {
            if let Some(v) = v {
                let _ = writeln!(s, "{k} = {v:e}");
            }
        }
        s.push('\n');
    }
    s
}

/// `residuals.png`: the fit's residual torque against time, one panel per
/// joint (every 10th row), with its RMS. Offline.
pub fn plot_residuals(fit: &Identified, path: &Path) -> Result<()> {
    use plotters::prelude::*;
    crate::plots::ensure_font();
    let err = crate::plots::PlotError::at(path);
    let root = BitMapBackend::new(path, (1200, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let hi = fit.residuals.iter().map(|(_, _, r)| r.abs()).fold(1e-6, f64::max);
    let t_max = fit.residuals.iter().map(|(t, _, _)| *t).fold(1e-3, f64::max);
    let colours = [RGBColor(0, 90, 200), RGBColor(200, 40, 40), RGBColor(20, 150, 60)];
    for (j, area) in root.split_evenly((3, 1)).iter().enumerate() {
        let pts: Vec<(f64, f64)> = fit
            .residuals
            .iter()
            .filter(|(_, joint, _)| *joint == j)
            .step_by(10)
            .map(|(t, _, r)| (*t, *r))
            .collect();
        let rms = (pts.iter().map(|(_, r)| r * r).sum::<f64>() / pts.len().max(1) as f64).sqrt();
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("joint {j}: residual torque, N·m (RMS {rms:.2e})"),
                ("sans-serif", 18),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_max, -hi..hi)
            .map_err(err)?;
        chart.configure_mesh().x_desc("t, s").draw().map_err(err)?;
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 1, colours[j].filled())))
            .map_err(err)?;
    }
    Ok(root.present().map_err(err)?)
}

/// `params.png`: each identified base parameter over the truth (1 is
/// exact), with ±2σ, where the truth is known (the simulator). Offline.
pub fn plot_against_truth(fit: &Identified, truth: &[f64], path: &Path) -> Result<()> {
    use plotters::prelude::*;
    crate::plots::ensure_font();
    let err = crate::plots::PlotError::at(path);
    let root = BitMapBackend::new(path, (1400, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let ratio: Vec<(f64, f64)> = fit
        .params
        .iter()
        .zip(truth)
        .map(|(e, t)| (e.value / t, 2.0 * e.std / t.abs()))
        .collect();
    let (lo, hi) = ratio
        .iter()
        .filter(|(r, s)| r.is_finite() && s.is_finite())
        .fold((0.8f64, 1.2f64), |(lo, hi), (r, s)| {
            (lo.min(r - s).max(-1.0), hi.max(r + s).min(3.0))
        });
    let n = ratio.len();
    let names: Vec<String> = fit.params.iter().map(|e| e.param.name()).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "identified / true base parameter (bars), ±2σ (lines); green: 0.95-1.05",
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(170)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 0.01 && i >= 0.0 && (i as usize) < names.len() {
                names[i as usize].clone()
            } else {
                String::new()
            }
        })
        .x_label_style(
            ("sans-serif", 12)
                .into_font()
                .transform(plotters::style::FontTransform::Rotate90),
        )
        .draw()
        .map_err(err)?;
    let band = RGBColor(20, 150, 60);
    for y in [0.95, 1.05] {
        chart
            .draw_series(LineSeries::new(vec![(-0.5, y), (n as f64 - 0.5, y)], band))
            .map_err(err)?;
    }
    let blue = RGBColor(0, 90, 200);
    for (i, (r, s)) in ratio.iter().enumerate() {
        if !r.is_finite() {
            continue;
        }
        let x = i as f64;
        let r = r.clamp(lo, hi);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x - 0.3, 1.0f64.clamp(lo, hi)), (x + 0.3, r)],
                blue.mix(0.6).filled(),
            )))
            .map_err(err)?;
        if s.is_finite() {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, (r - s).clamp(lo, hi)), (x, (r + s).clamp(lo, hi))],
                    BLACK.stroke_width(2),
                )))
                .map_err(err)?;
        }
    }
    Ok(root.present().map_err(err)?)
}

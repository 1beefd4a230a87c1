//! `host-sim analyze`: prints the closed-loop poles of the position (7.2)
//! and force (7.3) loops that [`delta_research::poles::analyse`] computes
//! (the printed plants and our linearised model; the method, the sign of the
//! force loop and the model's reading are documented there).

use std::fmt::Write as _;

use delta_research::poles::{analyse, printed_force_plant, stable, worst_relative_distance, C64};
use serde_json::{json, Value};

use crate::cli::AnalyzeArgs;
use crate::error::HostError;
use crate::params::Params;
use crate::Report;

fn poles_json(p: &[C64]) -> Value {
    Value::Array(p.iter().map(|z| json!([z.re, z.im])).collect())
}

fn fmt_pole(z: &C64) -> String {
    if z.im == 0.0 {
        format!("{:.1}", z.re)
    } else {
        format!("{:.1}{:+.1}i", z.re, z.im)
    }
}

fn fmt_poles(p: &[C64]) -> String {
    p.iter().map(fmt_pole).collect::<Vec<_>>().join(", ")
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// The lines of axis `k` of a loop: its printed-data, listed, model and
/// fixed-mode poles.
fn axis_lines(text: &mut String, k: usize, [printed, listed, model, fixed]: [&[C64]; 4]) {
    let _ = writeln!(text, "  {}:", AXES[k].to_uppercase());
    let _ = writeln!(text, "    printed data  {}", fmt_poles(printed));
    let _ = writeln!(
        text,
        "    listed        {}   (worst rel. distance {:.1} %)",
        fmt_poles(listed),
        100.0 * worst_relative_distance(printed, listed)
    );
    let _ = writeln!(text, "    model         {}", fmt_poles(model));
    let _ = writeln!(text, "    model, fixed  {}", fmt_poles(fixed));
}

/// Runs `host-sim analyze`.
pub fn run(params: &Params, _args: &AnalyzeArgs) -> Result<Report, HostError> {
    let p = analyse(params.model(), params.motor, params.sensor)?;
    let comp_notes: Vec<String> = p
        .preset_mismatches
        .iter()
        .map(|m| {
            if m.force {
                format!("force {} preset differs from (7.3.4)-(7.3.7)", AXES[m.axis])
            } else {
                format!("position {} preset differs from (7.2.4)-(7.2.7)", AXES[m.axis])
            }
        })
        .collect();
    let axes_json =
        |v: &[Vec<C64>]| json!({ "x": poles_json(&v[0]), "y": poles_json(&v[1]), "z": poles_json(&v[2]) });
    let dist_json = |ours: &[Vec<C64>], listed: &[Vec<C64>]| {
        json!({
            "x": worst_relative_distance(&ours[0], &listed[0]),
            "y": worst_relative_distance(&ours[1], &listed[1]),
            "z": worst_relative_distance(&ours[2], &listed[2]),
        })
    };
    let reading = json!({
        "position": "unity negative feedback, characteristic polynomial den_P den_C + K num_P num_C",
        "force": "compensator acts on F_m - F_ref (negative feedback on -P): den_P den_C - K num_P num_C; \
                  on F_ref - F_m the printed-data loop is unstable (see force_other_sign)",
        "xy_plants": "(7.2.1) and (7.2.2) are identical, so X and Y printed-data poles coincide; \
                      the dissertation lists different X and Y poles",
        "model_position": "12-state linearisation at (0,0,0.091) m, sensor free, F_ext = 0, input U = J^T e_k E_k, \
                           output x_k, compensator state appended; model.position lists the closed-loop eigenvalues the loop moves, \
                           model.fixed_modes those equal to open-loop eigenvalues (other axes' modes, unreachable or unseen \
                           from E_k, which minreal would cancel); all_loops_closed closes the three loops together",
        "model_force": "sensor mass held fixed (6 mechanism states), input U = J^T e_k E_k, output F_m,k, \
                        error F_m - F_ref as for the printed data; moved/fixed split as for the position loop",
    });
    let json = json!({
        "position": axes_json(&p.printed_position),
        "force": axes_json(&p.printed_force),
        "model": {
            "position": axes_json(&p.model_position),
            "force": axes_json(&p.model_force),
            "force_other_sign": axes_json(&p.model_force_other_sign),
            "fixed_modes": {
                "position": axes_json(&p.model_position_fixed),
                "force": axes_json(&p.model_force_fixed),
            },
            "all_loops_closed": {
                "position": poles_json(&p.model_position_all),
                "force": poles_json(&p.model_force_all),
            },
            "open_loop": {
                "position": poles_json(&p.open_position),
                "force": poles_json(&p.open_force),
            },
            "force_dc_gain_n_per_v": { "x": p.model_force_dc_gain_n_per_v[0], "y": p.model_force_dc_gain_n_per_v[1], "z": p.model_force_dc_gain_n_per_v[2] },
            "stable": {
                "position": p.model_position.iter().all(|p| stable(p)),
                "force": p.model_force.iter().all(|p| stable(p)),
                "force_other_sign": p.model_force_other_sign.iter().all(|p| stable(p)),
                "position_fixed_modes": p.model_position_fixed.iter().all(|p| stable(p)),
                "all_loops_closed": { "position": stable(&p.model_position_all), "force": stable(&p.model_force_all) },
            },
        },
        "force_other_sign": axes_json(&p.printed_force_other_sign),
        "printed_reference": {
            "position": axes_json(&p.listed_position),
            "force": axes_json(&p.listed_force),
        },
        "max_relative_distance_to_printed_reference": {
            "position": dist_json(&p.printed_position, &p.listed_position),
            "force": dist_json(&p.printed_force, &p.listed_force),
        },
        "compensators": {
            "position": p.position_compensators.iter().map(|c| json!([c.gain, c.zero_time_constant_s, c.pole_time_constant_s])).collect::<Vec<_>>(),
            "force": p.force_compensators.iter().map(|c| json!([c.gain, c.zero_time_constant_s, c.pole_time_constant_s])).collect::<Vec<_>>(),
            "match_printed": comp_notes.is_empty(),
            "notes": comp_notes,
        },
        "reading": reading,
    });

    let mut text = String::new();
    let _ = writeln!(text, "Closed-loop poles (rad/s), sorted by real part");
    let _ = writeln!(
        text,
        "  printed data: plants (7.2.1)-(7.2.3)/(7.3.1)-(7.3.3) with the printed compensators and gains"
    );
    let _ = writeln!(
        text,
        "  listed:       poles the dissertation prints after (7.2.7)/(7.3.7)"
    );
    let _ = writeln!(
        text,
        "  model:        our linearisation at (0, 0, 0.091) m, same compensators"
    );
    let _ = writeln!(
        text,
        "Compensators (gain, tau_z, tau_p) {} the printed ones",
        if comp_notes.is_empty() {
            "match"
        } else {
            "DIFFER from"
        }
    );
    for note in &comp_notes {
        let _ = writeln!(text, "  {note}");
    }
    let _ = writeln!(text, "\nPosition loop (7.2), gain 79100, unity negative feedback");
    for k in 0..3 {
        axis_lines(
            &mut text,
            k,
            [
                &p.printed_position[k],
                &p.listed_position[k],
                &p.model_position[k],
                &p.model_position_fixed[k],
            ],
        );
    }
    let _ = writeln!(
        text,
        "  (7.2.1) = (7.2.2): the printed data give the same poles for X and Y."
    );
    let _ = writeln!(text, "  model open loop  {}", fmt_poles(&p.open_position));
    let _ = writeln!(
        text,
        "  model, all three loops closed  {}",
        fmt_poles(&p.model_position_all)
    );
    let _ = writeln!(
        text,
        "\nForce loop (7.3), gain 220, compensator on F_m - F_ref (negative feedback on -P), sensor mass fixed"
    );
    for k in 0..3 {
        axis_lines(
            &mut text,
            k,
            [
                &p.printed_force[k],
                &p.listed_force[k],
                &p.model_force[k],
                &p.model_force_fixed[k],
            ],
        );
        let dc = p.model_force_dc_gain_n_per_v[k].map_or("n/a".to_string(), |g| format!("{g:.4}"));
        let _ = writeln!(text, "    model F_m/E DC gain {dc} N/V (printed plant: {:.4})", {
            let (n, d) = printed_force_plant(k);
            n[0] / d[d.len() - 1]
        });
    }
    let _ = writeln!(
        text,
        "  model open loop (sensor fixed)  {}",
        fmt_poles(&p.open_force)
    );
    let _ = writeln!(
        text,
        "  model, all three loops closed  {}",
        fmt_poles(&p.model_force_all)
    );
    let _ = writeln!(text, "  On F_ref - F_m instead (positive feedback on -P):");
    for (axis, (printed, model)) in AXES
        .iter()
        .zip(p.printed_force_other_sign.iter().zip(&p.model_force_other_sign))
    {
        let _ = writeln!(
            text,
            "    {} printed data {}   model {}",
            axis.to_uppercase(),
            fmt_poles(printed),
            fmt_poles(model)
        );
    }
    Ok(Report { json, text })
}

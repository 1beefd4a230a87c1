//! PNG plots of a run in the style of the dissertation's Gráficos 1-21:
//! positions, position vs reference, force vs reference, voltages with the
//! ±12 V limits. The font is embedded (DejaVu Sans, see `assets/`), so no
//! system font library is needed.

use std::fmt;
use std::path::{Path, PathBuf};

use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::record::Sample;

/// What the bitmap renderer reports.
pub type RenderError = DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

/// Why a PNG plot could not be drawn or written.
#[derive(Debug)]
pub struct PlotError {
    /// The file.
    pub path: PathBuf,
    /// The renderer's error.
    pub source: RenderError,
}

impl PlotError {
    /// The error constructor for the plot written to `path` (for
    /// `map_err`).
    pub fn at(path: &Path) -> impl Fn(RenderError) -> PlotError + Copy + '_ {
        move |source| PlotError {
            path: path.to_path_buf(),
            source,
        }
    }
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "plot {}: {}", self.path.display(), self.source)
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

pub(crate) fn ensure_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The embedded file is a valid TrueType font; a failure here would
        // only lose the text, never the curves.
        let _ = register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

const COLOURS: [RGBColor; 3] = [RGBColor(0, 90, 200), RGBColor(200, 40, 40), RGBColor(20, 150, 60)];

/// One curve of a panel.
struct Curve<'a> {
    label: &'a str,
    colour: RGBColor,
    dashed: bool,
    value: Box<dyn Fn(&Sample) -> f64 + 'a>,
}

fn range(samples: &[Sample], curves: &[Curve<'_>], extra: &[f64]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in samples {
        for c in curves {
            let v = (c.value)(s);
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    for &v in extra {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-6);
    (lo - pad, hi + pad)
}

/// Draws stacked panels sharing the time axis into `path`.
fn draw(
    path: &Path,
    title: &str,
    samples: &[Sample],
    panels: &[(&str, Vec<Curve<'_>>, Vec<f64>)],
) -> Result<(), PlotError> {
    ensure_font();
    let err = PlotError::at(path);
    let height = 260 * panels.len() as u32 + 60;
    let root = BitMapBackend::new(path, (1000, height)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (top, body) = root.split_vertically(50);
    top.titled(title, ("sans-serif", 26)).map_err(err)?;
    let t_end = samples.last().map_or(1.0, |s| s.t_s).max(1e-3);
    let t_start = samples.first().map_or(0.0, |s| s.t_s).min(t_end - 1e-3);
    for (area, (ylabel, curves, hlines)) in body.split_evenly((panels.len(), 1)).iter().zip(panels) {
        let (lo, hi) = range(samples, curves, hlines);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(80)
            .build_cartesian_2d(t_start..t_end, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc(*ylabel)
            .draw()
            .map_err(err)?;
        for &h in hlines {
            chart
                .draw_series(DashedLineSeries::new(
                    [(t_start, h), (t_end, h)],
                    6,
                    4,
                    ShapeStyle::from(&BLACK).stroke_width(1),
                ))
                .map_err(err)?;
        }
        for c in curves {
            let pts = samples.iter().map(|s| (s.t_s, (c.value)(s)));
            let style = ShapeStyle::from(&c.colour).stroke_width(2);
            let colour = c.colour;
            let series = if c.dashed {
                chart.draw_series(DashedLineSeries::new(pts, 8, 5, style))
            } else {
                chart.draw_series(LineSeries::new(pts, style))
            }
            .map_err(err)?;
            series
                .label(c.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)
}

fn curve<'a>(label: &'a str, colour: RGBColor, dashed: bool, f: impl Fn(&Sample) -> f64 + 'a) -> Curve<'a> {
    Curve {
        label,
        colour,
        dashed,
        value: Box::new(f),
    }
}

const AXES: [&str; 3] = ["X", "Y", "Z"];

/// Writes `positions.png`, `position_vs_reference.png`,
/// `force_vs_reference.png` and `voltages.png` into `dir`.
pub fn write_all(dir: &Path, strategy: &str, samples: &[Sample], supply_v: f64) -> Result<(), PlotError> {
    let pos: Vec<Curve<'_>> = (0..3)
        .map(|k| curve(["x", "y", "z"][k], COLOURS[k], false, move |s: &Sample| s.x_m[k]))
        .collect();
    draw(
        &dir.join("positions.png"),
        &format!("{strategy}: platform position"),
        samples,
        &[("position (m)", pos, vec![])],
    )?;
    let panels: Vec<_> = (0..3)
        .map(|k| {
            (
                ["X (m)", "Y (m)", "Z (m)"][k],
                vec![
                    curve(AXES[k], COLOURS[0], false, move |s: &Sample| s.x_m[k]),
                    curve("reference", COLOURS[1], true, move |s: &Sample| {
                        f64::from(s.x_ref_m[k])
                    }),
                ],
                vec![],
            )
        })
        .collect();
    draw(
        &dir.join("position_vs_reference.png"),
        &format!("{strategy}: position vs reference"),
        samples,
        &panels,
    )?;
    let panels: Vec<_> = (0..3)
        .map(|k| {
            (
                ["Fx (N)", "Fy (N)", "Fz (N)"][k],
                vec![
                    curve("measured", COLOURS[0], false, move |s: &Sample| {
                        f64::from(s.force_meas_n[k])
                    }),
                    curve("reference", COLOURS[1], true, move |s: &Sample| {
                        f64::from(s.force_ref_n[k])
                    }),
                    curve("user", COLOURS[2], false, move |s: &Sample| s.force_user_n[k]),
                ],
                vec![],
            )
        })
        .collect();
    draw(
        &dir.join("force_vs_reference.png"),
        &format!("{strategy}: force vs reference"),
        samples,
        &panels,
    )?;
    let volts: Vec<Curve<'_>> = (0..3)
        .map(|k| {
            curve(["U1", "U2", "U3"][k], COLOURS[k], false, move |s: &Sample| {
                s.voltage_v[k]
            })
        })
        .collect();
    draw(
        &dir.join("voltages.png"),
        &format!("{strategy}: motor voltages (limits ±{supply_v} V)"),
        samples,
        &[("voltage (V)", volts, vec![-supply_v, supply_v])],
    )
}

//! PNG plots of a run log, in the manner of Samadi 2021's figures 6–10: normal force desired vs
//! measured per contact, sliding trajectories desired vs actual (in the surface plane and vs
//! time), friction estimate vs truth, CoM measured vs target, Chebyshev radius; the plan's states
//! are shaded bands on every time axis.
//!
//! Drawn with plotters' bitmap backend; text with the DejaVu Sans font shipped in
//! `executor/assets/fonts` (Bitstream Vera licence), through ab_glyph: no system font needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::reader::{LogFile, Stamped};
use super::summary::{summarize, StateSummary};
use super::LogError;

const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER_FONT: Once = Once::new();

const WIDTH: u32 = 1400;
const PANEL_HEIGHT: u32 = 420;
const MEASURED: RGBColor = RGBColor(31, 100, 200);
const DESIRED: RGBColor = RGBColor(220, 80, 20);
const TARGET: RGBColor = RGBColor(20, 20, 20);
const THIRD: RGBColor = RGBColor(0, 150, 80);

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// One curve: a label and (time or x, value) points; NaN values break it.
struct Curve {
    label: String,
    color: RGBColor,
    width: u32,
    points: Vec<(f64, f64)>,
}

impl Curve {
    fn new(label: &str, color: RGBColor, width: u32, points: Vec<(f64, f64)>) -> Curve {
        Curve {
            label: label.to_owned(),
            color,
            width,
            points,
        }
    }
}

/// One time-axis panel.
struct Panel<'a> {
    title: String,
    y_desc: &'a str,
    curves: Vec<Curve>,
}

/// Writes every plot the log has data for into `dir` (created if needed) and returns their paths.
///
/// Files: `normal_force_<contact>.png`, `trajectory_<contact>.png`, `friction_<contact>.png`,
/// `com.png`, `chebyshev_radius.png`.
pub fn plot_log(file: &LogFile, dir: &Path) -> Result<Vec<PathBuf>, LogError> {
    std::fs::create_dir_all(dir).map_err(|source| LogError::PlotDir {
        path: dir.to_owned(),
        source,
    })?;
    REGISTER_FONT.call_once(|| {
        // The font is compiled in; a failure would show as missing text, not as a crash.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES);
    });
    let summary = summarize(file);
    let log = &file.log;
    let t_end = summary.duration_s.max(1e-3);
    // A gap longer than a few control periods breaks a curve (e.g. between two slides).
    let gap_s = 3.0 * file.run.control_period_s.max(1e-4);
    let plan = &file.run.plan_name;
    let mut written = Vec::new();
    let mut out = |name: String| {
        let p = dir.join(name);
        written.push(p.clone());
        p
    };
    let ctx = Context {
        states: &summary.states,
        t_end,
        gap_s,
    };

    for (contact, series) in &log.contacts {
        let measured = series_points(series, |r| r.force_measured_local_n[2]);
        let desired = series_points(series, |r| r.force_desired_local_n[2]);
        let target = series_points(series, |r| r.normal_force_target_n.unwrap_or(f64::NAN));
        let mut curves = vec![
            Curve::new("measured", MEASURED, 2, measured),
            Curve::new("desired (Chebyshev QP)", DESIRED, 2, desired),
        ];
        if target.iter().any(|p| p.1.is_finite()) {
            curves.push(Curve::new("regulated target", TARGET, 1, target));
        }
        let panel = Panel {
            title: format!("{plan}: normal force of {contact}"),
            y_desc: "normal force f_n (N)",
            curves,
        };
        ctx.time_figure(&out(format!("normal_force_{contact}.png")), &[panel])?;
    }

    for (contact, series) in &log.trajectories {
        let path = out(format!("trajectory_{contact}.png"));
        ctx.trajectory_figure(&path, plan, contact, series)?;
    }

    for (contact, series) in &log.friction {
        let mut curves = vec![Curve::new(
            "estimate (filtered)",
            MEASURED,
            2,
            series_points(series, |r| r.estimate),
        )];
        let raw = series_points(series, |r| r.measured.unwrap_or(f64::NAN));
        if raw.iter().any(|p| p.1.is_finite()) {
            curves.push(Curve::new("raw ‖f_t‖ / f_n", THIRD, 1, raw));
        }
        let truth = series_points(series, |r| r.truth.unwrap_or(f64::NAN));
        if truth.iter().any(|p| p.1.is_finite()) {
            curves.push(Curve::new("simulator (truth)", TARGET, 2, truth));
        }
        let panel = Panel {
            title: format!("{plan}: friction coefficient of {contact}"),
            y_desc: "friction coefficient μ (-)",
            curves,
        };
        ctx.time_figure(&out(format!("friction_{contact}.png")), &[panel])?;
    }

    if !log.com.is_empty() {
        let panels: Vec<Panel> = ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(i, axis)| {
                let mut curves = vec![
                    Curve::new(
                        "measured (estimate)",
                        MEASURED,
                        2,
                        series_points(&log.com, |r| r.position_measured_world_m[i]),
                    ),
                    Curve::new(
                        "target",
                        DESIRED,
                        2,
                        series_points(&log.com, |r| r.position_target_world_m[i]),
                    ),
                ];
                if !log.ground_truth_base.is_empty() {
                    curves.push(Curve::new(
                        "simulator (truth)",
                        THIRD,
                        1,
                        series_points(&log.ground_truth_base, |r| r.com_world_m[i]),
                    ));
                }
                Panel {
                    title: format!("{plan}: CoM {axis} (world)"),
                    y_desc: ["CoM x (m)", "CoM y (m)", "CoM z (m)"][i],
                    curves,
                }
            })
            .collect();
        ctx.time_figure(&out("com.png".into()), &panels)?;
    }

    if !log.balance.is_empty() {
        let radius = series_points(&log.balance, |r| r.chebyshev_radius);
        // Gaps (NaN) where it was not evaluated: a removed contact still unloading.
        let at_measured = series_points(&log.balance, |r| {
            r.radius_at_measured_com.unwrap_or(f64::NAN)
        });
        let panel = Panel {
            title: format!("{plan}: Chebyshev radius"),
            y_desc: "radius r (fraction of the weight)",
            curves: vec![
                Curve::new("r at the Chebyshev CoM", MEASURED, 2, radius),
                Curve::new("r at the measured CoM", THIRD, 1, at_measured),
                Curve::new(
                    "r = 0 (balance lost)",
                    TARGET,
                    1,
                    vec![(0.0, 0.0), (t_end, 0.0)],
                ),
            ],
        };
        ctx.time_figure(&out("chebyshev_radius.png".into()), &[panel])?;
    }
    Ok(written)
}

fn series_points<T>(series: &[Stamped<T>], f: impl Fn(&T) -> f64) -> Vec<(f64, f64)> {
    series.iter().map(|s| (s.time_s, f(&s.record))).collect()
}

/// Splits `points` into runs without NaN values or gaps in the abscissa longer than `gap`.
fn segments(points: &[(f64, f64)], gap: Option<f64>) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    for &p in points {
        let finite = p.0.is_finite() && p.1.is_finite();
        let jump = match (gap, current.last()) {
            (Some(g), Some(last)) => p.0 - last.0 > g,
            _ => false,
        };
        if (!finite || jump) && !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
        if finite {
            current.push(p);
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// Range of the finite values, padded by 8 % (and never empty).
fn value_range<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    value_range_padded(values, 0.08, 0.08)
}

/// Range of the finite values, padded below and above by these fractions of the span.
fn value_range_padded<'a>(
    values: impl Iterator<Item = &'a f64>,
    below: f64,
    above: f64,
) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    // A constant series gets a span of 1 % of its value (or 1e-6) around it.
    let span = (hi - lo).max(1e-2 * lo.abs().max(hi.abs())).max(1e-6);
    if hi - lo < span {
        let mid = 0.5 * (lo + hi);
        return (
            mid - 0.5 * span - below * span,
            mid + 0.5 * span + above * span,
        );
    }
    (lo - below * span, hi + above * span)
}

/// A tick label for an axis spanning `span`: as many decimals as a tenth of the span needs,
/// trailing zeros trimmed, no "-0".
fn tick(v: f64, span: f64) -> String {
    let step = (span / 10.0).abs().max(1e-12);
    if v.abs() < 1e-3 * step {
        return "0".to_owned();
    }
    let decimals = (-step.log10()).ceil().clamp(0.0, 9.0) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    if s == "-0" {
        "0".to_owned()
    } else {
        s.to_owned()
    }
}

struct Context<'a> {
    states: &'a [StateSummary],
    t_end: f64,
    gap_s: f64,
}

fn draw_err(path: &Path) -> impl Fn(String) -> LogError + '_ {
    move |problem| LogError::Plot {
        path: path.to_owned(),
        problem,
    }
}

impl Context<'_> {
    /// One figure of stacked time panels sharing the state bands.
    fn time_figure(&self, path: &Path, panels: &[Panel]) -> Result<(), LogError> {
        let err = draw_err(path);
        let height = PANEL_HEIGHT * panels.len() as u32;
        let root = BitMapBackend::new(path, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
            self.time_panel(area, panel).map_err(&err)?;
        }
        root.present().map_err(|e| err(e.to_string()))
    }

    fn time_panel(&self, area: &Area, panel: &Panel) -> Result<(), String> {
        // Room below the curves for the legend, above them for the state labels.
        let (y0, y1) = value_range_padded(
            panel
                .curves
                .iter()
                .flat_map(|c| c.points.iter().map(|p| &p.1)),
            0.08 + 0.1 * panel.curves.len() as f64,
            0.12,
        );
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, (FONT, 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..self.t_end, y0..y1)
            .map_err(|e| e.to_string())?;
        let t_end = self.t_end;
        let x_tick = move |v: &f64| tick(*v, t_end);
        let y_tick = move |v: &f64| tick(*v, y1 - y0);
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(panel.y_desc)
            .x_label_formatter(&x_tick)
            .y_label_formatter(&y_tick)
            .max_light_lines(4)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| e.to_string())?;
        let plot_width_px = chart.plotting_area().dim_in_pixel().0;
        self.draw_bands(&mut chart, y0, y1, plot_width_px)?;
        for curve in &panel.curves {
            draw_curve(&mut chart, curve, Some(self.gap_s))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font((FONT, 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())
    }

    /// The plan's states as alternating shaded bands, each labelled with its index and name
    /// when there is room.
    fn draw_bands<DB: DrawingBackend>(
        &self,
        chart: &mut Chart2d<DB>,
        y0: f64,
        y1: f64,
        plot_width_px: u32,
    ) -> Result<(), String> {
        let px_per_s = plot_width_px as f64 / self.t_end;
        for (i, s) in self.states.iter().enumerate() {
            let shade = if i % 2 == 0 {
                RGBColor(120, 140, 200).mix(0.10)
            } else {
                RGBColor(200, 160, 100).mix(0.10)
            };
            let (a, b) = (s.start_s.max(0.0), s.end_s.min(self.t_end));
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, y0), (b, y1)],
                    shade.filled(),
                )))
                .map_err(|e| e.to_string())?;
            let width_px = (b - a) * px_per_s;
            let full = format!("{} {}", s.index, s.name);
            let label = if full.chars().count() as f64 * 7.5 < width_px - 4.0 {
                full
            } else if width_px > 14.0 {
                s.index.to_string()
            } else {
                continue;
            };
            let text = Text::new(
                label,
                (a, y1),
                (FONT, 13).into_font().color(&RGBColor(60, 60, 60)),
            );
            chart
                .draw_series(std::iter::once(text))
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    /// Sliding trajectory: the path in the surface plane (left) and x, y vs time (right).
    fn trajectory_figure(
        &self,
        path: &Path,
        plan: &str,
        contact: &str,
        series: &[Stamped<super::records::TrajectoryRecord>],
    ) -> Result<(), LogError> {
        let err = draw_err(path);
        let root = BitMapBackend::new(path, (WIDTH, 2 * PANEL_HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (left, right) = root.split_horizontally(2 * PANEL_HEIGHT);

        // In-plane path: equal scales on both axes (the left panel is square).
        let desired: Vec<(f64, f64)> = series
            .iter()
            .map(|s| {
                (
                    s.record.position_desired_surface_m[0],
                    s.record.position_desired_surface_m[1],
                )
            })
            .collect();
        let actual: Vec<(f64, f64)> = series
            .iter()
            .map(|s| {
                (
                    s.record.position_actual_surface_m[0],
                    s.record.position_actual_surface_m[1],
                )
            })
            .collect();
        let (x0, x1) = value_range(desired.iter().chain(&actual).map(|p| &p.0));
        let (y0, y1) = value_range(desired.iter().chain(&actual).map(|p| &p.1));
        let half = 0.5 * (x1 - x0).max(y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let xy_tick = move |v: &f64| tick(*v, 2.0 * half);
        let plane = || -> Result<(), String> {
            let mut chart = ChartBuilder::on(&left)
                .caption(
                    format!("{plan}: {contact} path in the surface plane"),
                    (FONT, 22),
                )
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(80)
                .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("surface x (m)")
                .y_desc("surface y (m)")
                .x_label_formatter(&xy_tick)
                .y_label_formatter(&xy_tick)
                .max_light_lines(4)
                .label_style((FONT, 15))
                .axis_desc_style((FONT, 17))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| e.to_string())?;
            // Break the path where time jumps (separate motions), not where it is continuous.
            let with_time = |pts: &[(f64, f64)]| -> Vec<Vec<(f64, f64)>> {
                let times: Vec<(f64, f64)> = series.iter().map(|s| (s.time_s, 0.0)).collect();
                let mut out = Vec::new();
                for seg in segments(&times, Some(self.gap_s)) {
                    let start = series
                        .iter()
                        .position(|s| s.time_s == seg[0].0)
                        .unwrap_or(0);
                    out.push(pts[start..start + seg.len()].to_vec());
                }
                out
            };
            for (label, color, pts) in [
                ("desired", DESIRED, &desired),
                ("actual", MEASURED, &actual),
            ] {
                for (k, seg) in with_time(pts).into_iter().enumerate() {
                    draw_polyline(&mut chart, seg, color, 2, (k == 0).then_some(label))?;
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font((FONT, 15))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())
        };
        plane().map_err(&err)?;

        let panels = [
            Panel {
                title: format!("{plan}: {contact} surface x"),
                y_desc: "surface x (m)",
                curves: vec![
                    Curve::new(
                        "desired",
                        DESIRED,
                        2,
                        series_points(series, |r| r.position_desired_surface_m[0]),
                    ),
                    Curve::new(
                        "actual",
                        MEASURED,
                        2,
                        series_points(series, |r| r.position_actual_surface_m[0]),
                    ),
                ],
            },
            Panel {
                title: format!("{plan}: {contact} surface y"),
                y_desc: "surface y (m)",
                curves: vec![
                    Curve::new(
                        "desired",
                        DESIRED,
                        2,
                        series_points(series, |r| r.position_desired_surface_m[1]),
                    ),
                    Curve::new(
                        "actual",
                        MEASURED,
                        2,
                        series_points(series, |r| r.position_actual_surface_m[1]),
                    ),
                ],
            },
        ];
        for (area, panel) in right.split_evenly((2, 1)).iter().zip(&panels) {
            self.time_panel(area, panel).map_err(&err)?;
        }
        root.present().map_err(|e| err(e.to_string()))
    }
}

type Chart2d<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Draws `points` as a line `width` pixels wide, with a legend entry when `label` is given.
///
/// A wide line is drawn as copies of a 1-pixel line shifted by whole pixels: the bitmap
/// backend's wide-line polygons vanish on (near-)horizontal segments.
fn draw_polyline<DB: DrawingBackend>(
    chart: &mut Chart2d<DB>,
    points: Vec<(f64, f64)>,
    color: RGBColor,
    width: u32,
    label: Option<&str>,
) -> Result<(), String> {
    let points = decimate(chart, points);
    let (w_px, h_px) = chart.plotting_area().dim_in_pixel();
    let x = chart.as_coord_spec().get_x_range();
    let y = chart.as_coord_spec().get_y_range();
    let dx = (x.end - x.start) / w_px.max(1) as f64;
    let dy = (y.end - y.start) / h_px.max(1) as f64;
    for k in 1..width {
        for (sx, sy) in [(k as f64 * dx, 0.0), (0.0, k as f64 * dy)] {
            let shifted = points.iter().map(|p| (p.0 + sx, p.1 + sy));
            chart
                .draw_series(LineSeries::new(shifted, color))
                .map_err(|e| e.to_string())?;
        }
    }
    let s = chart
        .draw_series(LineSeries::new(points, color))
        .map_err(|e| e.to_string())?;
    if let Some(label) = label {
        s.label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 1), (x + 24, y + 1)], color.filled()));
    }
    Ok(())
}

/// Keeps the points at least 2 pixels from the previous kept one (and the last point): the
/// bitmap backend draws a wide line of sub-pixel segments as dots.
fn decimate<DB: DrawingBackend>(chart: &Chart2d<DB>, points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let coord = chart.as_coord_spec();
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    let mut last_px: Option<(i32, i32)> = None;
    let n = points.len();
    for (i, p) in points.into_iter().enumerate() {
        let px = coord.translate(&p);
        let far = last_px.is_none_or(|l| (px.0 - l.0).abs() + (px.1 - l.1).abs() >= 2);
        if far || i + 1 == n {
            out.push(p);
            last_px = Some(px);
        }
    }
    out
}

fn draw_curve<DB: DrawingBackend>(
    chart: &mut Chart2d<DB>,
    curve: &Curve,
    gap: Option<f64>,
) -> Result<(), String> {
    let color = curve.color;
    let width = curve.width;
    for (k, seg) in segments(&curve.points, gap).into_iter().enumerate() {
        draw_polyline(
            chart,
            seg,
            color,
            width,
            (k == 0).then_some(curve.label.as_str()),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_break_at_nan_and_gaps() {
        let pts = [
            (0.0, 1.0),
            (0.1, 2.0),
            (0.2, f64::NAN),
            (0.3, 1.0),
            (1.0, 1.0),
            (1.1, 2.0),
        ];
        let s = segments(&pts, Some(0.15));
        let lens: Vec<usize> = s.iter().map(Vec::len).collect();
        assert_eq!(lens, [2, 1, 2]);
        assert_eq!(segments(&pts, None).len(), 2);
    }

    #[test]
    fn ticks_have_the_decimals_of_the_axis() {
        assert_eq!(tick(0.78, 0.0078), "0.78");
        assert_eq!(tick(0.7808, 0.0078), "0.7808");
        assert_eq!(tick(12.0, 16.0), "12");
        assert_eq!(tick(-1.4e-17, 0.2), "0");
        assert_eq!(tick(0.05, 0.2), "0.05");
    }

    #[test]
    fn value_range_pads_and_survives_constant_and_empty_series() {
        let (lo, hi) = value_range([1.0, 3.0, f64::NAN].iter());
        assert!((lo - 0.84).abs() < 1e-12 && (hi - 3.16).abs() < 1e-12);
        let (lo, hi) = value_range([10.0, 10.0].iter());
        assert!(lo < 10.0 && hi > 10.0);
        assert_eq!(value_range([f64::NAN].iter()), (-1.0, 1.0));
    }
}

#[cfg(test)]
mod figure_tests {
    use super::*;
    use crate::log::read_log;
    use crate::log::synthetic::{write_synthetic_log, SyntheticEnding};

    /// Every figure of the synthetic log is written as a PNG of the stated size.
    #[test]
    fn the_synthetic_log_gives_every_figure() {
        let dir = std::env::temp_dir().join(format!("executor-plots-{}", std::process::id()));
        let log_path = dir.with_extension("mcap");
        write_synthetic_log(&log_path, SyntheticEnding::Completed).unwrap();
        let file = read_log(&log_path).unwrap();
        let written = plot_log(&file, &dir).unwrap();
        let mut names: Vec<String> = written
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            [
                "chebyshev_radius.png",
                "com.png",
                "friction_LeftHandBlock.png",
                "friction_RightHandPad.png",
                "normal_force_LeftFoot.png",
                "normal_force_LeftHandBlock.png",
                "normal_force_RightFoot.png",
                "normal_force_RightHandPad.png",
                "trajectory_RightHandPad.png",
            ]
        );
        for p in &written {
            let bytes = std::fs::read(p).unwrap();
            assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{}", p.display());
            // IHDR: width and height, big-endian, at bytes 16..24.
            let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
            let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
            assert_eq!(w, WIDTH, "{}", p.display());
            assert!(h == PANEL_HEIGHT || h == 2 * PANEL_HEIGHT || h == 3 * PANEL_HEIGHT);
            assert!(
                bytes.len() > 10_000,
                "{} is {} bytes",
                p.display(),
                bytes.len()
            );
        }
        std::fs::remove_file(&log_path).ok();
    }
}

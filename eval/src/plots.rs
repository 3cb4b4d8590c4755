//! Plots of the report, drawn with plotters on any backend: SVG strings for
//! the report ([`svg`]) and PNG files ([`png`]) where a raster is wanted.
//!
//! - [`draw_error_distribution`]: error per sequence for each scenario, a
//!   box (quartiles, Tukey whiskers at 1.5 IQR) over the strip of all points
//!   — the paper's Figure 5. Coverage in each category label.
//! - [`draw_sweep`]: mean |e|, median |e| and bias against one sweep
//!   variable, coverage written at every point.
//! - [`draw_bland_altman`]: difference (estimate − truth) against the mean
//!   of estimate and truth, bias and limits of agreement as lines.
//! - [`draw_heatmap`]: tuning grid, MAE per (lo, hi) cell as colour, MAE and
//!   coverage written in the cell.
//!
//! Errors are in mm, signed estimate − truth.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::metrics::percentile_sorted;
use crate::{EvalError, fonts};

/// Size of the report's plots, px (fits a laptop screen two abreast).
pub const PLOT_SIZE: (u32, u32) = (800, 500);
/// Font size of titles, px.
const TITLE_PX: u32 = 22;
/// Font size of axis labels and annotations, px.
const LABEL_PX: u32 = 15;
/// Tukey's whisker reach in interquartile ranges.
const WHISKER_IQR: f64 = 1.5;
/// Half width of a box and of the jittered strip, in category units.
const BOX_HALF_WIDTH: f64 = 0.25;
/// Margin added around data ranges so points do not sit on the frame.
const RANGE_MARGIN: f64 = 0.08;

/// Error values of one category of the distribution plot.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorGroup {
    /// Category name (the scenario).
    pub name: String,
    /// Signed errors of the estimated sequences, mm.
    pub errors_mm: Vec<f64>,
    /// Sequences in the category, estimated or not (for the coverage).
    pub sequences: usize,
}

/// One cell of a sweep variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPoint {
    /// Value of the sweep variable.
    pub x: f64,
    /// Sequences in the cell.
    pub sequences: usize,
    /// Estimated sequences.
    pub estimated: usize,
    /// Mean |e|, mm.
    pub mean_abs_mm: Option<f64>,
    /// Median |e|, mm.
    pub median_abs_mm: Option<f64>,
    /// Mean e, mm.
    pub bias_mm: Option<f64>,
}

/// Points of one scenario in the Bland–Altman plot.
#[derive(Debug, Clone, PartialEq)]
pub struct BlandAltmanSeries {
    /// Scenario name.
    pub name: String,
    /// (true depth, estimate) per estimated sequence, mm.
    pub pairs_mm: Vec<(f64, f64)>,
}

/// One cell of a tuning heatmap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatCell {
    /// Value of the parameter on the x axis.
    pub x: f64,
    /// Value of the parameter on the y axis.
    pub y: f64,
    /// MAE of the cell, mm.
    pub mae_mm: Option<f64>,
    /// Coverage of the cell, 0–1.
    pub coverage: Option<f64>,
}

fn plot_err<E: std::fmt::Debug>(plot: &str) -> impl Fn(E) -> EvalError + '_ {
    move |e| EvalError::Plot {
        plot: plot.to_owned(),
        message: format!("{e:?}"),
    }
}

/// Draws with `draw` into an SVG document of `size` px and returns it.
pub fn svg<F>(size: (u32, u32), draw: F) -> Result<String, EvalError>
where
    F: FnOnce(DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), EvalError>,
{
    fonts::ensure_registered()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        draw(root)?;
    }
    Ok(out)
}

/// Draws with `draw` into an RGB raster of `size` px and writes it as PNG to
/// `path` atomically.
pub fn png<F>(path: &std::path::Path, size: (u32, u32), draw: F) -> Result<(), EvalError>
where
    F: FnOnce(DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), EvalError>,
{
    fonts::ensure_registered()?;
    let mut buf = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw(root)?;
    }
    crate::overlay::write_png(path, size.0, size.1, &buf)
}

/// Coverage as "83 %" or "n/a".
pub fn coverage_label(estimated: usize, n: usize) -> String {
    if n == 0 {
        "n/a".to_owned()
    } else {
        format!("{:.0} %", 100.0 * estimated as f64 / n as f64)
    }
}

/// (min, max) of the values padded by [`RANGE_MARGIN`]; a fallback range
/// around `default` when there are none or all are equal.
fn padded_range(values: impl Iterator<Item = f64>, default: (f64, f64)) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return default;
    }
    let span = (hi - lo).max(1e-3 * (1.0 + lo.abs()));
    (lo - RANGE_MARGIN * span, hi + RANGE_MARGIN * span)
}

/// Deterministic jitter in [−1, 1] (golden-ratio sequence): the strip looks
/// the same on every run.
fn jitter(i: usize) -> f64 {
    const GOLDEN: f64 = 0.618_033_988_749_895;
    ((i as f64 * GOLDEN).fract()) * 2.0 - 1.0
}

/// Axis tick label with two decimals; adding +0.0 turns −0.0 into 0.0, so
/// the zero line is never labelled "-0.00".
fn tick(v: &f64) -> String {
    // round first: a key point of −1e−17 would otherwise print as "-0.00"
    format!("{:.2}", (*v * 100.0).round() / 100.0 + 0.0)
}

/// Colour of series `i`.
fn series_colour(i: usize) -> RGBColor {
    const COLOURS: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(23, 190, 207),
        RGBColor(140, 86, 75),
        RGBColor(127, 127, 127),
    ];
    COLOURS[i % COLOURS.len()]
}

/// The paper's Figure 5: per-scenario error distribution.
pub fn draw_error_distribution<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    groups: &[ErrorGroup],
) -> Result<(), EvalError> {
    let err = plot_err("error distribution");
    root.fill(&WHITE).map_err(&err)?;
    let k = groups.len().max(1);
    let (y0, y1) = padded_range(
        groups
            .iter()
            .flat_map(|g| g.errors_mm.iter().copied())
            .chain([0.0]),
        (-1.0, 1.0),
    );
    let labels: Vec<String> = groups
        .iter()
        .map(|g| {
            format!(
                "{} ({})",
                g.name,
                coverage_label(g.errors_mm.len(), g.sequences)
            )
        })
        .collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (fonts::FONT_FAMILY, TITLE_PX))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..k as f64 - 0.5, y0..y1)
        .map_err(&err)?;
    let label_of = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 {
            labels.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        // one label per category: with k labels on a span of k the step is 1
        .x_labels(k)
        .x_label_formatter(&label_of)
        .y_label_formatter(&tick)
        .y_desc("error = estimate − truth (mm)")
        .x_desc("scenario (coverage)")
        .label_style((fonts::FONT_FAMILY, LABEL_PX))
        .draw()
        .map_err(&err)?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(-0.5, 0.0), (k as f64 - 0.5, 0.0)],
            BLACK.mix(0.4),
        )))
        .map_err(&err)?;
    for (i, g) in groups.iter().enumerate() {
        let c = series_colour(i);
        let x = i as f64;
        let mut sorted = g.errors_mm.clone();
        sorted.sort_by(f64::total_cmp);
        if let (Some(q1), Some(q2), Some(q3)) = (
            percentile_sorted(&sorted, 25.0),
            percentile_sorted(&sorted, 50.0),
            percentile_sorted(&sorted, 75.0),
        ) {
            let iqr = q3 - q1;
            let lo = sorted
                .iter()
                .copied()
                .find(|v| *v >= q1 - WHISKER_IQR * iqr)
                .unwrap_or(q1);
            let hi = sorted
                .iter()
                .rev()
                .copied()
                .find(|v| *v <= q3 + WHISKER_IQR * iqr)
                .unwrap_or(q3);
            let w = BOX_HALF_WIDTH;
            chart
                .draw_series([
                    Rectangle::new([(x - w, q1), (x + w, q3)], c.mix(0.15).filled()),
                    Rectangle::new([(x - w, q1), (x + w, q3)], c.stroke_width(2)),
                ])
                .map_err(&err)?;
            chart
                .draw_series([
                    PathElement::new(vec![(x - w, q2), (x + w, q2)], c.stroke_width(3)),
                    PathElement::new(vec![(x, q3), (x, hi)], c.stroke_width(1)),
                    PathElement::new(vec![(x, q1), (x, lo)], c.stroke_width(1)),
                    PathElement::new(
                        vec![(x - w / 2.0, hi), (x + w / 2.0, hi)],
                        c.stroke_width(1),
                    ),
                    PathElement::new(
                        vec![(x - w / 2.0, lo), (x + w / 2.0, lo)],
                        c.stroke_width(1),
                    ),
                ])
                .map_err(&err)?;
        }
        chart
            .draw_series(g.errors_mm.iter().enumerate().map(|(j, e)| {
                Circle::new(
                    (x + 0.8 * BOX_HALF_WIDTH * jitter(j + 1), *e),
                    3,
                    c.mix(0.6).filled(),
                )
            }))
            .map_err(&err)?;
    }
    root.present().map_err(&err)?;
    Ok(())
}

/// Reads one figure of a sweep point.
type SweepGetter = fn(&SweepPoint) -> Option<f64>;

/// Error against one sweep variable `key`.
pub fn draw_sweep<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    key: &str,
    points: &[SweepPoint],
) -> Result<(), EvalError> {
    let err = plot_err("sweep");
    root.fill(&WHITE).map_err(&err)?;
    let mut pts = points.to_vec();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x));
    let (x0, x1) = padded_range(pts.iter().map(|p| p.x), (0.0, 1.0));
    let ys = pts
        .iter()
        .flat_map(|p| [p.mean_abs_mm, p.median_abs_mm, p.bias_mm])
        .flatten()
        .chain([0.0]);
    let (y0, y1) = padded_range(ys, (-1.0, 1.0));
    // head room for the coverage labels above the highest point
    let y1 = y1 + 0.1 * (y1 - y0);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("error against {key}"),
            (fonts::FONT_FAMILY, TITLE_PX),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc(key)
        .y_label_formatter(&tick)
        .y_desc("mm (labels: coverage)")
        .label_style((fonts::FONT_FAMILY, LABEL_PX))
        .draw()
        .map_err(&err)?;
    let lines: [(&str, SweepGetter, usize); 3] = [
        ("mean |e|", |p| p.mean_abs_mm, 0),
        ("median |e|", |p| p.median_abs_mm, 2),
        ("bias", |p| p.bias_mm, 1),
    ];
    for (name, get, ci) in lines {
        let c = series_colour(ci);
        let data: Vec<(f64, f64)> = pts
            .iter()
            .filter_map(|p| get(p).map(|y| (p.x, y)))
            .collect();
        chart
            .draw_series(LineSeries::new(data.clone(), c.stroke_width(2)))
            .map_err(&err)?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(
                data.iter()
                    .map(|&(x, y)| Circle::new((x, y), 4, c.filled())),
            )
            .map_err(&err)?;
    }
    let top = |p: &SweepPoint| {
        [p.mean_abs_mm, p.median_abs_mm, p.bias_mm]
            .into_iter()
            .flatten()
            .fold(0.0f64, f64::max)
    };
    let label_font = (fonts::FONT_FAMILY, LABEL_PX)
        .into_font()
        .color(&BLACK.mix(0.8));
    chart
        .draw_series(pts.iter().map(|p| {
            let label = coverage_label(p.estimated, p.sequences);
            Text::new(label, (p.x, top(p) + 0.04 * (y1 - y0)), label_font.clone())
        }))
        .map_err(&err)?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .label_font((fonts::FONT_FAMILY, LABEL_PX))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(&err)?;
    root.present().map_err(&err)?;
    Ok(())
}

/// Bland–Altman plot over all series; bias and limits over all points.
pub fn draw_bland_altman<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    series: &[BlandAltmanSeries],
) -> Result<(), EvalError> {
    let err = plot_err("Bland–Altman");
    root.fill(&WHITE).map_err(&err)?;
    let diffs: Vec<f64> = series
        .iter()
        .flat_map(|s| s.pairs_mm.iter().map(|(t, e)| e - t))
        .collect();
    let n_total: usize = series.iter().map(|s| s.pairs_mm.len()).sum();
    let stats = crate::metrics::error_stats(n_total, &diffs);
    let (x0, x1) = padded_range(
        series
            .iter()
            .flat_map(|s| s.pairs_mm.iter().map(|(t, e)| 0.5 * (t + e))),
        (0.0, 8.0),
    );
    let (y0, y1) = padded_range(
        diffs
            .iter()
            .copied()
            .chain([0.0])
            .chain(stats.loa_low)
            .chain(stats.loa_high),
        (-1.0, 1.0),
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Bland–Altman: estimate against truth",
            (fonts::FONT_FAMILY, TITLE_PX),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc("(estimate + truth) / 2 (mm)")
        .y_label_formatter(&tick)
        .y_desc("estimate − truth (mm)")
        .label_style((fonts::FONT_FAMILY, LABEL_PX))
        .draw()
        .map_err(&err)?;
    let mut hline = |y: f64, label: String, style: ShapeStyle| -> Result<(), EvalError> {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x0, y), (x1, y)],
                style,
            )))
            .map_err(plot_err("Bland–Altman"))?;
        chart
            .draw_series(std::iter::once(Text::new(
                label,
                (x0 + 0.01 * (x1 - x0), y + 0.01 * (y1 - y0)),
                above_line_font(RGBColor(40, 40, 40)),
            )))
            .map_err(plot_err("Bland–Altman"))?;
        Ok(())
    };
    if let Some(b) = stats.bias {
        hline(b, format!("bias {b:+.3} mm"), BLACK.stroke_width(2))?;
    }
    if let (Some(lo), Some(hi)) = (stats.loa_low, stats.loa_high) {
        hline(
            lo,
            format!("bias − 1.96 sd {lo:+.3} mm"),
            BLACK.mix(0.6).stroke_width(1),
        )?;
        hline(
            hi,
            format!("bias + 1.96 sd {hi:+.3} mm"),
            BLACK.mix(0.6).stroke_width(1),
        )?;
    }
    for (i, s) in series.iter().enumerate() {
        let c = series_colour(i);
        chart
            .draw_series(
                s.pairs_mm
                    .iter()
                    .map(|(t, e)| Circle::new((0.5 * (t + e), e - t), 3, c.mix(0.7).filled())),
            )
            .map_err(&err)?
            .label(s.name.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
    }
    if !series.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .label_font((fonts::FONT_FAMILY, LABEL_PX))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(&err)?;
    }
    root.present().map_err(&err)?;
    Ok(())
}

/// Text anchored at its bottom-left corner: labels sit just above their line.
fn above_line_font(colour: RGBColor) -> TextStyle<'static> {
    (fonts::FONT_FAMILY, LABEL_PX)
        .into_font()
        .color(&colour)
        .pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Bottom,
        ))
}

/// Colour for `t` in [0, 1] on a viridis-like ramp (dark blue → yellow):
/// perceptually ordered and readable in greyscale.
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let lerp = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// Tuning heatmap: one cell per (x, y) pair of two tuned parameters, named
/// by `axes` (x, y); `best` (if any) is outlined.
pub fn draw_heatmap<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    axes: (&str, &str),
    cells: &[HeatCell],
    best: Option<(f64, f64)>,
) -> Result<(), EvalError> {
    let err = plot_err("heatmap");
    root.fill(&WHITE).map_err(&err)?;
    let sorted_unique = |vals: Vec<f64>| {
        let mut v = vals;
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let los = sorted_unique(cells.iter().map(|c| c.x).collect());
    let his = sorted_unique(cells.iter().map(|c| c.y).collect());
    let pos = |vals: &[f64], v: f64| vals.iter().position(|x| *x == v).unwrap_or(0) as f64;
    let (m0, m1) = padded_range(cells.iter().filter_map(|c| c.mae_mm), (0.0, 1.0));
    let nx = los.len().max(1);
    let ny = his.len().max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (fonts::FONT_FAMILY, TITLE_PX))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)
        .map_err(&err)?;
    let fmt_axis = |vals: &[f64], x: f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 {
            vals.get(i as usize)
                .map(|v| format!("{v}"))
                .unwrap_or_default()
        } else {
            String::new()
        }
    };
    let fx = |x: &f64| fmt_axis(&los, *x);
    let fy = |y: &f64| fmt_axis(&his, *y);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nx)
        .y_labels(ny)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(axes.0)
        .y_desc(axes.1)
        .label_style((fonts::FONT_FAMILY, LABEL_PX))
        .draw()
        .map_err(&err)?;
    for c in cells {
        let (x, y) = (pos(&los, c.x), pos(&his, c.y));
        let fill = match c.mae_mm {
            Some(m) => ramp((m - m0) / (m1 - m0)),
            None => RGBColor(200, 200, 200),
        };
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                fill.filled(),
            )))
            .map_err(&err)?;
        // dark text on the light end of the ramp, white on the dark end
        let light = (fill.0 as u32 + fill.1 as u32 + fill.2 as u32) > 3 * 140;
        let text_colour = if light { BLACK } else { WHITE };
        let mae = c
            .mae_mm
            .map(|m| format!("{m:.3} mm"))
            .unwrap_or_else(|| "no estimate".to_owned());
        let cov = c
            .coverage
            .map(|v| format!("cov {:.0} %", 100.0 * v))
            .unwrap_or_else(|| "cov n/a".to_owned());
        let font = (fonts::FONT_FAMILY, LABEL_PX)
            .into_font()
            .color(&text_colour)
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ));
        chart
            .draw_series([
                Text::new(mae, (x, y + 0.12), font.clone()),
                Text::new(cov, (x, y - 0.12), font),
            ])
            .map_err(&err)?;
        if best == Some((c.x, c.y)) {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.47, y - 0.47), (x + 0.47, y + 0.47)],
                    RGBColor(230, 30, 30).stroke_width(4),
                )))
                .map_err(&err)?;
        }
    }
    root.present().map_err(&err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn groups() -> Vec<ErrorGroup> {
        vec![
            ErrorGroup {
                name: "setup-i".into(),
                errors_mm: vec![0.05, -0.02, 0.1, 0.07, -0.08, 0.3],
                sequences: 7,
            },
            ErrorGroup {
                name: "setup-ii".into(),
                errors_mm: vec![0.2, -0.25, 0.1],
                sequences: 3,
            },
            ErrorGroup {
                name: "empty".into(),
                errors_mm: vec![],
                sequences: 2,
            },
        ]
    }

    #[test]
    fn distribution_svg_has_labels_and_points() {
        let s = svg(PLOT_SIZE, |root| {
            draw_error_distribution(root, "error per scenario", &groups())
        })
        .unwrap();
        assert!(s.starts_with("<svg") || s.contains("<svg"));
        assert!(
            s.contains("setup-i (86 %)"),
            "coverage in the category label"
        );
        assert!(s.contains("empty (0 %)"));
        assert_eq!(
            s.matches("<circle").count(),
            9,
            "one point per estimated sequence"
        );
    }

    #[test]
    fn sweep_svg_annotates_coverage() {
        let pts = [
            SweepPoint {
                x: 1.6,
                sequences: 4,
                estimated: 3,
                mean_abs_mm: Some(0.3),
                median_abs_mm: Some(0.2),
                bias_mm: Some(0.1),
            },
            SweepPoint {
                x: 8.0,
                sequences: 4,
                estimated: 4,
                mean_abs_mm: Some(0.1),
                median_abs_mm: Some(0.1),
                bias_mm: Some(-0.05),
            },
            SweepPoint {
                x: 4.0,
                sequences: 4,
                estimated: 0,
                mean_abs_mm: None,
                median_abs_mm: None,
                bias_mm: None,
            },
        ];
        let s = svg(PLOT_SIZE, |root| draw_sweep(root, "depth_mm", &pts)).unwrap();
        for label in [
            "75 %",
            "100 %",
            "0 %",
            "mean |e|",
            "median |e|",
            "bias",
            "depth_mm",
        ] {
            assert!(s.contains(label), "missing {label}");
        }
    }

    #[test]
    fn bland_altman_draws_limits() {
        let series = [BlandAltmanSeries {
            name: "setup-i".into(),
            pairs_mm: vec![(6.0, 6.1), (6.0, 5.9), (6.0, 6.2), (6.0, 6.0)],
        }];
        let s = svg(PLOT_SIZE, |root| draw_bland_altman(root, &series)).unwrap();
        assert!(s.contains("bias +0.050 mm"), "bias line label");
        assert!(s.contains("bias + 1.96 sd"));
        // empty input still draws axes
        svg(PLOT_SIZE, |root| draw_bland_altman(root, &[])).unwrap();
    }

    #[test]
    fn heatmap_writes_cell_figures() {
        let cells = [
            HeatCell {
                x: 0.1,
                y: 0.3,
                mae_mm: Some(0.12),
                coverage: Some(0.9),
            },
            HeatCell {
                x: 0.2,
                y: 0.3,
                mae_mm: Some(0.30),
                coverage: Some(1.0),
            },
            HeatCell {
                x: 0.1,
                y: 0.5,
                mae_mm: None,
                coverage: Some(0.0),
            },
        ];
        let s = svg(PLOT_SIZE, |root| {
            draw_heatmap(
                root,
                "tuning",
                ("edge intensity lo", "edge intensity hi"),
                &cells,
                Some((0.1, 0.3)),
            )
        })
        .unwrap();
        for label in ["0.120 mm", "cov 90 %", "no estimate", "cov 0 %"] {
            assert!(s.contains(label), "missing {label}");
        }
    }

    #[test]
    fn ramp_ends_and_is_ordered_in_brightness() {
        assert_eq!(ramp(0.0), RGBColor(68, 1, 84));
        assert_eq!(ramp(1.0), RGBColor(253, 231, 37));
        let lum = |c: RGBColor| c.0 as u32 + c.1 as u32 + c.2 as u32;
        assert!((0..10).all(|i| lum(ramp(i as f64 / 10.0)) < lum(ramp((i + 1) as f64 / 10.0))));
    }

    #[test]
    fn png_output_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("dist.png");
        png(&path, PLOT_SIZE, |root| {
            draw_error_distribution(root, "error per scenario", &groups())
        })
        .unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), PLOT_SIZE);
        // not blank: some pixels are dark (text, axes)
        assert!(
            img.pixels()
                .filter(|p| p.0.iter().all(|c| *c < 100))
                .count()
                > 100
        );
    }
}

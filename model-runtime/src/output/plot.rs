//! SVG line plots of time series, drawn with plotters' SVG backend (text is emitted as
//! `<text>`, so no fonts are needed at plot time).
//!
//! We choose the ticks ourselves (1-2-5 steps) so labels are formatted from the step
//! and read cleanly at any scale, and we downsample long series to a few points per
//! pixel column, keeping each column's first, last, minimum and maximum, so a
//! 10⁶-sample run makes a small file that looks identical to the full one: peaks are
//! never lost. Same data ⇒ byte-identical SVG.

use std::path::Path;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::prelude::*;

use super::summary::write_atomic;
use super::OutputError;

/// One curve: `y[i]` at `x[i]`. Non-finite points break the line.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    pub label: &'a str,
    pub x: &'a [f64],
    pub y: &'a [f64],
}

/// A set of curves sharing a y axis.
#[derive(Debug, Clone)]
pub struct Panel<'a> {
    pub y_label: &'a str,
    pub series: Vec<Series<'a>>,
}

/// A figure: a title, a shared x label and one or more stacked panels with aligned x axes.
#[derive(Debug, Clone)]
pub struct LinePlot<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub panels: Vec<Panel<'a>>,
    /// Pixels; the default is 1000 × 420 per panel.
    pub size: Option<(u32, u32)>,
}

/// Series colours of every plot the runtime draws (the study's too), cycled.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
];
const LEFT_AREA: u32 = 90;
const MARGIN: u32 = 14;
pub(crate) const FONT: &str = "sans-serif";

/// Nice tick positions covering `[lo, hi]` (about `target` of them, step 1, 2 or 5 × 10ᵏ)
/// and the step. Each tick is an integer multiple of the step, computed without
/// accumulation, with values within round-off of 0 snapped to 0.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    if !(lo.is_finite() && hi.is_finite() && (hi - lo).is_finite()) || hi <= lo {
        return (vec![lo], 1.0);
    }
    let raw = (hi - lo) / target.max(2) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    if last.saturating_sub(first) > 1000 {
        return (vec![lo, hi], hi - lo); // round-off pathologies only; never loop unboundedly
    }
    let ticks = (first..=last)
        .map(|i| {
            let v = i as f64 * step;
            if v.abs() < step * 1e-9 {
                0.0
            } else {
                v
            }
        })
        .collect();
    (ticks, step)
}

/// A linear f64 axis with our own ticks (plotters' key-point combinator cannot be
/// combined with a label formatter for f64).
struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let frac = (value - self.lo) / (self.hi - self.lo);
        let px = limit.0 as f64 + frac * (limit.1 - limit.0) as f64;
        // Clamp so wild values cannot overflow i32 pixel math in the backend.
        px.round().clamp(-1e6, 1e6) as i32
    }

    fn key_points<H: KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        self.ticks.clone()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// Label text for a tick at a given step: as many decimals as the step needs, or
/// exponent form for very large or very small magnitudes.
fn tick_label(v: f64, step: f64, magnitude: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    if !(1e-3..1e5).contains(&magnitude) {
        let digits = (magnitude.log10().floor() - step.log10().floor()).clamp(0.0, 15.0) as usize;
        let s = format!("{v:.digits$e}");
        return s;
    }
    let decimals = (-step.log10().floor()).clamp(0.0, 15.0) as usize;
    format!("{v:.decimals$}")
}

/// Reduce a series to at most ~4 points per bucket of x (buckets evenly over the series'
/// x range), keeping each bucket's first, last, minimum and maximum in x order.
/// Non-finite points split the result into separate segments.
pub fn downsample(x: &[f64], y: &[f64], buckets: usize) -> Vec<Vec<(f64, f64)>> {
    let n = x.len().min(y.len());
    let finite = |i: usize| x[i].is_finite() && y[i].is_finite();
    let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in (0..n).filter(|&i| finite(i)) {
        x0 = x0.min(x[i]);
        x1 = x1.max(x[i]);
    }
    let mut segments: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let reduce = n > 4 * buckets.max(1) && x1 > x0;
    let width = (x1 - x0) / buckets.max(1) as f64;
    // Indices of first, min, max, last in the open bucket.
    let mut open: Option<(i64, [usize; 4])> = None;
    let close = |open: &mut Option<(i64, [usize; 4])>, out: &mut Vec<(f64, f64)>| {
        if let Some((_, mut idx)) = open.take() {
            idx.sort_unstable();
            let mut prev = usize::MAX;
            for i in idx {
                if i != prev {
                    out.push((x[i], y[i]));
                    prev = i;
                }
            }
        }
    };
    for i in 0..n {
        if !finite(i) {
            close(&mut open, &mut current);
            if !current.is_empty() {
                segments.push(std::mem::take(&mut current));
            }
            continue;
        }
        if !reduce {
            current.push((x[i], y[i]));
            continue;
        }
        let b = ((x[i] - x0) / width).floor() as i64;
        match &mut open {
            Some((ob, idx)) if *ob == b => {
                if y[i] < y[idx[1]] {
                    idx[1] = i;
                }
                if y[i] > y[idx[2]] {
                    idx[2] = i;
                }
                idx[3] = i;
            }
            _ => {
                close(&mut open, &mut current);
                open = Some((b, [i; 4]));
            }
        }
    }
    close(&mut open, &mut current);
    if !current.is_empty() {
        segments.push(current);
    }
    segments
}

/// Finite extent of values, or None.
fn extent<'a>(values: impl Iterator<Item = &'a f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, &v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Widen a degenerate range so a constant series is drawn mid-panel.
fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - d, hi + d)
    }
}

/// The corner whose legend-sized box the curves cross least (ties: upper right first),
/// so the legend hides as little data as possible.
fn legend_corner(
    segments: &[Vec<Vec<(f64, f64)>>],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let corners = [
        (SeriesLabelPosition::UpperRight, (0.7, 1.0), (0.72, 1.0)),
        (SeriesLabelPosition::UpperLeft, (0.0, 0.3), (0.72, 1.0)),
        (SeriesLabelPosition::LowerRight, (0.7, 1.0), (0.0, 0.28)),
        (SeriesLabelPosition::LowerLeft, (0.0, 0.3), (0.0, 0.28)),
    ];
    let mut hits = [0usize; 4];
    for seg in segments.iter().flatten() {
        for w in seg.windows(2) {
            // Sample each drawn piece so long straight pieces count too.
            for k in 0..8 {
                let f = k as f64 / 8.0;
                let fx = ((w[0].0 + f * (w[1].0 - w[0].0)) - x0) / (x1 - x0);
                let fy = ((w[0].1 + f * (w[1].1 - w[0].1)) - y0) / (y1 - y0);
                for (h, (_, (ax, bx), (ay, by))) in hits.iter_mut().zip(&corners) {
                    if fx >= *ax && fx <= *bx && fy >= *ay && fy <= *by {
                        *h += 1;
                    }
                }
            }
        }
    }
    let best = (0..4).min_by_key(|&i| (hits[i], i)).unwrap_or(0);
    corners[best].0.clone()
}

pub fn render_svg(plot: &LinePlot) -> Result<String, OutputError> {
    let fail = |e: &dyn std::fmt::Display| OutputError::Plot {
        title: plot.title.to_string(),
        message: e.to_string(),
    };
    if plot.panels.is_empty() {
        return Err(fail(&"no panels"));
    }
    for s in plot.panels.iter().flat_map(|p| &p.series) {
        if s.x.len() != s.y.len() {
            return Err(fail(&format!(
                "series `{}` has {} x values but {} y values",
                s.label,
                s.x.len(),
                s.y.len()
            )));
        }
    }
    let npanels = plot.panels.len() as u32;
    let (width, height) = plot.size.unwrap_or((1000, 60 + 420 * npanels));
    if width < 300 || height < 60 + 150 * npanels {
        return Err(fail(&format!(
            "{width}×{height} px is too small for {npanels} panel(s)"
        )));
    }
    let plot_px = width.saturating_sub(LEFT_AREA + 2 * MARGIN).max(50) as usize;

    let all_x = plot
        .panels
        .iter()
        .flat_map(|p| p.series.iter().flat_map(|s| s.x.iter()));
    let (x_lo, x_hi) = extent(all_x).map_or((0.0, 1.0), |(a, b)| widen(a, b));
    let (x_ticks, x_step) = nice_ticks(x_lo, x_hi, 10);
    let x_mag = x_lo.abs().max(x_hi.abs());

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let body = root
            .titled(plot.title, (FONT, 24).into_font().color(&BLACK))
            .map_err(|e| fail(&e))?;
        let areas = body.split_evenly((plot.panels.len(), 1));
        for (k, (panel, area)) in plot.panels.iter().zip(areas.iter()).enumerate() {
            let last = k + 1 == plot.panels.len();
            let segments: Vec<Vec<Vec<(f64, f64)>>> = panel
                .series
                .iter()
                .map(|s| downsample(s.x, s.y, plot_px))
                .collect();
            let ys = panel.series.iter().flat_map(|s| s.y.iter());
            let (y_lo, y_hi) = extent(ys).map_or((0.0, 1.0), |(a, b)| widen(a, b));
            let pad = 0.05 * (y_hi - y_lo);
            let (y0, y1) = (y_lo - pad, y_hi + pad);
            let (y_ticks, y_step) = nice_ticks(y0, y1, 8);
            let y_mag = y0.abs().max(y1.abs());

            let mut chart = ChartBuilder::on(area)
                .margin(MARGIN)
                .x_label_area_size(if last { 50 } else { 30 })
                .y_label_area_size(LEFT_AREA)
                .build_cartesian_2d(
                    Axis {
                        lo: x_lo,
                        hi: x_hi,
                        ticks: x_ticks.clone(),
                    },
                    Axis {
                        lo: y0,
                        hi: y1,
                        ticks: y_ticks,
                    },
                )
                .map_err(|e| fail(&e))?;
            let x_fmt = |v: &f64| tick_label(*v, x_step, x_mag);
            let y_fmt = |v: &f64| tick_label(*v, y_step, y_mag);
            let mut mesh = chart.configure_mesh();
            mesh.x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .y_desc(panel.y_label)
                .label_style((FONT, 15))
                .axis_desc_style((FONT, 17))
                .bold_line_style(BLACK.mix(0.12))
                .light_line_style(TRANSPARENT);
            if last {
                mesh.x_desc(plot.x_label);
            }
            mesh.draw().map_err(|e| fail(&e))?;

            for (j, (series, segs)) in panel.series.iter().zip(&segments).enumerate() {
                let color = PALETTE[j % PALETTE.len()];
                let style = color.stroke_width(2);
                let mut labelled = false;
                let first: &[(f64, f64)] = segs.first().map_or(&[], |s| s.as_slice());
                for seg in std::iter::once(first).chain(segs.iter().skip(1).map(|s| s.as_slice())) {
                    let drawn = chart
                        .draw_series(LineSeries::new(seg.iter().copied(), style))
                        .map_err(|e| fail(&e))?;
                    if !labelled {
                        drawn.label(series.label).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
                        });
                        labelled = true;
                    }
                }
            }
            if !panel.series.is_empty() {
                chart
                    .configure_series_labels()
                    .position(legend_corner(&segments, (x_lo, x_hi), (y0, y1)))
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK.mix(0.5))
                    .label_font((FONT, 15))
                    .draw()
                    .map_err(|e| fail(&e))?;
            }
        }
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(svg)
}

/// Render and write atomically (a viewer never sees half a plot).
pub fn write_svg(path: &Path, plot: &LinePlot) -> Result<(), OutputError> {
    let svg = render_svg(plot)?;
    write_atomic(path, svg.as_bytes())
}

/// One panel of a bar chart: a value per category (NaN: none, drawn as "n/a").
#[derive(Debug, Clone)]
pub struct BarPanel<'a> {
    pub y_label: &'a str,
    pub values: Vec<f64>,
    /// Decades on the y axis (values ≤ 0 are written "0" instead of a bar).
    pub log: bool,
}

/// Bars over named categories, one or more stacked panels sharing the categories.
#[derive(Debug, Clone)]
pub struct BarChart<'a> {
    pub title: &'a str,
    pub categories: Vec<&'a str>,
    pub panels: Vec<BarPanel<'a>>,
}

/// Bar charts share the line plots' axes and ticks; a log panel is drawn on log10 of
/// the values with ticks at whole decades, so its labels stay `1e-3` style and exact.
pub fn render_bars_svg(chart: &BarChart) -> Result<String, OutputError> {
    let fail = |e: &dyn std::fmt::Display| OutputError::Plot {
        title: chart.title.to_string(),
        message: e.to_string(),
    };
    let n = chart.categories.len();
    if n == 0 || chart.panels.is_empty() {
        return Err(fail(&"no categories or no panels"));
    }
    if let Some(p) = chart.panels.iter().find(|p| p.values.len() != n) {
        return Err(fail(&format!(
            "panel `{}` has {} values for {n} categories",
            p.y_label,
            p.values.len()
        )));
    }
    let npanels = chart.panels.len() as u32;
    let (width, height) = (
        (110 * n as u32 + LEFT_AREA + 2 * MARGIN).max(600),
        60 + 360 * npanels,
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let body = root
            .titled(chart.title, (FONT, 22).into_font().color(&BLACK))
            .map_err(|e| fail(&e))?;
        let areas = body.split_evenly((chart.panels.len(), 1));
        for (k, (panel, area)) in chart.panels.iter().zip(areas.iter()).enumerate() {
            let shown: Vec<Option<f64>> = panel
                .values
                .iter()
                .map(|&v| match (v.is_finite(), panel.log) {
                    (false, _) => None,
                    (true, true) if v <= 0.0 => None,
                    (true, true) => Some(v.log10()),
                    (true, false) => Some(v),
                })
                .collect();
            let (lo, hi) = extent(shown.iter().flatten()).unwrap_or((0.0, 1.0));
            let (y0, y1, ticks, step) = if panel.log {
                // A bar at a whole decade gets one more above it, so it does not touch
                // the frame.
                let top = if hi.ceil() - hi < 0.2 {
                    hi.ceil() + 1.0
                } else {
                    hi.ceil()
                };
                let (a, b) = (lo.floor() - 1.0, top.max(lo.floor() + 1.0));
                let ticks: Vec<f64> = (a as i64..=b as i64).map(|d| d as f64).collect();
                (a, b, ticks, 1.0)
            } else {
                let (a, b) = widen(lo.min(0.0), hi.max(0.0));
                let (a, b) = (a, b + 0.08 * (b - a));
                let (t, s) = nice_ticks(a, b, 6);
                (a, b, t, s)
            };
            let mag = y0.abs().max(y1.abs());
            let mut c = ChartBuilder::on(area)
                .margin(MARGIN)
                .x_label_area_size(if k + 1 == chart.panels.len() { 40 } else { 30 })
                .y_label_area_size(LEFT_AREA)
                .build_cartesian_2d(
                    Axis {
                        lo: 0.0,
                        hi: n as f64,
                        ticks: (0..n).map(|i| i as f64 + 0.5).collect(),
                    },
                    Axis {
                        lo: y0,
                        hi: y1,
                        ticks,
                    },
                )
                .map_err(|e| fail(&e))?;
            let x_fmt = |v: &f64| {
                chart
                    .categories
                    .get(v.floor().max(0.0) as usize)
                    .map_or(String::new(), |s| s.to_string())
            };
            let y_fmt = |v: &f64| {
                if panel.log {
                    format!("1e{}", *v as i64)
                } else {
                    tick_label(*v, step, mag)
                }
            };
            c.configure_mesh()
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .y_desc(panel.y_label)
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 16))
                .bold_line_style(BLACK.mix(0.12))
                .light_line_style(TRANSPARENT)
                .disable_x_mesh()
                .draw()
                .map_err(|e| fail(&e))?;
            let base = if panel.log { y0 } else { 0.0 };
            let color = PALETTE[k % PALETTE.len()];
            c.draw_series(shown.iter().enumerate().filter_map(|(i, v)| {
                v.map(|v| {
                    Rectangle::new(
                        [(i as f64 + 0.15, base), (i as f64 + 0.85, v)],
                        color.filled(),
                    )
                })
            }))
            .map_err(|e| fail(&e))?;
            // A value with no bar says why.
            let notes = panel.values.iter().enumerate().filter_map(|(i, v)| {
                let text = if !v.is_finite() {
                    "n/a"
                } else if panel.log && *v <= 0.0 {
                    "0"
                } else {
                    return None;
                };
                Some(Text::new(
                    text,
                    (i as f64 + 0.4, base + 0.04 * (y1 - y0)),
                    (FONT, 13),
                ))
            });
            c.draw_series(notes).map_err(|e| fail(&e))?;
        }
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(svg)
}

/// Render and write atomically.
pub fn write_bars_svg(path: &Path, chart: &BarChart) -> Result<(), OutputError> {
    let svg = render_bars_svg(chart)?;
    write_atomic(path, svg.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_multiples_of_1_2_5() {
        let (t, s) = nice_ticks(0.0, 30.0, 10);
        assert_eq!(s, 5.0);
        assert_eq!(t, vec![0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0]);
        let (t, s) = nice_ticks(-0.013, 0.021, 8);
        assert!((s - 0.005).abs() < 1e-18);
        assert_eq!(t.len(), 7);
        assert!(t.contains(&0.0));
        assert_eq!(tick_label(0.015, s, 0.021), "0.015");
        assert_eq!(tick_label(3.0e-6, 1e-6, 4e-6), "3e-6");
        assert_eq!(tick_label(2.5e7, 5e6, 3e7), "2.5e7");
        assert_eq!(tick_label(15.0, 5.0, 30.0), "15");
    }

    #[test]
    fn downsampling_keeps_extremes_and_bounds_size() {
        let n = 200_000;
        let x: Vec<f64> = (0..n).map(|i| i as f64 * 1e-4).collect();
        let mut y: Vec<f64> = x.iter().map(|t| (3.0 * t).sin()).collect();
        y[123_457] = 7.5; // a one-sample spike
        y[50_001] = -9.0;
        let segs = downsample(&x, &y, 500);
        assert_eq!(segs.len(), 1);
        let pts = &segs[0];
        assert!(pts.len() <= 4 * 501, "{}", pts.len());
        assert!(pts.contains(&(x[123_457], 7.5)) && pts.contains(&(x[50_001], -9.0)));
        assert_eq!(pts.first(), Some(&(x[0], y[0])));
        assert_eq!(pts.last(), Some(&(x[n - 1], y[n - 1])));
        assert!(pts.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn bar_chart_draws_a_bar_per_value_and_notes_the_rest() {
        let chart = BarChart {
            title: "t",
            categories: vec!["a", "b", "c", "d"],
            panels: vec![
                BarPanel {
                    y_label: "share",
                    values: vec![0.5, 0.25, f64::NAN, 0.0],
                    log: false,
                },
                BarPanel {
                    y_label: "change",
                    values: vec![1e-3, 2.0, 0.0, f64::NAN],
                    log: true,
                },
            ],
        };
        let svg = render_bars_svg(&chart).expect("renders");
        // 3 + 2 bars (a zero bar on a linear axis is still a bar) besides the background.
        assert_eq!(svg.matches("<rect").count() - 1, 5, "{svg}");
        let texts: Vec<&str> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| t.split_once('>')?.1.split_once("</text>"))
            .map(|(t, _)| t.trim())
            .collect();
        let count = |s: &str| texts.iter().filter(|t| **t == s).count();
        assert_eq!(count("n/a"), 2, "{texts:?}");
        assert_eq!(
            count("0"),
            2,
            "the log zero and the linear axis' 0 tick: {texts:?}"
        );
        assert_eq!(count("1e-3"), 1, "{texts:?}");
        assert_eq!(count("d"), 2, "{texts:?}");
        assert_eq!(svg, render_bars_svg(&chart).expect("renders"));
    }

    #[test]
    fn non_finite_points_split_lines() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, f64::NAN, 2.0, 3.0, f64::INFINITY];
        assert_eq!(
            downsample(&x, &y, 100),
            vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]
        );
    }
}

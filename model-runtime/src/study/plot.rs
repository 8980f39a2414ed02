//! Work-precision plots: error against cost, log–log, one line per series of the study,
//! the Pareto front drawn over them (plotters' SVG backend: text stays `<text>`).

use std::collections::BTreeMap;

use plotters::prelude::*;

use super::{Row, StudyReport};

use crate::output::plot::{FONT, PALETTE};

/// One plot per cost measure: (file name, SVG text).
pub fn plots(s: &StudyReport) -> Result<Vec<(String, String)>, String> {
    let reference = if s.self_referenced {
        "the most refined setting (self-referenced)".to_string()
    } else {
        "the reference".to_string()
    };
    let y_label = format!("max error over the history, relative to {reference} (1)");
    let wall = |r: &Row| r.wall_median_s;
    let rhs = |r: &Row| r.rhs_evals as f64;
    Ok(vec![
        (
            "work_precision_wall.svg".into(),
            plot(
                s,
                &format!(
                    "Work-precision, scene `{}`: error against wall time",
                    s.scene
                ),
                "integration wall time, median of the repeats (s)",
                &y_label,
                &wall,
            )?,
        ),
        (
            "work_precision_rhs.svg".into(),
            plot(
                s,
                &format!(
                    "Work-precision, scene `{}`: error against right-hand sides",
                    s.scene
                ),
                "right-hand-side evaluations (count)",
                &y_label,
                &rhs,
            )?,
        ),
    ])
}

fn plot(
    s: &StudyReport,
    title: &str,
    x_label: &str,
    y_label: &str,
    cost: &dyn Fn(&Row) -> f64,
) -> Result<String, String> {
    let point = |r: &Row| {
        let (c, e) = (cost(r), r.error_max);
        (r.completed() && c > 0.0 && c.is_finite() && e > 0.0 && e.is_finite()).then_some((c, e))
    };
    let mut lines: BTreeMap<&str, Vec<(f64, f64)>> = BTreeMap::new();
    for r in &s.rows {
        if let Some(p) = point(r) {
            lines.entry(r.setting.series.as_str()).or_default().push(p);
        }
    }
    if lines.is_empty() {
        return Err("no completed setting with a positive error and cost to plot".into());
    }
    for pts in lines.values_mut() {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let mut front: Vec<(f64, f64)> = s.rows.iter().filter_map(point).collect::<Vec<_>>();
    front.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    // The front of this cost measure (the table's ★ is for wall time).
    let mut best = f64::INFINITY;
    front.retain(|&(_, e)| {
        let keep = e < best;
        best = best.min(e);
        keep
    });
    let all = lines.values().flatten();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let (x0, x1) = (x0 / 1.5, x1 * 1.5);
    let (y0, y1) = (y0 / 3.0, y1 * 3.0);
    let height = 560 + 22 * lines.len() as u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, height)).into_drawing_area();
        let fail = |e: &dyn std::fmt::Display| format!("{title}: {e}");
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 22))
            .margin(16)
            .x_label_area_size(55)
            .y_label_area_size(95)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&|v: &f64| format!("{v:.0e}"))
            .y_label_formatter(&|v: &f64| format!("{v:.0e}"))
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .bold_line_style(BLACK.mix(0.12))
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(|e| fail(&e))?;
        for (k, (name, pts)) in lines.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                .map_err(|e| fail(&e))?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(|e| fail(&e))?;
        }
        chart
            .draw_series(LineSeries::new(
                front.iter().copied(),
                BLACK.stroke_width(1),
            ))
            .map_err(|e| fail(&e))?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(1)));
        chart
            .draw_series(
                front
                    .iter()
                    .map(|&p| Circle::new(p, 7, BLACK.stroke_width(2))),
            )
            .map_err(|e| fail(&e))?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.5))
            .label_font((FONT, 13))
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(svg)
}

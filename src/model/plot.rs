//! The training plot: training and held-out loss over steps (PNG, plotters),
//! from the CSV log that `gapless train` writes.

use plotters::prelude::*;
use std::path::Path;

/// (step, train loss, held-out loss if logged) rows of a training log.
/// Rows of a training log: step, training loss, held-out loss (every 250
/// steps), and for interpolated-input models the interpolation's own loss on
/// the same training batches.
pub type LogRow = (f64, f64, Option<f64>, Option<f64>);

pub fn read_log(csv: &Path) -> Result<Vec<LogRow>, String> {
    let text = std::fs::read_to_string(csv).map_err(|e| format!("{}: {e}", csv.display()))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        let num = |k: usize| c.get(k).and_then(|v| v.parse::<f64>().ok());
        let (Some(step), Some(train)) = (num(0), num(2)) else {
            return Err(format!("{}:{}: not a log row", csv.display(), i + 1));
        };
        rows.push((step, train, num(5), num(6)));
    }
    Ok(rows)
}

pub fn loss_png(csv: &Path, png: &Path, title: &str) -> Result<(), super::ModelError> {
    draw(csv, png, title).map_err(super::ModelError::plain)
}

fn draw(csv: &Path, png: &Path, title: &str) -> Result<(), String> {
    let rows = read_log(csv)?;
    if rows.is_empty() {
        return Err(format!("{}: no rows", csv.display()));
    }
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    let e = |e: &dyn std::fmt::Display| format!("{}: {e}", png.display());
    let root = BitMapBackend::new(png, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let max_step = rows.iter().map(|r| r.0).fold(1.0, f64::max);
    let vals: Vec<f64> = rows.iter().flat_map(|r| std::iter::once(r.1).chain(r.2)).filter(|v| *v > 0.0).collect();
    let lo = vals.iter().copied().fold(f64::INFINITY, f64::min).max(1e-6);
    let hi = vals.iter().copied().fold(0.0, f64::max).max(lo * 10.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(0f64..max_step, (lo * 0.8..hi * 1.2).log_scale())
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc("step")
        .y_desc("loss (m², log scale)")
        .label_style(("sans-serif", 14))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.3}"))
        .draw()
        .map_err(|x| e(&x))?;
    chart
        .draw_series(LineSeries::new(rows.iter().filter(|r| r.1 > 0.0).map(|r| (r.0, r.1)), &BLUE))
        .map_err(|x| e(&x))?
        .label("training loss")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    chart
        .draw_series(LineSeries::new(rows.iter().filter_map(|r| r.2.map(|h| (r.0, h))), &RED))
        .map_err(|x| e(&x))?
        .label("held-out loss")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    if rows.iter().any(|r| r.3.is_some()) {
        chart
            .draw_series(LineSeries::new(rows.iter().filter_map(|r| r.3.map(|v| (r.0, v))), &GREEN))
            .map_err(|x| e(&x))?
            .label("its input alone (linear interpolation), training batches")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
}

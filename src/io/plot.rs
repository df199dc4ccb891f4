//! The one plotting module (plotters, PNG): line and marker plots of named series,
//! the error-against-cost plot of a resolution ladder, the packing-fraction map of a
//! particle pack. Text is drawn with a system TrueType font (fonts-dejavu-core).

use std::path::{Path, PathBuf};

use crate::mesh::Vec3;
use plotters::style::RGBColor;

fn font_file() -> Option<PathBuf> {
    [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    ]
    .iter()
    .map(PathBuf::from)
    .find(|p| p.is_file())
}

/// Ten distinct colours (Tableau 10), so that a plot's series (a validation's ten runs,
/// a ladder's metrics) rarely share one.
const TABLEAU: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Registers the TrueType font plotters draws text with (once per process).
pub fn register_font() -> Result<(), String> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        let font = font_file().ok_or("no TrueType font found (install fonts-dejavu-core)")?;
        let bytes = std::fs::read(&font).map_err(|e| e.to_string())?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes)
            .map_err(|_| "cannot load font".to_string())
    })
    .clone()
}

/// A named series: points, and whether to draw it as markers only (measurements).
pub type Series = (String, Vec<(f64, f64)>, bool);

/// [`plot_xy`] on linear axes without a reference line.
pub fn plot_lines(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
) -> Result<(), String> {
    plot_xy(path, title, xlabel, ylabel, series, false, false, None)
}

/// Line/marker plot of named series.
#[allow(clippy::too_many_arguments)]
pub fn plot_xy(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    logx: bool,
    logy: bool,
    hline: Option<f64>,
) -> Result<(), String> {
    use plotters::prelude::*;
    register_font()?;
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.1.iter().cloned())
        .filter(|p| {
            p.0.is_finite() && p.1.is_finite() && (!logx || p.0 > 0.0) && (!logy || p.1 > 0.0)
        })
        .chain(hline.map(|h| (f64::NAN, h)))
        .collect();
    if all.is_empty() {
        return Err("nothing to plot".into());
    }
    let fold = |f: fn(&(f64, f64)) -> f64| {
        all.iter()
            .map(f)
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            })
    };
    let (x0, x1) = fold(|p| p.0);
    let (y0, y1) = fold(|p| p.1);
    let pad = |a: f64, b: f64, log: bool| -> (f64, f64) {
        if log {
            (a / 1.5, b * 1.5)
        } else {
            let d = (b - a).max(1e-300) * 0.08;
            (a - d, b + d)
        }
    };
    let (x0, x1) = pad(x0, x1, logx);
    let (y0, y1) = pad(y0, y1, logy);
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let colors = TABLEAU;
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(xlabel)
                .y_desc(ylabel)
                .x_label_formatter(&|v| format!("{v:.2e}"))
                .y_label_formatter(&|v| format!("{v:.2e}"))
                .light_line_style(WHITE)
                .draw()
                .map_err(|e| e.to_string())?;
            if let Some(h) = hline {
                chart
                    .draw_series(LineSeries::new(vec![(x0, h), (x1, h)], BLACK.mix(0.4)))
                    .map_err(|e| e.to_string())?
                    .label("tolerance")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.4)));
            }
            for ((name, pts, markers_only), color) in series.iter().zip(colors.iter().cycle()) {
                let pts: Vec<(f64, f64)> = pts
                    .iter()
                    .cloned()
                    .filter(|p| (!logx || p.0 > 0.0) && (!logy || p.1 > 0.0))
                    .collect();
                let c = *color;
                if *markers_only {
                    chart
                        .draw_series(pts.iter().map(|p| Circle::new(*p, 4, c.filled())))
                        .map_err(|e| e.to_string())?
                        .label(name.as_str())
                        .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
                } else {
                    chart
                        .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                        .map_err(|e| e.to_string())?
                        .label(name.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
                    if pts.len() <= 60 {
                        chart
                            .draw_series(pts.iter().map(|p| Circle::new(*p, 3, c.filled())))
                            .map_err(|e| e.to_string())?;
                    }
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())?;
        }};
    }
    macro_rules! builder {
        () => {
            ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 22))
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(85)
        };
    }
    match (logx, logy) {
        (true, true) => draw!(builder!()
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| e.to_string())?),
        (true, false) => draw!(builder!()
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .map_err(|e| e.to_string())?),
        (false, true) => draw!(builder!()
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(|e| e.to_string())?),
        (false, false) => draw!(builder!()
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?),
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

/// One level of a resolution ladder, as [`ladder`] plots it.
pub struct LadderLevel<'a> {
    /// Wall time [s].
    pub wall_s: f64,
    /// Cells.
    pub cells: f64,
    /// Its metrics (the error metrics `names`, and `h`).
    pub metrics: &'a std::collections::BTreeMap<String, f64>,
}

/// Log–log plot of the error metrics `names` of a ladder's levels against wall time and
/// against cells, with a second-order guide.
pub fn ladder(levels: &[LadderLevel], names: &[String], path: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    register_font()?;

    let metrics: Vec<&String> = names.iter().collect();
    if metrics.is_empty() {
        return Err("no error metric to plot".into());
    }
    let root = BitMapBackend::new(path, (1200, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let panels = root.split_evenly((1, 2));
    let colors = TABLEAU;
    for (panel, (xname, xs)) in panels.iter().zip([
        (
            "wall time [s]",
            levels.iter().map(|l| l.wall_s).collect::<Vec<f64>>(),
        ),
        (
            "cells",
            levels.iter().map(|l| l.cells).collect::<Vec<f64>>(),
        ),
    ]) {
        let all_e: Vec<f64> = levels
            .iter()
            .flat_map(|l| metrics.iter().filter_map(|m| l.metrics.get(*m).copied()))
            .filter(|v| *v > 0.0)
            .collect();
        let (emin, emax) = all_e
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        let (xmin, xmax) = xs
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("error vs {xname}"), ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (xmin * 0.7..xmax * 1.4).log_scale(),
                (emin * 0.5..emax * 2.0).log_scale(),
            )
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(xname)
            .y_desc("error")
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| format!("{v:.1e}"))
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .light_line_style(WHITE)
            .draw()
            .map_err(|e| e.to_string())?;
        if xname == "cells" {
            // Second-order guide, error ~ h^2 ~ cells^(-2/3) (or ^-1 in a slab: the
            // levels' h against their cells), through the finest level.
            let h_per_cells = match (levels.first(), levels.last()) {
                (Some(a), Some(b)) if b.cells > a.cells => {
                    match (a.metrics.get("h"), b.metrics.get("h")) {
                        (Some(ha), Some(hb)) => (hb / ha).ln() / (b.cells / a.cells).ln(),
                        _ => -1.0 / 3.0,
                    }
                }
                _ => -1.0 / 3.0,
            };
            if let (Some(last), Some(m)) = (levels.last(), metrics.first()) {
                if let Some(e) = last.metrics.get(*m) {
                    let x1 = last.cells;
                    let guide: Vec<(f64, f64)> = [xmin, x1]
                        .iter()
                        .map(|&x| (x, e * (x / x1).powf(2.0 * h_per_cells)))
                        .collect();
                    chart
                        .draw_series(LineSeries::new(guide, BLACK.mix(0.5)))
                        .map_err(|e| e.to_string())?
                        .label("2nd order")
                        .legend(|(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5))
                        });
                }
            }
        }
        for (m, color) in metrics.iter().zip(colors.iter().cycle()) {
            let pts: Vec<(f64, f64)> = xs
                .iter()
                .zip(levels)
                .filter_map(|(x, l)| l.metrics.get(*m).map(|e| (*x, *e)))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(m.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled())))
                .map_err(|e| e.to_string())?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

/// Viridis colour map (matplotlib's anchor colours, linearly interpolated), `t` in [0, 1].
fn viridis(t: f64) -> plotters::style::RGBColor {
    const ANCHORS: [(f64, f64, f64); 8] = [
        (68.0, 1.0, 84.0),
        (70.0, 50.0, 127.0),
        (54.0, 92.0, 141.0),
        (39.0, 127.0, 143.0),
        (31.0, 162.0, 136.0),
        (74.0, 194.0, 110.0),
        (160.0, 219.0, 57.0),
        (254.0, 232.0, 37.0),
    ];
    let s = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * (ANCHORS.len() - 1) as f64;
    // s is in [0, 7], so the index is too.
    let k = (s.floor() as usize).min(ANCHORS.len() - 2);
    let w = s - k as f64;
    let (a, b) = (ANCHORS[k], ANCHORS[k + 1]);
    let mix = |x: f64, y: f64| ((1.0 - w) * x + w * y).round().clamp(0.0, 255.0) as u8;
    plotters::style::RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Colour map of the packing fraction: each particle is drawn as a filled circle of its
/// radius, projected on the plane of axes `axes = (a, b)` (e.g. `(0, 1)` for x–y, `(0, 2)`
/// for x–z), coloured by `fraction` (viridis, with a labelled colour bar) under `title`;
/// the paper's Figs. A.2/A.3. Particles are drawn in increasing order of the third
/// coordinate, so the nearer ones cover the farther ones. Lengths are shown in mm when
/// the pack spans less than 0.5 (m), otherwise in m. Writes a PNG to `path`.
pub fn plot_packing(
    path: &Path,
    centres: &[Vec3],
    radii: &[f64],
    fraction: &[f64],
    axes: (usize, usize),
    title: &str,
) -> Result<(), String> {
    use plotters::prelude::*;

    let (a, b) = axes;
    if a > 2 || b > 2 || a == b {
        return Err(format!(
            "axes ({a}, {b}): need two different axes among 0, 1, 2"
        ));
    }
    let depth = 3 - a - b;
    if centres.len() != radii.len() || centres.len() != fraction.len() {
        return Err(format!(
            "{} centres, {} radii, {} fractions: lengths differ",
            centres.len(),
            radii.len(),
            fraction.len()
        ));
    }
    if centres.is_empty() {
        return Err("no particle to plot".into());
    }
    if centres.iter().any(|c| !c.iter().all(|v| v.is_finite()))
        || radii.iter().any(|r| !(r.is_finite() && *r > 0.0))
    {
        return Err("centres and radii must be finite, radii positive".into());
    }
    register_font()?;

    // Extent of the projected discs.
    let mut ext = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for (c, r) in centres.iter().zip(radii) {
        ext[0] = ext[0].min(c[a] - r);
        ext[1] = ext[1].max(c[a] + r);
        ext[2] = ext[2].min(c[b] - r);
        ext[3] = ext[3].max(c[b] + r);
    }
    let span = (ext[1] - ext[0]).max(ext[3] - ext[2]);
    let (scale, unit) = if span < 0.5 { (1e3, "mm") } else { (1.0, "m") };
    let pad = 0.04 * span;
    let (mut a0, mut a1) = ((ext[0] - pad) * scale, (ext[1] + pad) * scale);
    let (mut b0, mut b1) = ((ext[2] - pad) * scale, (ext[3] + pad) * scale);

    // Equal scales on both axes: the plotting area is sized from the data, within
    // [MIN_PX, MAX_W] x [MIN_PX, MAX_H]; a range too thin for MIN_PX is widened.
    const MAX_W: f64 = 800.0;
    const MAX_H: f64 = 800.0;
    const MIN_PX: f64 = 260.0;
    let px_per_unit = (MAX_W / (a1 - a0)).min(MAX_H / (b1 - b0));
    for (lo, hi) in [(&mut a0, &mut a1), (&mut b0, &mut b1)] {
        let need = MIN_PX / px_per_unit;
        if *hi - *lo < need {
            let mid = 0.5 * (*lo + *hi);
            *lo = mid - 0.5 * need;
            *hi = mid + 0.5 * need;
        }
    }
    let plot_w = ((a1 - a0) * px_per_unit).round() as u32;
    let plot_h = ((b1 - b0) * px_per_unit).round() as u32;

    const TITLE_H: u32 = 50;
    const MARGIN: u32 = 15;
    const X_LABELS: u32 = 55;
    const Y_LABELS: u32 = 75;
    const BAR_W: u32 = 190;
    let chart_w = plot_w + 2 * MARGIN + Y_LABELS;
    let width = chart_w + BAR_W;
    let height = TITLE_H + plot_h + 2 * MARGIN + X_LABELS;

    // Colour range: the data's, widened to at least 0.02 so a uniform pack (a lattice)
    // sits in the middle of a readable bar.
    let finite: Vec<f64> = fraction.iter().copied().filter(|f| f.is_finite()).collect();
    if finite.is_empty() {
        return Err("no finite packing fraction to plot".into());
    }
    let mut fmin = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let mut fmax = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if fmax - fmin < 0.02 {
        let mid = 0.5 * (fmin + fmax);
        fmin = mid - 0.01;
        fmax = mid + 0.01;
    }
    let colour = |f: f64| viridis((f - fmin) / (fmax - fmin));

    let err = |e: &dyn std::fmt::Display| e.to_string();
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (top, body) = root.split_vertically(TITLE_H);
    top.titled(title, ("sans-serif", 24)).map_err(|e| err(&e))?;
    let (left, right) = body.split_horizontally(chart_w);

    const NAMES: [&str; 3] = ["x", "y", "z"];
    let mut chart = ChartBuilder::on(&left)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(a0..a1, b0..b1)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(format!("{} [{unit}]", NAMES[a]))
        .y_desc(format!("{} [{unit}]", NAMES[b]))
        .x_labels(7)
        .y_labels(7)
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(|e| err(&e))?;

    let mut order: Vec<usize> = (0..centres.len()).collect();
    order.sort_by(|&i, &j| centres[i][depth].total_cmp(&centres[j][depth]));
    const SIDES: usize = 96;
    let disc = |i: usize| -> Vec<(f64, f64)> {
        let (x, y, r) = (
            centres[i][a] * scale,
            centres[i][b] * scale,
            radii[i] * scale,
        );
        (0..SIDES)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * k as f64 / SIDES as f64;
                (x + r * t.cos(), y + r * t.sin())
            })
            .collect()
    };
    for &i in &order {
        let outline = disc(i);
        let mut closed = outline.clone();
        closed.push(outline[0]);
        let fill = if fraction[i].is_finite() {
            colour(fraction[i]).filled()
        } else {
            RGBColor(200, 200, 200).filled()
        };
        chart
            .draw_series(std::iter::once(Polygon::new(outline, fill)))
            .map_err(|e| err(&e))?;
        chart
            .draw_series(std::iter::once(PathElement::new(closed, BLACK.mix(0.6))))
            .map_err(|e| err(&e))?;
    }

    // Colour bar: a column of thin rectangles on [fmin, fmax], labels on its right.
    let mut bar = ChartBuilder::on(&right)
        .margin_top(MARGIN)
        .margin_bottom(MARGIN + X_LABELS)
        .margin_left(20)
        .margin_right(10)
        .set_label_area_size(LabelAreaPosition::Right, 110)
        .build_cartesian_2d(0.0..1.0, fmin..fmax)
        .map_err(|e| err(&e))?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(8)
        .y_label_formatter(&|v| format!("{v:.3}"))
        .y_desc("packing fraction φ")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(|e| err(&e))?;
    const STEPS: usize = 200;
    let df = (fmax - fmin) / STEPS as f64;
    bar.draw_series((0..STEPS).map(|k| {
        let f = fmin + k as f64 * df;
        Rectangle::new([(0.0, f), (1.0, f + df)], colour(f + 0.5 * df).filled())
    }))
    .map_err(|e| err(&e))?;
    bar.draw_series(std::iter::once(PathElement::new(
        vec![
            (0.0, fmin),
            (1.0, fmin),
            (1.0, fmax),
            (0.0, fmax),
            (0.0, fmin),
        ],
        BLACK,
    )))
    .map_err(|e| err(&e))?;

    root.present().map_err(|e| err(&e))?;
    Ok(())
}

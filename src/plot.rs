//! PNG figures (plotters, bitmap backend, embedded DejaVu Sans so that no system font is needed):
//! the experiments' charts here, the map of one episode in [`episode`].

pub mod episode;

use std::path::Path;
use std::sync::Once;

use anyhow::Context;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;

static FONT: Once = Once::new();

fn font() {
    FONT.call_once(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        )
        .map_err(|_| ())
        .expect("embedded font parses");
    });
}

pub(crate) const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

pub(crate) fn draw_err<E: std::fmt::Debug>(path: &Path) -> impl FnOnce(E) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("drawing {}: {e:?}", path.display())
}

/// Draws a 800×480 PNG through `draw` into a temporary file, then renames it into place.
fn render(
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    render_sized(path, (800, 480), draw)
}

/// [`render`] at `size` (width, height) pixels; creates the folder if needed.
pub(crate) fn render_sized(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    font();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(path))?;
        draw(&root)?;
        root.present().map_err(draw_err(path))?;
    }
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} into place", tmp.display()))
}

/// Upper end of the y axis: room above the data (and its error bars) for the legend box (upper
/// right).
fn y_top(values: &[Vec<f64>], errs: Option<&[Vec<f64>]>) -> f64 {
    let mut top = 0.0f64;
    for (s, row) in values.iter().enumerate() {
        for (i, &v) in row.iter().enumerate() {
            top = top.max(v + err_at(errs, s, i));
        }
    }
    top.max(1e-6) * 1.35
}

/// The y axis' bottom: 0, unless a value is negative (a difference), then room below the lowest
/// error bar.
fn y_bottom(values: &[Vec<f64>], errs: Option<&[Vec<f64>]>) -> f64 {
    if values.iter().flatten().all(|&v| v >= 0.0) {
        return 0.0;
    }
    let mut bottom = 0.0f64;
    for (s, row) in values.iter().enumerate() {
        for (i, &v) in row.iter().enumerate() {
            bottom = bottom.min(v - err_at(errs, s, i));
        }
    }
    bottom * 1.35
}

/// `errs[series][i]`, 0 where there are none.
fn err_at(errs: Option<&[Vec<f64>]>, s: usize, i: usize) -> f64 {
    errs.and_then(|e| e.get(s))
        .and_then(|r| r.get(i))
        .copied()
        .unwrap_or(0.0)
}

/// A vertical error bar ±`e` around (`x`, `y`) with caps `cap` data units wide, cut at the
/// axis' bottom `floor`.
fn error_bar(
    x: f64,
    y: f64,
    e: f64,
    cap: f64,
    floor: f64,
    color: RGBColor,
) -> [PathElement<(f64, f64)>; 3] {
    let style = ShapeStyle::from(color).stroke_width(2);
    let (lo, hi) = ((y - e).max(floor), y + e);
    [
        PathElement::new(vec![(x, lo), (x, hi)], style),
        PathElement::new(vec![(x - cap, lo), (x + cap, lo)], style),
        PathElement::new(vec![(x - cap, hi), (x + cap, hi)], style),
    ]
}

/// A chart of both kinds: f64 on both axes.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The series legend, upper right, on a translucent box.
fn legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, path: &Path) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(draw_err(path))
}

/// Grouped bars: one group per `groups` entry, one bar per series (`values[series][group]`),
/// with error bars ±`errs[series][group]` when given.
pub fn grouped_bars(
    path: &Path,
    title: &str,
    y_label: &str,
    groups: &[String],
    series: &[String],
    values: &[Vec<f64>],
    errs: Option<&[Vec<f64>]>,
) -> anyhow::Result<()> {
    render(path, |root| {
        let ymax = y_top(values, errs);
        let ng = groups.len().max(1);
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..ng as f64, 0.0..ymax)
            .map_err(draw_err(path))?;
        let labels = groups.to_vec();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(ng * 2 + 1)
            .x_label_formatter(&|x| {
                let k = (x - 0.5).round();
                if (x - 0.5 - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < labels.len() {
                    labels[k as usize].clone()
                } else {
                    String::new()
                }
            })
            .y_desc(y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(draw_err(path))?;
        let ns = series.len().max(1);
        let w = 0.8 / ns as f64;
        for (s, name) in series.iter().enumerate() {
            let color = COLORS[s % COLORS.len()];
            chart
                .draw_series(values[s].iter().enumerate().map(|(g, &v)| {
                    let x0 = g as f64 + 0.1 + s as f64 * w;
                    Rectangle::new([(x0, 0.0), (x0 + w * 0.95, v)], color.filled())
                }))
                .map_err(draw_err(path))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled())
                });
            if errs.is_some() {
                let dark = RGBColor(40, 40, 40);
                chart
                    .draw_series(values[s].iter().enumerate().flat_map(|(g, &v)| {
                        let xc = g as f64 + 0.1 + s as f64 * w + w * 0.475;
                        error_bar(xc, v, err_at(errs, s, g), w * 0.2, 0.0, dark)
                    }))
                    .map_err(draw_err(path))?;
            }
        }
        legend(&mut chart, path)
    })
}

/// Lines over a shared x axis: `ys[series][i]` at `xs[i]`, with error bars ±`errs[series][i]`
/// when given (each series' bars shifted a little sideways, so that they do not hide each other).
#[allow(clippy::too_many_arguments)]
pub fn lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    xs: &[f64],
    series: &[String],
    ys: &[Vec<f64>],
    errs: Option<&[Vec<f64>]>,
) -> anyhow::Result<()> {
    render(path, |root| {
        let (x0, x1) = (
            xs.iter().copied().fold(f64::INFINITY, f64::min),
            xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        let (x0, x1) = if x1 > x0 {
            (x0, x1)
        } else {
            (x0 - 1.0, x0 + 1.0)
        };
        // Room at both ends for the outer error bars.
        let pad = if errs.is_some() {
            0.03 * (x1 - x0)
        } else {
            0.0
        };
        let (x0, x1) = (x0 - pad, x1 + pad);
        let (y0, ymax) = (y_bottom(ys, errs), y_top(ys, errs));
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1, y0..ymax)
            .map_err(draw_err(path))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(draw_err(path))?;
        if y0 < 0.0 {
            // Differences: the zero they are measured from.
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x0, 0.0), (x1, 0.0)],
                    ShapeStyle::from(RGBColor(40, 40, 40)).stroke_width(1),
                )))
                .map_err(draw_err(path))?;
        }
        for (s, name) in series.iter().enumerate() {
            let color = COLORS[s % COLORS.len()];
            let pts: Vec<(f64, f64)> = xs.iter().copied().zip(ys[s].iter().copied()).collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(draw_err(path))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 14, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(draw_err(path))?;
            if errs.is_some() {
                let span = x1 - x0;
                let shift = span * 0.01 * (s as f64 - (series.len() as f64 - 1.0) / 2.0);
                chart
                    .draw_series(pts.iter().enumerate().flat_map(|(i, &(x, y))| {
                        error_bar(x + shift, y, err_at(errs, s, i), span * 0.007, y0, color)
                    }))
                    .map_err(draw_err(path))?;
            }
        }
        legend(&mut chart, path)
    })
}

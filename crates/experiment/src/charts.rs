//! Charts as PNG and SVG with plotters. The PNG text is drawn with DejaVu Sans compiled into
//! the binary, so rendering never depends on the fonts a machine has.

use crate::Error;
use crate::error::io_error;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::path::{Path, PathBuf};
use std::sync::Once;

const WIDTH: u32 = 900;
const HEIGHT: u32 = 560;
const FONT: &str = "sans-serif";

fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Only fails on a malformed font, and this one is fixed at compile time.
        let _ = register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Colours of successive series.
const PALETTE: [RGBColor; 14] = [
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
    RGBColor(0, 0, 128),
    RGBColor(128, 0, 0),
    RGBColor(0, 100, 0),
    RGBColor(255, 20, 147),
];

/// A line with error bars: (x, mean, CI half-width) points.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// (x, y, ±) points, x ascending.
    pub points: Vec<(f64, f64, f64)>,
}

/// A bar: label, height, ± (0 for none).
pub type Bar = (String, f64, f64);

/// A vertical marker line: label, x.
pub type Marker = (String, f64);

fn err<E: std::fmt::Debug>(e: E) -> Error {
    Error::Draw(format!("chart: {e:?}"))
}

/// Renders `draw` to `base.png` and `base.svg`; returns both paths.
fn both(
    base: &Path,
    draw: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Result<(), Error>,
    draw_svg: impl Fn(&DrawingArea<SVGBackend, Shift>) -> Result<(), Error>,
) -> Result<Vec<PathBuf>, Error> {
    ensure_font();
    if let Some(dir) = base.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| io_error!("cannot create {}: {e}", dir.display()))?;
    }
    let png = base.with_extension("png");
    let svg = base.with_extension("svg");
    // Drawn to temporary names and renamed, so a chart is never half-written.
    let tmp_png = base.with_extension("png.tmp.png");
    let tmp_svg = base.with_extension("svg.tmp.svg");
    {
        let root = BitMapBackend::new(&tmp_png, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw(&root)?;
        root.present().map_err(err)?;
    }
    {
        let root = SVGBackend::new(&tmp_svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw_svg(&root)?;
        root.present().map_err(err)?;
    }
    std::fs::rename(&tmp_png, &png)
        .map_err(|e| io_error!("cannot write {}: {e}", png.display()))?;
    std::fs::rename(&tmp_svg, &svg)
        .map_err(|e| io_error!("cannot write {}: {e}", svg.display()))?;
    Ok(vec![png, svg])
}

/// Draws the series legend in one style for every chart.
fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    position: SeriesLabelPosition,
) -> Result<(), Error> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 15))
        .position(position)
        .draw()
        .map_err(err)
}

fn y_top(values: impl Iterator<Item = f64>) -> f64 {
    let m = values.filter(|v| v.is_finite()).fold(0.0f64, f64::max);
    if m <= 0.0 { 1.0 } else { m * 1.15 }
}

/// Writes `ticks` (data x values) as labels under the x axis of `chart` (drawn on `root`),
/// for log axes whose automatic labels would fall between the values played.
fn draw_ticks<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    ticks: &[f64],
    tx: impl Fn(f64) -> f64,
    y0: f64,
) -> Result<(), Error> {
    for &t in ticks {
        let (px, py) = chart.backend_coord(&(tx(t), y0));
        let label = if t.fract() == 0.0 {
            format!("{t:.0}")
        } else {
            format!("{t}")
        };
        let half = (label.chars().count() as i32 * 4).max(4);
        root.draw(&PathElement::new(
            vec![(px, py), (px, py + 5)],
            BLACK.stroke_width(1),
        ))
        .map_err(err)?;
        root.draw(&Text::new(label, (px - half, py + 8), (FONT, 14)))
            .map_err(err)?;
    }
    Ok(())
}

/// How a line chart's x axis is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum XAxis<'a> {
    /// Linear, labels chosen by plotters.
    Linear,
    /// Log scale, labelled at exactly these values (those played).
    Log(&'a [f64]),
}

fn lines_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    axis: XAxis,
) -> Result<(), Error> {
    let log_x = matches!(axis, XAxis::Log(_));
    let tx = |x: f64| if log_x { x.max(1e-9).log10() } else { x };
    let xs: Vec<f64> = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| tx(p.0)))
        .collect();
    let (mut x0, mut x1) = (
        xs.iter().copied().fold(f64::INFINITY, f64::min),
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    let pad = ((x1 - x0) * 0.05).max(0.05);
    let top = y_top(
        series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1 + p.2)),
    );
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), 0.0..top)
        .map_err(err)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_label).y_desc(y_label).label_style((FONT, 15));
    if log_x {
        mesh.x_labels(0).disable_x_mesh();
    }
    mesh.draw().map_err(err)?;
    if let XAxis::Log(ticks) = axis {
        draw_ticks(root, &chart, ticks, tx, 0.0)?;
    }
    for (i, s) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let pts: Vec<(f64, f64)> = s.points.iter().map(|p| (tx(p.0), p.1)).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(err)?
            .label(s.name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(err)?;
        chart
            .draw_series(s.points.iter().filter(|p| p.2 > 0.0).map(|p| {
                ErrorBar::new_vertical(tx(p.0), p.1 - p.2, p.1, p.1 + p.2, color.stroke_width(1), 8)
            }))
            .map_err(err)?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft)
}

/// A line chart of means with 95% CI error bars.
pub fn line_chart(
    base: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    axis: XAxis,
) -> Result<Vec<PathBuf>, Error> {
    both(
        base,
        |r| lines_on(r, title, x_label, y_label, series, axis),
        |r| lines_on(r, title, x_label, y_label, series, axis),
    )
}

/// A Kaplan–Meier curve: its name and (pipes, fraction of games still alive) steps.
pub type SurvivalCurve = (String, Vec<(f64, f64)>);

fn survival_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    curves: &[SurvivalCurve],
    cap: f64,
) -> Result<(), Error> {
    // log(1 + pipes), so a game lost at the first pipe (0 passed) stays on the chart.
    let tx = |x: f64| (1.0 + x.max(0.0)).log10();
    let x1 = tx(cap.max(1.0));
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..x1 * 1.03, 0.0..1.05)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("pipes passed (log scale of 1 + pipes)")
        .y_desc("fraction of games still alive")
        .label_style((FONT, 15))
        .x_labels(0)
        .disable_x_mesh()
        .draw()
        .map_err(err)?;
    let mut ticks: Vec<f64> = [
        0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0, 10000.0,
    ]
    .into_iter()
    .filter(|t| *t < cap * 0.8)
    .collect();
    ticks.push(cap);
    draw_ticks(root, &chart, &ticks, tx, 0.0)?;
    for (i, (name, steps)) in curves.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        // A step function: level until the next death time, then the drop.
        let mut pts = vec![(tx(0.0), 1.0)];
        let mut level = 1.0;
        for &(t, s) in steps {
            pts.push((tx(t), level));
            pts.push((tx(t), s));
            level = s;
        }
        pts.push((tx(cap), level));
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(err)?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    legend(&mut chart, SeriesLabelPosition::LowerLeft)
}

/// Kaplan–Meier survival curves against pipes passed, log x, up to `cap`.
pub fn survival_chart(
    base: &Path,
    title: &str,
    curves: &[SurvivalCurve],
    cap: f64,
) -> Result<Vec<PathBuf>, Error> {
    both(
        base,
        |r| survival_on(r, title, curves, cap),
        |r| survival_on(r, title, curves, cap),
    )
}

fn bars_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    bars: &[Bar],
) -> Result<(), Error> {
    let n = bars.len().max(1) as f64;
    // Head room for the legend above the tallest bar.
    let top = y_top(bars.iter().map(|b| b.1 + b.2)) * (1.3 + 0.08 * n);
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 24))
        .margin(15)
        .x_label_area_size(20)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n, 0.0..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc(y_label)
        .label_style((FONT, 15))
        .draw()
        .map_err(err)?;
    for (i, (label, value, ci)) in bars.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let x = i as f64;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x + 0.15, 0.0), (x + 0.85, *value)],
                color.filled(),
            )))
            .map_err(err)?
            .label(label.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 16, y + 6)], color.filled()));
        if *ci > 0.0 {
            chart
                .draw_series(std::iter::once(ErrorBar::new_vertical(
                    x + 0.5,
                    value - ci,
                    *value,
                    value + ci,
                    BLACK.stroke_width(1),
                    10,
                )))
                .map_err(err)?;
        }
        chart
            .draw_series(std::iter::once(Text::new(
                format!("{value:.1}"),
                (x + 0.38, value + ci + top * 0.02),
                (FONT, 15),
            )))
            .map_err(err)?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// A bar chart with optional error bars, labels in the legend.
pub fn bar_chart(
    base: &Path,
    title: &str,
    y_label: &str,
    bars: &[Bar],
) -> Result<Vec<PathBuf>, Error> {
    both(
        base,
        |r| bars_on(r, title, y_label, bars),
        |r| bars_on(r, title, y_label, bars),
    )
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7), accurate to ~1e-13.
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1−x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The Beta(a, b) density at θ ∈ (0, 1).
pub fn beta_pdf(theta: f64, a: f64, b: f64) -> f64 {
    if theta <= 0.0 || theta >= 1.0 {
        return 0.0;
    }
    let ln_b = ln_gamma(a) + ln_gamma(b) - ln_gamma(a + b);
    ((a - 1.0) * theta.ln() + (b - 1.0) * (1.0 - theta).ln() - ln_b).exp()
}

fn beta_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    curves: &[(String, f64, f64)],
    markers: &[Marker],
) -> Result<(), Error> {
    let x_max = 0.5;
    let grid: Vec<f64> = (1..500).map(|i| x_max * i as f64 / 500.0).collect();
    let dens: Vec<Vec<(f64, f64)>> = curves
        .iter()
        .map(|(_, a, b)| grid.iter().map(|&t| (t, beta_pdf(t, *a, *b))).collect())
        .collect();
    let top = y_top(dens.iter().flatten().map(|p| p.1).filter(|d| *d < 1e6)).min(60.0);
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..x_max, 0.0..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("θ_flap")
        .y_desc("density")
        .label_style((FONT, 15))
        .draw()
        .map_err(err)?;
    for (i, ((name, _, _), pts)) in curves.iter().zip(dens).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let pts: Vec<(f64, f64)> = pts.into_iter().map(|(x, y)| (x, y.min(top))).collect();
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(err)?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    for (j, (name, x)) in markers.iter().enumerate() {
        let color = PALETTE[(curves.len() + j) % PALETTE.len()];
        chart
            .draw_series(DashedLineSeries::new(
                vec![(*x, 0.0), (*x, top)],
                6,
                4,
                color.stroke_width(2),
            ))
            .map_err(err)?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// Beta(α_flap, α_idle) densities of θ_flap with vertical markers (θ* lines).
pub fn beta_chart(
    base: &Path,
    title: &str,
    curves: &[(String, f64, f64)],
    markers: &[Marker],
) -> Result<Vec<PathBuf>, Error> {
    both(
        base,
        |r| beta_on(r, title, curves, markers),
        |r| beta_on(r, title, curves, markers),
    )
}

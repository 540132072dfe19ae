//! Publication-style figures written as PNG and SVG.
//!
//! Every figure is rendered twice with the same layout: once to a 1000x800 px
//! bitmap and once to SVG. Text uses the DejaVu Sans font embedded in the
//! binary, so the output does not depend on the fonts installed on the host.
//!
//! Input data is sanitised before drawing: non-finite values are skipped (and,
//! on logarithmic axes, non-positive coordinates), so no input can make the
//! plotting code panic. An input without a single drawable point is an error.

use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, bail, Context, Result};
use plotters::chart::MeshStyle;
use plotters::coord::combinators::WithKeyPoints;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One point of a measured frequency response.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct BodePoint {
    /// Excitation frequency in Hz.
    pub freq_hz: f64,
    /// Magnitude of the response in dB.
    pub gain_db: f64,
    /// Phase of the response in degrees.
    pub phase_deg: f64,
}

/// A named line series for [`line_plot`].
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend entry; an empty label leaves the series out of the legend.
    pub label: &'a str,
    /// The points, drawn in the given order.
    pub xy: &'a [(f64, f64)],
}

/// Draws a two-panel Bode diagram (gain in dB on top, phase in degrees below,
/// sharing a log-scaled frequency axis in Hz) to `png_path` (1000x800 px
/// bitmap) and `svg_path`.
///
/// The -3 dB level is marked by a dashed horizontal line. If `bandwidth_hz` is
/// `Some` (finite and positive), a dashed vertical line is drawn at it in both
/// panels and labelled like "-3 dB at 2.31 Hz". `title` goes on top; an empty
/// title is left out.
///
/// Points with a non-finite or non-positive frequency are skipped, as are
/// non-finite gains and phases; the points need not be sorted.
///
/// # Errors
///
/// Fails with "no points to plot" if `points` holds no drawable point, and
/// with an error naming the file if a directory or image cannot be written.
pub fn bode_plot(
    points: &[BodePoint],
    bandwidth_hz: Option<f64>,
    title: &str,
    png_path: &Path,
    svg_path: &Path,
) -> Result<()> {
    let figure = BodeFigure::new(points, bandwidth_hz, title)?;
    save_figure(&figure, png_path, svg_path)
}

/// Simple multi-series line plot (linear axes, legend, axis labels) written to
/// `png_path` (1000x800 px bitmap) and `svg_path`.
///
/// Points with a non-finite coordinate are skipped. Series are coloured from
/// the Tableau-10 palette in order; series with an empty label are drawn but
/// not listed in the legend.
///
/// # Errors
///
/// Fails with "no points to plot" if no series holds a finite point, and with
/// an error naming the file if a directory or image cannot be written.
pub fn line_plot(
    series: &[Series<'_>],
    title: &str,
    x_label: &str,
    y_label: &str,
    png_path: &Path,
    svg_path: &Path,
) -> Result<()> {
    let figure = LineFigure::new(series, title, x_label, y_label)?;
    save_figure(&figure, png_path, svg_path)
}

/// [`line_plot`] with vertical error bars: `bars[i]` holds `(x, low, high)` for
/// `series[i]`, drawn in its colour.
pub fn line_plot_with_bars(
    series: &[Series<'_>],
    bars: &[Vec<(f64, f64, f64)>],
    title: &str,
    x_label: &str,
    y_label: &str,
    png_path: &Path,
    svg_path: &Path,
) -> Result<()> {
    let mut figure = LineFigure::new(series, title, x_label, y_label)?;
    figure.bars = bars
        .iter()
        .map(|b| {
            b.iter()
                .copied()
                .filter(|(x, lo, hi)| x.is_finite() && lo.is_finite() && hi.is_finite())
                .collect()
        })
        .collect();
    let ys = figure.bars.iter().flatten().flat_map(|b| [b.1, b.2]);
    let all_y: Vec<f64> = figure
        .series
        .iter()
        .flat_map(|s| s.xy.iter().map(|p| p.1))
        .chain(ys)
        .collect();
    figure.y_axis = LinearAxis::fit(all_y, &[], (0.0, 1.0), nice_step);
    save_figure(&figure, png_path, svg_path)
}

// ---------------------------------------------------------------------------
// Shared styling and output
// ---------------------------------------------------------------------------

/// Family name under which the embedded font is registered.
const FONT_FAMILY: &str = "sans-serif";
/// DejaVu Sans, embedded so that rendering never depends on system fonts.
static FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/fonts/DejaVuSans.ttf"
));

/// Size of every figure in pixels (PNG) or user units (SVG).
const FIGURE_SIZE: (u32, u32) = (1000, 800);
/// Font sizes in pixels.
const TITLE_FONT: f64 = 28.0;
const AXIS_DESC_FONT: f64 = 24.0;
const TICK_FONT: f64 = 20.0;
const NOTE_FONT: f64 = 20.0;
/// Length of the outward tick marks in pixels.
const TICK_MARK: i32 = 6;
/// Upper bound on the number of labelled ticks on a linear axis.
const MAX_LINEAR_TICKS: usize = 7;
/// Fraction of the data span added on each side of a linear axis.
const LINEAR_PAD: f64 = 0.06;

/// The Tableau-10 palette (matplotlib's default colour cycle).
const PALETTE: [RGBColor; 10] = [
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
/// Colour of measured curves in the Bode diagram.
const CURVE_COLOR: RGBColor = PALETTE[0];
/// Colour of the -3 dB marks.
const MARK_COLOR: RGBColor = PALETTE[3];
const MAJOR_GRID: RGBColor = RGBColor(205, 205, 205);
const MINOR_GRID: RGBColor = RGBColor(236, 236, 236);
const AXIS_COLOR: RGBColor = RGBColor(0, 0, 0);

/// A figure that can be drawn onto any plotters backend.
trait Figure {
    /// Draws the figure onto `root`, which is already cleared to white.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Registers the embedded font with plotters (once per process).
fn ensure_font_registered() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok());
    if ok {
        Ok(())
    } else {
        Err(anyhow!("failed to register the embedded DejaVu Sans font"))
    }
}

/// Creates the parent directory of `path` if it does not exist yet.
fn create_parent_dir(path: &Path) -> Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir)
            .with_context(|| format!("failed to create directory {}", dir.display())),
        _ => Ok(()),
    }
}

/// Renders `figure` to a PNG and an SVG file.
fn save_figure(figure: &impl Figure, png_path: &Path, svg_path: &Path) -> Result<()> {
    ensure_font_registered()?;

    create_parent_dir(png_path)?;
    let png = BitMapBackend::new(png_path, FIGURE_SIZE).into_drawing_area();
    render(figure, &png).with_context(|| format!("failed to write plot {}", png_path.display()))?;

    create_parent_dir(svg_path)?;
    let svg = SVGBackend::new(svg_path, FIGURE_SIZE).into_drawing_area();
    render(figure, &svg).with_context(|| format!("failed to write plot {}", svg_path.display()))
}

/// Clears `root`, draws `figure` on it and flushes the backend to its file.
fn render<DB: DrawingBackend>(figure: &impl Figure, root: &DrawingArea<DB, Shift>) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    figure.draw(root)?;
    root.present()?;
    Ok(())
}

/// The text style of the given size in the embedded font.
fn text_style(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT_FAMILY, size).into_font())
}

/// Draws `title` centred on top of `root` and returns the area below it.
fn with_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    let area = root.margin(12, 0, 0, 0);
    if title.trim().is_empty() {
        return Ok(area);
    }
    Ok(area.titled(title, text_style(TITLE_FONT))?)
}

/// Width of the left label area that fits the rotated axis description and
/// the widest of `labels`.
fn y_label_area_width<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    labels: impl IntoIterator<Item = String>,
) -> Result<u32>
where
    DB::ErrorType: 'static,
{
    let style = text_style(TICK_FONT);
    let mut widest = 0;
    for label in labels {
        widest = widest.max(root.estimate_text_size(&label, &style)?.0);
    }
    // Description (rotated, one line high) + gap + labels + tick-to-label gap.
    Ok(AXIS_DESC_FONT as u32 + 8 + widest + 2 * TICK_MARK as u32 + 4)
}

/// Applies the shared look (fonts, grid, axis lines, tick marks) to a mesh.
fn style_mesh<'m, 'a, 'b, X: Ranged, Y: Ranged, DB: DrawingBackend>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB> {
    mesh.label_style(text_style(TICK_FONT))
        .axis_desc_style(text_style(AXIS_DESC_FONT))
        .bold_line_style(MAJOR_GRID.stroke_width(1))
        .light_line_style(MINOR_GRID.stroke_width(1))
        .axis_style(AXIS_COLOR.stroke_width(1))
        .set_all_tick_mark_size(TICK_MARK)
}

/// Draws a frame around the plotting area of `chart`, two pixels wide on
/// every side: the axis lines the mesh draws just outside the left and bottom
/// edges supply the second pixel there.
fn draw_frame<DB: DrawingBackend, X: Ranged, Y: Ranged>(
    chart: &ChartContext<'_, DB, Cartesian2d<X, Y>>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let area = chart.plotting_area().strip_coord_spec();
    let (w, h) = area.dim_in_pixel();
    let right = i32::try_from(w).unwrap_or(i32::MAX).saturating_sub(1);
    let bottom = i32::try_from(h).unwrap_or(i32::MAX).saturating_sub(1);
    let style = AXIS_COLOR.stroke_width(1);
    area.draw(&Rectangle::new([(0, 0), (right, bottom)], style))?;
    area.draw(&PathElement::new(
        vec![(0, 1), (right - 1, 1), (right - 1, bottom)],
        style,
    ))?;
    Ok(())
}

// ---------------------------------------------------------------------------
// Axes
// ---------------------------------------------------------------------------

/// How the tick labels of a linear axis are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TickFormat {
    /// Fixed-point with this many decimals, e.g. "-0.25".
    Fixed(usize),
    /// Scientific with this many decimals in the mantissa, e.g. "2.5e7".
    Scientific(usize),
}

impl TickFormat {
    /// The format for multiples of `step` up to `max_abs` in magnitude:
    /// fixed-point unless that would need very long labels.
    fn for_ticks(step: f64, max_abs: f64) -> Self {
        if !(step.is_finite() && step > 0.0) {
            return TickFormat::Fixed(0);
        }
        let step_exp = step.log10().floor();
        let max_exp = if max_abs > 0.0 && max_abs.is_finite() {
            max_abs.log10().floor()
        } else {
            step_exp
        };
        if max_exp >= 6.0 || step_exp <= -5.0 {
            TickFormat::Scientific((max_exp.max(step_exp) - step_exp).clamp(0.0, 12.0) as usize)
        } else {
            TickFormat::Fixed(decimals_for(step))
        }
    }

    fn format(self, value: f64) -> String {
        match self {
            TickFormat::Fixed(decimals) => format_fixed(value, decimals),
            TickFormat::Scientific(_) if value == 0.0 => "0".to_owned(),
            TickFormat::Scientific(decimals) => format!("{value:.decimals$e}"),
        }
    }
}

/// A linear axis with "nice" tick positions.
#[derive(Debug, Clone)]
struct LinearAxis {
    range: Range<f64>,
    ticks: Vec<f64>,
    format: TickFormat,
}

impl LinearAxis {
    /// An axis spanning `lo..hi` plus a margin, with ticks every `step(span)`.
    fn new(lo: f64, hi: f64, step: impl Fn(f64) -> f64) -> Self {
        // Keep the padded span finite even for values near f64::MAX.
        let limit = f64::MAX / 4.0;
        let (lo, hi) = (lo.clamp(-limit, limit), hi.clamp(-limit, limit));
        let (lo, hi) = if hi - lo > f64::EPSILON * lo.abs().max(hi.abs()).max(1.0) {
            (lo, hi)
        } else {
            // Degenerate span: centre the single value in a small window.
            let half = (lo.abs() * 0.1).max(0.5);
            (lo - half, lo + half)
        };
        let pad = (hi - lo) * LINEAR_PAD;
        let range = (lo - pad)..(hi + pad);
        let step = step(range.end - range.start);
        let ticks = ticks_in(&range, step);
        let max_abs = ticks.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
        Self {
            format: TickFormat::for_ticks(step, max_abs),
            ticks,
            range,
        }
    }

    /// An axis for `values` (non-finite ones ignored), always covering
    /// `include`; `fallback` is used when there is nothing else to cover.
    fn fit(
        values: impl IntoIterator<Item = f64>,
        include: &[f64],
        fallback: (f64, f64),
        step: impl Fn(f64) -> f64,
    ) -> Self {
        let (lo, hi) =
            min_max(values.into_iter().chain(include.iter().copied())).unwrap_or(fallback);
        Self::new(lo, hi, step)
    }

    /// The coordinate specification with the precomputed ticks.
    fn spec(&self) -> Self {
        self.clone()
    }

    /// Formats a tick value with the precision implied by the tick step.
    fn label(&self, value: f64) -> String {
        self.format.format(value)
    }

    /// All tick labels of this axis.
    fn labels(&self) -> impl Iterator<Item = String> + '_ {
        self.ticks.iter().map(|&t| self.label(t))
    }
}

/// Maps linearly and labels exactly the precomputed ticks. (plotters'
/// `WithKeyPoints` cannot be used here: it has no label formatter for `f64`.)
impl Ranged for LinearAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.range.clone()).map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        // Major grid lines only.
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.range.clone()
    }
}

/// A base-10 logarithmic axis with major ticks at decades (or 1-2-5 steps
/// for narrow ranges) and minor grid lines in between.
#[derive(Debug, Clone)]
struct LogAxis {
    range: Range<f64>,
    major: Vec<f64>,
    minor: Vec<f64>,
}

impl LogAxis {
    /// An axis covering the positive, finite range `lo..hi` plus a margin.
    fn new(lo: f64, hi: f64) -> Self {
        let decades = (hi / lo).log10();
        // A single frequency gets one decade around it.
        let pad = if decades > 1e-6 {
            (decades * 0.04).max(0.02)
        } else {
            0.5
        };
        let scale = 10f64.powf(pad);
        let range = (lo / scale).max(f64::MIN_POSITIVE)..(hi * scale).min(f64::MAX);
        let (major, minor) = log_ticks(&range);
        Self {
            range,
            major,
            minor,
        }
    }

    /// The coordinate specification with the precomputed ticks and grid.
    fn spec(&self) -> WithKeyPoints<LogCoord<f64>> {
        self.range
            .clone()
            .log_scale()
            .with_key_points(self.major.clone())
            .with_light_points(self.minor.clone())
    }
}

/// Smallest and largest finite value, if any.
fn min_max(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// A 1-2-5 step giving at most about [`MAX_LINEAR_TICKS`] ticks over `span`.
fn nice_step(span: f64) -> f64 {
    let raw = span / MAX_LINEAR_TICKS as f64;
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let magnitude = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * magnitude)
        .find(|&step| step >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * magnitude)
}

/// Like [`nice_step`], but prefers multiples of 15 degrees for wide spans.
fn degree_step(span: f64) -> f64 {
    let raw = span / MAX_LINEAR_TICKS as f64;
    if raw <= 10.0 {
        return nice_step(span);
    }
    [15.0, 30.0, 45.0, 90.0, 180.0, 360.0]
        .into_iter()
        .find(|&step| step >= raw)
        .unwrap_or_else(|| nice_step(span))
}

/// Multiples of `step` inside `range`.
fn ticks_in(range: &Range<f64>, step: f64) -> Vec<f64> {
    if !(step.is_finite() && step > 0.0) {
        return Vec::new();
    }
    // Float-to-int casts saturate, and `take` bounds the work for odd input.
    let first = (range.start / step).ceil() as i64;
    let last = (range.end / step).floor() as i64;
    (first..=last).take(64).map(|k| k as f64 * step).collect()
}

/// Number of decimals needed to print multiples of `step` exactly.
fn decimals_for(step: f64) -> usize {
    if !(step.is_finite() && step > 0.0) {
        return 0;
    }
    // Steps are 1, 2 or 5 times a power of ten (or whole degrees).
    (-step.log10().floor()).clamp(0.0, 12.0) as usize
}

/// Formats `value` with `decimals` decimals, never printing "-0".
fn format_fixed(value: f64, decimals: usize) -> String {
    let text = format!("{value:.decimals$}");
    let unsigned = text.trim_start_matches('-');
    if unsigned.chars().all(|c| c == '0' || c == '.') {
        unsigned.to_owned()
    } else {
        text
    }
}

/// Formats a frequency tick: up to six significant digits without trailing
/// zeros for 0.001..100000 (e.g. "0.1", "3.4", "100"), otherwise "1e6".
fn format_frequency(value: f64) -> String {
    if !(1e-3..1e5).contains(&value) {
        return format!("{value:.0e}");
    }
    let decimals = (5.0 - value.log10().floor()).clamp(0.0, 12.0) as usize;
    let text = format_fixed(value, decimals);
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        text
    }
}

/// Formats `value` with three significant digits (e.g. 2.31, 0.0123, 1234,
/// 2.50e6).
fn format_significant(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return format!("{value}");
    }
    if !(1e-3..1e5).contains(&value.abs()) {
        return format!("{value:.2e}");
    }
    let decimals = (2.0 - value.abs().log10().floor()).clamp(0.0, 12.0) as usize;
    format_fixed(value, decimals)
}

/// Major and minor tick positions for a base-10 log axis over `range`.
fn log_ticks(range: &Range<f64>) -> (Vec<f64>, Vec<f64>) {
    // Positive finite doubles lie within 1e-324..1e309.
    let first = (range.start.log10().floor() as i32).max(-324);
    let last = (range.end.log10().ceil() as i32).min(309);
    let inside = |v: &f64| range.contains(v);
    // Candidate positions as (exponent, mantissa, value).
    let candidates: Vec<(i32, u32, f64)> = (first..=last)
        .flat_map(|e| (1..=9u32).map(move |m| (e, m, f64::from(m) * 10f64.powi(e))))
        .filter(|(_, _, v)| inside(v))
        .collect();

    let decades = candidates.iter().filter(|(_, m, _)| *m == 1).count();
    if decades > 10 {
        // Very wide range: label every `stride`-th decade and grid the rest.
        let stride = i32::try_from(decades.div_ceil(10)).unwrap_or(i32::MAX);
        let (major, minor): (Vec<_>, Vec<_>) = candidates
            .iter()
            .filter(|(_, m, _)| *m == 1)
            .partition(|(e, _, _)| e.rem_euclid(stride) == 0);
        let values =
            |v: Vec<&(i32, u32, f64)>| -> Vec<f64> { v.into_iter().map(|t| t.2).collect() };
        return (values(major), values(minor));
    }

    // Label decades; fall back to 1-2-5 and then to every mantissa when the
    // range is too narrow to show at least two labels.
    let levels: [&[u32]; 3] = [&[1], &[1, 2, 5], &[1, 2, 3, 4, 5, 6, 7, 8, 9]];
    let Some(chosen) = levels.iter().find(|level| {
        candidates
            .iter()
            .filter(|(_, m, _)| level.contains(m))
            .count()
            >= 2
    }) else {
        // Less than a factor of ~2 wide: plain linear ticks read best.
        let step = nice_step(range.end - range.start);
        return (ticks_in(range, step), Vec::new());
    };
    let (major, minor): (Vec<_>, Vec<_>) = candidates
        .iter()
        .map(|&(_, m, v)| (m, v))
        .partition(|(m, _)| chosen.contains(m));
    let values = |v: Vec<(u32, f64)>| -> Vec<f64> { v.into_iter().map(|(_, v)| v).collect() };
    (values(major), values(minor))
}

// ---------------------------------------------------------------------------
// Bode diagram
// ---------------------------------------------------------------------------

/// Left or right of a reference position.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

impl Side {
    fn other(self) -> Self {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// A position in backend pixels.
type BackendCoord = (i32, i32);

/// An axis-aligned rectangle in backend pixels (`x0 <= x1`, `y0 <= y1`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct PixelRect {
    x0: i32,
    y0: i32,
    x1: i32,
    y1: i32,
}

impl PixelRect {
    fn new(x0: i32, y0: i32, x1: i32, y1: i32) -> Self {
        Self {
            x0: x0.min(x1),
            y0: y0.min(y1),
            x1: x0.max(x1),
            y1: y0.max(y1),
        }
    }

    /// This rectangle moved by `(dx, dy)`.
    fn shifted(self, (dx, dy): BackendCoord) -> Self {
        Self::new(
            self.x0.saturating_add(dx),
            self.y0.saturating_add(dy),
            self.x1.saturating_add(dx),
            self.y1.saturating_add(dy),
        )
    }

    /// This rectangle enlarged by `by` pixels on every side.
    fn grown(self, by: i32) -> Self {
        Self::new(
            self.x0.saturating_sub(by),
            self.y0.saturating_sub(by),
            self.x1.saturating_add(by),
            self.y1.saturating_add(by),
        )
    }

    fn contains(&self, inner: &Self) -> bool {
        self.x0 <= inner.x0 && inner.x1 <= self.x1 && self.y0 <= inner.y0 && inner.y1 <= self.y1
    }

    /// Whether the segment `a`-`b` passes through this rectangle
    /// (Liang-Barsky clipping).
    fn meets_segment(&self, a: BackendCoord, b: BackendCoord) -> bool {
        let (ax, ay) = (f64::from(a.0), f64::from(a.1));
        let (dx, dy) = (f64::from(b.0) - ax, f64::from(b.1) - ay);
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for (p, q) in [
            (-dx, ax - f64::from(self.x0)),
            (dx, f64::from(self.x1) - ax),
            (-dy, ay - f64::from(self.y0)),
            (dy, f64::from(self.y1) - ay),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else if p < 0.0 {
                t0 = t0.max(q / p);
            } else {
                t1 = t1.min(q / p);
            }
            if t0 > t1 {
                return false;
            }
        }
        true
    }

    /// Whether the polyline through `points` (or the single point) touches
    /// this rectangle.
    fn meets_polyline(&self, points: &[BackendCoord]) -> bool {
        match points {
            [] => false,
            [p] => self.meets_segment(*p, *p),
            _ => points.windows(2).any(|w| self.meets_segment(w[0], w[1])),
        }
    }
}

/// A possible place for an annotation: the data point it is attached to and
/// its box relative to that point's pixel position.
#[derive(Debug, Clone, Copy)]
struct Spot {
    anchor: (f64, f64),
    rect: PixelRect,
}

/// Picks the first of `spots` that lies inside the plotting area and keeps
/// clear of every polyline in `obstacles`; failing that, the first one inside
/// the plotting area, or else the first.
fn pick_spot<DB: DrawingBackend>(
    chart: &BodeChart<'_, DB>,
    spots: &[Spot],
    obstacles: &[Vec<BackendCoord>],
) -> Option<Spot> {
    let (x, y) = chart.plotting_area().get_pixel_range();
    let area = PixelRect::new(x.start, y.start, x.end, y.end);
    let placed = |spot: &Spot| spot.rect.shifted(chart.backend_coord(&spot.anchor));
    let inside = |spot: &&Spot| area.contains(&placed(spot));
    // Keep a few pixels from curves, markers and lines.
    let clear = |spot: &&Spot| {
        let rect = placed(spot).grown(4);
        !obstacles.iter().any(|line| rect.meets_polyline(line))
    };
    spots
        .iter()
        .filter(inside)
        .find(clear)
        .or_else(|| spots.iter().find(inside))
        .or_else(|| spots.first())
        .copied()
}

/// Pixel size of `text` in `style`, as `i32` for offset arithmetic.
fn text_size<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    text: &str,
    style: &TextStyle<'_>,
) -> Result<(i32, i32)>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.estimate_text_size(text, style)?;
    let clamp = |v: u32| i32::try_from(v).unwrap_or(i32::MAX / 4).min(i32::MAX / 4);
    Ok((clamp(w), clamp(h)))
}

/// Sanitised data and layout of a Bode diagram.
#[derive(Debug)]
struct BodeFigure<'a> {
    title: &'a str,
    /// (frequency, gain) pairs sorted by frequency.
    gain: Vec<(f64, f64)>,
    /// (frequency, phase) pairs sorted by frequency.
    phase: Vec<(f64, f64)>,
    bandwidth_hz: Option<f64>,
    freq_axis: LogAxis,
    gain_axis: LinearAxis,
    phase_axis: LinearAxis,
}

/// The -3 dB level marked in the gain panel.
const MINUS_3DB: f64 = -3.0;

/// A Bode panel: log frequency axis against a linear value axis.
type BodeChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<WithKeyPoints<LogCoord<f64>>, LinearAxis>>;

impl<'a> BodeFigure<'a> {
    fn new(points: &[BodePoint], bandwidth_hz: Option<f64>, title: &'a str) -> Result<Self> {
        if points.is_empty() {
            bail!("no points to plot");
        }
        let mut valid: Vec<BodePoint> = points
            .iter()
            .copied()
            .filter(|p| p.freq_hz.is_finite() && p.freq_hz > 0.0)
            .filter(|p| p.gain_db.is_finite() || p.phase_deg.is_finite())
            .collect();
        valid.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
        let bandwidth_hz = bandwidth_hz.filter(|f| f.is_finite() && *f > 0.0);

        if valid.is_empty() {
            bail!(
                "no points to plot: none of the {} points has a frequency > 0 \
                 and a finite gain or phase",
                points.len()
            );
        }
        let freqs = valid.iter().map(|p| p.freq_hz).chain(bandwidth_hz);
        let (f_lo, f_hi) = min_max(freqs).ok_or_else(|| anyhow!("no points to plot"))?;

        let gain: Vec<(f64, f64)> = valid
            .iter()
            .filter(|p| p.gain_db.is_finite())
            .map(|p| (p.freq_hz, p.gain_db))
            .collect();
        let phase: Vec<(f64, f64)> = valid
            .iter()
            .filter(|p| p.phase_deg.is_finite())
            .map(|p| (p.freq_hz, p.phase_deg))
            .collect();

        Ok(Self {
            title,
            freq_axis: LogAxis::new(f_lo, f_hi),
            gain_axis: LinearAxis::fit(
                gain.iter().map(|p| p.1),
                &[0.0, MINUS_3DB],
                (MINUS_3DB, 0.0),
                nice_step,
            ),
            phase_axis: LinearAxis::fit(phase.iter().map(|p| p.1), &[], (-90.0, 0.0), degree_step),
            gain,
            phase,
            bandwidth_hz,
        })
    }

    /// The side of `split_hz` on which the gain curve runs lower on average
    /// (the side with free space just above the -3 dB line).
    fn low_gain_side(&self, split_hz: f64) -> Side {
        let mean = |right: bool| {
            let (sum, n) = self
                .gain
                .iter()
                .filter(|p| (p.0 > split_hz) == right)
                .fold((0.0, 0usize), |(s, n), p| (s + p.1, n + 1));
            (n > 0).then(|| sum / n as f64)
        };
        match (mean(false), mean(true)) {
            (Some(left), Some(right)) if left < right => Side::Left,
            (None, Some(_)) => Side::Left,
            _ => Side::Right,
        }
    }

    /// Draws a dashed vertical line at the bandwidth, if any.
    fn draw_bandwidth_line<DB: DrawingBackend>(
        &self,
        chart: &mut BodeChart<'_, DB>,
        y_range: &Range<f64>,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if let Some(bw) = self.bandwidth_hz {
            chart.draw_series(DashedLineSeries::new(
                [(bw, y_range.start), (bw, y_range.end)],
                10,
                6,
                MARK_COLOR.stroke_width(2),
            ))?;
        }
        Ok(())
    }

    /// One panel's chart on the shared log-frequency axis, with the panels' margins.
    fn panel<'b, DB: DrawingBackend>(
        &self,
        area: &'b DrawingArea<DB, Shift>,
        axis: &LinearAxis,
        y_area: u32,
        x_area: u32,
    ) -> Result<BodeChart<'b, DB>>
    where
        DB::ErrorType: 'static,
    {
        Ok(ChartBuilder::on(area)
            .margin_left(10)
            .margin_right(30)
            .margin_top(8)
            .margin_bottom(8)
            .y_label_area_size(y_area)
            .x_label_area_size(x_area)
            .build_cartesian_2d(self.freq_axis.spec(), axis.spec())?)
    }

    /// Draws the magnitude panel.
    fn draw_gain<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        y_area: u32,
        x_area: u32,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let axis = &self.gain_axis;
        let mut chart = self.panel(area, axis, y_area, x_area)?;
        let y_fmt = |v: &f64| axis.label(*v);
        // The frequency axis is labelled on the phase panel only.
        let x_fmt = |_: &f64| String::new();
        style_mesh(&mut chart.configure_mesh())
            .y_desc("Gain [dB]")
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .draw()?;
        draw_frame(&chart)?;

        let x = &self.freq_axis.range;
        chart.draw_series(DashedLineSeries::new(
            [(x.start, MINUS_3DB), (x.end, MINUS_3DB)],
            10,
            6,
            MARK_COLOR.stroke_width(2),
        ))?;
        self.draw_bandwidth_line(&mut chart, &axis.range)?;

        chart.draw_series(LineSeries::new(
            self.gain.iter().copied(),
            CURVE_COLOR.stroke_width(2),
        ))?;
        chart.draw_series(
            self.gain
                .iter()
                .map(|&p| Circle::new(p, 3, CURVE_COLOR.filled())),
        )?;

        match self.bandwidth_hz {
            Some(bw) => {
                chart.draw_series(std::iter::once(Circle::new(
                    (bw, MINUS_3DB),
                    6,
                    MARK_COLOR.stroke_width(2),
                )))?;
                self.draw_bandwidth_label(&mut chart, bw)?;
            }
            None => self.draw_level_label(&mut chart)?,
        }
        Ok(())
    }

    /// The gain curve in backend pixels, for collision checks.
    fn gain_pixels<DB: DrawingBackend>(&self, chart: &BodeChart<'_, DB>) -> Vec<BackendCoord> {
        self.gain.iter().map(|p| chart.backend_coord(p)).collect()
    }

    /// Names the dashed -3 dB line with a small "-3 dB" next to one of its
    /// ends, preferring the end where the curve runs far from it.
    fn draw_level_label<DB: DrawingBackend>(&self, chart: &mut BodeChart<'_, DB>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let text = "-3 dB";
        let style = text_style(NOTE_FONT).color(&MARK_COLOR);
        let (w, h) = text_size(chart.plotting_area(), text, &style)?;
        let x = &self.freq_axis.range;
        let (inset, gap) = (8, 6);
        let end = |side: Side, below: bool| {
            let (anchor_x, x0) = match side {
                Side::Left => (x.start, inset),
                Side::Right => (x.end, -inset - w),
            };
            let y0 = if below { gap } else { -gap - h };
            Spot {
                anchor: (anchor_x, MINUS_3DB),
                rect: PixelRect::new(x0, y0, x0 + w, y0 + h),
            }
        };
        let far = self.low_gain_side((x.start * x.end).sqrt());
        let near = far.other();
        let spots = [
            end(far, true),
            end(far, false),
            end(near, true),
            end(near, false),
        ];
        let Some(spot) = pick_spot(chart, &spots, &[self.gain_pixels(chart)]) else {
            return Ok(());
        };
        let origin = (spot.rect.x0, spot.rect.y0);
        chart.draw_series(std::iter::once(
            EmptyElement::at(spot.anchor)
                + Text::new(text, origin, style.pos(Pos::new(HPos::Left, VPos::Top))),
        ))?;
        Ok(())
    }

    /// Writes "-3 dB at `<bw>` Hz" in a box next to the bandwidth line, at the
    /// bottom or top of the gain panel, wherever it covers neither the curve
    /// nor the -3 dB line.
    fn draw_bandwidth_label<DB: DrawingBackend>(
        &self,
        chart: &mut BodeChart<'_, DB>,
        bw: f64,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let text = format!("-3 dB at {} Hz", format_significant(bw));
        let style = text_style(NOTE_FONT).color(&MARK_COLOR);
        let (w, h) = text_size(chart.plotting_area(), &text, &style)?;
        let (pad_x, pad_y, gap, inset) = (8, 6, 10, 12);
        let (box_w, box_h) = (w + 2 * pad_x, h + 2 * pad_y);
        let y = &self.gain_axis.range;
        let place = |side: Side, bottom: bool| {
            let x0 = match side {
                Side::Left => -gap - box_w,
                Side::Right => gap,
            };
            let (anchor_y, y0) = if bottom {
                (y.start, -inset - box_h)
            } else {
                (y.end, inset)
            };
            Spot {
                anchor: (bw, anchor_y),
                rect: PixelRect::new(x0, y0, x0 + box_w, y0 + box_h),
            }
        };
        // Below the curve on the side where it runs high, above it on the
        // side where it runs low; then the remaining corners.
        let low = self.low_gain_side(bw);
        let high = low.other();
        let spots = [
            place(high, true),
            place(low, false),
            place(low, true),
            place(high, false),
        ];
        let (x_px, _) = chart.plotting_area().get_pixel_range();
        let level_y = chart.backend_coord(&(bw, MINUS_3DB)).1;
        let level = vec![(x_px.start, level_y), (x_px.end, level_y)];
        let Some(spot) = pick_spot(chart, &spots, &[self.gain_pixels(chart), level]) else {
            return Ok(());
        };

        let r = spot.rect;
        chart.draw_series(std::iter::once(
            EmptyElement::at(spot.anchor)
                + Rectangle::new([(r.x0, r.y0), (r.x1, r.y1)], WHITE.filled())
                + Rectangle::new([(r.x0, r.y0), (r.x1, r.y1)], MARK_COLOR.stroke_width(1))
                + Text::new(
                    text,
                    (r.x0 + pad_x, (r.y0 + r.y1) / 2),
                    style.pos(Pos::new(HPos::Left, VPos::Center)),
                ),
        ))?;
        Ok(())
    }

    /// Draws the phase panel, which carries the frequency axis labels.
    fn draw_phase<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        y_area: u32,
        x_area: u32,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let axis = &self.phase_axis;
        let mut chart = self.panel(area, axis, y_area, x_area)?;
        let y_fmt = |v: &f64| axis.label(*v);
        let x_fmt = |v: &f64| format_frequency(*v);
        style_mesh(&mut chart.configure_mesh())
            .x_desc("Frequency [Hz]")
            .y_desc("Phase [deg]")
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .draw()?;
        draw_frame(&chart)?;

        self.draw_bandwidth_line(&mut chart, &axis.range)?;
        chart.draw_series(LineSeries::new(
            self.phase.iter().copied(),
            CURVE_COLOR.stroke_width(2),
        ))?;
        chart.draw_series(
            self.phase
                .iter()
                .map(|&p| Circle::new(p, 3, CURVE_COLOR.filled())),
        )?;
        Ok(())
    }
}

impl Figure for BodeFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let area = with_title(root, self.title)?;
        // Both panels share one label-area width so their plot areas align.
        let y_area = y_label_area_width(
            root,
            self.gain_axis.labels().chain(self.phase_axis.labels()),
        )?;
        let top_x_area = (TICK_MARK + 2) as u32;
        let bottom_x_area = 2 * TICK_MARK as u32 + 16 + TICK_FONT as u32 + AXIS_DESC_FONT as u32;
        // Split so that both plot areas get the same height.
        let height = i32::try_from(area.dim_in_pixel().1).unwrap_or(i32::MAX);
        let split = (height + top_x_area as i32 - bottom_x_area as i32) / 2;
        let (top, bottom) = area.split_vertically(split.max(0));
        self.draw_gain(&top, y_area, top_x_area)?;
        self.draw_phase(&bottom, y_area, bottom_x_area)?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Generic line plot
// ---------------------------------------------------------------------------

/// A sanitised series of [`LineFigure`].
#[derive(Debug)]
struct CleanSeries<'a> {
    label: &'a str,
    xy: Vec<(f64, f64)>,
}

/// Sanitised data and layout of a multi-series line plot.
#[derive(Debug)]
struct LineFigure<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    series: Vec<CleanSeries<'a>>,
    /// Error bars `(x, low, high)` per series.
    bars: Vec<Vec<(f64, f64, f64)>>,
    x_axis: LinearAxis,
    y_axis: LinearAxis,
}

impl<'a> LineFigure<'a> {
    fn new(
        series: &[Series<'a>],
        title: &'a str,
        x_label: &'a str,
        y_label: &'a str,
    ) -> Result<Self> {
        let series: Vec<CleanSeries<'a>> = series
            .iter()
            .map(|s| CleanSeries {
                label: s.label,
                xy: s
                    .xy
                    .iter()
                    .copied()
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .collect(),
            })
            .collect();
        let all = || series.iter().flat_map(|s| s.xy.iter());
        if all().next().is_none() {
            bail!("no points to plot");
        }
        Ok(Self {
            title,
            x_label,
            y_label,
            x_axis: LinearAxis::fit(all().map(|p| p.0), &[], (0.0, 1.0), nice_step),
            y_axis: LinearAxis::fit(all().map(|p| p.1), &[], (0.0, 1.0), nice_step),
            series,
            bars: Vec::new(),
        })
    }

    /// The legend corner whose neighbourhood holds the fewest data points.
    fn legend_position(&self) -> SeriesLabelPosition {
        let (x, y) = (&self.x_axis.range, &self.y_axis.range);
        let normalised = self.series.iter().flat_map(|s| s.xy.iter()).map(|p| {
            (
                (p.0 - x.start) / (x.end - x.start),
                (p.1 - y.start) / (y.end - y.start),
            )
        });
        // (position, right half?, upper half?) in order of preference.
        let corners = [
            (SeriesLabelPosition::UpperRight, true, true),
            (SeriesLabelPosition::UpperLeft, false, true),
            (SeriesLabelPosition::LowerRight, true, false),
            (SeriesLabelPosition::LowerLeft, false, false),
        ];
        let mut counts = [0usize; 4];
        for (u, v) in normalised {
            for (count, (_, right, upper)) in counts.iter_mut().zip(&corners) {
                let in_x = if *right { u > 0.55 } else { u < 0.45 };
                let in_y = if *upper { v > 0.6 } else { v < 0.4 };
                if in_x && in_y {
                    *count += 1;
                }
            }
        }
        let best = (0..corners.len()).min_by_key(|&i| counts[i]).unwrap_or(0);
        corners
            .into_iter()
            .nth(best)
            .map_or(SeriesLabelPosition::UpperRight, |(position, _, _)| position)
    }
}

impl Figure for LineFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let area = with_title(root, self.title)?;
        let y_area = y_label_area_width(root, self.y_axis.labels())?;
        let x_area = 2 * TICK_MARK as u32 + 16 + TICK_FONT as u32 + AXIS_DESC_FONT as u32;
        let mut chart = ChartBuilder::on(&area)
            .margin_left(10)
            .margin_right(30)
            .margin_top(8)
            .margin_bottom(8)
            .y_label_area_size(y_area)
            .x_label_area_size(x_area)
            .build_cartesian_2d(self.x_axis.spec(), self.y_axis.spec())?;
        let x_fmt = |v: &f64| self.x_axis.label(*v);
        let y_fmt = |v: &f64| self.y_axis.label(*v);
        style_mesh(&mut chart.configure_mesh())
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .draw()?;
        draw_frame(&chart)?;

        for (bars, color) in self.bars.iter().zip(PALETTE.iter().cycle()) {
            chart.draw_series(bars.iter().map(|&(x, lo, hi)| {
                PathElement::new(vec![(x, lo), (x, hi)], color.stroke_width(1))
            }))?;
        }
        for (series, color) in self.series.iter().zip(PALETTE.iter().cycle()) {
            let style = color.stroke_width(2);
            let anno = chart.draw_series(LineSeries::new(series.xy.iter().copied(), style))?;
            if !series.label.is_empty() {
                anno.label(series.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x - 4, y), (x + 24, y)], style));
            }
            // A lone point has no line segment; mark it instead.
            if let [point] = series.xy.as_slice() {
                chart.draw_series(std::iter::once(Circle::new(*point, 4, color.filled())))?;
            }
        }

        if self.series.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .position(self.legend_position())
                .margin(14)
                .legend_area_size(36)
                .label_font(text_style(NOTE_FONT))
                .background_style(WHITE.mix(0.9))
                .border_style(AXIS_COLOR.stroke_width(1))
                .draw()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh, unique directory under the system temp dir.
    fn temp_dir(name: &str) -> PathBuf {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let unique = format!(
            "simbench-plot-{name}-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        );
        let dir = std::env::temp_dir().join(unique);
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    /// Second-order low-pass response with natural frequency `fn_hz`.
    fn second_order(fn_hz: f64, zeta: f64) -> Vec<BodePoint> {
        (0..=60)
            .map(|i| {
                let f = 0.1 * 10f64.powf(f64::from(i) / 20.0);
                let r = f / fn_hz;
                let (re, im) = (1.0 - r * r, 2.0 * zeta * r);
                BodePoint {
                    freq_hz: f,
                    gain_db: -10.0 * (re * re + im * im).log10(),
                    phase_deg: -im.atan2(re).to_degrees(),
                }
            })
            .collect()
    }

    fn assert_png(path: &Path) -> Result<()> {
        let bytes = std::fs::read(path)?;
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
        assert!(bytes.len() > 10_000, "PNG only {} bytes", bytes.len());
        Ok(())
    }

    fn read_svg(path: &Path) -> Result<String> {
        let svg = std::fs::read_to_string(path)?;
        assert!(svg.contains("<svg"));
        Ok(svg)
    }

    #[test]
    fn bode_plot_writes_png_and_svg() -> Result<()> {
        let dir = temp_dir("bode");
        let (png, svg) = (dir.join("out/bode.png"), dir.join("out/bode.svg"));
        let mut points = second_order(3.0, 0.5);
        points.push(BodePoint {
            freq_hz: f64::NAN,
            gain_db: 0.0,
            phase_deg: 0.0,
        });
        points.push(BodePoint {
            freq_hz: -1.0,
            gain_db: 0.0,
            phase_deg: 0.0,
        });
        points[10].gain_db = f64::NAN;
        points[20].phase_deg = f64::INFINITY;

        bode_plot(
            &points,
            Some(3.0 * 1.2720),
            "Joint 1 frequency response",
            &png,
            &svg,
        )?;

        assert_png(&png)?;
        let svg = read_svg(&svg)?;
        assert!(svg.contains("-3 dB at 3.82 Hz"), "bandwidth label missing");
        assert!(svg.contains("Joint 1 frequency response"));
        assert!(svg.contains("Frequency [Hz]"));
        assert!(svg.contains("Gain [dB]"));
        assert!(svg.contains("Phase [deg]"));
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn bode_plot_handles_odd_input() -> Result<()> {
        let dir = temp_dir("bode-odd");
        let (png, svg) = (dir.join("a.png"), dir.join("a.svg"));
        let single = [BodePoint {
            freq_hz: 5.0,
            gain_db: 0.0,
            phase_deg: 0.0,
        }];
        bode_plot(&single, None, "", &png, &svg)?;
        let narrow: Vec<BodePoint> = second_order(3.0, 0.7)[30..33].to_vec();
        bode_plot(&narrow, Some(f64::NAN), "narrow", &png, &svg)?;
        let wide: Vec<BodePoint> = (0..40)
            .map(|i| BodePoint {
                freq_hz: 10f64.powi(i - 20),
                gain_db: -f64::from(i),
                phase_deg: f64::NAN,
            })
            .collect();
        bode_plot(&wide, Some(1e300), "wide", &png, &svg)?;
        assert!(read_svg(&svg)?.contains("-3 dB"));
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn bode_plot_rejects_empty_input() -> Result<()> {
        let dir = temp_dir("bode-empty");
        let (png, svg) = (dir.join("e.png"), dir.join("e.svg"));
        let err = bode_plot(&[], None, "empty", &png, &svg).expect_err("plotting should fail");
        assert!(err.to_string().contains("no points to plot"));
        let nan = [BodePoint {
            freq_hz: 0.0,
            gain_db: f64::NAN,
            phase_deg: f64::NAN,
        }];
        let err = bode_plot(&nan, Some(1.0), "nan", &png, &svg).expect_err("plotting should fail");
        assert!(err.to_string().contains("no points to plot"));
        assert!(!png.exists() && !svg.exists());
        Ok(())
    }

    #[test]
    fn line_plot_writes_png_and_svg() -> Result<()> {
        let dir = temp_dir("line");
        let (png, svg) = (dir.join("line.png"), dir.join("line.svg"));
        let t: Vec<f64> = (0..500).map(|i| f64::from(i) * 0.01).collect();
        let sine: Vec<(f64, f64)> = t.iter().map(|&t| (t, (2.0 * t).sin())).collect();
        let mut decay: Vec<(f64, f64)> = t.iter().map(|&t| (t, (-t).exp())).collect();
        decay[7].1 = f64::NAN;
        let series = [
            Series {
                label: "sin(2t)",
                xy: &sine,
            },
            Series {
                label: "exp(-t)",
                xy: &decay,
            },
            Series {
                label: "",
                xy: &[(2.5, 0.0)],
            },
        ];
        line_plot(
            &series,
            "Test signals",
            "Time [s]",
            "Position [rad]",
            &png,
            &svg,
        )?;
        assert_png(&png)?;
        let svg = read_svg(&svg)?;
        for text in [
            "sin(2t)",
            "exp(-t)",
            "Time [s]",
            "Position [rad]",
            "Test signals",
        ] {
            assert!(svg.contains(text), "{text} missing from SVG");
        }
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn line_plot_rejects_empty_input() -> Result<()> {
        let dir = temp_dir("line-empty");
        let (png, svg) = (dir.join("e.png"), dir.join("e.svg"));
        let err = line_plot(&[], "t", "x", "y", &png, &svg).expect_err("plotting should fail");
        assert!(err.to_string().contains("no points to plot"));
        let nan = [(f64::NAN, 1.0)];
        let series = [Series {
            label: "a",
            xy: &nan,
        }];
        assert!(line_plot(&series, "t", "x", "y", &png, &svg).is_err());
        Ok(())
    }

    #[test]
    fn unwritable_path_reports_file() -> Result<()> {
        let dir = temp_dir("bad");
        std::fs::create_dir_all(&dir)?;
        // A regular file where a directory is expected.
        let blocker = dir.join("file");
        std::fs::write(&blocker, b"x")?;
        let png = blocker.join("x.png");
        let err = bode_plot(&second_order(1.0, 0.5), None, "", &png, &dir.join("x.svg"))
            .expect_err("plotting should fail");
        assert!(
            format!("{err:#}").contains(&blocker.display().to_string()),
            "{err:#}"
        );
        // An image format the encoder does not know.
        let bad = dir.join("plot.unknown");
        let err = bode_plot(&second_order(1.0, 0.5), None, "", &bad, &dir.join("x.svg"))
            .expect_err("plotting should fail");
        assert!(
            format!("{err:#}").contains(&bad.display().to_string()),
            "{err:#}"
        );
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn tick_helpers() -> Result<()> {
        assert_eq!(format_significant(2.3145), "2.31");
        assert_eq!(format_significant(0.012345), "0.0123");
        assert_eq!(format_significant(1234.6), "1235");
        assert_eq!(format_significant(2.5e6), "2.50e6");
        assert_eq!(format_fixed(-0.0001, 2), "0.00");
        assert_eq!(format_frequency(0.1), "0.1");
        assert_eq!(format_frequency(100.0), "100");
        assert_eq!(format_frequency(1e6), "1e6");
        assert_eq!(format_frequency(3.4000000000000004), "3.4");
        assert_eq!(degree_step(180.0), 30.0);
        assert_eq!(nice_step(50.0), 10.0);
        let axis = LinearAxis::new(0.0, 4.1e7, nice_step);
        assert_eq!(axis.label(2e7), "2e7");
        let axis = LinearAxis::new(-1.0, 1.0, nice_step);
        let labels: Vec<String> = axis.labels().collect();
        assert_eq!(labels, ["-1.0", "-0.5", "0.0", "0.5", "1.0"]);
        let (major, minor) = log_ticks(&(0.05..250.0));
        let labels: Vec<String> = major.iter().map(|&v| format_frequency(v)).collect();
        assert_eq!(labels, ["0.1", "1", "10", "100"]);
        // 0.05..0.09, 0.2..0.9, 2..9, 20..90, 200.
        assert_eq!(minor.len(), 5 + 8 + 8 + 8 + 1);
        let (major, minor) = log_ticks(&(3.3..4.8));
        assert!(major.len() >= 2 && minor.is_empty());
        Ok(())
    }
}

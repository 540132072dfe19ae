//! Multi-series line plots on linear axes, optionally with vertical error
//! bars, with the legend in the corner that covers the fewest data points.

use std::path::Path;

use anyhow::{bail, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{nice_step, LinearAxis};

/// The paper's red reference lines.
const LEVEL_COLOR: RGBColor = RGBColor(200, 0, 0);
/// The palette's red, which a plot with reference levels leaves to them.
const RED_IN_PALETTE: usize = 3;
/// Vertical markers.
const MARK_COLOR: RGBColor = RGBColor(90, 90, 90);
use super::figure::{save_figure, with_title, y_label_area_width, Figure};
use super::style::{
    draw_frame, style_mesh, text_style, AXIS_COLOR, AXIS_DESC_FONT, NOTE_FONT, PALETTE, TICK_FONT,
    TICK_MARK,
};

/// A named line series for [`line_plot`].
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend entry; an empty label leaves the series out of the legend.
    pub label: &'a str,
    /// The points, drawn in the given order.
    pub xy: &'a [(f64, f64)],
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

/// What a [`line_plot_annotated`] adds to the lines.
#[derive(Debug, Clone, Copy, Default)]
pub struct Annotations<'a> {
    /// Points drawn as dots in the colour of the series of the same index (every
    /// trial behind a line of means, say); none for a series past its end.
    pub points: &'a [Vec<(f64, f64)>],
    /// Horizontal reference lines, dashed in red (the red lines of the paper's Figs.
    /// 11 and 14), named `level_label` in the legend.
    pub levels: &'a [f64],
    /// Their legend entry.
    pub level_label: &'a str,
    /// Vertical markers, dashed in grey, named `mark_label` in the legend.
    pub marks: &'a [f64],
    /// Their legend entry.
    pub mark_label: &'a str,
    /// Non-empty: the line y = x, dashed in black on top of the series (so that it
    /// shows where a series runs along it), named so in the legend.
    pub identity_label: &'a str,
}

/// [`line_plot`] with [`Annotations`]; the axes fit the points and the levels too.
pub fn line_plot_annotated(
    series: &[Series<'_>],
    notes: &Annotations<'_>,
    title: &str,
    x_label: &str,
    y_label: &str,
    png_path: &Path,
    svg_path: &Path,
) -> Result<()> {
    let mut figure = LineFigure::new(series, title, x_label, y_label)?;
    let finite = |v: &&f64| v.is_finite();
    figure.points = notes
        .points
        .iter()
        .map(|p| {
            p.iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect()
        })
        .collect();
    figure.levels = notes.levels.iter().filter(finite).copied().collect();
    figure.level_label = notes.level_label;
    figure.marks = notes.marks.iter().filter(finite).copied().collect();
    figure.mark_label = notes.mark_label;
    figure.identity_label = notes.identity_label;
    let points = || {
        figure
            .series
            .iter()
            .flat_map(|s| s.xy.iter())
            .chain(figure.points.iter().flatten())
    };
    let x_axis = LinearAxis::fit(points().map(|p| p.0), &figure.marks, (0.0, 1.0), nice_step);
    let y_axis = LinearAxis::fit(points().map(|p| p.1), &figure.levels, (0.0, 1.0), nice_step);
    figure.x_axis = x_axis;
    figure.y_axis = y_axis;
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
    /// Dots per series, horizontal reference lines, vertical markers (see
    /// [`Annotations`]).
    points: Vec<Vec<(f64, f64)>>,
    levels: Vec<f64>,
    level_label: &'a str,
    marks: Vec<f64>,
    mark_label: &'a str,
    identity_label: &'a str,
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
            points: Vec::new(),
            levels: Vec::new(),
            level_label: "",
            marks: Vec::new(),
            mark_label: "",
            identity_label: "",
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
        // dashed as well as coloured, so that they read in greyscale too
        let red = LEVEL_COLOR.stroke_width(2);
        let grey = MARK_COLOR.stroke_width(1);
        let (x0, x1) = (self.x_axis.range.start, self.x_axis.range.end);
        let (y0, y1) = (self.y_axis.range.start, self.y_axis.range.end);
        let dashed = [
            (&self.levels, self.level_label, red, true),
            (&self.marks, self.mark_label, grey, false),
        ];
        for (values, label, style, horizontal) in dashed {
            for (i, &v) in values.iter().enumerate() {
                let ends = if horizontal {
                    [(x0, v), (x1, v)]
                } else {
                    [(v, y0), (v, y1)]
                };
                let anno = chart.draw_series(DashedLineSeries::new(ends, 10, 6, style))?;
                if i == 0 && !label.is_empty() {
                    anno.label(label).legend(move |(x, y)| {
                        PathElement::new(vec![(x - 4, y), (x + 24, y)], style)
                    });
                }
            }
        }
        for (points, color) in self.points.iter().zip(PALETTE.iter().cycle()) {
            chart.draw_series(
                points
                    .iter()
                    .map(|p| Circle::new(*p, 3, color.mix(0.6).filled())),
            )?;
        }
        // the red reference lines keep their colour to themselves: skip the palette's red
        let series_colors = PALETTE
            .iter()
            .enumerate()
            .filter(|(i, _)| self.levels.is_empty() || *i != RED_IN_PALETTE)
            .map(|(_, c)| c)
            .cycle();
        for (series, color) in self.series.iter().zip(series_colors) {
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

        if !self.identity_label.is_empty() {
            let lo = x0.max(y0);
            let hi = x1.min(y1);
            let black = BLACK.stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new([(lo, lo), (hi, hi)], 8, 8, black))?
                .label(self.identity_label)
                .legend(move |(x, y)| PathElement::new(vec![(x - 4, y), (x + 24, y)], black));
        }
        if self.series.iter().any(|s| !s.label.is_empty())
            || !self.level_label.is_empty()
            || !self.mark_label.is_empty()
            || !self.identity_label.is_empty()
        {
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
    use crate::plot::test_support::{assert_png, read_svg, temp_dir};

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
    fn reference_levels_widen_the_axis_to_show_them_and_are_named() -> Result<()> {
        let dir = temp_dir("line-levels");
        let (png, svg) = (dir.join("l.png"), dir.join("l.svg"));
        let small: Vec<(f64, f64)> = (0..100)
            .map(|i| (f64::from(i) * 0.01, 0.05 * (f64::from(i) * 0.1).sin()))
            .collect();
        let series = [Series {
            label: "stroke",
            xy: &small,
        }];
        let notes = Annotations {
            levels: &[-0.15, 0.15],
            level_label: "red lines",
            ..Annotations::default()
        };
        line_plot_annotated(&series, &notes, "t", "x", "y", &png, &svg)?;
        assert_png(&png)?;
        assert!(read_svg(&svg)?.contains("red lines"));
        // the data the figure draws: the levels inside the y range the data alone
        // would not reach
        let mut fig = LineFigure::new(&series, "t", "x", "y")?;
        assert!(fig.y_axis.range.start > -0.15);
        let all = fig.series.iter().flat_map(|s| s.xy.iter().map(|p| p.1));
        fig.y_axis = LinearAxis::fit(all, &[-0.15, 0.15], (0.0, 1.0), nice_step);
        assert!(fig.y_axis.range.start <= -0.15 && fig.y_axis.range.end >= 0.15);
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
}

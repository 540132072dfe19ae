//! Publication-style figures written as PNG and SVG.
//!
//! Every figure is rendered twice with the same layout: once to a 1000x800 px
//! bitmap and once to SVG. Text uses the DejaVu Sans font embedded in the
//! binary, so the output does not depend on the fonts installed on the host.
//!
//! Input data is sanitised before drawing: non-finite values are skipped (and,
//! on logarithmic axes, non-positive coordinates), so no input can make the
//! plotting code panic. An input without a single drawable point is an error.
//!
//! The module is split along the parts every figure is made of:
//!
//! - `figure`: the `Figure` trait and rendering to PNG and
//!   SVG, the title and the width of the tick-label area;
//! - `style`: the embedded font, figure and font sizes, colours, and the look
//!   of grids, axes and frames;
//! - `axes`: linear and logarithmic axes, their tick positions and labels;
//! - `labels`: placing annotations where they cover no curve or line;
//! - `bode`: the two-panel Bode diagram ([`bode_plot`]);
//! - `heat`: heat maps of a rate over two categorical axes, a panel per method
//!   ([`heat_map`]);
//! - `line`: multi-series line plots, optionally with error bars
//!   ([`line_plot`], [`line_plot_with_bars`], [`line_plot_annotated`]).

mod axes;
mod bode;
mod figure;
mod heat;
mod labels;
mod line;
mod style;
#[cfg(test)]
mod test_support;

pub use bode::bode_plot;
pub use heat::{heat_map, HeatPanel};
pub use line::{line_plot, line_plot_annotated, line_plot_with_bars, Annotations, Series};

//! Heat maps of a rate over two categorical axes (frequency command × height, say),
//! one panel per method stacked vertically, every cell printed with its value so the
//! figure reads in greyscale and at half size.

use std::path::Path;

use anyhow::{bail, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::figure::{save_figure, with_title, Figure};
use super::style::{text_style, AXIS_COLOR, AXIS_DESC_FONT, NOTE_FONT, TICK_FONT};

/// One panel of a [`heat_map`]: its title and its cells, `cells[row][column]`, row 0
/// the first y label (drawn at the bottom), a value in [0, 1] or `None` for a cell
/// without data (drawn hatched grey, printed "–").
#[derive(Debug, Clone, Copy)]
pub struct HeatPanel<'a> {
    /// Panel title (the method).
    pub title: &'a str,
    /// The values, one row per y label, one column per x label.
    pub cells: &'a [Vec<Option<f64>>],
}

/// Draws `panels` (same labels) stacked in one figure written to `png_path` and
/// `svg_path`. Values are shown as percentages, on a colour scale whose lightness rises
/// with the value (viridis), each cell printed with its value.
///
/// # Errors
///
/// Fails if the panels' shapes do not match the labels, if no cell holds a finite
/// value, or if a file cannot be written.
#[allow(clippy::too_many_arguments)]
pub fn heat_map(
    panels: &[HeatPanel<'_>],
    x_labels: &[String],
    y_labels: &[String],
    title: &str,
    x_desc: &str,
    y_desc: &str,
    png_path: &Path,
    svg_path: &Path,
) -> Result<()> {
    if panels.is_empty() || x_labels.is_empty() || y_labels.is_empty() {
        bail!("no cells to plot");
    }
    for p in panels {
        if p.cells.len() != y_labels.len() || p.cells.iter().any(|r| r.len() != x_labels.len()) {
            bail!(
                "heat map panel `{}`: expected {} rows of {} cells",
                p.title,
                y_labels.len(),
                x_labels.len()
            );
        }
    }
    let finite = |v: &&Option<f64>| v.is_some_and(f64::is_finite);
    if !panels
        .iter()
        .any(|p| p.cells.iter().flatten().any(|v| finite(&v)))
    {
        bail!("no cells to plot");
    }
    let figure = HeatFigure {
        panels,
        x_labels,
        y_labels,
        title,
        x_desc,
        y_desc,
    };
    save_figure(&figure, png_path, svg_path)
}

struct HeatFigure<'a> {
    panels: &'a [HeatPanel<'a>],
    x_labels: &'a [String],
    y_labels: &'a [String],
    title: &'a str,
    x_desc: &'a str,
    y_desc: &'a str,
}

/// Viridis at five stops: lightness rises monotonically, so the order survives
/// greyscale.
const VIRIDIS: [(f64, f64, f64); 5] = [
    (68.0, 1.0, 84.0),
    (59.0, 82.0, 139.0),
    (33.0, 145.0, 140.0),
    (94.0, 201.0, 98.0),
    (253.0, 231.0, 37.0),
];

/// The colour of `v` in [0, 1] (clamped).
fn viridis(v: f64) -> RGBColor {
    let x = v.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let t = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: f64, q: f64| (p + t * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

const NO_DATA: RGBColor = RGBColor(235, 235, 235);

impl Figure for HeatFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let body = with_title(root, self.title)?;
        // the axis descriptions once for the figure: y on the left, x at the bottom
        let (w, h) = body.dim_in_pixel();
        let (w, h) = (w as i32, h as i32);
        let desc = text_style(AXIS_DESC_FONT);
        body.draw_text(
            self.x_desc,
            &desc.pos(Pos::new(HPos::Center, VPos::Bottom)),
            (w / 2, h - 6),
        )?;
        body.draw_text(
            self.y_desc,
            &desc
                .transform(FontTransform::Rotate270)
                .pos(Pos::new(HPos::Center, VPos::Top)),
            (6, h / 2),
        )?;
        let inner = body.margin(0, 40, 40, 0);
        let rows = inner.split_evenly((self.panels.len(), 1));
        for (panel, area) in self.panels.iter().zip(&rows) {
            self.draw_panel(panel, area)?;
        }
        Ok(())
    }
}

impl HeatFigure<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        panel: &HeatPanel<'_>,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (w, h) = area.dim_in_pixel();
        let (w, h) = (w as i32, h as i32);
        let (left, right, top, bottom) = (100, 16, 34, 34);
        area.draw_text(
            panel.title,
            &text_style(NOTE_FONT + 2.0).pos(Pos::new(HPos::Center, VPos::Top)),
            (left + (w - left - right) / 2, 4),
        )?;
        let nx = self.x_labels.len() as i32;
        let ny = self.y_labels.len() as i32;
        let cw = (w - left - right) / nx;
        let ch = (h - top - bottom) / ny;
        let tick = text_style(TICK_FONT);
        for (r, row) in panel.cells.iter().enumerate() {
            // row 0 at the bottom
            let y0 = top + (ny - 1 - r as i32) * ch;
            for (c, v) in row.iter().enumerate() {
                let x0 = left + c as i32 * cw;
                let cell = [(x0, y0), (x0 + cw - 2, y0 + ch - 2)];
                let (fill, text, ink) = match v.filter(|v| v.is_finite()) {
                    Some(v) => (
                        viridis(v),
                        format!("{:.0}", 100.0 * v.clamp(0.0, 1.0)),
                        if v < 0.6 { WHITE } else { BLACK },
                    ),
                    None => (NO_DATA, "–".to_owned(), RGBColor(120, 120, 120)),
                };
                area.draw(&Rectangle::new(cell, fill.filled()))?;
                area.draw_text(
                    &text,
                    &tick.color(&ink).pos(Pos::new(HPos::Center, VPos::Center)),
                    (x0 + cw / 2 - 1, y0 + ch / 2 - 1),
                )?;
            }
        }
        for (r, label) in self.y_labels.iter().enumerate() {
            let y = top + (ny - 1 - r as i32) * ch + ch / 2;
            area.draw_text(
                label,
                &tick.pos(Pos::new(HPos::Right, VPos::Center)),
                (left - 8, y),
            )?;
        }
        // the column labels a little smaller, so that many commands stay apart
        let small = text_style(0.8 * TICK_FONT);
        for (c, label) in self.x_labels.iter().enumerate() {
            let x = left + c as i32 * cw + cw / 2;
            area.draw_text(
                label,
                &small.pos(Pos::new(HPos::Center, VPos::Top)),
                (x, top + ny * ch + 4),
            )?;
        }
        area.draw(&Rectangle::new(
            [(left - 1, top - 1), (left + nx * cw - 1, top + ny * ch - 1)],
            AXIS_COLOR.stroke_width(1),
        ))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{assert_png, read_svg, temp_dir};
    use super::*;

    #[test]
    fn a_heat_map_prints_every_cell_and_refuses_bad_shapes() -> Result<()> {
        let dir = temp_dir("heat");
        let cells = vec![
            vec![Some(1.0), Some(0.25), None],
            vec![Some(0.0), None, None],
        ];
        let xs: Vec<String> = ["1.0", "2.0", "3.0"].map(String::from).to_vec();
        let ys: Vec<String> = ["5 cm", "7 cm"].map(String::from).to_vec();
        let panel = HeatPanel {
            title: "nn",
            cells: &cells,
        };
        let (png, svg) = (dir.join("h.png"), dir.join("h.svg"));
        heat_map(&[panel, panel], &xs, &ys, "t", "x", "y", &png, &svg)?;
        assert_png(&png)?;
        let text = read_svg(&svg)?.replace('\n', "");
        for v in [">100<", ">25<", ">0<", ">–<", ">7 cm<", ">3.0<"] {
            assert!(text.contains(v), "no {v} in the SVG");
        }
        let short = vec![vec![Some(1.0)]];
        let bad = HeatPanel {
            title: "m",
            cells: &short,
        };
        let err = heat_map(&[bad], &xs, &ys, "t", "x", "y", &png, &svg).expect_err("a short panel");
        assert!(
            err.to_string().contains("expected 2 rows of 3 cells"),
            "{err}"
        );
        let empty = vec![vec![None; 3]; 2];
        let none = HeatPanel {
            title: "m",
            cells: &empty,
        };
        let err =
            heat_map(&[none], &xs, &ys, "t", "x", "y", &png, &svg).expect_err("an empty panel");
        assert_eq!(err.to_string(), "no cells to plot");
        assert!(viridis(0.0) != viridis(1.0));
        let luma = |c: RGBColor| 0.299 * c.0 as f64 + 0.587 * c.1 as f64 + 0.114 * c.2 as f64;
        let l: Vec<f64> = (0..=10).map(|i| luma(viridis(i as f64 / 10.0))).collect();
        assert!(
            l.windows(2).all(|w| w[1] > w[0]),
            "lightness must rise: {l:?}"
        );
        Ok(())
    }
}

//! Figures like the paper's: a scenario's ground-truth energy map with a colour bar and every
//! method's trajectory overlaid, and the initialisation figure (high vs admissible initial cost:
//! trajectories over the estimate at the end).
//!
//! Drawn with plotters into an RGB buffer (text with the bundled DejaVu Sans, so no
//! system fonts are needed) and encoded as PNG with the `image` crate. Every function returns
//! the PNG's bytes; the caller writes them (with `terrawatt_outputs`, so a failed command leaves
//! no figure behind). A map of any shape fits: panels are at most [`MAX_PANEL_PX`] pixels on
//! their long side (a large map is sampled, one cell per pixel at the pixel's centre), and a
//! map whose values are all equal (or none finite) draws in one colour.

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use plotters::prelude::*;
/// The colour type of [`Trace`].
pub use plotters::style::RGBColor;
use terrawatt_terrain::{Cell, Grid};

/// The bundled DejaVu Sans, for every text of every figure (no system font is needed).
const FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Text drawn straight into the RGB buffer with `ab_glyph` after plotters has drawn the rest.
/// (plotters 0.3.7's ab_glyph backend truncates each glyph's vertical offset to whole pixels on
/// its own, so a `.` sat a pixel or two above the baseline of the digits around it — the
/// "7ꞏ1%" of the old figures.) Positions follow plotters' convention: `(x, y)` with the
/// baseline at `y + size/2`; anchored left, centred or right.
#[derive(Default)]
struct Labels(Vec<Label>);

struct Label {
    x: f64,
    y: f64,
    size: f32,
    text: String,
    align: Align,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Align {
    Left,
    Centre,
    Right,
}

fn font_ref() -> Result<ab_glyph::FontRef<'static>> {
    ab_glyph::FontRef::try_from_slice(FONT_BYTES).map_err(|e| anyhow!("the bundled figure font: {e}"))
}

/// The width of `text` at `size` px.
fn text_width(font: &ab_glyph::FontRef<'_>, size: f32, text: &str) -> f32 {
    use ab_glyph::{Font as _, ScaleFont as _};
    let f = font.as_scaled(size);
    let mut w = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            w += f.kern(p, id);
        }
        w += f.h_advance(id);
        prev = Some(id);
    }
    w
}

impl Labels {
    fn push(&mut self, (x, y): (i32, i32), size: f32, text: impl Into<String>, align: Align) {
        self.0.push(Label { x: f64::from(x), y: f64::from(y), size, text: text.into(), align });
    }

    /// Draws every label in black into `buf` (`width × height` RGB), blending by coverage.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss,
        reason = "pixel positions"
    )]
    fn render(&self, buf: &mut [u8], width: u32, height: u32) -> Result<()> {
        use ab_glyph::{Font as _, ScaleFont as _, point};
        let font = font_ref()?;
        for l in &self.0 {
            let f = font.as_scaled(l.size);
            let w = text_width(&font, l.size, &l.text);
            let mut x = match l.align {
                Align::Left => l.x as f32,
                Align::Centre => l.x as f32 - w / 2.0,
                Align::Right => l.x as f32 - w,
            };
            let baseline = l.y as f32 + l.size / 2.0;
            let mut prev = None;
            for c in l.text.chars() {
                let id = f.glyph_id(c);
                if let Some(p) = prev {
                    x += f.kern(p, id);
                }
                prev = Some(id);
                let glyph = id.with_scale_and_position(l.size, point(x, baseline));
                x += f.h_advance(id);
                let Some(outline) = font.outline_glyph(glyph) else { continue };
                let b = outline.px_bounds();
                outline.draw(|gx, gy, cov| {
                    let (px, py) = (b.min.x as i64 + i64::from(gx), b.min.y as i64 + i64::from(gy));
                    if px < 0 || py < 0 || px >= i64::from(width) || py >= i64::from(height) {
                        return;
                    }
                    let i = 3 * (py as usize * width as usize + px as usize);
                    let cov = cov.clamp(0.0, 1.0);
                    for v in &mut buf[i..i + 3] {
                        // Black over the pixel by the glyph's coverage.
                        *v = (f32::from(*v) * (1.0 - cov)).round().clamp(0.0, 255.0) as u8;
                    }
                });
            }
        }
        Ok(())
    }
}

/// Ticks `(value, label)` at a 1/2/5 spacing over `[lo, hi]`, labelled with `format`.
fn nice_ticks(lo: f64, hi: f64, format: &dyn Fn(f64) -> String) -> Vec<(f64, String)> {
    let step = tick_step(hi - lo);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * step.abs() && out.len() < 50 {
        // Avoid "-0".
        let v = if t.abs() < 1e-12 * step { 0.0 } else { t };
        out.push((v, format(v)));
        t += step;
    }
    out
}

/// A tick label with as many decimals as the spacing needs.
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    reason = "pixel sizes and counts of a figure are small (below 2^16), tick decimals are small and non-negative"
)]
fn tick_text(step: f64) -> impl Fn(f64) -> String {
    let decimals = if step >= 1.0 { 0 } else { (-step.log10().floor()) as usize };
    move |v| format!("{v:.decimals$}")
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A chart's frame drawn by hand: light grid lines and tick labels at `x_ticks` / `y_ticks`,
/// the axes, and the axis descriptions (the y one above the axis, horizontal).
#[allow(clippy::cast_possible_truncation, reason = "pixel positions")]
fn frame(
    chart: &mut Chart<'_, '_>,
    labels: &mut Labels,
    (x_range, y_range): ((f64, f64), (f64, f64)),
    x_ticks: &[(f64, String)],
    y_ticks: &[(f64, String)],
    (x_desc, y_desc): (&str, &str),
) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("drawing a figure: {e}");
    let grid = RGBColor(225, 225, 225);
    for (x, _) in x_ticks {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(*x, y_range.0), (*x, y_range.1)],
                grid.stroke_width(1),
            )))
            .map_err(|e| err(&e))?;
    }
    for (y, _) in y_ticks {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x_range.0, *y), (x_range.1, *y)],
                grid.stroke_width(1),
            )))
            .map_err(|e| err(&e))?;
    }
    let axes = vec![(x_range.0, y_range.1), (x_range.0, y_range.0), (x_range.1, y_range.0)];
    chart.draw_series(std::iter::once(PathElement::new(axes, BLACK.stroke_width(1)))).map_err(|e| err(&e))?;
    for (x, text) in x_ticks {
        let (px, py) = chart.backend_coord(&(*x, y_range.0));
        labels.push((px, py + 6), 11.0, text.clone(), Align::Centre);
    }
    for (y, text) in y_ticks {
        let (px, py) = chart.backend_coord(&(x_range.0, *y));
        labels.push((px - 6, py - 6), 11.0, text.clone(), Align::Right);
    }
    let (right, bottom) = chart.backend_coord(&(x_range.1, y_range.0));
    let (left, top) = chart.backend_coord(&(x_range.0, y_range.1));
    labels.push(((left + right) / 2, bottom + 24), 12.0, x_desc, Align::Centre);
    labels.push((left - 40, top - 20), 12.0, y_desc, Align::Left);
    Ok(())
}

/// A legend in the upper-left (`lower = false`) or lower-right corner of a chart: a line or a
/// dot and a label per entry, on a white box.
#[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap, reason = "pixel positions")]
fn legend(
    chart: &Chart<'_, '_>,
    root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    labels: &mut Labels,
    (x_range, y_range): ((f64, f64), (f64, f64)),
    entries: &[(String, RGBColor, bool)],
    lower: bool,
) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("drawing a figure: {e}");
    let font = font_ref()?;
    let w = entries.iter().map(|(t, ..)| text_width(&font, 12.0, t)).fold(0.0f32, f32::max) as i32 + 40;
    let h = 18 * entries.len() as i32 + 8;
    let (left, top) = chart.backend_coord(&(x_range.0, y_range.1));
    let (right, bottom) = chart.backend_coord(&(x_range.1, y_range.0));
    let (x0, y0) = if lower { (right - w - 8, bottom - h - 8) } else { (left + 8, top + 8) };
    root.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], WHITE.mix(0.9).filled())).map_err(|e| err(&e))?;
    root.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], BLACK.stroke_width(1))).map_err(|e| err(&e))?;
    for (i, (text, colour, dot)) in entries.iter().enumerate() {
        let y = y0 + 13 + 18 * i as i32;
        if *dot {
            root.draw(&Circle::new((x0 + 14, y), 4, colour.filled())).map_err(|e| err(&e))?;
        } else {
            root.draw(&PathElement::new(vec![(x0 + 6, y), (x0 + 24, y)], colour.stroke_width(3)))
                .map_err(|e| err(&e))?;
        }
        labels.push((x0 + 30, y - 6), 12.0, text.clone(), Align::Left);
    }
    Ok(())
}

/// Writes a figure's PNG bytes to `path` atomically.
pub fn save(path: &Path, png: &[u8]) -> Result<()> {
    terrawatt_outputs::write_atomically(path, |w| Ok(w.write_all(png)?))
        .with_context(|| format!("writing {}", path.display()))
}

/// The long side of a map panel, pixels, at most.
pub const MAX_PANEL_PX: u32 = 1200;

/// How a map of `w × h` cells is laid out in pixels: `scale` pixels per cell (4 for maps up to
/// 300 cells a side, less for larger ones) and the panel's size.
#[derive(Debug, Clone, Copy)]
struct Layout {
    scale: f64,
    pw: u32,
    ph: u32,
}

impl Layout {
    #[allow(
        clippy::cast_precision_loss,
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "pixel sizes"
    )]
    fn of(w: usize, h: usize) -> Self {
        let long = w.max(h) as f64;
        let scale = f64::from(SCALE).min(f64::from(MAX_PANEL_PX) / long);
        let px = |n: usize| ((n as f64 * scale).round() as u32).max(1);
        Self { scale, pw: px(w), ph: px(h) }
    }

    /// The pixel of a cell's centre, relative to the panel's corner.
    #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, reason = "pixel positions")]
    fn centre(&self, c: &Cell) -> (i32, i32) {
        (((c.x as f64 + 0.5) * self.scale) as i32, ((c.y as f64 + 0.5) * self.scale) as i32)
    }

    /// Paints the panel's pixels into an RGB buffer `width` pixels wide at `(x0, y0)`: each
    /// pixel takes the colour of the cell under its centre.
    #[allow(
        clippy::cast_precision_loss,
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "pixel positions"
    )]
    fn paint<T>(
        &self,
        buf: &mut [u8],
        width: u32,
        (x0, y0): (u32, u32),
        grid: &Grid<T>,
        colour: impl Fn(&T) -> RGBColor,
    ) {
        let (w, h) = grid.shape();
        for py in 0..self.ph {
            let y = (((f64::from(py) + 0.5) / self.scale) as usize).min(h - 1);
            for px in 0..self.pw {
                let x = (((f64::from(px) + 0.5) / self.scale) as usize).min(w - 1);
                let RGBColor(r, g, b) = colour(&grid[Cell::new(x, y)]);
                let i = 3 * ((y0 + py) as usize * width as usize + (x0 + px) as usize);
                buf[i..i + 3].copy_from_slice(&[r, g, b]);
            }
        }
    }
}

/// The colour range of a set of values: finite min and max, widened when they are (nearly)
/// equal, `(0, 1)` when no value is finite.
fn value_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = 1e-6 * lo.abs().max(hi.abs()).max(1.0);
    if hi - lo < pad { (lo - pad, hi + pad) } else { (lo, hi) }
}

/// Viridis at `v` on `[lo, hi]` (clamped), dark grey for non-finite values.
fn viridis(v: f64, lo: f64, hi: f64) -> RGBColor {
    if !v.is_finite() {
        return RGBColor(40, 40, 40);
    }
    #[allow(clippy::cast_possible_truncation, reason = "a colour position in [0, 1]")]
    let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0) as f32;
    ViridisRGB.get_color_normalized(t, 0.0, 1.0)
}

/// A colour-bar label: three significant digits, no exponent for ordinary magnitudes.
fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        format!("{v:.2e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// One trajectory to overlay.
pub struct Trace<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Cells driven.
    pub cells: &'a [Cell],
    /// Line colour.
    pub colour: RGBColor,
}

/// Colours of the four methods: ours, shortest, local, optimal.
pub const METHOD_COLOURS: [RGBColor; 4] =
    [RGBColor(230, 30, 30), RGBColor(255, 255, 255), RGBColor(255, 150, 0), RGBColor(0, 220, 255)];

/// One panel: a cost map (J/m) with traces.
struct Panel<'a> {
    title: String,
    costs: &'a Grid<f64>,
    traces: &'a [Trace<'a>],
}

const SCALE: u32 = 4;
const MARGIN: u32 = 30;
/// Room left of a map for the y axis's labels.
const AXIS: u32 = 48;
const BAR: u32 = 90;
/// The colour of impassable (non-finite) cells.
const IMPASSABLE: RGBColor = RGBColor(40, 40, 40);

/// A tick spacing of 1, 2 or 5 × 10^k metres giving four to ten ticks over `extent_m`.
fn tick_step(extent_m: f64) -> f64 {
    let raw = (extent_m / 5.0).max(f64::MIN_POSITIVE);
    let base = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * base).find(|&s| s >= raw).unwrap_or(10.0 * base)
}

/// A metre value for an axis label: no trailing zeros.
fn metres(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}

/// Axes in metres along the bottom and the left of a map panel whose top-left corner is at
/// `(x0, y0)` (the map frame: x along columns, y down the rows, origin at the top-left corner).
#[allow(clippy::cast_possible_truncation, clippy::cast_precision_loss, reason = "pixel positions")]
#[allow(
    clippy::cast_possible_wrap,
    reason = "pixel sizes and counts of a figure are small (below 2^16), tick decimals are small and non-negative"
)]
fn metre_axes<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    labels: &mut Labels,
    layout: &Layout,
    (x0, y0): (i32, i32),
    (w, h): (usize, usize),
    cell_size_m: f64,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let px_per_m = layout.scale / cell_size_m;
    let (wm, hm) = (w as f64 * cell_size_m, h as f64 * cell_size_m);
    let step = tick_step(wm.max(hm));
    let (pw, ph) = (layout.pw as i32, layout.ph as i32);
    let mut t = 0.0;
    while t <= wm * (1.0 + 1e-9) {
        let x = x0 + (t * px_per_m).round() as i32;
        root.draw(&PathElement::new(vec![(x, y0 + ph), (x, y0 + ph + 4)], BLACK.stroke_width(1)))?;
        labels.push((x, y0 + ph + 6), 11.0, metres(t), Align::Centre);
        t += step;
    }
    let mut t = 0.0;
    while t <= hm * (1.0 + 1e-9) {
        let y = y0 + (t * px_per_m).round() as i32;
        root.draw(&PathElement::new(vec![(x0 - 4, y), (x0, y)], BLACK.stroke_width(1)))?;
        labels.push((x0 - 7, y - 6), 11.0, metres(t), Align::Right);
        t += step;
    }
    root.draw(&Rectangle::new([(x0 - 1, y0 - 1), (x0 + pw, y0 + ph)], BLACK.stroke_width(1)))?;
    labels.push((x0 + pw, y0 + ph + 20), 11.0, "x (m)", Align::Right);
    labels.push((x0 - AXIS as i32 + 2, y0 - 14), 11.0, "y (m)", Align::Left);
    Ok(())
}

/// The start and goal markers: white discs with a black ring and the letter.
fn endpoint_markers<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    labels: &mut Labels,
    points: [(i32, i32); 2],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for ((x, y), label) in points.into_iter().zip(["S", "G"]) {
        root.draw(&Circle::new((x, y), 9, BLACK.filled()))?;
        root.draw(&Circle::new((x, y), 7, WHITE.filled()))?;
        labels.push((x, y - 7), 13.0, label, Align::Centre);
    }
    Ok(())
}

/// A legend row: a colour swatch and its label at `(x, y)`.
fn swatch<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    labels: &mut Labels,
    (x, y): (i32, i32),
    colour: RGBColor,
    label: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.draw(&Rectangle::new([(x, y + 1), (x + 14, y + 13)], colour.filled()))?;
    root.draw(&Rectangle::new([(x, y + 1), (x + 14, y + 13)], BLACK.stroke_width(1)))?;
    labels.push((x + 20, y), 13.0, label, Align::Left);
    Ok(())
}

/// Draws panels side by side, with one shared colour bar on the right; returns the PNG.
#[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap, reason = "pixel positions of a bounded figure")]
fn draw(panels: &[Panel<'_>], unit: &str, cell_size_m: f64) -> Result<Vec<u8>> {
    let Some(first) = panels.first() else {
        anyhow::bail!("a figure needs at least one panel");
    };
    let (w, h) = first.costs.shape();
    let layout = Layout::of(w, h);
    let (pw, ph) = (layout.pw.max(200), layout.ph.max(60));
    let n = u32::try_from(panels.len()).context("too many panels")?;
    let impassable = panels.iter().any(|p| p.costs.as_slice().iter().any(|v| !v.is_finite()));
    let legend_rows = panels.iter().map(|p| p.traces.len().div_ceil(2)).max().unwrap_or(0) + usize::from(impassable);
    let width = n * (AXIS + pw + MARGIN) + BAR;
    let height = MARGIN + ph + 40 + 18 * legend_rows as u32 + 10;
    let (lo, hi) = value_range(panels.iter().flat_map(|p| p.costs.as_slice().iter().copied()));
    let colour = |v: f64| if v.is_finite() { viridis(v, lo, hi) } else { IMPASSABLE };
    let mut buf = vec![255u8; (width * height * 3) as usize];
    let panel_x = |k: usize| AXIS + k as u32 * (AXIS + pw + MARGIN);
    let mut labels = Labels::default();
    for (k, p) in panels.iter().enumerate() {
        if p.costs.shape() != (w, h) {
            anyhow::bail!("the panels of a figure must have one shape");
        }
        layout.paint(&mut buf, width, (panel_x(k), MARGIN), p.costs, |v| colour(*v));
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| anyhow!("drawing a figure: {e}");
        for (k, p) in panels.iter().enumerate() {
            let x0 = panel_x(k) as i32;
            let y0 = MARGIN as i32;
            labels.push((x0, 8), 15.0, p.title.clone(), Align::Left);
            let centre = |c: &Cell| {
                let (x, y) = layout.centre(c);
                (x0 + x, y0 + y)
            };
            // The first trace is drawn last (on top) and thinnest, so overlapping paths stay visible.
            for (i, t) in p.traces.iter().enumerate().rev() {
                let points: Vec<(i32, i32)> = t.cells.iter().map(centre).collect();
                polyline(&root, &points, t.colour, 2 + 2 * i as u32).map_err(|e| err(&e))?;
            }
            metre_axes(&root, &mut labels, &layout, (x0, y0), (w, h), cell_size_m).map_err(|e| err(&e))?;
            let legend_y = y0 + layout.ph as i32 + 34;
            for (i, t) in p.traces.iter().enumerate() {
                let ly = legend_y + 18 * (i as i32 / 2);
                let lx = x0 + (i as i32 % 2) * (pw as i32 / 2);
                root.draw(&PathElement::new(vec![(lx, ly + 6), (lx + 18, ly + 6)], t.colour.stroke_width(3)))
                    .map_err(|e| err(&e))?;
                root.draw(&PathElement::new(vec![(lx, ly + 9), (lx + 18, ly + 9)], BLACK.stroke_width(1)))
                    .map_err(|e| err(&e))?;
                labels.push((lx + 24, ly), 13.0, t.label, Align::Left);
            }
            if impassable {
                let ly = legend_y + 18 * p.traces.len().div_ceil(2) as i32;
                swatch(&root, &mut labels, (x0, ly), IMPASSABLE, "impassable").map_err(|e| err(&e))?;
            }
            if let (Some(s), Some(g)) =
                (p.traces.first().and_then(|t| t.cells.first()), p.traces.first().and_then(|t| t.cells.last()))
            {
                endpoint_markers(&root, &mut labels, [centre(s), centre(g)]).map_err(|e| err(&e))?;
            }
        }
        // Colour bar.
        let bx = (width - BAR + 10) as i32;
        let steps = layout.ph.max(2) as i32;
        for i in 0..steps {
            let v = hi - (hi - lo) * f64::from(i) / f64::from(steps - 1);
            root.draw(&Rectangle::new([(bx, MARGIN as i32 + i), (bx + 18, MARGIN as i32 + i + 1)], colour(v).filled()))
                .map_err(|e| err(&e))?;
        }
        for k in 0..=4 {
            let v = hi - (hi - lo) * f64::from(k) / 4.0;
            let y = MARGIN as i32 + (f64::from(steps - 1) * f64::from(k) / 4.0) as i32;
            labels.push((bx + 22, y - 6), 12.0, tick_label(v), Align::Left);
        }
        labels.push((bx, MARGIN as i32 + steps + 6), 12.0, unit, Align::Left);
        root.present().map_err(|e| err(&e))?;
    }
    labels.render(&mut buf, width, height)?;
    encode_png(width, height, buf)
}

/// The scenario figure: ground truth (J/m) with every method's trajectory, axes in metres for
/// cells of `cell_size_m`.
pub fn scenario_figure(title: &str, truth: &Grid<f64>, cell_size_m: f64, traces: &[Trace<'_>]) -> Result<Vec<u8>> {
    draw(&[Panel { title: title.to_owned(), costs: truth, traces }], "J/m", cell_size_m)
}

/// A map of any per-cell quantity (`unit` under the colour bar, e.g. `"m"` for elevation) with
/// trajectories.
pub fn map_figure(
    title: &str,
    values: &Grid<f64>,
    cell_size_m: f64,
    unit: &str,
    traces: &[Trace<'_>],
) -> Result<Vec<u8>> {
    draw(&[Panel { title: title.to_owned(), costs: values, traces }], unit, cell_size_m)
}

/// The initialisation figure: for each case (label, estimate at the end, trajectory), a panel.
pub fn init_figure(cases: &[(&str, &Grid<f64>, Trace<'_>)], cell_size_m: f64) -> Result<Vec<u8>> {
    let traces: Vec<[Trace<'_>; 1]> =
        cases.iter().map(|(_, _, t)| [Trace { label: t.label, cells: t.cells, colour: t.colour }]).collect();
    let panels: Vec<Panel<'_>> = cases
        .iter()
        .zip(&traces)
        .map(|((title, costs, _), t)| Panel { title: (*title).to_owned(), costs, traces: t })
        .collect();
    draw(&panels, "J/m", cell_size_m)
}

/// Colours of up to eight series (classes) in line plots.
const SERIES: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// A line plot of named series of `(x, y)` points with a legend, and an optional reference line
/// (`y = x` for a QQ plot, `y = 0` for an autocorrelation); returns the PNG.
pub fn line_plot(
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[(String, Vec<(f64, f64)>)],
    reference: Option<&[(f64, f64)]>,
    markers: bool,
) -> Result<Vec<u8>> {
    let (width, height) = (760u32, 520u32);
    let finite = |v: f64| v.is_finite();
    let pts = || series.iter().flat_map(|(_, p)| p.iter().copied()).filter(|(x, y)| finite(*x) && finite(*y));
    let (x_lo, x_hi) = value_range(pts().map(|p| p.0));
    let (y_lo, y_hi) = value_range(pts().map(|p| p.1).chain(reference.into_iter().flatten().map(|p| p.1)));
    let pad = |lo: f64, hi: f64| 0.05 * (hi - lo);
    let xr = (x_lo - pad(x_lo, x_hi), x_hi + pad(x_lo, x_hi));
    let yr = (y_lo - pad(y_lo, y_hi), y_hi + pad(y_lo, y_hi));
    let mut buf = vec![0u8; (width * height * 3) as usize];
    let mut labels = Labels::default();
    labels.push((i32::try_from(width / 2).unwrap_or(0), 10), 15.0, title, Align::Centre);
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| anyhow!("drawing a figure: {e}");
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .margin_top(44)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| err(&e))?;
        let x_ticks = nice_ticks(xr.0, xr.1, &tick_text(tick_step(xr.1 - xr.0)));
        let y_ticks = nice_ticks(yr.0, yr.1, &tick_text(tick_step(yr.1 - yr.0)));
        frame(&mut chart, &mut labels, (xr, yr), &x_ticks, &y_ticks, (x_desc, y_desc))?;
        if let Some(r) = reference {
            chart
                .draw_series(std::iter::once(PathElement::new(r.to_vec(), BLACK.mix(0.5).stroke_width(1))))
                .map_err(|e| err(&e))?;
        }
        let mut entries = Vec::new();
        for (i, (name, p)) in series.iter().enumerate() {
            let colour = SERIES[i % SERIES.len()];
            let p: Vec<(f64, f64)> = p.iter().copied().filter(|(x, y)| finite(*x) && finite(*y)).collect();
            if markers {
                chart.draw_series(p.iter().map(|&q| Circle::new(q, 2, colour.filled()))).map_err(|e| err(&e))?;
            } else {
                chart.draw_series(std::iter::once(PathElement::new(p, colour.stroke_width(2)))).map_err(|e| err(&e))?;
            }
            entries.push((name.clone(), colour, markers));
        }
        legend(&chart, &root, &mut labels, (xr, yr), &entries, false)?;
        root.present().map_err(|e| err(&e))?;
    }
    labels.render(&mut buf, width, height)?;
    encode_png(width, height, buf)
}

/// One method's bar of a [`study_plot`]: its mean ratio to the optimum and the 95% CI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RatioBar<'a> {
    /// The method's name (a name starting with `ours` is drawn in red).
    pub method: &'a str,
    /// The mean ratio.
    pub mean: f64,
    /// The confidence interval of the mean, `(low, high)`.
    pub ci: (f64, f64),
}

/// A study's plot: the mean ratio to the optimum of every method with its 95% CI as an error bar,
/// and the optimum (1.0) as a line.
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_precision_loss,
    reason = "pixel sizes and counts of a figure are small (below 2^16), tick decimals are small and non-negative"
)]
pub fn study_plot(title: &str, stats: &[RatioBar<'_>]) -> Result<Vec<u8>> {
    let (width, height) = (140 + 100 * stats.len() as u32, 440u32);
    let lo = stats.iter().map(|s| s.ci.0.min(s.mean)).fold(1.0f64, f64::min);
    let hi = stats.iter().map(|s| s.ci.1.max(s.mean)).fold(1.0f64, f64::max);
    let pad = (hi - lo).max(0.01) * 0.1;
    let mut buf = vec![0u8; (width * height * 3) as usize];
    let mut labels = Labels::default();
    labels.push((i32::try_from(width / 2).unwrap_or(0), 10), 15.0, title, Align::Centre);
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| anyhow!("drawing a figure: {e}");
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let xr = (-0.5f64, stats.len() as f64 - 0.5);
        let yr = (lo - pad, hi + pad);
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .margin_top(44)
            .x_label_area_size(60)
            .y_label_area_size(60)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| err(&e))?;
        let x_ticks: Vec<(f64, String)> =
            stats.iter().enumerate().map(|(i, st)| (i as f64, st.method.to_owned())).collect();
        let y_ticks = nice_ticks(yr.0, yr.1, &tick_text(tick_step(yr.1 - yr.0)));
        frame(&mut chart, &mut labels, (xr, yr), &x_ticks, &y_ticks, ("", "energy / optimal energy (mean, 95% CI)"))?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(-0.5, 1.0), (stats.len() as f64 - 0.5, 1.0)],
                RGBColor(0, 150, 200).stroke_width(1),
            )))
            .map_err(|e| err(&e))?;
        for (i, st) in stats.iter().enumerate() {
            let x = i as f64;
            let colour = if st.method.starts_with("ours") { RGBColor(210, 30, 30) } else { RGBColor(60, 60, 60) };
            chart
                .draw_series([
                    PathElement::new(vec![(x, st.ci.0), (x, st.ci.1)], colour.stroke_width(2)),
                    PathElement::new(vec![(x - 0.12, st.ci.0), (x + 0.12, st.ci.0)], colour.stroke_width(2)),
                    PathElement::new(vec![(x - 0.12, st.ci.1), (x + 0.12, st.ci.1)], colour.stroke_width(2)),
                ])
                .map_err(|e| err(&e))?;
            chart.draw_series(std::iter::once(Circle::new((x, st.mean), 4, colour.filled()))).map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    labels.render(&mut buf, width, height)?;
    encode_png(width, height, buf)
}

/// A thick polyline with round joins: one segment per move and a disc at every vertex (a single
/// thick path gets mitre spikes where a trajectory turns back on itself).
fn polyline<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    points: &[(i32, i32)],
    colour: RGBColor,
    width: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for w in points.windows(2) {
        root.draw(&PathElement::new(vec![w[0], w[1]], colour.stroke_width(width)))?;
    }
    if width > 2 {
        for &p in points {
            root.draw(&Circle::new(p, width / 2, colour.filled()))?;
        }
    }
    Ok(())
}

/// Encodes an RGB buffer as PNG.
fn encode_png(width: u32, height: u32, buf: Vec<u8>) -> Result<Vec<u8>> {
    let image = image::RgbImage::from_raw(width, height, buf).context("figure buffer has the wrong size")?;
    let mut out = std::io::Cursor::new(Vec::new());
    image.write_to(&mut out, image::ImageFormat::Png).context("encoding a figure as PNG")?;
    Ok(out.into_inner())
}

/// The field figure of one start/goal pair, like the paper's: left, the segmented map (class
/// colours from `class_colour`) with the trajectories; right, the measured J/m along each
/// trajectory against the distance driven (the turning peaks show there).
#[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap, reason = "pixel positions of a bounded figure")]
pub fn field_figure(
    title: &str,
    classes: &Grid<terrawatt_terrain::ClassId>,
    cell_size_m: f64,
    class_colour: &dyn Fn(terrawatt_terrain::ClassId) -> RGBColor,
    class_legend: &[(String, RGBColor)],
    traces: &[(Trace<'_>, &[(f64, f64)])],
) -> Result<Vec<u8>> {
    let (w, h) = classes.shape();
    let layout = Layout::of(w, h);
    let (pw, ph) = (layout.pw, layout.ph);
    let chart_w = 560u32;
    let map_h = ph + 40 + 18 * class_legend.len() as u32;
    let (width, height) = (AXIS + pw + MARGIN + chart_w + MARGIN, MARGIN + map_h.max(300) + 30);
    let mut buf = vec![255u8; (width * height * 3) as usize];
    layout.paint(&mut buf, width, (AXIS, MARGIN), classes, |c| class_colour(*c));
    let mut labels = Labels::default();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| anyhow!("drawing a figure: {e}");
        labels.push((AXIS as i32, 8), 15.0, title, Align::Left);
        let (x0, y0) = (AXIS as i32, MARGIN as i32);
        let centre = |c: &Cell| {
            let (x, y) = layout.centre(c);
            (x0 + x, y0 + y)
        };
        for (i, (t, _)) in traces.iter().enumerate().rev() {
            let points: Vec<(i32, i32)> = t.cells.iter().map(centre).collect();
            polyline(&root, &points, t.colour, 2 + i as u32).map_err(|e| err(&e))?;
        }
        metre_axes(&root, &mut labels, &layout, (x0, y0), (w, h), cell_size_m).map_err(|e| err(&e))?;
        for (i, (label, colour)) in class_legend.iter().enumerate() {
            swatch(&root, &mut labels, (x0, y0 + ph as i32 + 34 + 18 * i as i32), *colour, label)
                .map_err(|e| err(&e))?;
        }
        if let Some((t, _)) = traces.first()
            && let (Some(s), Some(g)) = (t.cells.first(), t.cells.last())
        {
            endpoint_markers(&root, &mut labels, [centre(s), centre(g)]).map_err(|e| err(&e))?;
        }
        let chart_area = root.margin(MARGIN, 10, (AXIS + pw + MARGIN) as i32, 10);
        let x_max = traces.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)).fold(1.0f64, f64::max);
        let ys: Vec<f64> = traces.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)).collect();
        let (y_lo, y_hi) = (
            ys.iter().copied().fold(f64::INFINITY, f64::min).min(0.0),
            ys.iter().copied().fold(0.0f64, f64::max) * 1.05 + 1.0,
        );
        let (xr, yr) = ((0.0, x_max * 1.02), (y_lo, y_hi));
        let mut chart = ChartBuilder::on(&chart_area)
            .margin_top(30)
            .margin_left(20)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| err(&e))?;
        let (cx, cy) = chart.backend_coord(&(0.5 * (xr.0 + xr.1), yr.1));
        labels.push((cx, cy - 34), 14.0, "measured energy along the trajectory", Align::Centre);
        let x_ticks = nice_ticks(xr.0, xr.1, &tick_text(tick_step(xr.1 - xr.0)));
        let y_ticks = nice_ticks(yr.0, yr.1, &tick_text(tick_step(yr.1 - yr.0)));
        frame(&mut chart, &mut labels, (xr, yr), &x_ticks, &y_ticks, ("distance driven (m)", "J/m"))?;
        let mut entries = Vec::new();
        for (t, profile) in traces {
            chart
                .draw_series(std::iter::once(PathElement::new(profile.to_vec(), t.colour.stroke_width(2))))
                .map_err(|e| err(&e))?;
            entries.push((t.label.to_owned(), t.colour, false));
        }
        legend(&chart, &root, &mut labels, (xr, yr), &entries, true)?;
        root.present().map_err(|e| err(&e))?;
    }
    labels.render(&mut buf, width, height)?;
    encode_png(width, height, buf)
}

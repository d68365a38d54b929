//! Drawing plumbing shared by the figures: the embedded font, the figure
//! style (sizes scaled by dpi), titles, legend strips that sit outside the
//! data, and PNG or SVG encoding through the atomic writer.
//!
//! Every drawing helper is generic over the plotters backend, so that one
//! figure body draws both a PNG (an in-memory RGB buffer) and an SVG
//! (plotters' SVG backend: vector paths, text as `<text>` elements); the
//! file appears under its final name only when complete
//! ([`crate::io::output::write_bytes_atomic`]).
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::error::{Error, Result};
use crate::io::output::write_bytes_atomic;

/// DejaVu Sans (Bitstream Vera licence, see `assets/fonts/DejaVu-LICENSE.txt`),
/// embedded so that figures never depend on the system's fonts.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The font family name every figure uses.
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers the embedded font with plotters once per process.
pub(crate) fn ensure_font() -> Result<()> {
    static OK: OnceLock<bool> = OnceLock::new();
    let ok = *OK.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok()
            && plotters::style::register_font(FAMILY, FontStyle::Bold, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::Other("the embedded font could not be loaded".into()))
    }
}

/// The drawing area of one figure, on backend `DB` (bitmap or SVG).
pub(crate) type Area<DB> = DrawingArea<DB, Shift>;

/// The file format of the figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ImageFormat {
    /// PNG with the dpi in a pHYs chunk.
    #[default]
    Png,
    /// SVG (vector; text stays text, in the font family `sans-serif`).
    Svg,
}

impl ImageFormat {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Png => "png",
            ImageFormat::Svg => "svg",
        }
    }
}

/// What drawing code returns; plotters' errors are turned into [`Error`] at
/// the end by [`render`].
pub(crate) type DrawResult<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Pixel size and dpi of a figure; every length of the figures is given at
/// 96 dpi and multiplied by `s` = dpi / 96.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Style {
    /// Width, px.
    pub w: u32,
    /// Height, px.
    pub h: u32,
    /// Resolution written into the PNG, dots per inch.
    pub dpi: u32,
    /// Scale of text and lines, dpi / 96.
    pub s: f64,
    /// The file format the figure is written in.
    pub format: ImageFormat,
}

impl Style {
    pub fn new(w: u32, h: u32, dpi: u32) -> Self {
        Style {
            w,
            h,
            dpi,
            s: dpi as f64 / 96.0,
            format: ImageFormat::Png,
        }
    }
    /// A length given at 96 dpi, in pixels of this figure.
    pub fn px(&self, v: f64) -> u32 {
        (v * self.s).round().max(1.0) as u32
    }
    /// A signed length given at 96 dpi, in pixels.
    pub fn ipx(&self, v: f64) -> i32 {
        (v * self.s).round() as i32
    }
    /// The embedded font at `size` px (at 96 dpi).
    pub fn font(&self, size: f64) -> TextStyle<'static> {
        TextStyle::from((FAMILY, size * self.s).into_font()).color(&BLACK)
    }
    /// Title font.
    pub fn title_font(&self) -> TextStyle<'static> {
        self.font(24.0)
    }
    /// Axis-description font.
    pub fn label_font(&self) -> TextStyle<'static> {
        self.font(19.0)
    }
    /// Tick-label font.
    pub fn tick_font(&self) -> TextStyle<'static> {
        self.font(16.0)
    }
    /// Legend font.
    pub fn legend_font(&self) -> TextStyle<'static> {
        self.font(17.0)
    }
}

/// Colours of the figures (matplotlib's "tab10" for lines, grey for the reference).
pub(crate) mod palette {
    use plotters::style::RGBColor;
    pub const REFERENCE: RGBColor = RGBColor(110, 110, 110);
    pub const ESTIMATE: RGBColor = RGBColor(31, 119, 180);
    pub const GPS: RGBColor = RGBColor(214, 39, 40);
    pub const CEP50: RGBColor = RGBColor(255, 127, 14);
    pub const CEP95: RGBColor = RGBColor(148, 0, 0);
    pub const OUTAGE: RGBColor = RGBColor(255, 187, 120);
    pub const BAND: RGBColor = RGBColor(44, 160, 44);
    pub const BAND2: RGBColor = RGBColor(148, 103, 189);
    pub const GRID_BOLD: RGBColor = RGBColor(215, 215, 215);
    pub const GRID_LIGHT: RGBColor = RGBColor(240, 240, 240);
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Mark {
    /// A solid line.
    Line(RGBAColor),
    /// A dashed line.
    Dashed(RGBAColor),
    /// A filled dot.
    Dot(RGBAColor),
    /// A hollow circle.
    Ring(RGBAColor),
    /// A diagonal cross.
    Cross(RGBAColor),
    /// A filled rectangle.
    Patch(RGBAColor),
    /// A short gradient of the viridis map.
    Viridis,
}

/// Draws the title centred at the top and returns the area below it.
pub(crate) fn title<DB: DrawingBackend>(
    root: &Area<DB>,
    st: &Style,
    text: &str,
) -> DrawResult<Area<DB>>
where
    DB::ErrorType: 'static,
{
    let h = st.px(40.0);
    let (top, rest) = root.split_vertically(h);
    let font = st.title_font().pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Center,
    ));
    let (w, _) = top.dim_in_pixel();
    top.draw(&Text::new(
        text.to_string(),
        (w as i32 / 2, h as i32 / 2),
        font,
    ))?;
    Ok(rest)
}

/// Draws a legend strip (one or more centred rows of entries) at the top of
/// `area`, outside any plotting area, and returns the area below it.
pub(crate) fn legend<DB: DrawingBackend>(
    area: &Area<DB>,
    st: &Style,
    items: &[(Mark, String)],
) -> DrawResult<Area<DB>>
where
    DB::ErrorType: 'static,
{
    if items.is_empty() {
        return Ok(area.clone());
    }
    let font = st.legend_font();
    let (w, _) = area.dim_in_pixel();
    let sample = st.ipx(34.0);
    let gap = st.ipx(8.0);
    let spacing = st.ipx(28.0);
    let row_h = st.ipx(28.0);
    let avail = w as i32 - st.ipx(40.0);
    // Lay out rows greedily.
    let mut rows: Vec<Vec<(usize, i32)>> = vec![Vec::new()];
    let mut row_w = 0;
    for (i, (_, label)) in items.iter().enumerate() {
        let (tw, _) = area.estimate_text_size(label, &font)?;
        let iw = sample + gap + tw as i32;
        let add = if rows.last().is_some_and(|r| !r.is_empty()) {
            spacing + iw
        } else {
            iw
        };
        if row_w + add > avail && rows.last().is_some_and(|r| !r.is_empty()) {
            rows.push(Vec::new());
            row_w = iw;
        } else {
            row_w += add;
        }
        if let Some(r) = rows.last_mut() {
            r.push((i, iw));
        }
    }
    let total_h = rows.len() as i32 * row_h + st.ipx(6.0);
    let (strip, rest) = area.split_vertically(total_h as u32);
    let text_style = font.pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Left,
        plotters::style::text_anchor::VPos::Center,
    ));
    for (r, row) in rows.iter().enumerate() {
        let width: i32 =
            row.iter().map(|(_, iw)| iw).sum::<i32>() + spacing * (row.len() as i32 - 1);
        let mut x = (w as i32 - width) / 2;
        let yc = r as i32 * row_h + row_h / 2 + st.ipx(3.0);
        for (i, iw) in row {
            let (mark, label) = &items[*i];
            draw_mark(&strip, st, *mark, x, yc, sample)?;
            strip.draw(&Text::new(
                label.clone(),
                (x + sample + gap, yc),
                text_style.clone(),
            ))?;
            x += iw + spacing;
        }
    }
    Ok(rest)
}

fn draw_mark<DB: DrawingBackend>(
    area: &Area<DB>,
    st: &Style,
    mark: Mark,
    x: i32,
    yc: i32,
    sample: i32,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let lw = st.px(3.0);
    match mark {
        Mark::Line(c) => {
            area.draw(&PathElement::new(
                vec![(x, yc), (x + sample, yc)],
                c.stroke_width(lw),
            ))?;
        }
        Mark::Dashed(c) => {
            let d = sample / 4;
            for k in [0, 2] {
                let a = x + k * d + d / 4;
                area.draw(&PathElement::new(
                    vec![(a, yc), (a + d + d / 2, yc)],
                    c.stroke_width(lw),
                ))?;
            }
        }
        Mark::Dot(c) => {
            area.draw(&Circle::new((x + sample / 2, yc), st.px(4.5), c.filled()))?;
        }
        Mark::Ring(c) => {
            area.draw(&Circle::new(
                (x + sample / 2, yc),
                st.px(4.5),
                c.stroke_width(st.px(1.5)),
            ))?;
        }
        Mark::Cross(c) => {
            let r = st.ipx(7.0);
            let cx = x + sample / 2;
            for (dx, dy) in [(r, r), (r, -r)] {
                area.draw(&PathElement::new(
                    vec![(cx - dx, yc - dy), (cx + dx, yc + dy)],
                    c.stroke_width(st.px(2.5)),
                ))?;
            }
        }
        Mark::Patch(c) => {
            let h = st.ipx(8.0);
            area.draw(&Rectangle::new(
                [(x, yc - h), (x + sample, yc + h)],
                c.filled(),
            ))?;
        }
        Mark::Viridis => {
            for k in 0..sample {
                let col = ViridisRGB::get_color_normalized(k as f64, 0.0, sample as f64);
                area.draw(&Rectangle::new(
                    [(x + k, yc - st.ipx(3.0)), (x + k + 1, yc + st.ipx(3.0))],
                    col.filled(),
                ))?;
            }
        }
    }
    Ok(())
}

/// Splits a polyline into runs of consecutive finite points (NaN breaks the line).
pub(crate) fn finite_runs(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![Vec::new()];
    for p in points {
        if p.0.is_finite() && p.1.is_finite() {
            if let Some(r) = runs.last_mut() {
                r.push(p);
            }
        } else if runs.last().is_some_and(|r| !r.is_empty()) {
            runs.push(Vec::new());
        }
    }
    runs.retain(|r| !r.is_empty());
    runs
}

/// Tick labels without trailing zeros, with a precision that suits `v`'s range `span`.
pub(crate) fn tick_label(v: f64, span: f64) -> String {
    let decimals = if span >= 50.0 {
        0
    } else if span >= 5.0 {
        1
    } else if span >= 0.5 {
        2
    } else if span >= 0.05 {
        3
    } else {
        4
    };
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Renders a figure of `st`'s size with `draw` and writes it as a PNG
/// (with its dpi in a pHYs chunk) to `path` atomically.
pub(crate) fn render_png<F>(path: &Path, force: bool, st: &Style, draw: F) -> Result<()>
where
    F: FnOnce(&Area<BitMapBackend>) -> DrawResult,
{
    ensure_font()?;
    let mut buf = vec![255u8; st.w as usize * st.h as usize * 3];
    paint(
        BitMapBackend::with_buffer(&mut buf, (st.w, st.h)).into_drawing_area(),
        path,
        draw,
    )?;
    let png = encode_png(&buf, st.w, st.h, st.dpi).map_err(|e| Error::Encode {
        path: path.into(),
        message: format!("PNG encoding failed: {e}"),
    })?;
    write_bytes_atomic(path, force, &png)
}

/// White background, `draw`, present: the one drawing sequence of both
/// backends; a failure is an [`Error::Encode`] naming `path`.
fn paint<DB: DrawingBackend, F>(root: Area<DB>, path: &Path, draw: F) -> Result<()>
where
    F: FnOnce(&Area<DB>) -> DrawResult,
{
    root.fill(&WHITE)
        .map_err(|e| e.to_string())
        .and_then(|_| draw(&root).map_err(|e| e.to_string()))
        .and_then(|_| root.present().map_err(|e| e.to_string()))
        .map_err(|e| Error::Encode {
            path: path.into(),
            message: format!("drawing failed: {e}"),
        })
}

/// Renders a figure of `st`'s size with `draw` and writes it as an SVG
/// document of `st.w` × `st.h` px to `path` atomically.
pub(crate) fn render_svg<F>(path: &Path, force: bool, st: &Style, draw: F) -> Result<()>
where
    F: FnOnce(&Area<SVGBackend>) -> DrawResult,
{
    ensure_font()?;
    let mut svg = String::new();
    paint(
        SVGBackend::with_string(&mut svg, (st.w, st.h)).into_drawing_area(),
        path,
        draw,
    )?;
    write_bytes_atomic(path, force, svg.as_bytes())
}

/// Renders one figure body in `format` to `path`: the body (`|root| { .. }`,
/// returning a [`DrawResult`]) is compiled once per backend.
macro_rules! render {
    ($path:expr, $force:expr, $st:expr, $format:expr, |$root:ident| $body:block) => {
        match $format {
            $crate::plot::draw::ImageFormat::Png => {
                $crate::plot::draw::render_png($path, $force, $st, |$root| $body)
            }
            $crate::plot::draw::ImageFormat::Svg => {
                $crate::plot::draw::render_svg($path, $force, $st, |$root| $body)
            }
        }
    };
}
pub(crate) use render;

/// Encodes an RGB8 buffer as PNG with a pHYs chunk for `dpi`.
pub(crate) fn encode_png(
    rgb: &[u8],
    w: u32,
    h: u32,
    dpi: u32,
) -> std::result::Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Default);
        let ppm = (dpi as f64 / 0.0254).round() as u32;
        enc.set_pixel_dims(Some(png::PixelDimensions {
            xppu: ppm,
            yppu: ppm,
            unit: png::Unit::Meter,
        }));
        let mut wr = enc.write_header()?;
        wr.write_image_data(rgb)?;
        wr.finish()?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels() {
        assert_eq!(tick_label(100.0, 500.0), "100");
        assert_eq!(tick_label(2.50, 10.0), "2.5");
        assert_eq!(tick_label(-0.0001, 1.0), "0");
        assert_eq!(tick_label(0.125, 0.2), "0.125");
    }

    #[test]
    fn runs_break_at_nan() {
        let r = finite_runs(vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)]);
        assert_eq!(r, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }
}

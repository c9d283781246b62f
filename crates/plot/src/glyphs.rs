//! Correct text rasterisation for bitmap output.
//!
//! plotters 0.3.7's `ab_glyph` text path places each glyph by the left edge
//! of its ink box and ignores the glyph's left side bearing, so letters
//! crowd or gap ("Vval" reads "Wal"). [`TextFix`] wraps a raster backend and
//! draws text itself with `ab_glyph`, positioning every glyph by its bearing
//! and kerning; everything else goes to the wrapped backend unchanged. SVG
//! output does not need it: the viewer lays out the `<text>` elements.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use plotters::prelude::DrawingBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};

/// A raster backend whose text is drawn with the embedded Noto Sans.
pub(crate) struct TextFix<B> {
    inner: B,
    font: FontRef<'static>,
}

impl<B: DrawingBackend> TextFix<B> {
    /// Wraps `inner`; `None` if the embedded font cannot be parsed.
    pub(crate) fn new(inner: B) -> Option<Self> {
        let font = FontRef::try_from_slice(ttf_noto_sans::REGULAR).ok()?;
        Some(Self { inner, font })
    }

    /// The pen positions of `text` at `size` pixels: each glyph with its x
    /// offset, plus the total advance.
    fn layout(&self, text: &str, size: f64) -> (Vec<(ab_glyph::Glyph, f32)>, f32) {
        let font = self.font.as_scaled(PxScale::from(size as f32));
        let mut pen = 0.0_f32;
        let mut prev = None;
        let mut glyphs = Vec::with_capacity(text.len());
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                pen += font.kern(p, id);
            }
            glyphs.push((id.with_scale(PxScale::from(size as f32)), pen));
            pen += font.h_advance(id);
            prev = Some(id);
        }
        (glyphs, pen)
    }

    /// Width and height of the text box: the advance and ascent - descent.
    fn text_box(&self, text: &str, size: f64) -> (i32, i32) {
        let (_, width) = self.layout(text, size);
        let height = self.font.as_scaled(PxScale::from(size as f32)).height();
        (width.ceil() as i32, height.ceil() as i32)
    }
}

impl<B: DrawingBackend> DrawingBackend for TextFix<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let (w, h) = self.text_box(text, style.size());
        Ok((w.max(0) as u32, h.max(0) as u32))
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 || text.is_empty() {
            return Ok(());
        }
        let size = style.size();
        let (width, height) = self.text_box(text, size);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let ascent = self.font.as_scaled(PxScale::from(size as f32)).ascent();
        let transform = style.transform();
        let (glyphs, _) = self.layout(text, size);
        let mut pixels = Vec::new();
        for (mut glyph, pen) in glyphs {
            glyph.position = ab_glyph::point(pen, ascent);
            if let Some(outline) = self.font.outline_glyph(glyph) {
                let bounds = outline.px_bounds();
                let (x0, y0) = (bounds.min.x as i32, bounds.min.y as i32);
                outline.draw(|x, y, coverage| {
                    if coverage > 0.0 {
                        pixels.push((x0 + x as i32, y0 + y as i32, coverage));
                    }
                });
            }
        }
        for (x, y, coverage) in pixels {
            let (x, y) = transform.transform(x + dx, y + dy);
            let c = BackendColor {
                alpha: color.alpha * f64::from(coverage.min(1.0)),
                rgb: color.rgb,
            };
            self.inner.draw_pixel((pos.0 + x, pos.1 + y), c)?;
        }
        Ok(())
    }
}

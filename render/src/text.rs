//! Text set in the shipped font and rasterised with `ab_glyph`, for the charts' backend
//! and the picture overlay. Sizes are **em sizes in pixels** (a 15 px font has 15 px
//! between successive baselines of tightly set text, roughly 11 px capital height).

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont, point};
use glam::Vec2;

use crate::font::font;

/// The scale `ab_glyph` wants (ascent-to-descent height) for an em size of `em_px`.
fn scale(f: &FontRef<'static>, em_px: f32) -> PxScale {
    let upem = f.units_per_em().unwrap_or(2048.0).max(1.0);
    PxScale::from(em_px * f.height_unscaled() / upem)
}

/// Metrics of a line of text (px): advance width, ascent above and descent below the
/// baseline (both positive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TextMetrics {
    pub width: f32,
    pub ascent: f32,
    pub descent: f32,
}

impl TextMetrics {
    /// Width and height (ascent + descent) as a vector.
    pub fn size(&self) -> Vec2 {
        Vec2::new(self.width, self.ascent + self.descent)
    }
}

/// Measures `text` at an em size of `em_px`.
pub(crate) fn measure(text: &str, em_px: f32) -> TextMetrics {
    let f = font();
    let sf = f.as_scaled(scale(f, em_px));
    let mut width = 0.0;
    let mut prev: Option<GlyphId> = None;
    for c in text.chars() {
        let id = sf.glyph_id(c);
        if let Some(p) = prev {
            width += sf.kern(p, id);
        }
        width += sf.h_advance(id);
        prev = Some(id);
    }
    TextMetrics {
        width,
        ascent: sf.ascent(),
        descent: -sf.descent(),
    }
}

/// Calls `put(x, y, coverage)` for every pixel `text` covers when set at `em_px` with its
/// baseline starting at `origin` (px; rounded to whole pixels so cached glyphs line up).
pub(crate) fn rasterize(text: &str, em_px: f32, origin: Vec2, mut put: impl FnMut(i32, i32, f32)) {
    let f = font();
    let s = scale(f, em_px);
    let sf = f.as_scaled(s);
    let baseline = origin.y.round() as i32;
    let mut pen = origin.x;
    let mut prev: Option<GlyphId> = None;
    for ch in text.chars() {
        let id = sf.glyph_id(ch);
        if let Some(p) = prev {
            pen += sf.kern(p, id);
        }
        prev = Some(id);
        let g = cached_glyph(f, id, s);
        let (ox, oy) = (pen.round() as i32 + g.left, baseline + g.top);
        if g.width > 0 {
            for (j, row) in g.coverage.chunks_exact(g.width).enumerate() {
                for (i, &c) in row.iter().enumerate() {
                    if c > 0 {
                        put(ox + i as i32, oy + j as i32, f32::from(c) / 255.0);
                    }
                }
            }
        }
        pen += sf.h_advance(id);
    }
}

/// A rasterised glyph: coverage bytes, row-major, `width` per row, placed at (left, top)
/// px from the pen position on the baseline.
struct GlyphBitmap {
    left: i32,
    top: i32,
    width: usize,
    coverage: Vec<u8>,
}

/// Glyph `id` at scale `s`, rasterised once per process (frame sequences draw the same
/// few characters again and again).
fn cached_glyph(f: &FontRef<'static>, id: GlyphId, s: PxScale) -> Arc<GlyphBitmap> {
    type Cache = Mutex<HashMap<(u16, u32), Arc<GlyphBitmap>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = (id.0, s.y.to_bits());
    let cache = CACHE.get_or_init(Default::default);
    if let Some(g) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
        return g;
    }
    let bitmap = Arc::new(
        match f.outline_glyph(id.with_scale_and_position(s, point(0.0, 0.0))) {
            Some(o) => {
                let b = o.px_bounds();
                let (w, h) = (b.width() as usize, b.height() as usize);
                let mut coverage = vec![0u8; w * h];
                o.draw(|x, y, c| {
                    if let Some(v) = coverage.get_mut(y as usize * w + x as usize) {
                        *v = (c.clamp(0.0, 1.0) * 255.0).round() as u8;
                    }
                });
                GlyphBitmap {
                    left: b.min.x as i32,
                    top: b.min.y as i32,
                    width: w,
                    coverage,
                }
            }
            None => GlyphBitmap {
                left: 0,
                top: 0,
                width: 0,
                coverage: Vec::new(),
            },
        },
    );
    if let Ok(mut c) = cache.lock() {
        c.insert(key, bitmap.clone());
    }
    bitmap
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ink_stays_within_the_measured_box_and_scales_with_the_em_size() {
        for em in [12.0f32, 24.0] {
            let m = measure("Hg [m] 0.5", em);
            let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
            let mut ink = 0.0;
            rasterize("Hg [m] 0.5", em, Vec2::new(10.0, 50.0), |x, y, c| {
                let p = Vec2::new(x as f32, y as f32);
                lo = lo.min(p);
                hi = hi.max(p);
                ink += c;
            });
            assert!(
                lo.x >= 9.0 && hi.x <= 10.0 + m.width + 1.0,
                "{lo} {hi} {m:?}"
            );
            assert!(lo.y >= 50.0 - m.ascent - 1.0 && hi.y <= 50.0 + m.descent + 1.0);
            // Capitals reach about 0.73 em above the baseline.
            assert!(
                (50.0 - lo.y - 0.73 * em).abs() < 0.12 * em + 1.0,
                "{lo} at {em}"
            );
            assert!(ink > 2.0 * em, "too little ink: {ink}");
        }
        assert!(measure("00", 20.0).width > 1.9 * measure("0", 20.0).width);
    }
}

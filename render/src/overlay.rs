//! 2D drawing on the CPU over a read-back frame: text (the shipped font, rasterised with
//! `ab_glyph`), legend boxes, keys and tick marks.
//!
//! An [`Overlay`] is a list of operations in pixel coordinates (x right, y down, origin at
//! the top-left corner of the image), recorded while a scene is filled (when the camera
//! is known) and applied to the [`Image`] after read-back, possibly on another thread.
//! Colours are sRGB bytes with alpha; blending acts on the encoded values, as the GPU
//! pipelines do.

use glam::Vec2;

use crate::color::Color;
use crate::image::Image;
use crate::text::{measure, rasterize};
use crate::vehicles::MarkerShape;

/// An axis-aligned pixel rectangle (min inclusive, max exclusive, fractional).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rect {
    pub min: Vec2,
    pub max: Vec2,
}

impl Rect {
    pub fn new(min: Vec2, max: Vec2) -> Self {
        Self {
            min: min.min(max),
            max: min.max(max),
        }
    }

    /// The `size` box whose point at fraction `anchor` (0..1 in x and y) is `at`.
    pub fn anchored(at: Vec2, size: Vec2, anchor: Vec2) -> Self {
        let min = at - size * anchor;
        Self::new(min, min + size)
    }

    pub fn grown(&self, by: f32) -> Self {
        Self::new(self.min - Vec2::splat(by), self.max + Vec2::splat(by))
    }

    pub fn overlaps(&self, o: &Rect) -> bool {
        self.min.x < o.max.x && o.min.x < self.max.x && self.min.y < o.max.y && o.min.y < self.max.y
    }

    /// Whether the rectangle lies inside a `w`×`h` image.
    pub fn inside(&self, w: u32, h: u32) -> bool {
        self.min.x >= 0.0 && self.min.y >= 0.0 && self.max.x <= w as f32 && self.max.y <= h as f32
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Op {
    Fill {
        rect: Rect,
        rgba: [u8; 4],
    },
    Frame {
        rect: Rect,
        rgba: [u8; 4],
    },
    Line {
        a: Vec2,
        b: Vec2,
        width: f32,
        rgba: [u8; 4],
        dash: [f32; 2],
    },
    Marker {
        centre: Vec2,
        size: f32,
        shape: MarkerShape,
        fill: [u8; 4],
        edge: [u8; 4],
    },
    Text {
        /// Start of the baseline (px).
        origin: Vec2,
        em_px: f32,
        rgba: [u8; 4],
        text: String,
    },
}

/// Blends `rgba` into the pixel `px` with opacity `a` (0..=255), in integers.
#[inline]
fn blend_px(px: &mut [u8], rgba: [u8; 4], a: u32) {
    let b = 255 - a;
    for (d, s) in px.iter_mut().zip(rgba).take(3) {
        *d = ((u32::from(*d) * b + u32::from(s) * a + 127) / 255) as u8;
    }
    px[3] = 255;
}

/// Recorded 2D drawing operations, applied in order by [`Overlay::apply`].
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Overlay {
    ops: Vec<Op>,
}

impl Overlay {
    /// Removes every operation (capacity kept).
    pub fn clear(&mut self) {
        self.ops.clear();
    }

    /// A filled rectangle.
    pub fn fill(&mut self, rect: Rect, rgba: [u8; 4]) {
        self.ops.push(Op::Fill { rect, rgba });
    }

    /// A one-pixel outline just inside `rect`.
    pub fn frame(&mut self, rect: Rect, rgba: [u8; 4]) {
        self.ops.push(Op::Frame { rect, rgba });
    }

    /// An anti-aliased segment `a`→`b` of `width` px; `dash` = (dash, gap) in px, (0, 0)
    /// for a solid line.
    pub fn line(&mut self, a: Vec2, b: Vec2, width: f32, rgba: [u8; 4], dash: [f32; 2]) {
        self.ops.push(Op::Line {
            a,
            b,
            width,
            rgba,
            dash,
        });
    }

    /// A marker as the GPU draws it: `color` fill with a dark outline, `size` px across.
    pub fn marker(&mut self, centre: Vec2, size: f32, shape: MarkerShape, color: Color) {
        let edge = Color {
            r: color.r * 0.18,
            g: color.g * 0.18,
            b: color.b * 0.18,
            a: color.a,
        };
        self.ops.push(Op::Marker {
            centre,
            size,
            shape,
            fill: color.to_srgba8(),
            edge: edge.to_srgba8(),
        });
    }

    /// `text` at an em size of `em_px` whose box (advance width × ascent + descent) has
    /// its point at fraction `anchor` (0..1; (0, 0) top left, (0.5, 0.5) centre) at `at`.
    /// Returns the box.
    pub fn text(&mut self, text: &str, em_px: f32, at: Vec2, anchor: Vec2, rgba: [u8; 4]) -> Rect {
        let m = measure(text, em_px);
        let rect = Rect::anchored(at, m.size(), anchor);
        self.ops.push(Op::Text {
            origin: Vec2::new(rect.min.x, rect.min.y + m.ascent),
            em_px,
            rgba,
            text: text.to_string(),
        });
        rect
    }

    /// Draws every operation onto `img` (8-bit sRGB RGBA, rows from the top).
    pub fn apply(&self, img: &mut Image) {
        let mut canvas = Canvas {
            w: img.width as i32,
            h: img.height as i32,
            rgba: &mut img.rgba,
        };
        if canvas.rgba.len() < (canvas.w * canvas.h * 4).max(0) as usize {
            return;
        }
        for op in &self.ops {
            match op {
                Op::Fill { rect, rgba } => canvas.fill(*rect, *rgba),
                Op::Frame { rect, rgba } => {
                    let (a, b) = (rect.min, rect.max - Vec2::ONE);
                    for (p, q) in [
                        (a, Vec2::new(b.x + 1.0, a.y + 1.0)),
                        (Vec2::new(a.x, b.y), b + Vec2::ONE),
                        (a, Vec2::new(a.x + 1.0, b.y + 1.0)),
                        (Vec2::new(b.x, a.y), b + Vec2::ONE),
                    ] {
                        canvas.fill(Rect::new(p, q), *rgba);
                    }
                }
                Op::Line {
                    a,
                    b,
                    width,
                    rgba,
                    dash,
                } => canvas.line(*a, *b, *width, *rgba, *dash),
                Op::Marker {
                    centre,
                    size,
                    shape,
                    fill,
                    edge,
                } => canvas.marker(*centre, *size, *shape, *fill, *edge),
                Op::Text {
                    origin,
                    em_px,
                    rgba,
                    text,
                } => rasterize(text, *em_px, *origin, |x, y, c| {
                    canvas.blend(x, y, *rgba, c)
                }),
            }
        }
    }
}

struct Canvas<'a> {
    w: i32,
    h: i32,
    rgba: &'a mut [u8],
}

impl Canvas<'_> {
    /// Blends `rgba` with extra coverage `cov` (0..1) into pixel (x, y).
    #[inline]
    fn blend(&mut self, x: i32, y: i32, rgba: [u8; 4], cov: f32) {
        if x < 0 || y < 0 || x >= self.w || y >= self.h {
            return;
        }
        let a = (cov.clamp(0.0, 1.0) * f32::from(rgba[3])) as u32;
        if a == 0 {
            return;
        }
        let i = ((y * self.w + x) * 4) as usize;
        blend_px(&mut self.rgba[i..i + 4], rgba, a);
    }

    /// Pixel range [lo, hi) of the pixel centres inside [a, b), clipped to 0..n.
    fn span(a: f32, b: f32, n: i32) -> (i32, i32) {
        (
            ((a - 0.5).ceil() as i32).clamp(0, n),
            ((b - 0.5).ceil() as i32).clamp(0, n),
        )
    }

    fn fill(&mut self, r: Rect, rgba: [u8; 4]) {
        let (x0, x1) = Self::span(r.min.x, r.max.x, self.w);
        let (y0, y1) = Self::span(r.min.y, r.max.y, self.h);
        let a = u32::from(rgba[3]);
        if a == 0 || x0 >= x1 {
            return;
        }
        for y in y0..y1 {
            let row = ((y * self.w + x0) * 4) as usize..((y * self.w + x1) * 4) as usize;
            for px in self.rgba[row].chunks_exact_mut(4) {
                blend_px(px, rgba, a);
            }
        }
    }

    fn line(&mut self, a: Vec2, b: Vec2, width: f32, rgba: [u8; 4], dash: [f32; 2]) {
        let hw = 0.5 * width.max(0.5);
        let d = b - a;
        let len = d.length();
        let dir = if len > 1e-6 { d / len } else { Vec2::X };
        let lo = a.min(b) - Vec2::splat(hw + 1.0);
        let hi = a.max(b) + Vec2::splat(hw + 1.0);
        let (x0, x1) = Self::span(lo.x, hi.x, self.w);
        let (y0, y1) = Self::span(lo.y, hi.y, self.h);
        let period = dash[0] + dash[1];
        for y in y0..y1 {
            for x in x0..x1 {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - a;
                let u = p.dot(dir);
                let v = p.perp_dot(dir);
                // Butt ends (flat), one-pixel ramps at the sides and ends.
                let side = (hw + 0.5 - v.abs()).clamp(0.0, 1.0);
                let ends = (u + 0.5).clamp(0.0, 1.0) * (len - u + 0.5).clamp(0.0, 1.0);
                let mut cov = side * ends;
                if dash[0] > 0.0 && period > 0.0 {
                    let phase = u.rem_euclid(period);
                    let inside = phase.min(dash[0] - phase);
                    let gap_end = period - phase;
                    cov *= (inside.max(-gap_end) + 0.5).clamp(0.0, 1.0);
                }
                if cov > 0.0 {
                    self.blend(x, y, rgba, cov);
                }
            }
        }
    }

    fn marker(&mut self, c: Vec2, size: f32, shape: MarkerShape, fill: [u8; 4], edge: [u8; 4]) {
        let r = 0.5 * size.max(1.0);
        let (x0, x1) = Self::span(c.x - r - 1.0, c.x + r + 1.0, self.w);
        let (y0, y1) = Self::span(c.y - r - 1.0, c.y + r + 1.0, self.h);
        // As the marker shader: distance in units of the radius, 1 px ramps.
        let px = 1.0 / r;
        let smooth = |e0: f32, e1: f32, x: f32| {
            let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
            t * t * (3.0 - 2.0 * t)
        };
        for y in y0..y1 {
            for x in x0..x1 {
                let uv = (Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - c) / r;
                let d = match shape {
                    MarkerShape::Circle => uv.length(),
                    MarkerShape::Diamond => uv.x.abs() + uv.y.abs(),
                    MarkerShape::Square => uv.x.abs().max(uv.y.abs()),
                };
                let cov = 1.0 - smooth(1.0 - px, 1.0, d);
                if cov <= 0.0 {
                    continue;
                }
                let e = smooth(1.0 - 5.0 * px, 1.0 - 3.5 * px, d);
                let mix = |i: usize| {
                    (f32::from(fill[i]) + (f32::from(edge[i]) - f32::from(fill[i])) * e).round()
                        as u8
                };
                self.blend(x, y, [mix(0), mix(1), mix(2), fill[3]], cov);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_drawn_inside_its_box_in_its_colour() {
        let mut img = Image::filled(200, 60, [255, 255, 255, 255]);
        let mut o = Overlay::default();
        let rect = o.text(
            "x [m] 12.5",
            18.0,
            Vec2::new(100.0, 30.0),
            Vec2::splat(0.5),
            [200, 0, 0, 255],
        );
        o.apply(&mut img);
        let mut inside = 0;
        for y in 0..60 {
            for x in 0..200 {
                let p = img.pixel(x, y).expect("in image");
                if p[1] < 128 {
                    let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    assert!(
                        q.cmpge(rect.min - 1.0).all() && q.cmple(rect.max + 1.0).all(),
                        "ink at {q} outside {rect:?}"
                    );
                    assert!(p[0] > 150, "ink is not red: {p:?}");
                    inside += 1;
                }
            }
        }
        assert!(inside > 100, "only {inside} ink pixels");
        // DejaVu Sans: ascent + descent = 1.16 em.
        assert!(
            (rect.max.y - rect.min.y - 1.16 * 18.0).abs() < 1.0,
            "{rect:?}"
        );
    }

    #[test]
    fn dashed_line_has_gaps_and_solid_line_has_none() {
        let row = |dash: [f32; 2]| {
            let mut img = Image::filled(100, 10, [255, 255, 255, 255]);
            let mut o = Overlay::default();
            o.line(
                Vec2::new(0.0, 5.0),
                Vec2::new(100.0, 5.0),
                3.0,
                [0, 0, 0, 255],
                dash,
            );
            o.apply(&mut img);
            (0..100)
                .map(|x| img.pixel(x, 5).expect("in")[0])
                .collect::<Vec<_>>()
        };
        assert!(row([0.0, 0.0]).iter().all(|v| *v < 10));
        let dashed = row([10.0, 6.0]);
        let ink = dashed.iter().filter(|v| **v < 10).count();
        assert!(
            (55..=70).contains(&ink),
            "{ink} dark px of 100 (10 on, 6 off)"
        );
    }
}

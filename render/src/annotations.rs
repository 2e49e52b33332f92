//! Text and keys over a 3D picture: a legend box and scale labels in metres.
//!
//! [`Annotations`] is plain data in each scene. The renderer turns it into an overlay
//! (see `overlay.rs`) with the scene's camera, and draws that on the CPU onto the
//! read-back image in the shipped font, so labels cost no GPU passes and look the same
//! on every adapter.

use glam::Vec2;

use crate::color::Color;
use crate::overlay::{Overlay, Rect};
use crate::vehicles::{LineStyle, Marker, MarkerShape, Polyline};

/// A corner of the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Corner {
    /// Top left.
    TopLeft,
    /// Top right.
    TopRight,
    /// Bottom left.
    BottomLeft,
    /// Bottom right.
    BottomRight,
}

impl Corner {
    /// All corners, in the order ties are broken when one is picked automatically.
    pub const ALL: [Corner; 4] = [
        Corner::TopRight,
        Corner::TopLeft,
        Corner::BottomRight,
        Corner::BottomLeft,
    ];
}

/// The key drawn left of a legend entry's label.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegendKey {
    /// A short line, as a path is drawn.
    Line {
        /// Line colour.
        color: Color,
        /// Width (px).
        width_px: f32,
        /// Dashed (like the reference path) or solid.
        dashed: bool,
    },
    /// A marker, as drawn in the scene.
    Marker {
        /// Shape.
        shape: MarkerShape,
        /// Fill colour.
        color: Color,
        /// Diameter (px).
        size_px: f32,
    },
    /// A filled swatch (water, a highlighted component).
    Patch {
        /// Fill colour.
        color: Color,
    },
}

/// One row of a legend: a key and its label.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendEntry {
    /// Text right of the key.
    pub label: String,
    /// What the key looks like.
    pub key: LegendKey,
}

impl LegendEntry {
    /// An entry whose key is drawn like `path` (colour, width, dashed or solid).
    pub fn path(label: impl Into<String>, path: &Polyline<'_>) -> Self {
        Self {
            label: label.into(),
            key: LegendKey::Line {
                color: path.color,
                width_px: path.width_px,
                dashed: matches!(path.style, LineStyle::Dashed { .. }),
            },
        }
    }

    /// An entry whose key is a line of `color`, `width_px` wide, dashed or solid.
    pub fn line(label: impl Into<String>, color: Color, width_px: f32, dashed: bool) -> Self {
        Self {
            label: label.into(),
            key: LegendKey::Line {
                color,
                width_px,
                dashed,
            },
        }
    }

    /// An entry whose key is drawn like `marker`.
    pub fn marker(label: impl Into<String>, marker: &Marker) -> Self {
        Self {
            label: label.into(),
            key: LegendKey::Marker {
                shape: marker.shape,
                color: marker.color,
                size_px: marker.size_px,
            },
        }
    }

    /// An entry with a filled swatch of `color`.
    pub fn patch(label: impl Into<String>, color: Color) -> Self {
        Self {
            label: label.into(),
            key: LegendKey::Patch { color },
        }
    }
}

/// What is written over a 3D picture. Plain data; drawn after the frame is read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Annotations {
    /// Legend rows, top to bottom; empty draws no legend box (default empty).
    pub legend: Vec<LegendEntry>,
    /// Corner of the legend box, or `None` (default) for the scene's choice: the quadrotor
    /// view takes the corner with the least of the scene in it
    /// ([`VehicleScene::resolved_legend_corner`](crate::VehicleScene::resolved_legend_corner)),
    /// the tank view its top right, which its framing leaves free.
    pub legend_corner: Option<Corner>,
    /// Scale labels in metres (default true): the quadrotor view numbers the ground grid's
    /// x and y edges and a vertical z scale; the tank view names the tanks, writes each
    /// level beside its water surface and draws a level scale.
    pub labels: bool,
    /// Em size of all text (px), or `None` (default) for 1/48 of the image height, at least
    /// 11 px (15 px at 720 p).
    pub text_px: Option<f32>,
}

impl Default for Annotations {
    fn default() -> Self {
        Self {
            legend: Vec::new(),
            legend_corner: None,
            labels: true,
            text_px: None,
        }
    }
}

/// Text colour of labels and legends (sRGB).
pub(crate) const INK: [u8; 4] = [34, 38, 46, 255];
/// Margin between the legend box and the image border (px).
const MARGIN: f32 = 10.0;

impl Annotations {
    /// Em size (px) of the text in an image `height` px high.
    pub(crate) fn em(&self, height: u32) -> f32 {
        self.text_px
            .filter(|p| p.is_finite() && *p > 0.0)
            .unwrap_or((height as f32 / 48.0).max(11.0))
    }

    /// Size (px) of the legend box at em size `em` (zero if there is no legend).
    pub(crate) fn legend_size(&self, em: f32) -> Vec2 {
        if self.legend.is_empty() {
            return Vec2::ZERO;
        }
        let (pad, key_w) = (0.6 * em, 2.4 * em);
        let text_w = self
            .legend
            .iter()
            .map(|e| crate::text::measure(&e.label, em).width)
            .fold(0.0, f32::max);
        let rows: f32 = self.legend.iter().map(|e| row_height(e, em)).sum();
        Vec2::new(pad + key_w + 0.5 * em + text_w + pad, pad + rows + pad)
    }

    /// The legend box in `corner` of a `w`×`h` image.
    pub(crate) fn legend_rect(&self, corner: Corner, em: f32, w: u32, h: u32) -> Rect {
        let size = self.legend_size(em);
        let (w, h) = (w as f32, h as f32);
        let min = match corner {
            Corner::TopLeft => Vec2::splat(MARGIN),
            Corner::TopRight => Vec2::new(w - MARGIN - size.x, MARGIN),
            Corner::BottomLeft => Vec2::new(MARGIN, h - MARGIN - size.y),
            Corner::BottomRight => Vec2::new(w - MARGIN - size.x, h - MARGIN - size.y),
        };
        Rect::new(min, min + size)
    }

    /// Draws the legend box into `rect` (from [`Annotations::legend_rect`]).
    pub(crate) fn draw_legend(&self, o: &mut Overlay, rect: Rect, em: f32) {
        if self.legend.is_empty() {
            return;
        }
        o.fill(rect, [255, 255, 255, 225]);
        o.frame(rect, [160, 164, 172, 255]);
        let (pad, key_w) = (0.6 * em, 2.4 * em);
        let mut y = rect.min.y + pad;
        for e in &self.legend {
            let rh = row_height(e, em);
            let mid = y + 0.5 * rh;
            let key_c = Vec2::new(rect.min.x + pad + 0.5 * key_w, mid);
            match e.key {
                LegendKey::Line {
                    color,
                    width_px,
                    dashed,
                } => {
                    let half = Vec2::new(0.5 * key_w, 0.0);
                    let dash = if dashed {
                        [0.7 * em, 0.42 * em]
                    } else {
                        [0.0, 0.0]
                    };
                    o.line(
                        key_c - half,
                        key_c + half,
                        width_px,
                        color.to_srgba8(),
                        dash,
                    );
                }
                LegendKey::Marker {
                    shape,
                    color,
                    size_px,
                } => o.marker(key_c, size_px, shape, color),
                LegendKey::Patch { color } => {
                    let half = Vec2::new(0.5 * key_w, 0.36 * em);
                    let r = Rect::new(key_c - half, key_c + half);
                    o.fill(r, color.to_srgba8());
                    o.frame(r, [90, 94, 102, 255]);
                }
            }
            o.text(
                &e.label,
                em,
                Vec2::new(rect.min.x + pad + key_w + 0.5 * em, mid),
                Vec2::new(0.0, 0.5),
                INK,
            );
            y += rh;
        }
    }
}

fn row_height(e: &LegendEntry, em: f32) -> f32 {
    let key = match e.key {
        LegendKey::Marker { size_px, .. } => size_px + 4.0,
        _ => 0.0,
    };
    (1.55 * em).max(key)
}

/// Labels placed so far in a picture: a new one is dropped if it would overlap one of
/// them or leave the image.
#[derive(Debug, Default)]
pub(crate) struct Placed {
    rects: Vec<Rect>,
}

impl Placed {
    /// Reserves `r` (e.g. the legend box).
    pub fn reserve(&mut self, r: Rect) {
        self.rects.push(r);
    }

    /// Whether `r` (grown by `gap` px) is free and inside a `w`×`h` image.
    pub fn fits(&self, r: &Rect, gap: f32, w: u32, h: u32) -> bool {
        r.inside(w, h) && !self.rects.iter().any(|p| p.overlaps(&r.grown(gap)))
    }

    /// Writes `text` with its box centred at `at` if it fits; returns whether it did.
    pub fn label(
        &mut self,
        o: &mut Overlay,
        text: &str,
        em: f32,
        at: Vec2,
        anchor: Vec2,
        size: (u32, u32),
    ) -> bool {
        let r = Rect::anchored(at, crate::text::measure(text, em).size(), anchor);
        if !self.fits(&r, 0.25 * em, size.0, size.1) {
            return false;
        }
        self.rects.push(o.text(text, em, at, anchor, INK));
        true
    }
}

/// The smallest of 1, 2, 5 × 10ⁿ that is ≥ `x` (> 0).
pub(crate) fn nice_ceil(x: f32) -> f32 {
    let x = x.max(1e-6);
    let p = 10f32.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|v| *v >= x * (1.0 - 1e-5))
        .unwrap_or(10.0 * p)
}

/// `v` written with as many decimals as a tick `step` needs ("-0" written as "0").
pub(crate) fn tick_text(v: f32, step: f32) -> String {
    let decimals = (-step.abs().max(1e-6).log10() - 1e-4).ceil().max(0.0) as usize;
    let v = if v.abs() < 0.5 * step.abs() * 1e-3 {
        0.0
    } else {
        v
    };
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_and_tick_texts() {
        assert_eq!(nice_ceil(0.7), 1.0);
        assert_eq!(nice_ceil(1.0), 1.0);
        assert_eq!(nice_ceil(1.3), 2.0);
        assert_eq!(nice_ceil(3.0), 5.0);
        assert!((nice_ceil(0.03) - 0.05).abs() < 1e-7);
        assert_eq!(tick_text(2.0, 1.0), "2");
        assert_eq!(tick_text(-0.0001, 0.5), "0.0");
        assert_eq!(tick_text(0.3, 0.1), "0.3");
        assert_eq!(tick_text(0.25, 0.05), "0.25");
        assert_eq!(tick_text(20.0, 10.0), "20");
    }

    #[test]
    fn legend_rects_sit_in_their_corners_and_grow_with_entries() {
        let mut a = Annotations::default();
        assert_eq!(a.legend_size(15.0), Vec2::ZERO);
        a.legend
            .push(LegendEntry::patch("water", Color::srgb(0, 0, 255)));
        let one = a.legend_size(15.0);
        a.legend.push(LegendEntry::marker(
            "fault onset",
            &Marker::fault_onset(glam::Vec3::ZERO),
        ));
        let two = a.legend_size(15.0);
        assert!(two.y > one.y && two.x >= one.x);
        let r = a.legend_rect(Corner::BottomRight, 15.0, 640, 360);
        assert!((r.max - Vec2::new(630.0, 350.0)).length() < 1e-3);
        let r = a.legend_rect(Corner::TopLeft, 15.0, 640, 360);
        assert!((r.min - Vec2::splat(10.0)).length() < 1e-3);
    }
}

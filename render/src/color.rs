/// A colour in **linear** RGBA, each channel in 0..=1 (alpha 1 = opaque).
///
/// Build it from the sRGB bytes you know from colour pickers with [`Color::srgb`] /
/// [`Color::srgba`]; the renderer shades in linear light and writes sRGB images.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Color {
    /// Red, linear 0..=1.
    pub r: f32,
    /// Green, linear 0..=1.
    pub g: f32,
    /// Blue, linear 0..=1.
    pub b: f32,
    /// Alpha (coverage/opacity) 0..=1.
    pub a: f32,
}

fn srgb_to_linear(c: u8) -> f32 {
    let c = f32::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

impl Color {
    /// Opaque colour from linear RGB.
    pub const fn linear(r: f32, g: f32, b: f32) -> Self {
        Self { r, g, b, a: 1.0 }
    }

    /// Opaque colour from sRGB bytes (e.g. `#1f77b4` → `Color::srgb(0x1f, 0x77, 0xb4)`).
    pub fn srgb(r: u8, g: u8, b: u8) -> Self {
        Self::srgba(r, g, b, 255)
    }

    /// Colour from sRGB bytes and an alpha byte (alpha is not gamma encoded).
    pub fn srgba(r: u8, g: u8, b: u8, a: u8) -> Self {
        Self {
            r: srgb_to_linear(r),
            g: srgb_to_linear(g),
            b: srgb_to_linear(b),
            a: f32::from(a) / 255.0,
        }
    }

    /// The same colour with another alpha.
    pub fn with_alpha(self, a: f32) -> Self {
        Self { a, ..self }
    }

    /// sRGB bytes `[r, g, b, a]` of this colour (as they appear in a PNG).
    pub fn to_srgba8(self) -> [u8; 4] {
        [
            linear_to_srgb(self.r),
            linear_to_srgb(self.g),
            linear_to_srgb(self.b),
            (self.a.clamp(0.0, 1.0) * 255.0).round() as u8,
        ]
    }

    pub(crate) fn to_array(self) -> [f32; 4] {
        [self.r, self.g, self.b, self.a]
    }

    /// Black.
    pub const BLACK: Self = Self::linear(0.0, 0.0, 0.0);
    /// White.
    pub const WHITE: Self = Self::linear(1.0, 1.0, 1.0);
}

/// A small qualitative palette (sRGB values of the "tab10" colours) for runs and series.
///
/// `palette(i)` cycles, so any number of runs gets a colour.
pub fn palette(i: usize) -> Color {
    const P: [[u8; 3]; 8] = [
        [0x1f, 0x77, 0xb4], // blue
        [0xd6, 0x27, 0x28], // red
        [0x2c, 0xa0, 0x2c], // green
        [0xff, 0x7f, 0x0e], // orange
        [0x94, 0x67, 0xbd], // purple
        [0x8c, 0x56, 0x4b], // brown
        [0xe3, 0x77, 0xc2], // pink
        [0x17, 0xbe, 0xcf], // cyan
    ];
    let [r, g, b] = P[i % P.len()];
    Color::srgb(r, g, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips() {
        for v in [0u8, 1, 10, 50, 128, 200, 255] {
            let c = Color::srgb(v, v, v);
            assert_eq!(c.to_srgba8()[0], v);
        }
    }
}

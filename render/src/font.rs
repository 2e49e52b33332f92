//! The shipped font: DejaVu Sans (`render/assets/fonts/`, Bitstream Vera licence beside
//! it), compiled into the crate, so text needs no system fonts, fontconfig or freetype.
//! The charts' backend and the picture overlay both set text with it ([`crate::text`]).

use std::sync::OnceLock;

use ab_glyph::FontRef;

/// DejaVu Sans 2.37 (Debian `fonts-dejavu-core` 2.37-6), unmodified.
const DEJAVU_SANS: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// The parsed shipped font.
pub(crate) fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| {
        // Invariant: the font compiled in is a valid TrueType file (tested below).
        #[allow(clippy::expect_used)]
        FontRef::try_from_slice(DEJAVU_SANS).expect("the shipped DejaVuSans.ttf parses")
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ab_glyph::Font;

    #[test]
    fn shipped_font_parses_and_has_the_glyphs_the_pictures_use() {
        let f = font();
        for c in "0123456789.−–-+ []|≤·→ xyzψθφ tank m s".chars() {
            assert_ne!(f.glyph_id(c).0, 0, "no glyph for {c:?}");
        }
    }
}

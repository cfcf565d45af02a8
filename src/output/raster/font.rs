//! The 5 x 7 bitmap font the frames' names and time counter are drawn in (tiny-skia has
//! no text).

use tiny_skia::{FillRule, PathBuilder, Pixmap, Rect, Transform};

use super::{WHITE, paint};

/// The characters of [`GLYPHS`], in order.
const GLYPH_CHARS: &str =
    "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz .-_:=/()#?";
/// 5 x 7 glyphs: 7 rows of 5 bits, top row in the highest bits, bit 4 of a row = its left
/// column. Characters not in [`GLYPH_CHARS`] draw as `?`.
#[rustfmt::skip]
const GLYPHS: [u64; 73] = [
    0x3a33ae62e, 0x11842108e, 0x3a211111f, 0x7c441062e, 0x08ca97c42, 0x7e1e0862e,
    0x1910f462e, 0x7c2222108, 0x3a317462e, 0x3a317844c, 0x3a318fe31, 0x7a31f463e,
    0x3a308422e, 0x72518c65c, 0x7e10f421f, 0x7e10f4210, 0x3a30bc62f, 0x4631fc631,
    0x38842108e, 0x1c4210a4c, 0x4654c5251, 0x42108421f, 0x4775ac631, 0x4639ace31,
    0x3a318c62e, 0x7a31f4210, 0x3a318d64d, 0x7a31f5251, 0x3e107043e, 0x7c8421084,
    0x46318c62e, 0x46318c544, 0x4631ad6aa, 0x462a22a31, 0x463151084, 0x7c222221f,
    0x000e0be2f, 0x4216cc63e, 0x000e8422e, 0x042d9c62f, 0x000e8fe0e, 0x1928e2108,
    0x01f18bc2e, 0x4216cc631, 0x100c2108e, 0x080610a4c, 0x4212a6292, 0x30842108e,
    0x001aad631, 0x0016cc631, 0x000e8c62e, 0x001e8fa10, 0x000d9bc21, 0x0016cc210,
    0x000e8383e, 0x211c42126, 0x00118c66d, 0x00118c544, 0x00118d6aa, 0x001151151,
    0x00118bc2e, 0x001f1111f, 0x000000000, 0x00000018c, 0x0000f8000, 0x00000001f,
    0x018c03180, 0x001f07c00, 0x002222200, 0x088842082, 0x208210888, 0x295f57d4a,
    0x3a2111004,
];

fn glyph(c: char) -> u64 {
    let at = |c: char| GLYPH_CHARS.chars().position(|g| g == c);
    at(c).or_else(|| at('?')).map_or(0, |k| GLYPHS[k])
}

pub(super) fn text_width(text: &str, scale: f32) -> f32 {
    (text.chars().count() as f32 * 6.0 - 1.0).max(0.0) * scale
}

/// Draws `text` with its top-left corner at `(x, y)`, `scale` px per font pixel, over a
/// one-pixel white halo.
pub(super) fn draw_text(pm: &mut Pixmap, x: f32, y: f32, text: &str, scale: f32, colour: [u8; 3]) {
    let (x, y) = (x.round(), y.round());
    let mut halo = PathBuilder::new();
    let mut ink = PathBuilder::new();
    for (k, c) in text.chars().enumerate() {
        let gx = x + k as f32 * 6.0 * scale;
        let bits = glyph(c);
        for row in 0..7 {
            for col in 0..5 {
                if bits >> (5 * (6 - row) + 4 - col) & 1 == 0 {
                    continue;
                }
                let (px, py) = (gx + col as f32 * scale, y + row as f32 * scale);
                if let Some(r) = Rect::from_xywh(px - 1.0, py - 1.0, scale + 2.0, scale + 2.0) {
                    halo.push_rect(r);
                }
                if let Some(r) = Rect::from_xywh(px, py, scale, scale) {
                    ink.push_rect(r);
                }
            }
        }
    }
    for (pb, c, a) in [(halo, WHITE, 0.85), (ink, colour, 1.0)] {
        let mut p = paint(c, a);
        p.anti_alias = false;
        if let Some(path) = pb.finish() {
            pm.fill_path(&path, &p, FillRule::Winding, Transform::identity(), None);
        }
    }
}

//! The bundled font (DejaVu Sans, `assets/fonts/`, Bitstream Vera licence),
//! registered with plotters' ab_glyph text backend. plotters measures text
//! with it (SVG and bitmap) and rasterises it (bitmap); SVG files name the
//! family `sans-serif`, which any browser has.

use std::sync::OnceLock;

use plotters::style::FontStyle;

use crate::EvalError;

/// The font file, compiled in so plots need nothing at run time.
pub static FONT_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Family name the plots use.
pub const FONT_FAMILY: &str = "sans-serif";

/// Registers the bundled font for every style plotters asks for (once per
/// process). Call before drawing anything with text.
pub fn ensure_registered() -> Result<(), EvalError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ]
        .into_iter()
        .all(|style| plotters::style::register_font(FONT_FAMILY, style, FONT_TTF).is_ok())
    });
    if ok {
        Ok(())
    } else {
        Err(EvalError::Plot {
            plot: "font".to_owned(),
            message: "bundled DejaVuSans.ttf could not be parsed".to_owned(),
        })
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn registers() {
        super::ensure_registered().unwrap();
        super::ensure_registered().unwrap();
        assert!(super::FONT_TTF.len() > 100_000);
    }
}

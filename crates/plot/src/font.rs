//! Registration of the embedded Noto Sans font with plotters.

use std::sync::OnceLock;

use plotters::style::{register_font, FontStyle};

use crate::PlotError;

/// Font family names plotters may ask for; all map to Noto Sans Regular
/// (bold and italic requests fall back to it).
const FAMILIES: [&str; 3] = ["sans-serif", "serif", "monospace"];

/// Registers the embedded Noto Sans Regular font with plotters under the
/// family names `sans-serif`, `serif` and `monospace`.
///
/// The plotting functions of this crate call it themselves; it is public for
/// callers that draw with plotters directly (with plotters' `ab_glyph` font
/// backend, drawing any text fails with `FontUnavailable` until a font is
/// registered). Registration runs once per process; later calls return the
/// first call's outcome.
pub fn register_embedded_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            for family in FAMILIES {
                register_font(family, FontStyle::Normal, ttf_noto_sans::REGULAR)
                    .map_err(|_| format!("the font data for '{family}' is not a valid font"))?;
            }
            Ok(())
        })
        .clone()
        .map_err(|message| PlotError::Font { message })
}

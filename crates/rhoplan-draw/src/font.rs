//! The one font of the pictures and plots: DejaVu Sans, embedded in the binary (the `dejavu`
//! crate), so that no system font or font library is needed at run time.

use std::sync::OnceLock;

use plotters::style::{register_font, FontStyle};

/// The family name under which the embedded font is registered with plotters.
pub const FAMILY: &str = "sans-serif";

/// Register the embedded font with plotters (once; later calls do nothing).
pub fn ensure_registered() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // The bytes are a valid TrueType font shipped by the `dejavu` crate.
        let regular = dejavu::sans::regular();
        let bold = dejavu::sans::bold();
        let registered = register_font(FAMILY, FontStyle::Normal, regular)
            .and_then(|()| register_font(FAMILY, FontStyle::Bold, bold));
        debug_assert!(registered.is_ok(), "the embedded font parses");
    });
}

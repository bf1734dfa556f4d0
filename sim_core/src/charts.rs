//! Chart support shared by the `jamgrip` studies and the node suite's `bag_plot`.

use plotters::style::FontStyle;

/// Registers a TrueType font as plotters' `sans-serif`: `$JAMGRIP_FONT`, else DejaVu Sans from
/// the usual system paths.
pub fn register_font() -> Result<(), String> {
    let candidates = [
        std::env::var("JAMGRIP_FONT").unwrap_or_default(),
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf".into(),
        "/usr/share/fonts/TTF/DejaVuSans.ttf".into(),
        "/usr/share/fonts/dejavu/DejaVuSans.ttf".into(),
    ];
    for path in candidates.iter().filter(|p| !p.is_empty()) {
        if let Ok(bytes) = std::fs::read(path) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                .map_err(|_| format!("{path} is not a usable TrueType font"));
        }
    }
    Err(
        "no font for the charts: install fonts-dejavu-core or set JAMGRIP_FONT to a .ttf file"
            .into(),
    )
}

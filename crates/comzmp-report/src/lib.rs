//! # comzmp-report
//!
//! Figures of comzmp, drawn with plotters into SVG or PNG (an embedded DejaVu Sans font, so no system
//! fonts are needed):
//!
//! - [`portrait`]: phase portraits with switching lines, capture-strip edges, the exact stable region
//!   and measured loci (the paper's Figs. 2, 6 and 10).
//! - [`series`]: per-trial time series with the support limits and mode bands.
//! - [`charts`]: bootstrap distributions, loci of several conditions overlaid, residual maps.
//! - [`html`]: a self-contained HTML report (inline SVG, no scripts, no external resources).
//! - [`session`]: the report of an identified session (tables, figures, warnings, provenance).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, Figs. 2, 6, 9 and 10.

pub mod charts;
pub mod html;
pub mod portrait;
pub mod series;
pub mod session;

pub use portrait::{PlotError, PortraitOptions, portrait_png, portrait_svg};

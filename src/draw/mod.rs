//! Pictures and numbers for people: the pixel canvas that `powder render` and `peaks` draw
//! on, the viridis colormap, the one number format every report and label uses, and the
//! glue that lets the `plotters` crate draw the check and bench plots onto that canvas.
//!
//! Everything here is deterministic (no system fonts, no time stamps in files), so the same
//! data gives the same image bytes.

pub mod canvas;
pub mod chart;
pub mod colormap;
pub mod number;

pub use canvas::Canvas;

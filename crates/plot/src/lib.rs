//! Plots of qzs outputs: frequency responses, natural frequencies, time
//! histories and heat maps, as SVG or PNG (chosen by the file's extension).
//!
//! The text of every figure is laid out with DejaVu Sans, embedded in the
//! crate (`assets/DejaVuSans.ttf`, licence in `assets/DejaVuSans-LICENSE.txt`),
//! so a PNG renders on a machine without any installed font. The four kinds:
//!
//! - [`response`]: a response (worst-case deflection, acceleration, stroke)
//!   against the pacing frequency for chosen designs of a sweep's `runs.parquet`,
//!   optionally as percent change against a reference design;
//! - [`frequencies`]: natural frequencies f1..fN against k_h or β_s, computed
//!   on the fly with the solver;
//! - [`history`]: a time history from `qzs simulate --out` with running RMS;
//! - [`heatmap`]: a design value over two axes of a sweep's `designs.parquet`.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod error;
pub mod figure;
pub mod frequencies;
pub mod heatmap;
pub mod history;
pub mod response;
pub mod scatter;
pub mod table;
pub mod units;

pub use error::PlotError;
pub use figure::{save, svg_string, Area, Figure, Format, LineChart, Marker, Panels, Series, Size};
pub use heatmap::{Cell, HeatMap};
pub use scatter::{Group, Scatter};
pub use table::{Column, Table};

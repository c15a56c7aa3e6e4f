//! Figures and the experiment report: one description of each figure drawn as SVG and PNG,
//! and the report as data written to a self-contained HTML page and to Markdown.

pub mod figure;
mod font;
pub mod report;

pub use figure::{Color, Figure, Item};
pub use report::{Block, Report, Section, Table};

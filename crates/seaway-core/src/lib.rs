//! seaway-core: what every other seaway crate shares.
//!
//! - [`geo`]: positions in degrees, great-circle and rhumb-line geometry in nautical miles;
//! - [`time`]: UTC timestamps as Unix milliseconds, parsed from the formats AIS exports use;
//! - [`land`]: the embedded Natural Earth clip of the default region and a fast land mask;
//! - [`track`]: vessel static data, ship classes and resampled track points;
//! - [`io`]: atomic file output (temporary file, then rename);
//! - [`checkpoint`]: checkpoint folders that a killed process never leaves half-written;
//! - [`canvas`]: an RGB raster with lines and dots, saved as PNG;
//! - [`stats`]: the mean ± sd the tables report;
//! - [`progress`]: the one progress line of every long command.
//!
//! ```
//! use seaway_core::geo::LatLon;
//! // One minute of latitude is one nautical mile.
//! let d = LatLon::new(0.0, 0.0).distance_nm(LatLon::new(1.0 / 60.0, 0.0));
//! assert!((d - 1.0).abs() < 0.001);
//! ```

pub mod canvas;
pub mod checkpoint;
pub mod geo;
pub mod io;
pub mod land;
pub mod progress;
pub mod stats;
pub mod time;
pub mod track;

pub use geo::LatLon;
pub use time::UnixMs;

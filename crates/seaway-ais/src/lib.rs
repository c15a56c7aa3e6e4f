//! seaway-ais: AIS in, clean tracks out.
//!
//! Data flow (docs/design/spec.md section 2):
//! [`nmea`] frames sentences and reassembles fragments → [`message`] decodes ITU-R M.1371 bodies
//! (with [`bits`]) → [`gpsd`] prints them the way `gpsdecode` does; [`csv_input`] reads
//! MarineCadastre, DMA and mapped CSV exports → [`clean`] drops bad fixes, splits tracks at gaps
//! and port stays and resamples them along the great circle → [`tracks`] stores them as Parquet.
//! [`import`] runs the whole pipeline over files and directories; [`synth`] generates the
//! embedded default traffic of the default region in the same format; [`quality`] judges
//! generated tracks against real ones (JSDs, nearest-neighbour distances, the random-walk and
//! replay baselines) and [`support`] rasterises the lanes generated traffic keeps to;
//! [`bench`](mod@bench) times the decoder.

pub mod bench;
pub mod bits;
pub mod clean;
pub mod csv_input;
pub mod gpsd;
pub mod import;
pub mod message;
pub mod nmea;
pub mod quality;
pub mod support;
pub mod synth;
pub mod tracks;

pub use message::AisMessage;
pub use nmea::{DecodeStats, Decoded, NmeaDecoder, Reject};

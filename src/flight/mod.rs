//! Flying a mission: the per-tick [`Pilot`] shared by the in-process flight and the MAVLink
//! service, and the in-process flight loop with its log.
pub mod log;
pub mod pilot;
pub mod plots;
pub mod run;

pub use log::{write_csv, LogRow};
pub use pilot::{Pilot, Tick};
pub use run::{fly, FlightResult, FlyOptions};

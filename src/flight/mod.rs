//! The in-process flight: the bundled vehicle and the companion's autopilot in one loop
//! ([`run::fly`]), its CSV log and plots.
pub mod log;
pub mod plots;
pub mod run;

pub use log::{write_csv, LogRow};
pub use run::{fly, FlightResult, FlyOptions};

//! ccdrl: cc-DRL flight control for a morphing quadrotor (Yang, Wu and Wang), shipped as a
//! MAVLink companion service. The pure core lives in `ccdrl_sitl` (re-exported as [`sitl`]).
//!
//! - [`autopilot`]: the companion's pure state machine (modes, aborts, recovery), under the service
//! - [`flight`]: the per-tick `Pilot` (shared with the service) and the in-process flight
//! - [`controllers`]: controllers by name (`pid`, ...)
//! - [`missions`]: loading missions and planning their arm motion
//! - [`service`]: the MAVLink companion service; [`tlog`]: its traffic log; [`plot`]: SVG charts
//! - [`scheduler`]: the arm-length scheduler for narrow-channel missions
//! - [`cli`]: the `ccdrl` subcommands
pub mod autopilot;
pub mod catalog;
pub mod cli;
pub mod flight;
pub mod flightlog;
pub mod mission_setup;
pub mod plot;
pub mod policy;
pub mod ppo;
pub mod scenarios;
pub mod scheduler;
pub mod service;
pub mod stats;
pub mod tlog;
pub mod weights;
pub use ccdrl_mav as mav;
pub use ccdrl_sitl as sitl;

//! ccdrl-sitl: the morphing-quadrotor model, training environment, mission world and the SITL
//! vehicle. Pure and synchronous; nothing here touches sockets or the wall clock.
//!
//! - [`params`]: vehicle parameters and `config/vehicle.toml` profiles (MODEL.md, Table I)
//! - [`param_def`]: a tunable parameter's one declaration and typed parameter ids
//! - [`frames`]: ENU/FLU, ZYX Euler, NED/FRD conversions (MAVROS conventions)
//! - [`state`], [`mass`], [`dynamics`], [`vehicle`]: rigid body, arm-dependent mass model, RK4
//! - [`mixer`]: control allocation from the current geometry
//! - [`trajectory`]: figure-8 (eq. 26), hover, circle
//! - [`observation`]: THE observation builders (eq. 6, and each policy-input variant)
//! - [`reward`]: eq. 20b with Table II
//! - [`stepper`]: THE flight stepper (wind, physics, ground, observation, score) every path uses
//! - [`scenario`], [`sensor`], [`wind`]: plant/belief split, sensor noise and latency, gusts
//! - [`env`](mod@env), [`batch`], [`randomise`]: the training environment, its rayon batch, domain randomisation
//! - [`world`], [`metrics`], [`mission`]: channels, flight metrics, mission files
//! - [`controller`], [`pid`], [`recovery`]: the one `Controller` interface, the geometry-aware baseline
//!   and the attitude-first recovery controller (the one failsafe)
//! - [`cascade`], [`hover_thrust`]: the PX4-grade cascade (issue 19) and its thrust-effectiveness
//!   estimator; [`geometric`]: geometric tracking control on SE(3) with integral terms (issue 19)
//! - [`companion`]: the companion's front end (observer, latency predictor, lag compensation),
//!   stepped by the training environment too; [`compensate`]: it wrapped around any controller;
//!   [`oracle`]: a controller told what a cell hides (the true gust force), to bound the cell;
//!   [`feedforward`]: a classical controller told to fly the companion's disturbance estimate
//!   (and [`gravity_frame`]: the estimate shown as part of gravity to an eq.-6 controller;
//!   [`disturbance`]: the exact-sensor estimate, withheld while it looks like noise)
//! - [`predict`], [`timesync`], [`lag_robust`]: a late state predicted to its actuation time, the
//!   vehicle clock from TIMESYNC, the rotor-lag fit for noisy telemetry (issue 20); [`lag_select`]:
//!   the candidate latencies' fits and the choice among them
//! - [`node`]: the SITL vehicle as a pure state machine (`VehicleNode`) under `ccdrl-sitl`'s shell
//! - [`wire`], [`command_wire`]: the state's and the command's f32 quantisation exactly as on
//!   MAVLink
//! - [`config_file`], [`error`]: the one config loader (`load::<T>`: read, parse, validate,
//!   resolve relative paths) and the crate's one error type (configuration and input files)
//! - [`lag_estimate`]: the online estimate of the rotors' time constant; [`rotor_lag`]: the
//!   rotors under motor lag as the recovery controller and the compensation see them (lead state,
//!   lag-free commands, torque-first mix); [`observer`]: the observer for a noisy sensor, two
//!   [`state_filter`]s (calm and gusty, each horizontal axis's tilt coupled in by [`tilt_gain`];
//!   their gains from [`kalman`])
#![deny(rustdoc::broken_intra_doc_links)]
// Index loops over the four rotors read like the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod batch;
pub mod cascade;
pub mod command_wire;
pub mod companion;
pub mod compensate;
pub mod config_file;
pub mod controller;
pub mod disturbance;
pub mod dynamics;
pub mod env;
pub mod error;
pub mod feedforward;
pub mod frames;
pub mod geometric;
pub mod gravity_frame;
pub mod hover_thrust;
pub mod kalman;
pub mod lag_estimate;
pub mod lag_robust;
pub mod lag_select;
pub mod mass;
pub mod metrics;
pub mod mission;
pub mod mixer;
pub mod node;
pub mod observation;
pub mod observer;
pub mod oracle;
pub mod param_def;
pub mod params;
pub mod pid;
pub mod predict;
pub mod randomise;
pub mod recovery;
pub mod reward;
pub mod rotor_lag;
pub mod scenario;
pub mod sensor;
pub mod state;
pub mod state_filter;
pub mod stepper;
pub mod tilt_gain;
pub mod timesync;
pub mod trajectory;
pub mod vehicle;
pub mod wind;
pub mod wire;
pub mod world;

pub use controller::{Controller, Measurement};
pub use error::ConfigError;
pub use params::VehicleParams;
pub use state::State;
pub use vehicle::{hover_speeds, Command, Vehicle};

//! PPO with a Beta policy (the paper's Algorithm 1, eqs. 20-23, Table III).
//!
//! - [`config`]: hyperparameters from `config/ppo.toml`, validated.
//! - [`vec_env`]: the batched-environment interface rollouts come from.
//! - [`gae`]: generalised advantage estimation with crash vs time-limit handling.
//! - [`loss`]: the clipped-surrogate actor loss with entropy and the critic MSE, with gradients.
//! - [`adam`]: the optimiser.
//! - [`blend_select`]: ranking a stage's candidates by cc-DRL's reward on missions.
//! - [`curve`]: the reward-curve CSV and PNG (Fig. 5).
//! - [`eval`]: nominal reward, seeded random starts and flight metrics of a controller.
//! - [`plan`]: training plans (stages, warm-start graph, seeds, shards) for `ccdrl train --plan`.
//! - [`run`]: training one mode end to end (evaluation, checkpoints, curve); [`select`]: the pick
//!   of the shipped policy among its candidates;
//!   [`job`]: what it is given and gives back.
//! - [`sitl_env`]: the simulator's batch environment behind that interface.
//! - [`trainer`]: rollout collection and the K-epoch minibatch update.
//! - [`update`]: what an update reports, the lr schedule, seed derivation.
//! - [`toy`]: a small synthetic environment for tests of the learner alone.
pub mod adam;
pub mod blend_select;
pub mod config;
pub mod curve;
pub mod eval;
pub mod gae;
pub mod job;
pub mod loss;
pub mod plan;
pub mod run;
pub mod select;
pub mod sitl_env;
pub mod toy;
pub mod trainer;
pub mod update;
pub mod vec_env;

//! ccdrl: cc-DRL flight control for a morphing quadrotor (Yang, Wu and Wang), shipped as a
//! MAVLink companion service. The simulator is `ccdrl_sitl` (re-exported as [`sitl`]), the
//! MAVLink pieces `ccdrl_mav` ([`mav`]); docs/architecture.md draws how they fit.
//!
//! - [`autopilot`]: THE core, pure and fenced: the companion's state machine (modes, aborts,
//!   recovery), its pilot, failsafe limits and parameters, arm scheduler and replanning
//! - [`flight`]: the in-process flight (the bundled vehicle and the autopilot in one loop), its log
//! - [`catalog`]: controllers by name (`pid`, `single:K`, `ccdrl`, ...); [`controller_cache`]:
//!   the shells' build cache of the configured controller
//! - [`policy`]: policy files, the observation builders and cc-DRL's blend (Algorithm 3);
//!   [`weights`]: the blend weights (Algorithm 2)
//! - [`ppo`]: PPO with a Beta policy (Algorithm 1) and training plans
//! - [`mission_setup`]: loading missions and vehicles (the planning is [`autopilot::scheduler`])
//! - [`scenarios`]: scenario sweeps (the robustness table); [`stats`]: their statistics
//! - [`service`]: the MAVLink companion service; [`flightlog`]: its per-flight logs; [`tlog`]: its
//!   traffic log; [`plot`]: SVG charts
//! - [`tune`]: `ccdrl tune`, CMA-ES on the episode reward for the classical controllers' gains
//! - [`cli`]: the `ccdrl` subcommands
#![deny(rustdoc::broken_intra_doc_links)]
pub mod autopilot;
pub mod catalog;
pub mod cli;
pub mod controller_cache;
pub mod flight;
pub mod flightlog;
pub mod mission_setup;
pub mod plot;
pub mod policy;
pub mod ppo;
pub mod scenarios;
pub mod service;
pub mod stats;
pub mod tlog;
pub mod tune;
pub mod weights;
pub use ccdrl_mav as mav;
pub use ccdrl_sitl as sitl;

/// An I/O error on a named file or folder: "reading X: ...", "writing X: ...", "creating X: ...".
#[derive(Debug, thiserror::Error)]
#[error("{what} {}: {cause}", path.display())]
pub struct FileError {
    /// "reading", "writing" or "creating".
    pub what: &'static str,
    /// The file or folder.
    pub path: std::path::PathBuf,
    /// The I/O error.
    pub cause: std::io::Error,
}

impl FileError {
    /// Wraps an I/O error of `what`-ing `path` (for `map_err`).
    pub fn on<'a>(what: &'static str, path: &'a std::path::Path) -> impl FnOnce(std::io::Error) -> Self + 'a {
        move |cause| FileError { what, path: path.to_path_buf(), cause }
    }
}

/// serde's default for a boolean key that is on unless configured off.
pub(crate) fn yes() -> bool {
    true
}

/// Appends `x` to a report list that a long-running service keeps bounded: once `v` holds
/// `cap` entries, the older half goes first.
pub(crate) fn keep_latest<T>(v: &mut Vec<T>, x: T, cap: usize) {
    if v.len() >= cap {
        v.drain(..cap / 2);
    }
    v.push(x);
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_kept_list_stays_bounded_and_keeps_the_latest_entries_in_order() {
        let mut v = Vec::new();
        for i in 0..2_500 {
            super::keep_latest(&mut v, i, 1000);
            assert!(v.len() <= 1000);
        }
        assert_eq!(v.last(), Some(&2_499));
        assert!(v.windows(2).all(|w| w[1] == w[0] + 1), "contiguous, oldest first");
        assert!(v.len() >= 500);
    }
}

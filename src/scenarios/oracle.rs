//! Oracle controllers in a sweep (issue 21): `oracle-gusts:NAME` flies controller NAME told the
//! flight's true gust force ([`ccdrl_sitl::oracle`]: as a feedforward, or for an eq.-6 policy in
//! place of the companion's estimate), to bound what a gust cell allows. A cell is out of reach
//! only if the oracle fails it too.
use crate::catalog::{CatalogError, ControllerOpts};
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::oracle::TrueGusts;
use ccdrl_sitl::scenario::Scenario;
use ccdrl_sitl::VehicleParams;

/// The prefix of a gust-feedforward oracle.
pub const GUSTS: &str = "oracle-gusts:";

/// The controller name under an oracle prefix, and whether there was one.
pub fn split(name: &str) -> (&str, bool) {
    match name.strip_prefix(GUSTS) {
        Some(inner) => (inner, true),
        None => (name, false),
    }
}

/// Controller `name` (after the prefix) for a flight of `scenario`, told its true gusts when
/// `oracle` ([`crate::catalog::build_told_gusts`]).
///
/// # Errors
/// As [`crate::catalog::build`].
pub fn build(
    name: &str,
    oracle: bool,
    params: &VehicleParams,
    opts: &ControllerOpts,
    scenario: &Scenario,
) -> Result<Box<dyn Controller>, CatalogError> {
    if oracle {
        crate::catalog::build_told_gusts(name, params, opts, TrueGusts::new(params, scenario))
    } else {
        crate::catalog::build(name, params, opts)
    }
}

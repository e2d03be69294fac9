//! Oracle controllers in a sweep (issue 21): `oracle-gusts:NAME` flies controller NAME told the
//! flight's true gust force ([`ccdrl_sitl::oracle::GustFeedforward`]), to bound what a gust cell
//! allows. A cell is out of reach only if the oracle fails it too.
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::oracle::GustFeedforward;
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

/// `c`, told the true gusts of `scenario` when `oracle`.
pub fn wrap(c: Box<dyn Controller>, oracle: bool, params: &VehicleParams, scenario: &Scenario) -> Box<dyn Controller> {
    if oracle {
        Box::new(GustFeedforward::new(c, params, scenario))
    } else {
        c
    }
}

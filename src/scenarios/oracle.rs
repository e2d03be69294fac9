//! Oracle controllers in a sweep (issue 21): `oracle-gusts:NAME` flies controller NAME told the
//! flight's true gust force over the coming control interval, and `oracle-gusts-now:NAME` told
//! only the force at the measurement's time ([`ccdrl_sitl::oracle`]: as a feedforward, or for an
//! eq.-6 policy in place of the companion's estimate), to bound what a gust cell allows. The
//! first knows draws no sensor can have; the second is the bound of every causal estimate. A
//! cell is out of reach only if the oracle fails it too.
use crate::catalog::{CatalogError, ControllerOpts};
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::oracle::TrueGusts;
use ccdrl_sitl::scenario::Scenario;
use ccdrl_sitl::VehicleParams;

/// The prefix of a gust-feedforward oracle told the coming interval's gusts.
pub const GUSTS: &str = "oracle-gusts:";

/// The prefix of the causal one, told the gust force now.
pub const GUSTS_NOW: &str = "oracle-gusts-now:";

/// What an oracle is told.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Oracle {
    /// Nothing: the controller as it is.
    None,
    /// The mean gust force of the coming control interval.
    Ahead,
    /// The gust force at the measurement's time.
    Now,
}

/// The controller name under an oracle prefix, and which oracle.
pub fn split(name: &str) -> (&str, Oracle) {
    if let Some(inner) = name.strip_prefix(GUSTS) {
        (inner, Oracle::Ahead)
    } else if let Some(inner) = name.strip_prefix(GUSTS_NOW) {
        (inner, Oracle::Now)
    } else {
        (name, Oracle::None)
    }
}

/// Controller `name` (after the prefix) for a flight of `scenario`, told its true gusts as
/// `oracle` says ([`crate::catalog::build_told_gusts`]).
///
/// # Errors
/// As [`crate::catalog::build`].
pub fn build(
    name: &str,
    oracle: Oracle,
    params: &VehicleParams,
    opts: &ControllerOpts,
    scenario: &Scenario,
) -> Result<Box<dyn Controller>, CatalogError> {
    let told = match oracle {
        Oracle::None => return crate::catalog::build(name, params, opts),
        Oracle::Ahead => TrueGusts::new(params, scenario),
        Oracle::Now => TrueGusts::causal(params, scenario),
    };
    crate::catalog::build_told_gusts(name, params, opts, told)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_prefixes_name_their_oracle() {
        assert_eq!(split("oracle-gusts:ccdrl"), ("ccdrl", Oracle::Ahead));
        assert_eq!(split("oracle-gusts-now:cascade@x.toml"), ("cascade@x.toml", Oracle::Now));
        assert_eq!(split("ccdrl"), ("ccdrl", Oracle::None));
    }
}

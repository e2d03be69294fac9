//! The blend method: which weights the cc-DRL controller uses (chosen on the CLI or in TOML).
use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{maxnorm, multilinear, nearest, normalise, simplex, slsqp, Weights, WeightsError};

/// How arm lengths become weights over the 16 modes (names as written in TOML and on the CLI).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BlendMethod {
    /// Exact global maximiser of `sum chi^2`, eq. 25b ([`maxnorm`]).
    #[default]
    Maxnorm,
    /// Kuhn/Freudenthal simplex weights ([`simplex`]).
    Simplex,
    /// Multilinear tensor-product weights ([`multilinear`]).
    Multilinear,
    /// One-hot nearest mode ([`nearest`]).
    Nearest,
    /// The paper's SLSQP with random restarts, Algorithm 2 ([`slsqp`]).
    Slsqp,
}

impl BlendMethod {
    /// Every method, in the order the CLI and benchmark list them.
    pub const ALL: [BlendMethod; 5] = [Self::Maxnorm, Self::Simplex, Self::Multilinear, Self::Nearest, Self::Slsqp];

    /// The lowercase name (as in TOML).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Maxnorm => "maxnorm",
            Self::Simplex => "simplex",
            Self::Multilinear => "multilinear",
            Self::Nearest => "nearest",
            Self::Slsqp => "slsqp",
        }
    }

    /// Whether the weights reproduce `l` (eq. 25a); only [`BlendMethod::Nearest`] does not.
    pub const fn reconstructs(self) -> bool {
        !matches!(self, Self::Nearest)
    }

    /// Weights for arm lengths `l` (m) in `[l_min, l_max]^4`.
    ///
    /// # Errors
    /// [`WeightsError`] for a bad range or lengths outside it (see [`normalise`]), and
    /// [`WeightsError::SlsqpFailed`] from the SLSQP reference.
    pub fn weights(&self, l: &[f64; 4], l_min: f64, l_max: f64) -> Result<Weights, WeightsError> {
        let u = normalise(l, l_min, l_max)?;
        self.weights_normalised(&u)
    }

    /// Weights at normalised lengths `u` in `[0, 1]^4` (not checked).
    ///
    /// # Errors
    /// [`WeightsError::SlsqpFailed`] from the SLSQP reference.
    pub fn weights_normalised(&self, u: &[f64; 4]) -> Result<Weights, WeightsError> {
        Ok(match self {
            Self::Maxnorm => maxnorm::solve_normalised(u),
            Self::Simplex => simplex::solve_normalised(u),
            Self::Multilinear => multilinear::solve_normalised(u),
            Self::Nearest => nearest::solve_normalised(u),
            Self::Slsqp => slsqp::solve_normalised(u, &slsqp::SlsqpConfig::default())?.weights,
        })
    }
}

impl fmt::Display for BlendMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for BlendMethod {
    type Err = WeightsError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| WeightsError::UnknownMethod(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_display_fromstr_and_serde() {
        for m in BlendMethod::ALL {
            assert_eq!(m.to_string().parse::<BlendMethod>().unwrap(), m);
            let j = serde_json::to_string(&m).unwrap();
            assert_eq!(j, format!("\"{}\"", m.name()));
            assert_eq!(serde_json::from_str::<BlendMethod>(&j).unwrap(), m);
        }
        assert!(matches!("bogus".parse::<BlendMethod>(), Err(WeightsError::UnknownMethod(_))));
    }
}

//! The error type of the weights module.
use thiserror::Error;

/// Why weights could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WeightsError {
    /// `l_min`/`l_max` are not finite or not increasing.
    #[error("bad arm-length range: l_min = {l_min} m, l_max = {l_max} m (need finite l_min < l_max)")]
    BadRange { l_min: f64, l_max: f64 },
    /// An arm length is NaN or infinite.
    #[error("arm length L{arm} is not a finite number ({value})")]
    NotFinite { arm: usize, value: f64 },
    /// An arm length lies outside `[l_min, l_max]` by more than the tolerance.
    #[error("arm length L{arm} = {value} m is outside [{l_min}, {l_max}] m")]
    OutOfRange { arm: usize, value: f64, l_min: f64, l_max: f64 },
    /// The SLSQP reference found no solution with at most 5 nonzero weights.
    #[error("SLSQP found no solution with at most 5 nonzero weights in {restarts} random restarts")]
    SlsqpFailed { restarts: usize },
    /// A blend method name that is not one of the known ones.
    #[error("unknown blend method {0:?} (expected maxnorm, simplex, multilinear, nearest or slsqp)")]
    UnknownMethod(String),
}

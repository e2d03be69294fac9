//! The thrust-effectiveness (hover-thrust) estimator: a one-state Kalman filter on the vertical
//! acceleration with an innovation gate, in the manner of PX4's `mc_hover_thrust_estimator`.
//!
//! PX4 estimates the hover throttle h from a_z = g (T / h) - g. Here the state is the thrust
//! effectiveness eta, the ratio of the specific thrust the vehicle really gets to what the
//! nominal profile predicts (eta = (k_f,true / k_f) (m / m_true); 1 on the nominal plant), so the
//! measurement is linear: y = a_z + g = eta H with H = b3_z T_nom / m (T_nom the collective thrust
//! the commanded rotor speeds make on the nominal profile, b3_z the body z axis's vertical
//! component). A mass or k_f error moves eta; the cascade divides its thrust by it.

use crate::params::VehicleParams;

/// One-state Kalman filter for the thrust effectiveness (a random walk).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustEffectiveness {
    /// Estimate of eta (1 = nominal).
    pub eta: f64,
    /// Its variance.
    pub var: f64,
    /// Measurement variance of y, (m/s^2)^2.
    r: f64,
    /// Process variance added per update (sigma^2 dt).
    q: f64,
    /// Innovation gate, in innovation sigmas.
    gate: f64,
}

/// Prior sigma of eta at reset: a 20 % thrust error is 1 sigma.
pub const PRIOR_SIGMA: f64 = 0.2;

impl ThrustEffectiveness {
    /// A filter at eta = 1 with measurement sigma `acc_sigma` (m/s^2), process sigma
    /// `process_sigma` (1/sqrt(s)) over updates `dt` apart, and `gate` innovation sigmas.
    pub fn new(acc_sigma: f64, process_sigma: f64, gate: f64, dt: f64) -> Self {
        ThrustEffectiveness {
            eta: 1.0,
            var: PRIOR_SIGMA * PRIOR_SIGMA,
            r: acc_sigma * acc_sigma,
            q: process_sigma * process_sigma * dt,
            gate,
        }
    }

    /// Back to the prior (at take-off).
    pub fn reset(&mut self) {
        self.eta = 1.0;
        self.var = PRIOR_SIGMA * PRIOR_SIGMA;
    }

    /// One update with the measured specific force y = a_z + g (m/s^2) and H = b3_z T_nom / m.
    /// A measurement whose innovation exceeds the gate is rejected (PX4: the test ratio
    /// nu^2 / (gate^2 S) > 1); returns whether it was used. Skipped for H near 0 (no thrust).
    pub fn update(&mut self, y: f64, h: f64) -> bool {
        self.var += self.q;
        if !(y.is_finite() && h.is_finite()) || h.abs() < 1e-3 {
            return false;
        }
        let nu = y - self.eta * h;
        let s = h * h * self.var + self.r;
        if nu * nu > self.gate * self.gate * s {
            return false;
        }
        let k = self.var * h / s;
        self.eta += k * nu;
        self.var *= 1.0 - k * h;
        true
    }
}

/// The thrust's effectiveness as a controller flies it (`cascade`, `geometric`): the filter, the
/// value the thrust divides by (following the estimate at most `slew` per second, so the thrust
/// stays continuous), and what the last interval commanded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustScale {
    /// The filter.
    pub eff: ThrustEffectiveness,
    /// The effectiveness the thrust divides by (1 = nominal), within [0.3, 3].
    pub eta: f64,
    /// Largest change of `eta` per second.
    slew: f64,
    /// The last tick's vertical velocity (m/s), body z's vertical component and collective
    /// thrust on the nominal profile (N).
    last: Option<(f64, f64, f64)>,
}

impl ThrustScale {
    /// At eta = 1, the filter's parameters as [`ThrustEffectiveness::new`], `slew` per second.
    pub fn new(eff: ThrustEffectiveness, slew: f64) -> Self {
        ThrustScale { eff, eta: 1.0, slew, last: None }
    }

    /// Back to the prior (at take-off).
    pub fn reset(&mut self) {
        self.eff.reset();
        self.eta = 1.0;
        self.last = None;
    }

    /// Steps the filter on the interval that just ended (measured vertical velocity `vz` and
    /// body z's vertical component `b3z` now) and moves `eta` toward the estimate.
    pub fn estimate(&mut self, p: &VehicleParams, vz: f64, b3z: f64) {
        if let Some((vz0, b3z0, thrust)) = self.last {
            let y = (vz - vz0) / p.control_dt + p.gravity;
            self.eff.update(y, 0.5 * (b3z + b3z0) * thrust / p.mass);
        }
        let step = self.slew * p.control_dt;
        self.eta = self.eff.eta.clamp(self.eta - step, self.eta + step).clamp(0.3, 3.0);
    }

    /// Records this tick's commanded rotor speeds (the collective they make on the nominal
    /// profile) with the measured `vz` and `b3z`, for the next [`Self::estimate`].
    pub fn record(&mut self, p: &VehicleParams, vz: f64, b3z: f64, speeds: &[f64; 4]) {
        let thrust = speeds.iter().map(|n| p.k_f * n * n).sum();
        self.last = Some((vz, b3z, thrust));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Broken by dropping the gate test: the outlier drags eta away.
    #[test]
    fn an_outlier_beyond_the_gate_is_rejected() {
        let mut f = ThrustEffectiveness::new(0.5, 0.01, 3.0, 0.1);
        for _ in 0..20 {
            f.update(9.81, 9.81);
        }
        let before = f.eta;
        assert!(!f.update(9.81 + 20.0, 9.81));
        assert_eq!(f.eta, before);
    }
}

//! The thrust-effectiveness (hover-thrust) estimator: a one-state Kalman filter on the vertical
//! acceleration with an innovation gate, in the manner of PX4's `mc_hover_thrust_estimator`.
//!
//! PX4 estimates the hover throttle h from a_z = g (T / h) - g. Here the state is the thrust
//! effectiveness eta, the ratio of the specific thrust the vehicle really gets to what the
//! nominal profile predicts (eta = (k_f,true / k_f) (m / m_true); 1 on the nominal plant), so the
//! measurement is linear: y = a_z + g = eta H with H = b3_z T_nom / m (T_nom the collective thrust
//! the commanded rotor speeds make on the nominal profile, b3_z the body z axis's vertical
//! component). A mass or k_f error moves eta; the cascade divides its thrust by it.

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

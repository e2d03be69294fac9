//! Domain randomisation for training (issue 9; MODEL.md "The ground, uncertainty and
//! disturbances" lists the kinds): each episode of a randomised environment draws its own
//! [`Scenario`] (plant, sensor, latency, gusts) from these ranges. A curriculum scale s in
//! [0, 1] shrinks every range toward the nominal value (s = 0 is the nominal world), and each
//! kind of perturbation is switched on per episode with probability `p_each`, so episodes near
//! the nominal world stay in the data. The controller (the policy) keeps the nominal profile:
//! the plant/belief split of the scenarios.
use crate::scenario::{PlantSpec, Scenario, SensorSpec, WindSpec, MIN_MOTOR_TAU};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Ranges of the randomised world. Factor ranges are `[lo, hi]` around 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Randomise {
    /// Probability that each kind (mass, inertia, k_f, motor lag, noise, latency, gusts) is on.
    pub p_each: f64,
    /// Body-mass factor range.
    pub mass: [f64; 2],
    /// Inertia factor range.
    pub inertia: [f64; 2],
    /// Thrust-coefficient factor range.
    pub k_f: [f64; 2],
    /// Motor time-constant range when the lag is on, s; the curriculum scales its width from
    /// `lo` (lo >= 5 ms: a shorter lag is stiff for the 2 ms RK4 step, see [`MIN_MOTOR_TAU`]).
    pub motor_tau: [f64; 2],
    /// Largest sensor noise (a uniform scale in [0, 1] multiplies all four sigmas).
    pub sensor: SensorSpec,
    /// Probability of one step of latency when the latency kind is on.
    pub latency: f64,
    /// Largest gust sigma, N (uniform in [0, max]); tau_g 1 s.
    pub sigma_g: f64,
    /// Largest stamped state-estimate latency, s (issue 20's sub-step latency; uniform in [0,
    /// max]), drawn when the latency kind is on and the whole-step latency is not; 0: never.
    pub state_latency: f64,
}

impl Default for Randomise {
    fn default() -> Self {
        Randomise {
            p_each: 0.5,
            mass: [0.8, 1.2],
            inertia: [0.9, 1.4],
            k_f: [0.85, 1.05],
            motor_tau: [0.01, 0.08],
            sensor: SensorSpec::gaussian(0.01, 0.05, 0.01, 0.02),
            latency: 1.0,
            sigma_g: 1.0,
            state_latency: 0.0,
        }
    }
}

impl Randomise {
    /// Checks the ranges; the error names the key.
    ///
    /// # Errors
    /// A message naming the bad key.
    pub fn validate(&self) -> Result<(), String> {
        let prob = |k: &str, p: f64| {
            if (0.0..=1.0).contains(&p) {
                Ok(())
            } else {
                Err(format!("randomise.{k} must be a probability in [0, 1], got {p}"))
            }
        };
        prob("p_each", self.p_each)?;
        prob("latency", self.latency)?;
        for (k, [lo, hi], min) in [
            ("mass", self.mass, 1e-3),
            ("inertia", self.inertia, 1e-3),
            ("k_f", self.k_f, 1e-3),
            ("motor_tau", self.motor_tau, MIN_MOTOR_TAU),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo >= min && lo <= hi) {
                return Err(format!("randomise.{k} must be [lo, hi] with {min} <= lo <= hi, got [{lo}, {hi}]"));
            }
        }
        let s = &self.sensor;
        if !(self.state_latency.is_finite() && (0.0..=0.2).contains(&self.state_latency)) {
            return Err(format!("randomise.state_latency must be in [0, 0.2] s, got {}", self.state_latency));
        }
        if [s.sigma_p, s.sigma_v, s.sigma_att, s.sigma_w, self.sigma_g].iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err("randomise: sensor sigmas and sigma_g must be finite and >= 0".into());
        }
        Ok(())
    }

    /// One episode's scenario at curriculum scale `scale` (clamped to [0, 1]), drawn from `rng`.
    /// The number of draws is fixed (every kind is drawn whether on or not), so one episode's
    /// draw never shifts the next one's.
    pub fn draw<R: Rng>(&self, rng: &mut R, scale: f64) -> Scenario {
        let s = scale.clamp(0.0, 1.0);
        let mut on = [false; 7];
        on.iter_mut().for_each(|o| *o = rng.gen::<f64>() < self.p_each);
        let mut u = [0.0; 7];
        u.iter_mut().for_each(|x| *x = rng.gen::<f64>());
        // A factor range shrunk toward 1 (the nominal value) by the scale.
        let factor = |[lo, hi]: [f64; 2], u: f64| {
            let (lo, hi) = (1.0 + (lo - 1.0) * s, 1.0 + (hi - 1.0) * s);
            lo + (hi - lo) * u
        };
        let pick = |k: usize, v: f64, nominal: f64| if on[k] { v } else { nominal };
        let plant = PlantSpec {
            mass: pick(0, factor(self.mass, u[0]), 1.0),
            inertia: pick(1, factor(self.inertia, u[1]), 1.0),
            k_f: pick(2, factor(self.k_f, u[2]), 1.0),
            motor_tau: on[3].then(|| self.motor_tau[0] + s * (self.motor_tau[1] - self.motor_tau[0]) * u[3]),
            ..PlantSpec::default()
        };
        let n = pick(4, s * u[4], 0.0);
        let whole = on[5] && u[5] < self.latency * s;
        // Drawn only when configured, so a config without it keeps its draws.
        let stamped = if self.state_latency > 0.0 { rng.gen::<f64>() * self.state_latency * s } else { 0.0 };
        let z = &self.sensor;
        let sensor = SensorSpec {
            sigma_p: z.sigma_p * n,
            sigma_v: z.sigma_v * n,
            sigma_att: z.sigma_att * n,
            sigma_w: z.sigma_w * n,
            latency: usize::from(whole),
            state_latency: if on[5] && !whole { stamped } else { 0.0 },
            ..SensorSpec::default()
        };
        let wind = WindSpec { sigma_g: pick(6, self.sigma_g * s * u[6], 0.0), ..WindSpec::default() };
        Scenario { seed: rng.gen(), plant, sensor, wind, ..Scenario::default() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn scale_zero_is_the_nominal_world_and_draws_stay_in_range() {
        let r = Randomise::default();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let sc = r.draw(&mut rng, 0.0);
            assert_eq!(sc.plant.mass, 1.0);
            assert_eq!(sc.plant.k_f, 1.0);
            assert!(sc.plant.motor_tau.is_none_or(|t| t == 0.01), "the shortest lag at scale 0");
            assert!(sc.sensor.is_ideal());
            assert_eq!(sc.wind.sigma_g, 0.0);
        }
        let (mut lag, mut lat, mut heavy) = (0, 0, 0);
        for _ in 0..400 {
            let sc = r.draw(&mut rng, 1.0);
            assert!((0.8..=1.2).contains(&sc.plant.mass));
            assert!((0.85..=1.05).contains(&sc.plant.k_f));
            assert!(sc.sensor.sigma_p <= 0.01 && sc.wind.sigma_g <= 1.0);
            lag += sc.plant.motor_tau.is_some_and(|t| t > 0.04) as usize;
            lat += sc.sensor.latency;
            heavy += (sc.plant.mass > 1.1) as usize;
        }
        let mut bad = Scenario::default();
        bad.plant.motor_tau = Some(0.0005);
        let e = bad.validate(std::path::Path::new("s.toml")).unwrap_err().to_string();
        assert!(e.contains("plant.motor_tau") && e.contains("RK4"), "{e}");
        // p_each = 0.5: each kind on in about half the episodes (lag > 40 ms: half of those).
        assert!((60..140).contains(&lag), "{lag}");
        assert!((150..250).contains(&lat), "{lat}");
        assert!((25..80).contains(&heavy), "{heavy}"); // on, and in the top quarter of [0.8, 1.2]
    }
}

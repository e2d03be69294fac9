//! The tuning objective: the mean episode reward (eq. 20b, the policies' training objective) of
//! a controller's gains over a named set of flights: each mission and cell of a sweep file
//! (`config/scenarios/tune.toml`) and `randomised` worlds per mission drawn from the robust
//! training's ranges (`ccdrl_sitl::randomise::Randomise::default()`, every kind on with
//! probability 1/2), flown in process in parallel (rayon), as the scenario runner flies them.
use super::TuneError;
use crate::catalog::{ControllerOpts, Gains};
use crate::flight::{fly, FlyOptions};
use crate::scenarios::expand::derive_seed;
use crate::scenarios::spec::Sweep;
use ccdrl_sitl::cascade::CascadeGains;
use ccdrl_sitl::geometric::GeometricGains;
use ccdrl_sitl::randomise::Randomise;
use ccdrl_sitl::scenario::Scenario;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::Path;

/// The flights one candidate is scored on.
#[derive(Debug, Clone)]
pub struct TuneSet {
    pub sweep: Sweep,
    /// (mission index, scenario) per flight, in a fixed order.
    pub flights: Vec<(usize, Scenario)>,
}

impl TuneSet {
    /// The sweep file's missions x cells (each cell's runs) plus `randomised` draws per mission
    /// (seeded from the sweep's seed).
    ///
    /// # Errors
    /// The sweep file does not load.
    pub fn load(
        file: &Path,
        params: &ccdrl_sitl::VehicleParams,
        randomised: usize,
        opts: &ControllerOpts,
    ) -> Result<Self, TuneError> {
        let sweep = Sweep::load(file, params, opts)
            .map_err(|e| TuneError::Set { file: file.to_path_buf(), cause: Box::new(e) })?;
        let mut flights = Vec::new();
        for m in 0..sweep.missions.len() {
            for (c, cell) in sweep.cells.iter().enumerate() {
                for run in 0..cell.runs {
                    flights.push((m, sweep.scenario(c, run)));
                }
            }
            for k in 0..randomised {
                let seed = derive_seed(sweep.seed, &format!("randomised {m}"), k);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let mut s = Randomise::default().draw(&mut rng, 1.0);
                s.seed = seed;
                flights.push((m, s));
            }
        }
        Ok(TuneSet { sweep, flights })
    }

    /// Mean reward of `spec` with `gains` over the set (a crash scores its crash reward).
    /// Deterministic: the sum runs in flight order whatever the thread count.
    pub fn score(&self, spec: &str, gains: impl Into<Gains>) -> Result<f64, TuneError> {
        let gains: Gains = gains.into();
        let rewards: Vec<Result<f64, TuneError>> = self
            .flights
            .par_iter()
            .map(|(m, sc)| {
                let sm = &self.sweep.missions[*m];
                let opts = self.sweep.controller_opts.told(&sc.sensor);
                let c = crate::catalog::build_tuned(spec, &self.sweep.params, &opts, &gains)?;
                let o = FlyOptions { quantise: false, scenario: *sc, tunables: self.sweep.tunables };
                Ok(fly(&sm.mission, &self.sweep.params, &sm.plan, c, &o).report.reward)
            })
            .collect();
        let mut sum = 0.0;
        for r in rewards {
            sum += r?;
        }
        Ok(sum / self.flights.len().max(1) as f64)
    }
}

/// The cascade's tuned coordinates: the six translational poles and the attitude pole through a
/// logistic (any real maps into (0, 1)), the hover-thrust slew through exp. The geometric
/// controller's: the six translational and three attitude poles, then the slew.
pub const DIM: usize = 8;

fn logit(z: f64) -> f64 {
    (z / (1.0 - z)).ln()
}
fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}
fn logistic3(x: &[f64]) -> [f64; 3] {
    [logistic(x[0]), logistic(x[1]), logistic(x[2])]
}

/// `gains` as coordinates.
pub fn encode(g: &Gains) -> Vec<f64> {
    match g {
        Gains::Cascade(g) => {
            let (a, b) = (g.xy_poles, g.z_poles);
            let x = [a[0], a[1], a[2], b[0], b[1], b[2], g.att_pole].map(logit);
            x.iter().copied().chain([g.ht_slew.ln()]).collect()
        }
        Gains::Geometric(g) => {
            let poles = g.xy_poles.iter().chain(&g.z_poles).chain(&g.att_poles);
            poles.map(|&z| logit(z)).chain([g.ht_slew.ln()]).collect()
        }
    }
}

/// Coordinates as gains, the other keys from `base` (whose family they are).
pub fn decode(x: &[f64], base: &Gains) -> Gains {
    match base {
        Gains::Cascade(b) => Gains::Cascade(CascadeGains {
            xy_poles: logistic3(&x[0..3]),
            z_poles: logistic3(&x[3..6]),
            att_pole: logistic(x[6]),
            ht_slew: x[7].exp(),
            ..*b
        }),
        Gains::Geometric(b) => Gains::Geometric(GeometricGains {
            xy_poles: logistic3(&x[0..3]),
            z_poles: logistic3(&x[3..6]),
            att_poles: logistic3(&x[6..9]),
            ht_slew: x[9].exp(),
            ..*b
        }),
    }
}

//! Expansion of a sweep into numbered flights, with the seeds and the Monte Carlo draws.
//!
//! Flight order (the flight index): mission, then cell, then run (seed or case), then
//! controller. Every controller and mission flies the same scenario for a (cell, run): the
//! same seed, hence the same sensor-noise and gust draws (MODEL.md "Sensor noise", "Wind"),
//! and the same Monte Carlo initial condition, so the comparisons are paired.
use super::spec::{AttitudeDraw, MonteCarloSpec, Sweep};
use ccdrl_sitl::scenario::Scenario;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// One flight of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// Position in the sweep, 0-based (the JSON lines are written in this order).
    pub index: usize,
    /// Indices into the sweep's missions, cells and controllers.
    pub mission: usize,
    pub cell: usize,
    pub controller: usize,
    /// Seed or case number within the cell, 0-based.
    pub run: usize,
    /// The full scenario, its seed set.
    pub scenario: Scenario,
}

/// SplitMix64's output function: a bijective 64-bit mix.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// FNV-1a of a string (stable across platforms and releases, unlike `std`'s hasher).
fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The seed of run `run` of the cell named `cell` in a sweep with master seed `master`. It
/// depends on the cell's name, not its place, so adding or moving cells keeps the others' seeds.
pub fn derive_seed(master: u64, cell: &str, run: usize) -> u64 {
    splitmix64(splitmix64(master ^ fnv1a(cell)).wrapping_add(run as u64))
}

/// Shoemake's uniform random rotation ("Uniform random rotations", Graphics Gems III, 1992)
/// from three uniform numbers in [0, 1): the unit quaternion [w, x, y, z].
pub fn shoemake(u1: f64, u2: f64, u3: f64) -> [f64; 4] {
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let (s2, c2) = (TAU * u2).sin_cos();
    let (s3, c3) = (TAU * u3).sin_cos();
    let q = [b * c3, a * s2, a * c2, b * s3];
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    q.map(|x| x / n)
}

/// The Monte Carlo draw of case seed `seed` laid onto `s`: attitude uniform on SO(3), rates
/// uniform in +-max_rate per axis. Its own ChaCha stream (3), apart from the sensor's (1) and
/// the wind's (2), so the draw does not correlate with the noise.
pub fn draw_case(mc: &MonteCarloSpec, seed: u64, s: &mut Scenario) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(3);
    if mc.attitude == AttitudeDraw::Uniform {
        s.initial.quaternion = Some(shoemake(rng.gen(), rng.gen(), rng.gen()));
    }
    if mc.max_rate > 0.0 {
        s.initial.rates = std::array::from_fn(|_| rng.gen_range(-mc.max_rate..=mc.max_rate));
    }
}

impl Sweep {
    /// The scenario of run `run` of cell `cell`: the cell's, its seed derived, the Monte Carlo
    /// case drawn.
    pub fn scenario(&self, cell: usize, run: usize) -> Scenario {
        let c = &self.cells[cell];
        let mut s = c.scenario;
        s.seed = derive_seed(self.seed, &c.name, run);
        if let Some(mc) = &self.monte_carlo {
            draw_case(mc, s.seed, &mut s);
        }
        s
    }

    /// Number of flights of the whole sweep.
    pub fn len(&self) -> usize {
        self.missions.len() * self.controllers.len() * self.cells.iter().map(|c| c.runs).sum::<usize>()
    }

    /// True when the sweep has no flight (never, for a loaded sweep).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every flight, in index order, for which `keep(index)` holds (a shard keeps its slice;
    /// the scenarios of the others are not drawn).
    pub fn flights(&self, keep: impl Fn(usize) -> bool) -> Vec<Flight> {
        let mut out = Vec::new();
        let mut index = 0;
        for mission in 0..self.missions.len() {
            for (cell, c) in self.cells.iter().enumerate() {
                for run in 0..c.runs {
                    let n = self.controllers.len();
                    if (index..index + n).any(&keep) {
                        let scenario = self.scenario(cell, run);
                        for controller in 0..n {
                            if keep(index + controller) {
                                let index = index + controller;
                                out.push(Flight { index, mission, cell, controller, run, scenario });
                            }
                        }
                    }
                    index += n;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shoemake_quaternions_are_unit_and_cover_so3_evenly() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 20_000;
        let (mut upper, mut cos_sum) = (0, 0.0);
        for _ in 0..n {
            let [w, x, y, z] = shoemake(rng.gen(), rng.gen(), rng.gen());
            assert!(((w * w + x * x + y * y + z * z) - 1.0).abs() < 1e-12);
            // Body z in the world: uniform on the sphere, so its world z is uniform in [-1, 1].
            let bz = 1.0 - 2.0 * (x * x + y * y);
            upper += usize::from(bz > 0.0);
            cos_sum += bz;
        }
        let frac = upper as f64 / n as f64;
        assert!((frac - 0.5).abs() < 0.02, "{frac}");
        assert!((cos_sum / n as f64).abs() < 0.02);
    }

    #[test]
    fn seeds_depend_on_the_cell_name_and_run_only() {
        assert_eq!(derive_seed(7, "mass +10%", 3), derive_seed(7, "mass +10%", 3));
        assert_ne!(derive_seed(7, "mass +10%", 3), derive_seed(7, "mass +10%", 4));
        assert_ne!(derive_seed(7, "mass +10%", 3), derive_seed(7, "mass +20%", 3));
        assert_ne!(derive_seed(7, "a", 0), derive_seed(8, "a", 0));
    }
}

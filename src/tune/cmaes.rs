//! CMA-ES, the (mu/mu_w, lambda) covariance matrix adaptation evolution strategy with the
//! default parameters of Hansen, "The CMA Evolution Strategy: A Tutorial" (arXiv 1604.00772,
//! Table 1 and Fig. 6, as in his `purecma.py`). Written here (no maintained Rust crate on this
//! machine's registry list fit; the reference test below checks it on known functions).
//!
//! Deterministic: generation g's samples come from a ChaCha8 stream keyed by (seed, g), so a
//! run resumed from its saved [`CmaState`] continues exactly as the uninterrupted one.
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// The strategy's whole state between generations (f64 kept as bit patterns in its JSON, so a
/// resumed run is bit for bit the uninterrupted one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaState {
    pub seed: u64,
    pub lambda: usize,
    pub generation: usize,
    mean: Vec<u64>,
    sigma: u64,
    cov: Vec<u64>,
    ps: Vec<u64>,
    pc: Vec<u64>,
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}
fn floats(v: &[u64]) -> Vec<f64> {
    v.iter().map(|&b| f64::from_bits(b)).collect()
}

/// The strategy.
#[derive(Debug, Clone)]
pub struct CmaEs {
    n: usize,
    seed: u64,
    lambda: usize,
    mu: usize,
    weights: Vec<f64>,
    mueff: f64,
    cc: f64,
    cs: f64,
    c1: f64,
    cmu: f64,
    damps: f64,
    chi_n: f64,
    pub generation: usize,
    pub mean: DVector<f64>,
    pub sigma: f64,
    cov: DMatrix<f64>,
    ps: DVector<f64>,
    pc: DVector<f64>,
}

impl CmaEs {
    /// A fresh strategy at `x0` with step `sigma0` and population `lambda` (0: the default
    /// 4 + floor(3 ln n)).
    pub fn new(x0: &[f64], sigma0: f64, lambda: usize, seed: u64) -> Self {
        let n = x0.len();
        let nf = n as f64;
        let lambda = if lambda == 0 { 4 + (3.0 * nf.ln()).floor() as usize } else { lambda.max(2) };
        let mu = lambda / 2;
        let raw: Vec<f64> = (0..mu).map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln()).collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        CmaEs {
            n,
            seed,
            lambda,
            mu,
            weights,
            mueff,
            cc,
            cs,
            c1,
            cmu,
            damps,
            chi_n,
            generation: 0,
            mean: DVector::from_column_slice(x0),
            sigma: sigma0,
            cov: DMatrix::identity(n, n),
            ps: DVector::zeros(n),
            pc: DVector::zeros(n),
        }
    }

    /// Population size.
    pub fn lambda(&self) -> usize {
        self.lambda
    }

    /// B and D of C = B D^2 B^T (eigenvalues floored at 1e-20).
    fn eigen(&self) -> (DMatrix<f64>, DVector<f64>) {
        let sym = (&self.cov + self.cov.transpose()) * 0.5;
        let e = sym.symmetric_eigen();
        (e.eigenvectors, e.eigenvalues.map(|v| v.max(1e-20).sqrt()))
    }

    /// This generation's `lambda` candidates, x = m + sigma B D z with z ~ N(0, I).
    pub fn ask(&self) -> Vec<DVector<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(self.generation as u64);
        let (b, d) = self.eigen();
        (0..self.lambda)
            .map(|_| {
                let z = DVector::from_fn(self.n, |_, _| StandardNormal.sample(&mut rng));
                &self.mean + (&b * d.component_mul(&z)) * self.sigma
            })
            .collect()
    }

    /// Updates the distribution from the candidates `xs` and their costs (lower is better;
    /// ties keep the sampling order).
    pub fn tell(&mut self, xs: &[DVector<f64>], costs: &[f64]) {
        let mut order: Vec<usize> = (0..xs.len()).collect();
        order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]).then(a.cmp(&b)));
        let old = self.mean.clone();
        let mut mean = DVector::zeros(self.n);
        for (w, &i) in self.weights.iter().zip(&order) {
            mean += &xs[i] * *w;
        }
        self.mean = mean;
        let y = (&self.mean - &old) / self.sigma;
        let (b, d) = self.eigen();
        let c_inv_sqrt = &b * DMatrix::from_diagonal(&d.map(|v| 1.0 / v)) * b.transpose();
        self.ps = &self.ps * (1.0 - self.cs) + (&c_inv_sqrt * &y) * (self.cs * (2.0 - self.cs) * self.mueff).sqrt();
        let g = (self.generation + 1) as f64;
        let nf = self.n as f64;
        let hsig_lhs = self.ps.norm() / (1.0 - (1.0 - self.cs).powf(2.0 * g)).sqrt() / self.chi_n;
        let hsig = if hsig_lhs < 1.4 + 2.0 / (nf + 1.0) { 1.0 } else { 0.0 };
        self.pc = &self.pc * (1.0 - self.cc) + &y * (hsig * (self.cc * (2.0 - self.cc) * self.mueff).sqrt());
        let mut rank_mu = DMatrix::zeros(self.n, self.n);
        for (w, &i) in self.weights.iter().zip(order.iter().take(self.mu)) {
            let yi = (&xs[i] - &old) / self.sigma;
            rank_mu += (&yi * yi.transpose()) * *w;
        }
        let c1a = self.c1 * (1.0 - (1.0 - hsig) * self.cc * (2.0 - self.cc));
        self.cov = &self.cov * (1.0 - c1a - self.cmu) + (&self.pc * self.pc.transpose()) * self.c1 + rank_mu * self.cmu;
        self.sigma *= ((self.cs / self.damps) * (self.ps.norm() / self.chi_n - 1.0)).min(1.0).exp();
        self.generation += 1;
    }

    /// The state to save.
    pub fn state(&self) -> CmaState {
        CmaState {
            seed: self.seed,
            lambda: self.lambda,
            generation: self.generation,
            mean: bits(self.mean.as_slice()),
            sigma: self.sigma.to_bits(),
            cov: bits(self.cov.as_slice()),
            ps: bits(self.ps.as_slice()),
            pc: bits(self.pc.as_slice()),
        }
    }

    /// A strategy continuing from `s` (dimension from its mean); `None` if it is inconsistent.
    pub fn resume(s: &CmaState) -> Option<Self> {
        let n = s.mean.len();
        if s.cov.len() != n * n || s.ps.len() != n || s.pc.len() != n || n == 0 {
            return None;
        }
        let mut c = CmaEs::new(&floats(&s.mean), f64::from_bits(s.sigma), s.lambda, s.seed);
        c.generation = s.generation;
        c.cov = DMatrix::from_column_slice(n, n, &floats(&s.cov));
        c.ps = DVector::from_vec(floats(&s.ps));
        c.pc = DVector::from_vec(floats(&s.pc));
        Some(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn minimise(f: impl Fn(&DVector<f64>) -> f64, x0: &[f64], gens: usize) -> (CmaEs, f64) {
        let mut es = CmaEs::new(x0, 0.5, 0, 7);
        let mut best = f64::INFINITY;
        for _ in 0..gens {
            let xs = es.ask();
            let c: Vec<f64> = xs.iter().map(&f).collect();
            best = c.iter().cloned().fold(best, f64::min);
            es.tell(&xs, &c);
        }
        (es, best)
    }

    /// Reference: Rosenbrock and an ellipsoid (condition 1e3) in 5-D reach 1e-10 (Hansen's
    /// purecma needs a few hundred generations for these). Seen to fail with the step-size
    /// adaptation removed (sigma held at 0.5): the ellipsoid stops at 2e-8.
    #[test]
    fn it_finds_the_minimum_of_the_rosenbrock_function_and_an_ellipsoid() {
        let rosen = |x: &DVector<f64>| {
            (0..x.len() - 1).map(|i| 100.0 * (x[i + 1] - x[i] * x[i]).powi(2) + (1.0 - x[i]).powi(2)).sum()
        };
        let (es, best) = minimise(rosen, &[-1.0, 0.5, 0.0, 1.5, -0.5], 800);
        assert!(best < 1e-10, "rosenbrock {best}");
        assert!((es.mean.add_scalar(-1.0)).norm() < 1e-4, "{}", es.mean);
        let ell = |x: &DVector<f64>| (0..x.len()).map(|i| 1e3f64.powf(i as f64 / 4.0) * x[i] * x[i]).sum();
        let (_, best) = minimise(ell, &[1.0; 5], 400);
        assert!(best < 1e-10, "ellipsoid {best}");
    }

    /// Saving and resuming mid-run changes nothing. Broken by reseeding from the wall clock.
    #[test]
    fn a_resumed_run_is_the_uninterrupted_run_bit_for_bit() {
        let f = |x: &DVector<f64>| x.norm_squared();
        let run = |stop: Option<usize>| {
            let mut es = CmaEs::new(&[1.0, 2.0, 3.0], 0.3, 6, 11);
            for g in 0..20 {
                if Some(g) == stop {
                    let text = serde_json::to_string(&es.state()).unwrap();
                    es = CmaEs::resume(&serde_json::from_str(&text).unwrap()).unwrap();
                }
                let xs = es.ask();
                let c: Vec<f64> = xs.iter().map(f).collect();
                es.tell(&xs, &c);
            }
            es.state()
        };
        assert_eq!(run(None), run(Some(9)));
    }
}

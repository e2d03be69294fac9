//! The Adam optimiser (Kingma & Ba) with bias correction; Table III's eps_Adam = 1e-5.

use crate::policy::float::Float;

/// Adam state for one parameter vector.
#[derive(Clone, Debug)]
pub struct Adam<F: Float> {
    /// First-moment estimate.
    pub m: Vec<F>,
    /// Second-moment estimate.
    pub v: Vec<F>,
    /// Number of steps taken.
    pub t: u64,
    /// beta1 (0.9).
    pub beta1: f64,
    /// beta2 (0.999).
    pub beta2: f64,
    /// eps (Table III: 1e-5).
    pub eps: f64,
}

impl<F: Float> Adam<F> {
    /// Fresh state for `n` parameters.
    pub fn new(n: usize, eps: f64) -> Self {
        Self { m: vec![F::ZERO; n], v: vec![F::ZERO; n], t: 0, beta1: 0.9, beta2: 0.999, eps }
    }

    /// One step `p -= lr * mhat / (sqrt(vhat) + eps)`.
    pub fn step(&mut self, p: &mut [F], g: &[F], lr: f64) {
        self.t += 1;
        let b1 = F::from_f64(self.beta1);
        let b2 = F::from_f64(self.beta2);
        let c1 = F::from_f64(1.0 - self.beta1);
        let c2 = F::from_f64(1.0 - self.beta2);
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2 = 1.0 - self.beta2.powi(self.t as i32);
        // p -= lr/bc1 * m / (sqrt(v)/sqrt(bc2) + eps)
        let step = F::from_f64(lr / bc1);
        let inv_sbc2 = F::from_f64(1.0 / bc2.sqrt());
        let eps = F::from_f64(self.eps);
        for i in 0..p.len() {
            let gi = g[i];
            let m = b1 * self.m[i] + c1 * gi;
            let v = b2 * self.v[i] + c2 * gi * gi;
            self.m[i] = m;
            self.v[i] = v;
            p[i] -= step * m / (v.sqrt() * inv_sbc2 + eps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_each_parameter_by_about_lr_against_its_gradient() {
        let mut a = Adam::<f64>::new(2, 1e-8);
        let mut p = [1.0, -1.0];
        a.step(&mut p, &[3.0, -0.5], 0.1);
        assert!((p[0] - 0.9).abs() < 1e-6 && (p[1] + 0.9).abs() < 1e-6);
    }
}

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

    /// Three steps against values worked out by hand (step 1 alone cannot tell: bias correction
    /// makes its step lr * sign(g) whatever the betas). Parameter 0, gradients 1, -2, 0.5,
    /// lr 0.1, eps 1e-8:
    /// - t = 1: m = 0.1, v = 0.001, mhat = 1, vhat = 1, p = 1 - 0.1 / (1 + 1e-8) = 0.900000001.
    /// - t = 2: m = 0.9 * 0.1 + 0.1 * (-2) = -0.11, v = 0.999 * 0.001 + 0.001 * 4 = 0.004999,
    ///   mhat = -0.11 / 0.19 = -0.578947, vhat = 0.004999 / 0.001999 = 2.500750,
    ///   p = 0.900000001 + 0.1 * 0.578947 / (1.581376 + 1e-8) = 0.936610353.
    /// - t = 3: m = 0.9 * (-0.11) + 0.1 * 0.5 = -0.049, v = 0.999 * 0.004999 + 0.001 * 0.25
    ///   = 0.005244001, mhat = -0.049 / 0.271 = -0.180812, vhat = 0.005244001 / 0.002997001
    ///   = 1.749749, p = 0.936610353 + 0.1 * 0.180812 / 1.322781 = 0.950279420.
    #[test]
    fn three_steps_match_the_hand_computed_adam_with_beta1_0_9_and_beta2_0_999() {
        let mut a = Adam::<f64>::new(2, 1e-8);
        let mut p = [1.0, -1.0];
        let grads = [[1.0, -0.5], [-2.0, 0.25], [0.5, 3.0]];
        let want = [
            [0.900000001, -0.900000002],
            [0.9366103534720749, -0.8733662987078463],
            [0.9502794196738216, -0.9324004368027249],
        ];
        for (t, (g, w)) in grads.iter().zip(&want).enumerate() {
            a.step(&mut p, g, 0.1);
            for i in 0..2 {
                assert!((p[i] - w[i]).abs() < 1e-12, "step {}: p[{i}] = {} want {}", t + 1, p[i], w[i]);
            }
        }
        assert_eq!(a.t, 3);
        assert!((a.m[0] + 0.049).abs() < 1e-15 && (a.v[0] - 0.005244001).abs() < 1e-15, "{:?} {:?}", a.m, a.v);
    }

    /// Textbook Adam (Kingma & Ba, Algorithm 1) over many steps, with gradients that change sign
    /// and scale, and the learning rate changing between steps as the PPO schedule does.
    #[test]
    fn many_steps_match_textbook_adam_in_f64_and_in_f32() {
        let n = 5;
        let grad =
            |t: usize, i: usize| ((t * 7 + i * 3) as f64 * 0.37).sin() * (1.0 + i as f64) * 10f64.powi(i as i32 - 2);
        let lr = |t: usize| 3e-3 * (1.0 - t as f64 / 400.0);
        let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-5);
        let mut p_ref: Vec<f64> = (0..n).map(|i| i as f64 - 2.0).collect();
        let (mut m, mut v) = (vec![0.0; n], vec![0.0; n]);
        let mut a64 = Adam::<f64>::new(n, eps);
        let mut a32 = Adam::<f32>::new(n, eps);
        let mut p64 = p_ref.clone();
        let mut p32: Vec<f32> = p_ref.iter().map(|&x| x as f32).collect();
        for t in 1..=200 {
            let g: Vec<f64> = (0..n).map(|i| grad(t, i)).collect();
            for i in 0..n {
                m[i] = b1 * m[i] + (1.0 - b1) * g[i];
                v[i] = b2 * v[i] + (1.0 - b2) * g[i] * g[i];
                let mhat = m[i] / (1.0 - b1.powi(t as i32));
                let vhat = v[i] / (1.0 - b2.powi(t as i32));
                p_ref[i] -= lr(t) * mhat / (vhat.sqrt() + eps);
            }
            a64.step(&mut p64, &g, lr(t));
            let g32: Vec<f32> = g.iter().map(|&x| x as f32).collect();
            a32.step(&mut p32, &g32, lr(t));
            for i in 0..n {
                assert!((p64[i] - p_ref[i]).abs() < 1e-12, "f64 step {t} p[{i}]: {} vs {}", p64[i], p_ref[i]);
                assert!((p32[i] as f64 - p_ref[i]).abs() < 1e-5, "f32 step {t} p[{i}]: {} vs {}", p32[i], p_ref[i]);
            }
        }
    }
}

//! A 12 -> 64 -> 64 -> O multilayer perceptron with tanh hidden layers (the paper's Section III-B),
//! its input zero-padded to [`IN`] = the widest observation variant (20): a variant with `d`
//! inputs holds zero weights in columns `d..IN`, so the padding never changes an output.
//!
//! The parameters live in one flat vector (so Adam and gradient clipping see one slice), in the
//! order `l1.weight [64,IN]`, `l1.bias [64]`, `l2.weight [64,64]`, `l2.bias [64]`,
//! `head.weight [O,64]`, `head.bias [O]`, every weight row-major `[out, in]` as in PyTorch.
//! Batched forward and backward passes use a preallocated [`Workspace`], so the training loop
//! does not allocate.

use super::float::Float;
use rand::Rng;
use rand_distr::StandardNormal;

/// Input width: the widest policy input (`ObsVariant::Rotors20`); eq. 6 is its first 12.
pub const IN: usize = ccdrl_sitl::observation::OBS_MAX;
/// Hidden width of both hidden layers (Section III-B).
pub const HIDDEN: usize = 64;

/// Named parameter blocks of a network: (name suffix, shape).
pub fn layout(out: usize) -> [(&'static str, [usize; 2]); 6] {
    [
        ("l1.weight", [HIDDEN, IN]),
        ("l1.bias", [HIDDEN, 1]),
        ("l2.weight", [HIDDEN, HIDDEN]),
        ("l2.bias", [HIDDEN, 1]),
        ("head.weight", [out, HIDDEN]),
        ("head.bias", [out, 1]),
    ]
}

/// Number of parameters of a network with `out` outputs.
pub const fn n_params(out: usize) -> usize {
    HIDDEN * IN + HIDDEN + HIDDEN * HIDDEN + HIDDEN + out * HIDDEN + out
}

const W1: usize = 0;
const B1: usize = W1 + HIDDEN * IN;
const W2: usize = B1 + HIDDEN;
const B2: usize = W2 + HIDDEN * HIDDEN;
const W3: usize = B2 + HIDDEN;

/// A multilayer perceptron 12 -> 64 -> 64 -> `out`, tanh hidden, linear head.
#[derive(Clone, Debug)]
pub struct Mlp<F: Float> {
    /// Output width (8 for the actor, 1 for the critic).
    pub out: usize,
    /// All parameters, in the order documented at the top of this file.
    pub params: Vec<F>,
}

/// Activations and scratch for batched passes of up to `cap` rows.
#[derive(Clone, Debug)]
pub struct Workspace<F: Float> {
    cap: usize,
    /// Hidden layer 1 after tanh, `[cap, 64]`.
    pub h1: Vec<F>,
    /// Hidden layer 2 after tanh, `[cap, 64]`.
    pub h2: Vec<F>,
    /// Head output (pre-activation), `[cap, out]`.
    pub out: Vec<F>,
    d1: Vec<F>,
    d2: Vec<F>,
}

impl<F: Float> Workspace<F> {
    /// Scratch for batches of up to `cap` rows of a network with `out` outputs.
    pub fn new(cap: usize, out: usize) -> Self {
        Self {
            cap,
            h1: vec![F::ZERO; cap * HIDDEN],
            h2: vec![F::ZERO; cap * HIDDEN],
            out: vec![F::ZERO; cap * out],
            d1: vec![F::ZERO; cap * HIDDEN],
            d2: vec![F::ZERO; cap * HIDDEN],
        }
    }
}

/// A random orthogonal `rows x cols` matrix times `gain` (as `torch.nn.init.orthogonal_`).
pub fn orthogonal<R: Rng>(rng: &mut R, rows: usize, cols: usize, gain: f64) -> Vec<f64> {
    let (r, c) = if rows >= cols { (rows, cols) } else { (cols, rows) };
    let g = nalgebra::DMatrix::<f64>::from_fn(r, c, |_, _| rng.sample(StandardNormal));
    let qr = g.qr();
    let mut q = qr.q();
    let rr = qr.r();
    for j in 0..c {
        if rr[(j, j)] < 0.0 {
            q.column_mut(j).neg_mut();
        }
    }
    let mut w = vec![0.0; rows * cols];
    for i in 0..rows {
        for j in 0..cols {
            let v = if rows >= cols { q[(i, j)] } else { q[(j, i)] };
            w[i * cols + j] = gain * v;
        }
    }
    w
}

/// A row-major `[rows, from]` matrix widened to `[rows, to]` with zero columns (or cut to its
/// first `to` columns when `to < from`).
pub fn pad_columns<T: Copy + Default>(w: &[T], from: usize, to: usize) -> Vec<T> {
    w.chunks_exact(from.max(1))
        .flat_map(|row| (0..to).map(move |j| if j < from { row[j] } else { T::default() }))
        .collect()
}

impl<F: Float> Mlp<F> {
    /// Orthogonal initialisation for the paper's 12 inputs (see [`Mlp::orthogonal_in`]).
    pub fn orthogonal<R: Rng>(rng: &mut R, out: usize, hidden_gain: f64, head_gain: f64) -> Self {
        Self::orthogonal_in(rng, out, ccdrl_sitl::observation::OBS_DIM, hidden_gain, head_gain)
    }

    /// Orthogonal initialisation of a network with `dim` inputs (the rest of `IN` zero): hidden
    /// gain `hidden_gain`, head gain `head_gain`, zero biases. The first layer is drawn as a
    /// `[64, dim]` matrix, so a variant's networks do not depend on the padding.
    pub fn orthogonal_in<R: Rng>(rng: &mut R, out: usize, dim: usize, hidden_gain: f64, head_gain: f64) -> Self {
        let mut params = Vec::with_capacity(n_params(out));
        let mut push = |w: Vec<f64>| params.extend(w.into_iter().map(F::from_f64));
        push(pad_columns(&orthogonal(rng, HIDDEN, dim, hidden_gain), dim, IN));
        push(vec![0.0; HIDDEN]);
        push(orthogonal(rng, HIDDEN, HIDDEN, hidden_gain));
        push(vec![0.0; HIDDEN]);
        push(orthogonal(rng, out, HIDDEN, head_gain));
        push(vec![0.0; out]);
        Self { out, params }
    }

    /// A network from a flat parameter vector.
    pub fn from_params(out: usize, params: Vec<F>) -> Option<Self> {
        (params.len() == n_params(out)).then_some(Self { out, params })
    }

    /// The head bias, `out` values.
    pub fn head_bias_mut(&mut self) -> &mut [F] {
        let o = W3 + self.out * HIDDEN;
        &mut self.params[o..o + self.out]
    }

    /// Converts the parameters to another float type.
    pub fn cast<G: Float>(&self) -> Mlp<G> {
        Mlp { out: self.out, params: self.params.iter().map(|p| G::from_f64(p.to_f64())).collect() }
    }

    /// Forward pass of `b` rows of `x` (`[b, 12]` row-major); the head output is in `ws.out`.
    pub fn forward(&self, x: &[F], b: usize, ws: &mut Workspace<F>) {
        assert!(b <= ws.cap && x.len() >= b * IN);
        let p = &self.params;
        let o = self.out;
        dense(x, b, IN, &p[W1..B1], &p[B1..W2], HIDDEN, &mut ws.h1);
        for h in &mut ws.h1[..b * HIDDEN] {
            *h = h.tanh_fast();
        }
        dense(&ws.h1, b, HIDDEN, &p[W2..B2], &p[B2..W3], HIDDEN, &mut ws.h2);
        for h in &mut ws.h2[..b * HIDDEN] {
            *h = h.tanh_fast();
        }
        let b3 = W3 + o * HIDDEN;
        dense(&ws.h2, b, HIDDEN, &p[W3..b3], &p[b3..b3 + o], o, &mut ws.out);
    }

    /// Backward pass after [`Mlp::forward`] on the same `x`: `dout` is dLoss/d(head output)
    /// (`[b, out]`); the parameter gradient is written (not added) into `grad`.
    pub fn backward(&self, x: &[F], b: usize, ws: &mut Workspace<F>, dout: &[F], grad: &mut [F]) {
        assert!(b <= ws.cap && grad.len() == self.params.len() && dout.len() >= b * self.out);
        let p = &self.params;
        let o = self.out;
        let b3 = W3 + o * HIDDEN;
        let (g1, rest) = grad.split_at_mut(W2);
        let (g2, g3) = rest.split_at_mut(W3 - W2);
        // Head.
        dense_grad(dout, &ws.h2, b, HIDDEN, o, g3);
        // dH2 = dout W3, then through tanh; dH1 = dH2 W2, through tanh.
        dense_back_tanh(dout, b, o, &p[W3..b3], &ws.h2, &mut ws.d2);
        dense_grad(&ws.d2, &ws.h1, b, HIDDEN, HIDDEN, g2);
        dense_back_tanh(&ws.d2, b, HIDDEN, &p[W2..B2], &ws.h1, &mut ws.d1);
        dense_grad(&ws.d1, x, b, IN, HIDDEN, g1);
    }
}

/// `y[b, out] = x[b, inp] W^T + bias`.
fn dense<F: Float>(x: &[F], b: usize, inp: usize, w: &[F], bias: &[F], out: usize, y: &mut [F]) {
    for row in y[..b * out].chunks_exact_mut(out) {
        row.copy_from_slice(bias);
    }
    unsafe {
        (F::GEMM)(
            b,
            inp,
            out,
            F::ONE,
            x.as_ptr(),
            inp as isize,
            1,
            w.as_ptr(),
            1,
            inp as isize,
            F::ONE,
            y.as_mut_ptr(),
            out as isize,
            1,
        );
    }
}

/// The gradient at a tanh layer's input from the gradient `dy[b, out]` of the dense layer that
/// follows it (`W` row-major `[out, HIDDEN]`, `h` the tanh layer's output `[b, HIDDEN]`):
/// `dx = (dy W) * (1 - h^2)`.
fn dense_back_tanh<F: Float>(dy: &[F], b: usize, out: usize, w: &[F], h: &[F], dx: &mut [F]) {
    assert!(dy.len() >= b * out && w.len() >= out * HIDDEN && h.len() >= b * HIDDEN && dx.len() >= b * HIDDEN);
    unsafe {
        (F::GEMM)(
            b,
            out,
            HIDDEN,
            F::ONE,
            dy.as_ptr(),
            out as isize,
            1,
            w.as_ptr(),
            HIDDEN as isize,
            1,
            F::ZERO,
            dx.as_mut_ptr(),
            HIDDEN as isize,
            1,
        );
    }
    for (d, h) in dx[..b * HIDDEN].iter_mut().zip(&h[..b * HIDDEN]) {
        *d *= F::ONE - *h * *h;
    }
}

/// Gradient of a dense layer: `g = [dW (out x inp) | db (out)]` from `dy[b, out]` and `x[b, inp]`.
fn dense_grad<F: Float>(dy: &[F], x: &[F], b: usize, inp: usize, out: usize, g: &mut [F]) {
    let (gw, gb) = g.split_at_mut(out * inp);
    unsafe {
        (F::GEMM)(
            out,
            b,
            inp,
            F::ONE,
            dy.as_ptr(),
            1,
            out as isize,
            x.as_ptr(),
            inp as isize,
            1,
            F::ZERO,
            gw.as_mut_ptr(),
            inp as isize,
            1,
        );
    }
    let gb = &mut gb[..out];
    gb.fill(F::ZERO);
    for row in dy[..b * out].chunks_exact(out) {
        for (g, d) in gb.iter_mut().zip(row) {
            *g += *d;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn orthogonal_rows_are_orthonormal_times_gain() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let w = orthogonal(&mut rng, 8, 64, 2.0);
        for i in 0..8 {
            for j in 0..8 {
                let d: f64 = (0..64).map(|k| w[i * 64 + k] * w[j * 64 + k]).sum();
                let want = if i == j { 4.0 } else { 0.0 };
                assert!((d - want).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn batched_forward_equals_row_by_row_forward() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let net = Mlp::<f64>::orthogonal(&mut rng, 8, 2f64.sqrt(), 1.0);
        let x: Vec<f64> = (0..5 * IN).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut ws = Workspace::new(5, 8);
        net.forward(&x, 5, &mut ws);
        let all = ws.out.clone();
        let mut ws1 = Workspace::new(1, 8);
        for r in 0..5 {
            net.forward(&x[r * IN..(r + 1) * IN], 1, &mut ws1);
            for k in 0..8 {
                assert!((ws1.out[k] - all[r * 8 + k]).abs() < 1e-12);
            }
        }
    }
}

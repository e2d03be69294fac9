#![allow(clippy::needless_range_loop)] // index loops mirror the math of the finite differences
//! The analytic gradient of the full PPO loss (eq. 23 clipped surrogate with entropy bonus, plus
//! the eq. 21 critic MSE) w.r.t. every actor and critic parameter matches central finite
//! differences, in f64.
use ccdrl::policy::batched_mlp::{Mlp, Workspace, IN};
use ccdrl::policy::beta;
use ccdrl::ppo::loss::{actor_loss_grad, critic_loss_grad, ACT, HEAD};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Batch {
    x: Vec<f64>,
    logs: Vec<[(f64, f64); ACT]>,
    logp_old: Vec<f64>,
    adv: Vec<f64>,
    targets: Vec<f64>,
}

const B: usize = 24;
const CLIP: f64 = 0.2;
const ENT: f64 = 0.01;

fn losses(actor: &Mlp<f64>, critic: &Mlp<f64>, d: &Batch) -> (f64, Vec<f64>, Vec<f64>) {
    let mut wa = Workspace::new(B, HEAD);
    let mut wc = Workspace::new(B, 1);
    let mut dz = vec![0.0; B * HEAD];
    let mut dv = vec![0.0; B];
    actor.forward(&d.x, B, &mut wa);
    let st = actor_loss_grad(&wa.out, &d.logs, &d.logp_old, &d.adv, CLIP, ENT, &mut dz);
    critic.forward(&d.x, B, &mut wc);
    let vl = critic_loss_grad(&wc.out, &d.targets, &mut dv);
    let mut ga = vec![0.0; actor.params.len()];
    let mut gc = vec![0.0; critic.params.len()];
    actor.backward(&d.x, B, &mut wa, &dz, &mut ga);
    critic.backward(&d.x, B, &mut wc, &dv, &mut gc);
    (st.loss + vl, ga, gc)
}

#[test]
fn full_ppo_loss_gradient_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let actor = Mlp::<f64>::orthogonal(&mut rng, HEAD, 2f64.sqrt(), 1.0);
    let critic = Mlp::<f64>::orthogonal(&mut rng, 1, 2f64.sqrt(), 1.0);
    let x: Vec<f64> = (0..B * IN).map(|_| rng.gen_range(-2.0..2.0)).collect();
    // Old log-probs: the current policy's, shifted so that some ratios fall outside [0.8, 1.2]
    // (clipped branch, zero gradient) and some inside.
    let mut wa = Workspace::new(B, HEAD);
    actor.forward(&x, B, &mut wa);
    let mut logs = vec![[(0.0, 0.0); ACT]; B];
    let mut logp_old = vec![0.0; B];
    for i in 0..B {
        let mut lp = 0.0;
        for r in 0..ACT {
            let (a, _) = beta::param_from_raw(wa.out[i * HEAD + r]);
            let (b, _) = beta::param_from_raw(wa.out[i * HEAD + ACT + r]);
            let s = beta::sample(&mut rng, a, b);
            logs[i][r] = beta::log_pair(s);
            lp += beta::log_prob(s, a, b);
        }
        logp_old[i] = lp + [0.0, 0.05, -0.05, 0.5, -0.5, 0.1][i % 6];
    }
    let adv: Vec<f64> = (0..B).map(|i| if i % 2 == 0 { 1.3 } else { -0.7 } * (1.0 + i as f64 / B as f64)).collect();
    let targets: Vec<f64> = (0..B).map(|_| rng.gen_range(-3.0..3.0)).collect();
    let d = Batch { x, logs, logp_old, adv, targets };
    let (_, ga, gc) = losses(&actor, &critic, &d);
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for (net, g, is_actor) in [(&actor, &ga, true), (&critic, &gc, false)] {
        for k in 0..net.params.len() {
            let mut plus = net.clone();
            plus.params[k] += h;
            let mut minus = net.clone();
            minus.params[k] -= h;
            let (lp, lm) = if is_actor {
                (losses(&plus, &critic, &d).0, losses(&minus, &critic, &d).0)
            } else {
                (losses(&actor, &plus, &d).0, losses(&actor, &minus, &d).0)
            };
            let fd = (lp - lm) / (2.0 * h);
            let err = (fd - g[k]).abs() / (1e-6 + fd.abs().max(g[k].abs()));
            // Absolute floor for tiny gradients where both are at rounding level.
            if (fd - g[k]).abs() > 1e-8 {
                worst = worst.max(err);
            }
            checked += 1;
        }
    }
    assert_eq!(checked, actor.params.len() + critic.params.len());
    assert!(worst < 1e-4, "worst relative gradient error {worst}");
}

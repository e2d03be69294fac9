//! PPO learns: on the synthetic point-mass task (`ccdrl::ppo::toy`), a short training run raises
//! the deterministic return from fixed starts well above the untrained policy's.
use ccdrl::policy::actor_net::PolicyNet;
use ccdrl::ppo::config::PpoConfig;
use ccdrl::ppo::toy::{ToyEnv, HOVER};
use ccdrl::ppo::trainer::Trainer;

fn eval(net: &PolicyNet) -> f64 {
    let starts = [[0.8, -0.5, 0.3], [-0.9, 0.2, -0.6], [0.1, 0.9, 0.9]];
    starts.iter().map(|s| ToyEnv::episode(*s, |o| net.mean_action(o))).sum::<f64>() / 3.0
}

#[test]
fn short_training_on_the_point_mass_task_improves_the_deterministic_return() {
    let cfg = PpoConfig { steps: 400_000, ..PpoConfig::default() };
    let env = ToyEnv::new(cfg.n_envs, 7);
    let mut tr = Trainer::new(cfg.clone(), env, 11, [HOVER; 4]);
    let before = eval(&PolicyNet::new(&tr.ac.actor, tr.obs_norm()));
    let t0 = std::time::Instant::now();
    while tr.steps_done < 300_000 {
        let st = tr.update();
        if (st.steps / 2048) % 20 == 0 {
            eprintln!(
                "steps {} ret {:?} ent {:.3} kl {:.4} clip {:.3} vl {:.4} eval {:.1}",
                st.steps,
                st.mean_return,
                st.actor.entropy,
                st.actor.approx_kl,
                st.actor.clip_frac,
                st.value_loss,
                eval(&PolicyNet::new(&tr.ac.actor, tr.obs_norm()))
            );
        }
    }
    let after = eval(&PolicyNet::new(&tr.ac.actor, tr.obs_norm()));
    eprintln!("before {before:.1} after {after:.1} in {:.1}s", t0.elapsed().as_secs_f64());
    assert!(after > before + 20.0, "before {before}, after {after}");
}

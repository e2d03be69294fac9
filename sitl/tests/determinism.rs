//! Determinism: two runs with the same seed are identical bit for bit, and the batched
//! environment gives the same result whatever the rayon thread count.
use ccdrl_sitl::batch::{BatchEnv, BatchStep};
use ccdrl_sitl::env::{Env, EnvConfig, StartDist};
use ccdrl_sitl::VehicleParams;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn cfg() -> EnvConfig {
    EnvConfig { start: StartDist::default_random(), ..EnvConfig::for_mode(VehicleParams::paper(), 11) }
}

fn single_run(seed: u64) -> Vec<u64> {
    let mut env = Env::new(cfg(), seed);
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let mut bits = vec![];
    for _ in 0..3 {
        env.reset().iter().for_each(|x| bits.push(x.to_bits()));
        for _ in 0..60 {
            let a: [f64; 4] = std::array::from_fn(|_| rng.gen_range(0.3..0.45));
            let s = env.step(&a);
            bits.extend(s.obs.iter().map(|x| x.to_bits()));
            bits.push(s.reward.to_bits());
            if s.done.is_done() {
                break;
            }
        }
    }
    bits
}

#[test]
fn two_runs_with_the_same_seed_are_identical_bit_for_bit() {
    assert_eq!(single_run(7), single_run(7));
    assert_ne!(single_run(7), single_run(8));
}

fn batch_run(threads: usize) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let n = 16;
        let mut b = BatchEnv::new(cfg(), n, 5);
        let mut obs = vec![[0.0; ccdrl_sitl::observation::OBS_MAX]; n];
        b.reset_all(&mut obs);
        let mut out = vec![BatchStep::default(); n];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut bits: Vec<u64> = obs.iter().flatten().map(|x| x.to_bits()).collect();
        for _ in 0..250 {
            let acts: Vec<[f64; 4]> = (0..n).map(|_| std::array::from_fn(|_| rng.gen_range(0.3..0.45))).collect();
            b.step_all(&acts, &mut out);
            for o in &out {
                bits.extend(o.obs.iter().map(|x| x.to_bits()));
                bits.push(o.reward.to_bits());
                bits.push(o.episode_return.unwrap_or(0.0).to_bits());
            }
        }
        bits
    })
}

#[test]
fn the_batch_gives_the_same_bits_on_one_thread_and_on_four() {
    assert_eq!(batch_run(1), batch_run(4));
}

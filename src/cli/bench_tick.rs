//! `ccdrl bench tick` and `ccdrl bench train` (see [`super::bench`]).
use crate::policy::blend::CcDrl;
use crate::ppo::config::PpoConfig;
use crate::ppo::trainer::Trainer;
use crate::stats::quantile;
use crate::weights::BlendMethod;
use anyhow::Result;
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::trajectory::Reference;
use ccdrl_sitl::{hover_speeds, State, VehicleParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// Times one cc-DRL tick (weights of new arm lengths, every nonzero-weight policy, blend) for
/// each blend method. Every tick gets fresh arm lengths, so the weights are always re-solved
/// (the worst case; in flight Algorithm 3 reuses them while the arms are still).
pub fn run(policies: &Path, p: &VehicleParams, n: usize) -> Result<()> {
    anyhow::ensure!(n > 0, "--n must be at least 1");
    let p = *p;
    let reference = Reference::figure8();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let inputs: Vec<(Measurement, f64)> = (0..n)
        .map(|k| {
            let t = (k % 200) as f64 * 0.1;
            let mut s = State::at_rest(reference.sample(t).p);
            for i in 0..3 {
                s.p[i] += rng.gen_range(-0.05..0.05);
                s.v[i] += rng.gen_range(-0.1..0.1);
            }
            let arms = std::array::from_fn(|_| rng.gen_range(p.l_min..p.l_max));
            (Measurement { t, state: s, arms, rotors: [0.0; 4], ages: Default::default() }, t)
        })
        .collect();
    println!("cc-DRL controller tick, {n} ticks with fresh random arm lengths each (weights re-solved every tick)");
    println!("{:<12} {:>12} {:>12} {:>12} {:>14}", "blend", "median (us)", "p99 (us)", "max (us)", "modes/tick");
    for m in BlendMethod::ALL {
        let mut c = CcDrl::load(policies, &p, m)?;
        // Warm-up outside the timings: builds the max-norm lookup table once per process.
        let _ = c.update(&inputs[0].0, &reference.sample(0.0));
        let mut times = Vec::with_capacity(n);
        let mut evals = 0usize;
        for (meas, t) in &inputs {
            let r = reference.sample(*t);
            let s = Instant::now();
            let u = c.update(black_box(meas), &r);
            times.push(s.elapsed().as_secs_f64() * 1e6);
            black_box(u);
            evals += crate::weights::nonzero_count(c.weights());
        }
        times.sort_by(f64::total_cmp);
        let (med, p99, max) = (quantile(&times, 0.5), quantile(&times, 0.99), quantile(&times, 1.0));
        println!("{:<12} {med:>12.2} {p99:>12.2} {max:>12.1} {:>14.2}", m.name(), evals as f64 / n as f64);
    }
    // The service's controller: the default blend inside the latency / motor-lag compensation,
    // fed rotor speeds that echo the command one tick late (d = 0: the estimator only) or two
    // ticks late (d = 1: the one-step prediction of the late state runs every tick).
    for d in [0usize, 1] {
        let inner = CcDrl::load(policies, &p, crate::catalog::DEFAULT_BLEND)?;
        let mut c = ccdrl_sitl::compensate::Compensated::new(inner, p);
        let mut sent = vec![hover_speeds(&p, &inputs[0].0.arms); d + 1];
        let mut times = Vec::with_capacity(n);
        for (meas, t) in &inputs {
            let r = reference.sample(*t);
            let m = Measurement { rotors: sent[sent.len() - 1 - d], ..*meas };
            let s = Instant::now();
            let u = c.update(black_box(&m), &r);
            times.push(s.elapsed().as_secs_f64() * 1e6);
            sent.push(black_box(u));
        }
        anyhow::ensure!(c.latency_estimate() == d, "the bench's latency was not found");
        times.sort_by(f64::total_cmp);
        let (med, p99, max) = (quantile(&times, 0.5), quantile(&times, 0.99), quantile(&times, 1.0));
        println!(
            "{:<12} {med:>12.2} {p99:>12.2} {max:>12.1}   compensated, delay {d}",
            crate::catalog::DEFAULT_BLEND.name()
        );
    }
    classical(&p, &inputs, &reference)
}

/// Times the classical controllers' tick on the same inputs: `pid`, `cascade`, `geometric` (each
/// hand-placed and with the shipped tuned gains, `catalog::TUNED`, when found) and their `:noff`,
/// each bare.
fn classical(p: &VehicleParams, inputs: &[(Measurement, f64)], reference: &Reference) -> Result<()> {
    let opts = crate::catalog::ControllerOpts { compensation: false, ..Default::default() };
    let (tuned, geo) = (crate::catalog::TUNED[0], crate::catalog::TUNED[2]);
    for name in ["pid", "cascade", "cascade:noff", tuned, "geometric", "geometric:noff", geo] {
        // The tuned gains files are relative to the repository root: timed when they are there.
        if name.split_once('@').is_some_and(|(_, f)| !Path::new(f).exists()) {
            println!("{name}: not found from this directory, not timed");
            continue;
        }
        let mut c = crate::catalog::build(name, p, &opts)?;
        let mut times = Vec::with_capacity(inputs.len());
        for (meas, t) in inputs {
            let r = reference.sample(*t);
            let s = Instant::now();
            let u = c.update(black_box(meas), &r);
            times.push(s.elapsed().as_secs_f64() * 1e6);
            black_box(u);
        }
        times.sort_by(f64::total_cmp);
        let (med, p99, max) = (quantile(&times, 0.5), quantile(&times, 0.99), quantile(&times, 1.0));
        println!("{name:<12} {med:>12.2} {p99:>12.2} {max:>12.1}   classical");
    }
    Ok(())
}

/// End-to-end PPO throughput with the PPO config `config` (the shipped one has Table III sizes:
/// 2048 steps per update, K = 10 epochs, minibatch 256): `updates` updates of mode 1 of vehicle
/// `p` from scratch on the rayon pool.
pub fn train(config: &Path, p: &VehicleParams, updates: usize) -> Result<()> {
    use anyhow::Context;
    anyhow::ensure!(updates > 0, "--n must be at least 1");
    let cfg = PpoConfig::load(config).with_context(|| format!("loading PPO config {} (--config)", config.display()))?;
    let p = *p;
    // The environments `ccdrl train` builds for this config (variant, companion, randomised world).
    let (env_cfg, venv) = crate::ppo::run::training_env(&cfg, &p, 1, 1);
    let hover = hover_speeds(&p, &env_cfg.arms).map(|x| x / p.n_max);
    let mut tr = Trainer::new(cfg.clone(), venv, 1, hover);
    tr.update(); // warm-up
    let s0 = tr.steps_done;
    let t0 = Instant::now();
    for _ in 0..updates {
        tr.update();
    }
    let dt = t0.elapsed().as_secs_f64();
    let steps = (tr.steps_done - s0) as f64;
    println!(
        "PPO end to end: {steps:.0} env steps in {dt:.2} s = {:.0} env steps/s on {} threads ({} envs x {} steps per update, K = {}, minibatch {})",
        steps / dt,
        rayon::current_num_threads(),
        cfg.n_envs,
        cfg.n_steps,
        cfg.epochs,
        cfg.minibatch
    );
    Ok(())
}

//! `ccdrl train --all` without a plan file: the 16 modes on `--jobs` workers, scratch modes
//! first, each other mode warm-started from its best trained neighbour (Hamming distance 1) as
//! soon as one is trained (`config/ppo.toml` `[warm_start]`).
use super::{bar, report, Args};
use crate::policy::file::PolicyFile;
use crate::ppo::config::PpoConfig;
use crate::ppo::plan::hamming;
use crate::ppo::run::{train_mode, Init, ModeJob, ModeResult};
use crate::sitl::VehicleParams;
use anyhow::bail;
use indicatif::MultiProgress;
use std::path::Path;
use std::sync::{Condvar, Mutex};

/// The `--all` run's fixed inputs, shared by the workers.
struct AllRun<'a> {
    a: &'a Args,
    cfg: &'a PpoConfig,
    params: VehicleParams,
    rev: &'a str,
    modes: &'a [usize],
}

/// The modes still to train, the results so far and how many are training.
struct Queue {
    pending: Vec<usize>,
    done: Vec<ModeResult>,
    running: usize,
    failed: Option<String>,
}

/// What a worker does next.
enum Next {
    /// Train this mode from this start.
    Train(usize, Init),
    /// Nothing can start until a running mode ends.
    Wait,
    /// All done, or another worker failed: clear the bar and end.
    Stop,
    /// This worker set `failed`: wake the others and end.
    Fail,
}

impl Queue {
    /// Takes the first pending mode that can start now (a scratch mode, or one with a trained
    /// neighbour in this run or on disk) with its start.
    fn next(&mut self, r: &AllRun) -> Next {
        let (a, cfg) = (r.a, r.cfg);
        let warm = cfg.warm_start.enabled;
        if self.failed.is_some() || self.pending.is_empty() {
            return Next::Stop;
        }
        let ready = self.pending.iter().position(|&k| {
            a.refine
                || a.from.is_some()
                || !warm
                || cfg.warm_start.scratch_modes.contains(&k)
                || self.done.iter().any(|d| hamming(d.mode, k) == 1)
                || existing_neighbour(&a.out, k, r.modes).is_some()
        });
        let Some(i) = ready else {
            if self.running == 0 {
                self.failed = Some("no mode can start: warm-start graph has no trained neighbour".into());
                return Next::Fail;
            }
            return Next::Wait;
        };
        let k = self.pending.remove(i);
        match self.start(r, k) {
            Ok(init) => {
                self.running += 1;
                Next::Train(k, init)
            }
            Err(e) => {
                self.failed = Some(e);
                Next::Fail
            }
        }
    }

    /// Mode `k`'s start: `--refine`/`--from`, scratch, or the best trained neighbour of this run
    /// (else one on disk).
    fn start(&self, r: &AllRun, k: usize) -> Result<Init, String> {
        let (a, cfg) = (r.a, r.cfg);
        let load = |f: usize| PolicyFile::load(&crate::ppo::run::policy_path(&a.out, f));
        if a.refine || a.from.is_some() {
            let f = a.from.unwrap_or(k);
            return match load(f) {
                Ok(file) => Ok(Init::WarmStart { from: f, file: Box::new(file) }),
                Err(e) => Err(format!("warm start from mode {f}: {e}")),
            };
        }
        if !cfg.warm_start.enabled || cfg.warm_start.scratch_modes.contains(&k) {
            return Ok(Init::Scratch);
        }
        let from = self
            .done
            .iter()
            .filter(|d| hamming(d.mode, k) == 1)
            .max_by(|x, y| x.nominal.total_cmp(&y.nominal))
            .map(|d| d.mode)
            .or_else(|| existing_neighbour(&a.out, k, r.modes));
        match from.map(|f| (f, load(f))) {
            Some((f, Ok(file))) => Ok(Init::WarmStart { from: f, file: Box::new(file) }),
            Some((_, Err(e))) => Err(e.to_string()),
            None => Ok(Init::Scratch),
        }
    }
}

impl AllRun<'_> {
    /// Mode `k`'s training job from `init`.
    fn job(&self, k: usize, init: Init) -> ModeJob {
        let (a, cfg) = (self.a, self.cfg);
        let steps = match init {
            Init::Scratch => a.steps.unwrap_or(cfg.steps),
            Init::WarmStart { .. } => a.warm_steps.unwrap_or(cfg.warm_start.steps),
        };
        ModeJob {
            mode: k,
            cfg: cfg.clone(),
            params: self.params,
            steps,
            seed: a.seed + k as u64,
            out_dir: a.out.clone(),
            init,
            resume: a.resume,
            source_revision: self.rev.to_string(),
            keep_better: a.keep_better,
            rescore: None,
        }
    }
}

/// One `--all` worker: takes modes from the queue and trains each on a one-thread pool.
fn worker(r: &AllRun, q: &Mutex<Queue>, cv: &Condvar, mp: &MultiProgress) {
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
        Ok(p) => p,
        Err(e) => {
            q.lock().map(|mut g| g.failed = Some(e.to_string())).ok();
            cv.notify_all();
            return;
        }
    };
    let b = bar(mp, 1);
    loop {
        let (k, init) = {
            let Ok(mut g) = q.lock() else { return };
            loop {
                match g.next(r) {
                    Next::Train(k, init) => break (k, init),
                    Next::Stop => {
                        b.finish_and_clear();
                        return;
                    }
                    Next::Fail => {
                        cv.notify_all();
                        return;
                    }
                    Next::Wait => {
                        g = match cv.wait(g) {
                            Ok(g) => g,
                            Err(_) => return,
                        }
                    }
                }
            }
        };
        let job = r.job(k, init);
        b.reset();
        let res = pool.install(|| train_mode(&job, &|p| report(&b, &p)));
        let Ok(mut g) = q.lock() else { return };
        g.running -= 1;
        match res {
            Ok(res) => {
                b.println(format!(
                    "mode {:2}: nominal {:.2}, {} crashes in {} random starts, {:.0} s",
                    res.mode, res.nominal, res.random.crashes, res.random.episodes, res.seconds
                ));
                g.done.push(res);
            }
            Err(e) => g.failed = Some(format!("mode {k}: {e}")),
        }
        cv.notify_all();
    }
}

pub(super) fn train_all(
    a: &Args,
    cfg: &PpoConfig,
    params: VehicleParams,
    rev: &str,
    modes: &[usize],
    mp: &MultiProgress,
) -> anyhow::Result<Vec<ModeResult>> {
    // Scratch modes first, then by distance to the nearest scratch mode.
    let mut pending = modes.to_vec();
    let dist = |k: usize| cfg.warm_start.scratch_modes.iter().map(|&s| hamming(k, s)).min().unwrap_or(0);
    pending.sort_by_key(|&k| (dist(k), k));
    let q = Mutex::new(Queue { pending, done: Vec::new(), running: 0, failed: None });
    let cv = Condvar::new();
    let run = AllRun { a, cfg, params, rev, modes };
    std::thread::scope(|s| {
        for _ in 0..a.jobs.max(1) {
            s.spawn(|| worker(&run, &q, &cv, mp));
        }
    });
    let g = q.into_inner().map_err(|_| anyhow::anyhow!("a training worker panicked"))?;
    if let Some(e) = g.failed {
        bail!("training failed: {e}");
    }
    Ok(g.done)
}

/// A neighbour's policy file already on disk and not retrained in this run (for `--only`).
fn existing_neighbour(out: &Path, k: usize, modes: &[usize]) -> Option<usize> {
    (1..=16).find(|&f| hamming(f, k) == 1 && !modes.contains(&f) && crate::ppo::run::policy_path(out, f).exists())
}

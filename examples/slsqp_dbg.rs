use ccdrl::weights::slsqp;
use rand::{Rng, SeedableRng};
fn main() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let cfg = slsqp::SlsqpConfig { max_restarts: 100, ..Default::default() };
    let mut hist = [0usize; 101];
    let mut fails = 0;
    for _ in 0..300 {
        let u: [f64; 4] = std::array::from_fn(|_| rng.gen::<f64>());
        match slsqp::solve_normalised(&u, &cfg) {
            Ok(o) => hist[o.runs] += 1,
            Err(_) => { fails += 1; if fails < 3 { eprintln!("fail {u:?}"); } }
        }
    }
    eprintln!("fails {fails}; runs hist {:?}", &hist[..12]);
}

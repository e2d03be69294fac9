//! Time per solve of the blend methods side by side (issue 4: exact max-norm solver against the
//! paper's SLSQP reference, target median <= 10 µs), on the fixed seeded points of
//! `ccdrl::weights::bench::points`. Each iteration solves the next point of the set.
use std::hint::black_box;
use std::time::Duration;

use ccdrl::weights::{bench, brute, maxnorm, BlendMethod};
use criterion::{criterion_group, criterion_main, Criterion};

fn weights(c: &mut Criterion) {
    let _ = maxnorm::table();
    let _ = brute::bases();
    let pts = bench::points(512);
    let mut g = c.benchmark_group("weights");
    g.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_millis(500));
    for m in BlendMethod::ALL {
        if m == BlendMethod::Slsqp {
            g.sample_size(20);
        }
        g.bench_function(m.name(), |b| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % pts.len();
                black_box(m.weights_normalised(black_box(&pts[i])).ok())
            })
        });
    }
    g.bench_function("brute-force", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % pts.len();
            black_box(brute::solve_normalised(black_box(&pts[i])))
        })
    });
    g.finish();
}

criterion_group!(benches, weights);
criterion_main!(benches);

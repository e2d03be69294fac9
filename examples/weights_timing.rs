fn main() {
    let t = std::time::Instant::now();
    let tab = ccdrl::weights::maxnorm::table();
    println!("table build {:.1} ms, {} entries", t.elapsed().as_secs_f64() * 1e3, tab.entries.len());
    for f in ccdrl::weights::bench::run(2000) {
        println!("{:12} median {:8.3} us  p90 {:8.3}  max {:8.3}", f.method.name(), f.median_us, f.p90_us, f.max_us);
    }
}

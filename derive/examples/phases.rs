fn main() {
    for f in std::env::args().skip(1) {
        let t = std::time::Instant::now();
        let m = lagrangen_derive::Model::load(&f).unwrap();
        let tp = t.elapsed().as_secs_f64();
        let d = lagrangen_derive::derive(&m).unwrap();
        eprintln!("{f}: parse {tp:.3} {:?} total {:.3}", d.timings, t.elapsed().as_secs_f64());
    }
}

//! Criterion benchmark of the DEM step on the LIGGGHTS benchmark box (params/bench_box.yaml),
//! after 20000 settling steps; criterion keeps stepping the same world, so it measures the
//! settling, contact-rich bed (coordination rising towards 6), not the falling phase the
//! 45000-step `jamgrip bench` averages over. `cargo bench -p sim_core`.
//! The peer comparison (LIGGGHTS in the same run) is bench/compare_liggghts.sh.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sim_core::scene::BoxScene;

fn bench_box(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../params/bench_box.yaml");
    let scene = BoxScene::load(&path).expect("params/bench_box.yaml loads");
    let n = scene.particles.len() as u64;
    let mut group = c.benchmark_group("bench_box");
    group.sample_size(20);
    for threads in [1, 2] {
        let mut world = scene.build(threads).expect("bench world");
        world.run(20_000).expect("settling run");
        group.throughput(Throughput::Elements(100 * n));
        group.bench_function(format!("100 steps, {threads} thread(s)"), |b| {
            b.iter(|| world.run(100).expect("bench steps"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_box);
criterion_main!(benches);

//! Criterion benchmark: rendering a PNG snapshot of an n × n particle lattice
//! (n = 316 and 1000, about 1e5 and 1e6 particles) in material and stress
//! colours. The time was an assertion in tests/snapshot.rs (under 2 s), which a
//! loaded machine could fail; it is measured here instead.
//!
//! ```sh
//! cargo bench -p mmpm-cli --bench snapshot
//! ```

#[path = "../../tests/common/lattice.rs"]
mod lattice;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use lattice::lattice;
use mmpm::output::snapshot::{self, SnapshotStyle};
use mmpm::scene::SnapshotColor;

fn render(c: &mut Criterion) {
    let mut group = c.benchmark_group("snapshot");
    group.sample_size(10);
    for n in [316usize, 1000] {
        let (model, parts) = lattice(n);
        group.throughput(Throughput::Elements(parts.len() as u64));
        for mode in [SnapshotColor::Material, SnapshotColor::Stress] {
            let st = SnapshotStyle {
                color: mode,
                width: 800,
                speed_range: None,
                stress_range: None,
            };
            group.bench_function(BenchmarkId::new(format!("{mode:?}"), parts.len()), |b| {
                b.iter(|| snapshot::render(&model, &parts, &[], 0.0, &st))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);

//! Criterion benchmark: rendering a PNG snapshot of an n × n particle lattice
//! (n = 316 and 1000, about 1e5 and 1e6 particles) in material and stress
//! colours. The time was an assertion in tests/snapshot.rs (under 2 s), which a
//! loaded machine could fail; it is measured here instead.
//!
//! ```sh
//! cargo bench -p mmpm-cli --bench snapshot
//! ```

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use mmpm::model::Particle;
use mmpm::output::snapshot::{self, SnapshotStyle};
use mmpm::scene::SnapshotColor;
use mmpm::{Model, Scene};

/// The lattice scene of tests/snapshot.rs: two materials in a unit square.
const SCENE: &str = r#"
[run]
end_time = 1e-3
output_interval = 1e-3
[grid]
origin = [0.0, 0.0]
size = [1.0, 1.0]
cells = [CELLS, CELLS]
[[material]]
name = "steel"
kind = "elastic"
E = 1e6
nu = 0.3
rho = 1000
[[material]]
name = "rubber"
kind = "elastic"
E = 1e5
nu = 0.3
rho = 1000
[[body]]
material = "steel"
shape = { rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }
[[body]]
material = "rubber"
shape = { disk = { center = [0.7, 0.25], radius = 0.15 } }
"#;

/// A unit square filled with an n × n lattice of particles, half of them sheared.
fn lattice(n: usize) -> (Model, Vec<Particle>) {
    let text = SCENE.replace("CELLS", &(n / 2).max(1).to_string());
    let model = Model::build(&Scene::parse(&text, "lattice.toml").expect("scene parses")).expect("model builds");
    let h = 0.5 / n as f32;
    let mut parts = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let x = [(i as f32 + 0.5) * 2.0 * h, (j as f32 + 0.5) * 2.0 * h];
            parts.push(Particle {
                u: [0.0; 2],
                v: [x[0], x[1]],
                x0: x,
                half: [h, h],
                disp_grad: if j >= n / 2 { [0.0, 0.05, 0.0, 0.0] } else { [0.0; 4] },
                stress: [x[0] * 1e3, 0.0, 0.0, 0.0],
                mass: 1.0,
                vol0: 4.0 * h * h,
                material: (i * 2 / n) as u32,
                field: 0,
            });
        }
    }
    (model, parts)
}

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
                b.iter(|| snapshot::render(&model, &parts, 0.0, &st))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);

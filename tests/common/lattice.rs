//! A unit square filled with an n × n lattice of particles: the large snapshot
//! that tests/snapshot.rs checks and cli/benches/snapshot.rs times (included
//! by both with `#[path]`).

use mmpm::model::Particle;
use mmpm::{Model, Scene};

/// Two materials in a unit square of CELLS × CELLS cells.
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

/// The lattice and its model, half of the particles sheared.
pub fn lattice(n: usize) -> (Model, Vec<Particle>) {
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

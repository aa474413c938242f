//! The GPU path against the CPU reference: nodal quantities after P2G, particle
//! state after tens of steps, every method × shape, native and CAS atomics,
//! contact (stick between bodies, three fields, rigid partners; frictionless,
//! Coulomb with and without static friction, specified normals; maxvol
//! normals, rigid_bias, vmin and contact under USL−, each also shown to change
//! the CPU's result by 10× a tolerance or more, so a path that ignored it would
//! fail; imperfect
//! interfaces: imperfect, bonded, open, mixed and too stiff for the step) with
//! the whole tally, the compacted contact pass (its node lists against the CPU's
//! multi-field nodes, rows of indirect workgroups, the full-grid fallback),
//! stage by stage, faults, large dispatches, and the GL backend.
//!
//! Needs a GPU adapter (lavapipe in CI). With `CI` set a missing adapter fails
//! the tests; on a developer machine without one they skip, loudly. Every loop
//! over `contexts()` asserts which atomics modes it compared: native f32
//! atomics (Auto, where the adapter has SHADER_FLOAT32_ATOMIC) and CAS; native
//! missing is a skip, so a failure under CI.
//!
//! Tolerances. Both paths run the same f32 operations in the same order, except:
//! (1) the scatters add into nodes with atomics in an arbitrary order, so every
//!     nodal sum differs in its last bits: a sum of n terms in f32 is off by at
//!     most (n-1)·2⁻²⁴·Σ|terms|; a node gets at most 4·4 (linear, 2×2 particles
//!     per cell) to 6·6 (uGIMP) particles, so n ≤ 36 and the difference is below
//!     36·6e-8 ≈ 2e-6 of the largest such sum. Nodal checks allow 1e-5 of the
//!     largest magnitude of each quantity (5× margin);
//! (2) the GPU may contract a·b+c into one fused multiply-add and round
//!     division and sqrt within a few ulp (Vulkan allows 2.5 ulp): more ulp-level
//!     noise of the same size. (The natural log is computed in the kernel to
//!     ~2 ulp rather than by the built-in `log`, which Vulkan lets be off by
//!     2⁻²¹ absolute near 1.)
//! These differences then ride the dynamics for N steps; explicit elasticity at
//! CFL < 1 does not amplify them much, so after 60–80 steps positions must
//! agree to 5e-5 of a cell (≈20 ulp of a coordinate near 1 with h = 0.025),
//! velocities to 5e-4 of the largest speed, and stresses to 1e-3 of the largest
//! stress. The displacement gradient ∇u = F − I integrates the same nodal
//! velocity gradients as the stress increments, so it carries their relative
//! noise: it must agree to 2e-5 of its largest entry, 4× the largest
//! difference measured over every comparison here (5.0e-6, the Coulomb slide
//! with maxvol normals after 150 steps; 3.8e-6 with the gap check after 300;
//! typically 3e-7 to 3e-6; lavapipe Vulkan and GL, native and CAS; it varies
//! by ~15% from run to run with the atomics' order). A GPU update of F in the
//! wrong order, F(I + ΔtL) for (I + ΔtL)F, fails it in the full-grid, Coulomb
//! and USL− slides (2e-4 there), where σ and v stay within theirs. Measured on lavapipe (Vulkan and GL): positions ≤ 3.6e-6, velocities
//! ≤ 9e-6 (FLIP integrates the force noise of light edge nodes), stresses
//! ≤ 3.3e-6, so the margins are 14× to 300×; nodes after one stage ≤ 1.5e-6
//! (7×). (Stresses agreed only to 4e-5 before stress.wgsl computed u − 1 in
//! ln_1p from the bits of u: lavapipe folded (1 + x) − 1 into x, an error of
//! λ·6e-8 in the pressure whatever the strain, 1e-4 of the stress of the block
//! resting on the floor below.) Contact adds thresholds (approach dn < 0, gap
//! < 0, the static-friction cone) that a tiny difference can flip at a node
//! where the value is ~0; the change applied there is then also ~0 (Coulomb's
//! is continuous there), so the same tolerances hold, with the tally's node
//! counts allowed to differ by 4 nodes plus 0.5% of the contact node-steps
//! (resting contact holds nodes at dn ≈ 0 step after step; measured: identical
//! counts but one node in 532). The tally's f32 sums and maxima (reaction,
//! friction work, max penetration), summed over nodes and steps in f32 and
//! atomic order on the GPU and in f64 on the CPU, must agree to 1e-3 relative
//! (measured ≤ 1.2e-5 friction work, ≤ 7.8e-6 max penetration). Imperfect
//! interfaces add the interface energy (same bound; measured ≤ 2.1e-6) and the
//! fallback node count (a threshold on D·A_c, same allowance as the other
//! counts; measured identical). Their traction D·A_c·[u] reads the opening from
//! the particles' x − x0 in f32, so it moves by D·A_c·ulp(x) when the paths'
//! positions differ by an ulp: the interface scenes keep the openings many ulp
//! wide (see `interface_bar`); measured there positions ≤ 9.3e-7, velocities
//! ≤ 9.0e-6, stresses ≤ 1.8e-5 (lavapipe, native and CAS).

mod common;
use common::skip;

use mmpm::cpu::CpuSolver;
use mmpm::gpu::kernels::dispatch_size;
use mmpm::gpu::{AtomicsMode, BackendChoice, ContactDispatch, GpuContext, GpuError, GpuOptions, GpuSolver};
use mmpm::model::{node, Particle};
use mmpm::physics::ContactTally;
use mmpm::scene::{Method, MultimaterialSpec, Normals, RigidNormals};
use mmpm::step::{stages, Stage};
use mmpm::{Model, Scene, Solver, SolverError};
use skip::gpu_or_skip;
use std::sync::{Arc, OnceLock};

const NODE_TOL: f32 = 1e-5;
const X_TOL: f32 = 5e-5;
const V_TOL: f32 = 5e-4;
const S_TOL: f32 = 1e-3;
/// The displacement gradient, relative to its largest entry: see the module notes.
const F_TOL: f32 = 2e-5;

// ---------------------------------------------------------------- contexts

/// One device per atomics mode, shared by the tests (and their pipelines). The
/// mode it resolved to is checked as it is made (see `check_resolved`).
fn context(atomics: AtomicsMode) -> Option<Arc<GpuContext>> {
    static AUTO: OnceLock<Option<Arc<GpuContext>>> = OnceLock::new();
    static CAS: OnceLock<Option<Arc<GpuContext>>> = OnceLock::new();
    let cell = match atomics {
        AtomicsMode::Cas => &CAS,
        _ => &AUTO,
    };
    cell.get_or_init(|| {
        let c = gpu_or_skip(&GpuOptions { atomics, ..Default::default() });
        if let Some(c) = &c {
            eprintln!("GPU context ({}): {}", atomics.name(), c.describe());
            // A panic here leaves the cell empty: every test asking for it fails.
            check_resolved(atomics, c);
        }
        c
    })
    .clone()
}

/// Auto is native f32 atomics exactly where the adapter has
/// SHADER_FLOAT32_ATOMIC (and then the device was opened with it), else CAS;
/// an explicit mode is itself.
fn check_resolved(asked: AtomicsMode, ctx: &GpuContext) {
    let float_atomics = ctx.adapter.features().contains(wgpu::Features::SHADER_FLOAT32_ATOMIC);
    let want = match asked {
        AtomicsMode::Auto if float_atomics => AtomicsMode::Native,
        AtomicsMode::Auto => AtomicsMode::Cas,
        m => m,
    };
    assert_eq!(
        ctx.atomics,
        want,
        "atomics '{}' on {} (SHADER_FLOAT32_ATOMIC: {float_atomics}) resolved to '{}'",
        asked.name(),
        ctx.describe(),
        ctx.atomics.name()
    );
    if ctx.atomics == AtomicsMode::Native {
        assert!(
            ctx.device.features().contains(wgpu::Features::SHADER_FLOAT32_ATOMIC),
            "native atomics on a device opened without SHADER_FLOAT32_ATOMIC: {}",
            ctx.describe()
        );
    }
}

/// The contexts a comparison loops over: Auto (native f32 atomics where the
/// adapter has them) and CAS. A loop that runs to its end says which modes it
/// compared, and must have compared both; native atomics missing (an adapter
/// without SHADER_FLOAT32_ATOMIC, where Auto is CAS too) is a skip of that
/// half, so a failure under CI, whose lavapipe has them.
fn contexts() -> Contexts {
    let all: Vec<_> = [AtomicsMode::Auto, AtomicsMode::Cas].into_iter().filter_map(context).collect();
    Contexts {
        left: all.into_iter(),
        ran: Vec::new(),
        done: false,
        both_modes: true,
    }
}

/// Auto alone, for the comparisons of contact options and dispatch variants:
/// their kernels add through the same atomics as the scenes that `contexts()`
/// compares in both modes (every method and shape, contact stage by stage,
/// stick, three fields, friction, interfaces), so a second mode there checks
/// nothing new and doubled the suite's GPU time.
fn auto_context() -> Contexts {
    Contexts {
        left: context(AtomicsMode::Auto).into_iter().collect::<Vec<_>>().into_iter(),
        ran: Vec::new(),
        done: false,
        both_modes: false,
    }
}

struct Contexts {
    left: std::vec::IntoIter<Arc<GpuContext>>,
    /// The modes handed out; all of them ran once `done`.
    ran: Vec<AtomicsMode>,
    done: bool,
    /// Both modes asked for (`contexts()`), so CAS must have run.
    both_modes: bool,
}

impl Iterator for Contexts {
    type Item = Arc<GpuContext>;
    fn next(&mut self) -> Option<Arc<GpuContext>> {
        let c = self.left.next();
        match &c {
            Some(c) => self.ran.push(c.atomics),
            None => self.done = true,
        }
        c
    }
}

impl Drop for Contexts {
    fn drop(&mut self) {
        if std::thread::panicking() {
            return;
        }
        let test = std::thread::current().name().unwrap_or("?").to_string();
        assert!(self.done, "{test}: the loop over contexts() ended early, after {:?}", self.ran);
        // No context at all: gpu_or_skip has skipped (or, under CI, failed) already.
        if self.ran.is_empty() {
            return;
        }
        let names: Vec<&str> = self.ran.iter().map(|m| m.name()).collect();
        eprintln!("{test}: compared with {} atomics", names.join(" and "));
        if self.both_modes {
            assert!(self.ran.contains(&AtomicsMode::Cas), "{test}: CAS atomics never ran: {names:?}");
        }
        if !self.ran.contains(&AtomicsMode::Native) {
            skip::skip("native f32 atomics: the adapter lacks SHADER_FLOAT32_ATOMIC, so only CAS atomics were compared with the CPU");
        }
    }
}

// ---------------------------------------------------------------- scenes

fn model(text: &str, name: &str) -> Model {
    let scene = Scene::parse(text, name).unwrap_or_else(|e| panic!("{e}"));
    Model::build(&scene).unwrap_or_else(|e| panic!("{e}"))
}

fn method_name(m: Method) -> &'static str {
    m.name()
}

/// One elastic block with a shear wave, falling under gravity on a fixed floor
/// next to a slip wall: every single-field stage and both BC kinds.
fn single_body(method: Method, shape: &str) -> Model {
    let text = format!(
        r#"
[run]
end_time = 1.0
output_interval = 0.1
cfl = 0.3
method = "{}"
shape = "{shape}"
gravity = [0.0, -9.81]

[grid]
origin = [0.0, 0.0]
size = [1.0, 0.6]
cell = 0.025
bc = {{ bottom = "fixed", left = "slip" }}

[[material]]
name = "rubber"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[body]]
material = "rubber"
shape = {{ rect = {{ min = [0.0, 0.0125], max = [0.4, 0.3125] }} }}
velocity = [0.1, -0.2]
velocity_sine = {{ amplitude = [0.2, 0.2], direction = [1.0, 0.0], wavelength = 0.4 }}
particles_per_cell = 2
"#,
        method_name(method)
    );
    model(&text, "single_body.toml")
}

/// Two elastic disks in head-on impact, each its own field, `stick` contact.
fn two_disks(method: Method, shape: &str) -> Model {
    let text = format!(
        r#"
[run]
end_time = 1.0
output_interval = 0.1
cfl = 0.25
method = "{}"
shape = "{shape}"

[grid]
origin = [0.0, 0.0]
size = [1.0, 0.6]
cell = 0.025

[[material]]
name = "left"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "right"
kind = "linear_elastic"
E = 2.0e6
nu = 0.25
rho = 1500.0

[[body]]
material = "left"
shape = {{ disk = {{ center = [0.33, 0.3], radius = 0.15 }} }}
velocity = [3.0, 0.2]
particles_per_cell = 2

[[body]]
material = "right"
shape = {{ disk = {{ center = [0.67, 0.31], radius = 0.15 }} }}
velocity = [-3.0, 0.0]
particles_per_cell = 2

[multimaterial]
normals = "avggrad"

[[contact]]
law = "stick"
"#,
        method_name(method)
    );
    model(&text, "two_disks.toml")
}

/// Three deformable fields meeting at a corner (each corrected against the
/// lumped rest), maxgrad normals, gap check with a position cutoff. The disk
/// falls 0.4 cells off the blocks' junction: centred on it, the blocks'
/// mirror-equal gradients at the junction's nodes made maxgrad's choice a tie
/// that the GPU's atomic order broke either way (one particle's vx differed
/// by 6e-5 of the largest speed in 3 of 14 runs, from step 38 on).
fn three_fields() -> Model {
    let text = r#"
[run]
end_time = 1.0
output_interval = 0.1
cfl = 0.25
method = "USL+"
shape = "linear"
gravity = [0.0, -9.81]

[grid]
origin = [0.0, 0.0]
size = [0.8, 0.6]
cell = 0.025
bc = { bottom = "fixed" }

[[material]]
name = "a"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "b"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "c"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[body]]
material = "a"
shape = { rect = { min = [0.1, 0.0125], max = [0.4, 0.2] } }
velocity = [1.0, 0.0]
particles_per_cell = 2

[[body]]
material = "b"
shape = { rect = { min = [0.4, 0.0125], max = [0.7, 0.2] } }
velocity = [-1.0, 0.0]
particles_per_cell = 2

[[body]]
material = "c"
shape = { disk = { center = [0.41, 0.32], radius = 0.1 } }
velocity = [0.0, -2.0]
particles_per_cell = 2

[multimaterial]
normals = "maxgrad"
dcheck = true
contact_position = 0.8

[[contact]]
law = "stick"
"#;
    model(text, "three_fields.toml")
}

/// A rigid plate driven down into an elastic block on a fixed floor.
fn rigid_plate(law: &str) -> Model {
    let text = format!(
        r#"
[run]
end_time = 1.0
output_interval = 0.1
cfl = 0.25
method = "USAVG+"
shape = "uGIMP"

[grid]
origin = [0.0, 0.0]
size = [1.0, 0.6]
cell = 0.025
bc = {{ bottom = "fixed" }}

[[material]]
name = "block"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "plate"
kind = "rigid"
velocity = [0.0, -2.0]

[[body]]
material = "block"
shape = {{ rect = {{ min = [0.2, 0.0125], max = [0.8, 0.3] }} }}
particles_per_cell = 2

[[body]]
material = "plate"
shape = {{ rect = {{ min = [0.35, 0.32], max = [0.65, 0.4] }} }}
particles_per_cell = 2

[multimaterial]
normals = "avggrad"

[[contact]]
law = "{law}"
"#
    );
    model(&text, "rigid_plate.toml")
}

/// Two elastic disks colliding obliquely (the tangential velocities slip),
/// `frictionless`, avggrad normals, gap check with a position cutoff: USAVG+
/// runs all three contact passes.
fn frictionless_disks() -> Model {
    frictionless_disks_with("avggrad")
}

fn frictionless_disks_with(normals: &str) -> Model {
    let text = r#"
[run]
end_time = 1.0
output_interval = 0.1
cfl = 0.25
method = "USAVG+"
shape = "uGIMP"

[grid]
origin = [0.0, 0.0]
size = [0.7, 0.5]
cell = 0.025

[[material]]
name = "a"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "b"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[body]]
material = "a"
shape = { disk = { center = [0.25, 0.22], radius = 0.1 } }
velocity = [2.0, 0.5]

[[body]]
material = "b"
shape = { disk = { center = [0.45, 0.29], radius = 0.1 } }
velocity = [-2.0, -0.5]

[multimaterial]
normals = "NORMALS"
dcheck = true
contact_position = 0.8

[[contact]]
law = "frictionless"
"#
    .replace("NORMALS", normals);
    model(&text, "frictionless_disks.toml")
}

/// An elastic block on a rigid floor under gravity tilted by 30° and ramped in
/// (scenes/slide_flat.toml, made small: 2 mm cells), with the given contact
/// row(s) and `[multimaterial]` options.
fn slide(contact: &str, multimaterial: &str) -> Model {
    let text = format!(
        r#"
[run]
end_time = 1.0
output_interval = 0.1
cfl = 0.25
method = "USAVG+"
shape = "uGIMP"
gravity = [4.9, -8.5]
gravity_ramp = 0.001

[grid]
origin = [0.0, 0.0]
size = [0.05, 0.024]
cell = 0.002

[[material]]
name = "block"
kind = "elastic"
E = 1.0e6
nu = 0.33
rho = 1000.0

[[material]]
name = "floor"
kind = "rigid"

[[body]]
material = "floor"
shape = {{ rect = {{ min = [0.0, 0.0], max = [0.05, 0.004] }} }}

[[body]]
material = "block"
shape = {{ rect = {{ min = [0.006, 0.004], max = [0.026, 0.014] }} }}

[multimaterial]
{multimaterial}

{contact}
"#
    );
    model(&text, "slide.toml")
}

const COULOMB: &str = "[[contact]]\nlaw = \"coulomb\"\nfriction = 0.3\n";
const COULOMB_STATIC: &str = "[[contact]]\nlaw = \"coulomb\"\nfriction = 0.3\nstatic_friction = 0.8\n";
const AVGGRAD: &str = "normals = \"avggrad\"";
const SPECIFIED: &str = "normals = \"specified\"";
const AVGGRAD_DCHECK: &str = "normals = \"avggrad\"\ndcheck = true\ncontact_position = 0.8";
const COULOMB_SPECIFIED: &str = "[[contact]]\nmaterials = [\"block\", \"floor\"]\nlaw = \"coulomb\"\nfriction = 0.3\nnormal = [0.0, -1.0]\n";

/// An imperfect-interface row between `a` and `b` with stiffnesses (Pa/m; −1
/// perfect, 0 free) `[dt, dn_tension, dn_compression]`.
fn interface_row(a: &str, b: &str, d: [f64; 3]) -> String {
    format!(
        "[[contact]]\nmaterials = [\"{a}\", \"{b}\"]\nlaw = \"interface\"\ndt = {:e}\ndn_tension = {:e}\ndn_compression = {:e}\n",
        d[0], d[1], d[2]
    )
}

/// Interface stiffnesses `[dt, dn_tension, dn_compression]` of the interface tests.
const IMPERFECT: [f64; 3] = [1e7, 1e8, 1e8];
const BONDED: [f64; 3] = [-1.0, -1.0, -1.0];
/// Free in tension and tangentially, perfect in compression: frictionless-like.
const OPEN: [f64; 3] = [0.0, 0.0, -1.0];
/// Perfect in compression, imperfect in tension and shear: both kinds at once.
const MIXED: [f64; 3] = [1e7, 1e8, -1.0];
/// Far too stiff for the time step: every direction falls back to perfect.
const STIFF: [f64; 3] = [1e14, 1e14, 1e14];

/// A bar of two elastic materials (E = 1e6 and 2e6) joined end to end by an
/// interface at x = 0, vibrating in a longitudinal and transverse sine wave
/// across the joint, so the interface opens and closes, normally and
/// tangentially. `normals` picks the pair path: `avggrad` computes the pair once
/// (±), `owngrad` corrects each field against the rest.
///
/// The opening c_b/m_b − c_a/m_a comes from the particles' x − x0 in f32, so a
/// 1-ulp difference in a particle's position between the paths moves the
/// traction by D·A_c·ulp(x): the bar is centred on the origin, where positions
/// keep the most bits. (With the joint at x = 0.3, ulp 3e-8 m against openings
/// of ~1e-4 m, velocities ended 1.2e-4 of the largest apart after 120 steps,
/// only 4× within V_TOL, and CPU against CPU with x nudged by an ulp as far;
/// centred, ≤ 9e-6.)
fn interface_bar(d: [f64; 3], normals: &str) -> Model {
    let text = format!(
        r#"
[run]
end_time = 1.0
output_interval = 0.1
cfl = 0.25
method = "USAVG+"
shape = "uGIMP"

[grid]
origin = [-0.3, -0.1]
size = [0.6, 0.2]
cell = 0.02

[[material]]
name = "a"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "b"
kind = "elastic"
E = 2.0e6
nu = 0.3
rho = 1000.0

[[body]]
material = "a"
shape = {{ rect = {{ min = [-0.2, -0.04], max = [0.0, 0.04] }} }}
velocity_sine = {{ amplitude = [0.5, 0.3], direction = [1.0, 0.0], wavelength = 0.4 }}
particles_per_cell = 2

[[body]]
material = "b"
shape = {{ rect = {{ min = [0.0, -0.04], max = [0.2, 0.04] }} }}
velocity_sine = {{ amplitude = [0.5, 0.3], direction = [1.0, 0.0], wavelength = 0.4 }}
particles_per_cell = 2

[multimaterial]
normals = "{normals}"

{}
"#,
        interface_row("a", "b", d)
    );
    model(&text, "interface_bar.toml")
}

/// `m`'s scene after a typed edit, built again.
fn edited(m: &Model, edit: impl FnOnce(&mut Scene)) -> Model {
    let mut scene = m.scene.clone();
    edit(&mut scene);
    Model::build(&scene).unwrap_or_else(|e| panic!("{e}"))
}

/// `m`'s scene with its `[multimaterial]` options edited.
fn with_multimaterial(m: &Model, edit: impl FnOnce(&mut MultimaterialSpec)) -> Model {
    edited(m, |s| edit(s.multimaterial.as_mut().expect("a scene with contact")))
}

// ---------------------------------------------------------------- comparisons

#[derive(Debug, Default, Clone, Copy)]
struct ParticleDiff {
    /// max |Δx| / cell size
    x: f32,
    /// max |Δv| / max |v|
    v: f32,
    /// max |Δσ| / max |σ|
    s: f32,
    /// max |Δ∇u| / max |∇u| (the displacement gradient F − I)
    f: f32,
}

fn compare_particles(model: &Model, cpu: &[Particle], gpu: &[Particle]) -> ParticleDiff {
    assert_eq!(cpu.len(), gpu.len());
    let h = model.params.cell_x.min(model.params.cell_y);
    let vmax = cpu.iter().flat_map(|p| p.v).fold(0.0f32, |m, v| m.max(v.abs())).max(1e-30);
    let smax = cpu.iter().flat_map(|p| p.stress).fold(0.0f32, |m, v| m.max(v.abs())).max(1e-30);
    let fmax = cpu.iter().flat_map(|p| p.disp_grad).fold(0.0f32, |m, v| m.max(v.abs())).max(1e-30);
    let mut d = ParticleDiff::default();
    for (a, b) in cpu.iter().zip(gpu) {
        assert_eq!((a.material, a.field), (b.material, b.field));
        for k in 0..2 {
            d.x = d.x.max((a.position()[k] - b.position()[k]).abs() / h);
            d.v = d.v.max((a.v[k] - b.v[k]).abs() / vmax);
        }
        for k in 0..4 {
            d.s = d.s.max((a.stress[k] - b.stress[k]).abs() / smax);
            d.f = d.f.max((a.disp_grad[k] - b.disp_grad[k]).abs() / fmax);
        }
        // NaN anywhere fails every comparison above silently: check it.
        assert!(
            b.u.iter().chain(&b.v).chain(&b.stress).chain(&b.disp_grad).all(|v| v.is_finite()),
            "non-finite GPU particle {b:?}"
        );
    }
    d
}

impl ParticleDiff {
    fn within_tolerance(&self) -> bool {
        self.x <= X_TOL && self.v <= V_TOL && self.s <= S_TOL && self.f <= F_TOL
    }
}

fn assert_particles_close(what: &str, d: ParticleDiff) {
    eprintln!(
        "{what}: max |dx|/h = {:.2e}, |dv|/vmax = {:.2e}, |dsigma|/smax = {:.2e}, |dF|/Fmax = {:.2e}",
        d.x, d.v, d.s, d.f
    );
    assert!(d.within_tolerance(), "{what}: CPU and GPU particles differ beyond tolerance: {d:?}");
}

/// Per node quantity: max |Δ| / max |cpu value| of that quantity.
fn compare_nodes(model: &Model, cpu: &[f32], gpu: &[f32]) -> Vec<f32> {
    assert_eq!(cpu.len(), gpu.len());
    let stride = model.config.node_stride();
    (0..stride)
        .map(|q| {
            let scale = cpu.iter().skip(q).step_by(stride).fold(0.0f32, |m, v| m.max(v.abs()));
            let diff = cpu.iter().zip(gpu).skip(q).step_by(stride).fold(0.0f32, |m, (a, b)| {
                assert!(b.is_finite(), "non-finite GPU node value");
                m.max((a - b).abs())
            });
            if scale > 0.0 {
                diff / scale
            } else {
                diff
            }
        })
        .collect()
}

fn assert_nodes_close(what: &str, d: &[f32], tol: f32) {
    let names = ["mass", "px", "py", "fx", "fy", "vol", "gx", "gy", "cx", "cy"];
    let shown: Vec<String> = d.iter().zip(names).map(|(v, n)| format!("{n} {v:.1e}")).collect();
    eprintln!("{what}: relative node differences: {}", shown.join(", "));
    let worst = d.iter().cloned().fold(0.0f32, f32::max);
    assert!(
        worst <= tol,
        "{what}: CPU and GPU nodes differ by {worst:e} (> {tol:e}) of the quantity's largest value: {shown:?}"
    );
}

/// Relative tolerance of the tally's f32 sums and maxima (reaction, friction
/// work, max penetration): summed over nodes and steps in f32 in atomic order on
/// the GPU, in f64 on the CPU, from node values that differ at the 1e-6 level.
const TALLY_TOL: f64 = 1e-3;
/// Node counts may differ by this fraction of the contact node-steps (besides a
/// fixed few): nodes sit at a threshold (dn ≈ 0 in resting contact).
const NODE_COUNT_TOL: f64 = 0.005;

fn compare_tallies(what: &str, cpu: &ContactTally, gpu: &ContactTally, max_node_diff: u64) {
    eprintln!(
        "{what}: tally cpu {} contact / {} no-normal / {} low-mass nodes, gpu {} / {} / {}; reaction cpu {:?} gpu {:?}",
        cpu.contact_nodes,
        cpu.no_normal_nodes,
        cpu.low_mass_nodes,
        gpu.contact_nodes,
        gpu.no_normal_nodes,
        gpu.low_mass_nodes,
        cpu.reaction[1],
        gpu.reaction[1]
    );
    let rel = |a: f64, b: f64| (a - b).abs() / a.abs().max(1e-300);
    eprintln!(
        "{what}: friction work cpu {:e} gpu {:e} (rel {:.1e}); max penetration cpu {:e} gpu {:e} (rel {:.1e})",
        cpu.friction_work,
        gpu.friction_work,
        rel(cpu.friction_work, gpu.friction_work),
        cpu.max_penetration,
        gpu.max_penetration,
        rel(cpu.max_penetration as f64, gpu.max_penetration as f64)
    );
    assert!(cpu.contact_nodes > 0, "{what}: the scene never made contact on the CPU");
    // Resting contact keeps nodes at dn ≈ 0 step after step, where either path
    // may flip: allow a fraction of the node-steps besides the fixed count.
    let max_node_diff = max_node_diff + (NODE_COUNT_TOL * cpu.contact_nodes as f64) as u64;
    assert!(
        cpu.contact_nodes.abs_diff(gpu.contact_nodes) <= max_node_diff,
        "{what}: contact node counts differ: {} vs {}",
        cpu.contact_nodes,
        gpu.contact_nodes
    );
    assert!(
        cpu.no_normal_nodes.abs_diff(gpu.no_normal_nodes) <= max_node_diff,
        "{what}: no-normal counts differ"
    );
    assert!(
        cpu.low_mass_nodes.abs_diff(gpu.low_mass_nodes) <= max_node_diff,
        "{what}: low-mass counts differ"
    );
    // A node that flips at a threshold adds its work too, but that work is ~0
    // (the thresholds are where the change vanishes), so the relative bound holds.
    assert!(
        (cpu.friction_work - gpu.friction_work).abs() <= TALLY_TOL * cpu.friction_work.abs(),
        "{what}: friction work differs: cpu {:e} gpu {:e}",
        cpu.friction_work,
        gpu.friction_work
    );
    let (pc, pg) = (cpu.max_penetration as f64, gpu.max_penetration as f64);
    assert!((pc - pg).abs() <= TALLY_TOL * pc, "{what}: max penetration differs: cpu {pc:e} gpu {pg:e}");
    if cpu.interface_energy != 0.0 || gpu.interface_energy != 0.0 || cpu.interface_fallback_nodes + gpu.interface_fallback_nodes > 0 {
        eprintln!(
            "{what}: interface energy cpu {:e} gpu {:e} (rel {:.1e}); fallback nodes cpu {} gpu {}",
            cpu.interface_energy,
            gpu.interface_energy,
            rel(cpu.interface_energy, gpu.interface_energy),
            cpu.interface_fallback_nodes,
            gpu.interface_fallback_nodes
        );
    }
    // Also summed over nodes and steps in f32 on the GPU, f64 on the CPU.
    assert!(
        (cpu.interface_energy - gpu.interface_energy).abs() <= TALLY_TOL * cpu.interface_energy.abs(),
        "{what}: interface energy differs: cpu {:e} gpu {:e}",
        cpu.interface_energy,
        gpu.interface_energy
    );
    // A node falls back where D A_c crosses 2.25 m_red/Δt²: a threshold too.
    assert!(
        cpu.interface_fallback_nodes.abs_diff(gpu.interface_fallback_nodes) <= max_node_diff,
        "{what}: interface fallback counts differ: {} vs {}",
        cpu.interface_fallback_nodes,
        gpu.interface_fallback_nodes
    );
    let rmax = cpu.reaction.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    for f in 0..cpu.reaction.len() {
        for k in 0..2 {
            let d = (cpu.reaction[f][k] - gpu.reaction[f][k]).abs();
            // Summed over nodes and steps in f32 on the GPU, f64 on the CPU.
            assert!(
                d <= TALLY_TOL * rmax.max(1e-30),
                "{what}: reaction on field {f} differs: cpu {} gpu {}",
                cpu.reaction[f][k],
                gpu.reaction[f][k]
            );
        }
    }
}

fn gpu_solver(ctx: &Arc<GpuContext>, model: &Model) -> GpuSolver {
    GpuSolver::with_context(ctx.clone(), model).unwrap_or_else(|e| panic!("{e}"))
}

/// Step both solvers `steps` times; return the final particles.
fn run_both(cpu: &mut CpuSolver, gpu: &mut GpuSolver, steps: usize) -> (Vec<Particle>, Vec<Particle>) {
    for _ in 0..steps {
        cpu.step().unwrap_or_else(|e| panic!("CPU: {e}"));
        gpu.step().unwrap_or_else(|e| panic!("GPU: {e}"));
    }
    (cpu.particles().unwrap(), gpu.particles().unwrap_or_else(|e| panic!("GPU: {e}")))
}

/// Step both `steps` times; compare the particles and the whole tally.
fn compare_run(m: &Model, gpu: &mut GpuSolver, steps: usize, tag: &str, max_node_diff: u64) -> (Vec<Particle>, ContactTally) {
    let mut cpu = CpuSolver::new(m);
    let (a, b) = run_both(&mut cpu, gpu, steps);
    assert_particles_close(&format!("{steps} steps {tag} ({} particles)", a.len()), compare_particles(m, &a, &b));
    let (tc, tg) = (cpu.take_tally().unwrap(), gpu.take_tally().unwrap());
    compare_tallies(tag, &tc, &tg, max_node_diff);
    (a, tc)
}

/// The CPU's particles and tally after `steps` steps.
fn cpu_run(m: &Model, steps: usize) -> (Vec<Particle>, ContactTally) {
    let mut cpu = CpuSolver::new(m);
    for _ in 0..steps {
        cpu.step().unwrap_or_else(|e| panic!("CPU: {e}"));
    }
    (cpu.particles().unwrap(), cpu.take_tally().unwrap())
}

/// Nodes where two or more fields have mass above the field's floor
/// (volume_floor for rigid fields, mass_floor for the others), as the first
/// test of the CPU's correct_node makes them, from a node buffer.
fn multi_field_nodes(m: &Model, nodes: &[f32]) -> Vec<u32> {
    let (nf, stride) = (m.fields.len(), m.config.node_stride());
    (0..m.n_nodes())
        .filter(|&n| {
            let present = (0..nf).filter(|&f| nodes[(n * nf + f) * stride + node::MASS] > floor(m, f)).count();
            present >= 2
        })
        .map(|n| n as u32)
        .collect()
}

fn floor(m: &Model, f: usize) -> f32 {
    if m.fields[f].rigid {
        m.params.volume_floor
    } else {
        m.params.mass_floor
    }
}

/// The device's last contact list against the multi-field nodes: exactly
/// those of the device's own node buffer, and those of the CPU's except at a
/// node where some field's mass lies within the nodal tolerance of its floor
/// (the two paths' masses differ in their last bits). Returns the list length.
fn check_contact_list(what: &str, m: &Model, gpu: &mut GpuSolver, cpu_nodes: &[f32]) -> usize {
    let mut list = gpu
        .contact_list()
        .unwrap()
        .unwrap_or_else(|| panic!("{what}: the contact pass is not compacted"));
    list.sort_unstable();
    let n = list.len();
    list.dedup();
    assert_eq!(list.len(), n, "{what}: a node is listed twice");
    let gpu_nodes = gpu.nodes().unwrap();
    assert_eq!(
        list,
        multi_field_nodes(m, &gpu_nodes),
        "{what}: the list is not the device's set of multi-field nodes"
    );
    let want = multi_field_nodes(m, cpu_nodes);
    let (nf, stride) = (m.fields.len(), m.config.node_stride());
    let max_mass: Vec<f32> = (0..nf)
        .map(|f| (0..m.n_nodes()).map(|k| cpu_nodes[(k * nf + f) * stride]).fold(0.0, f32::max))
        .collect();
    let in_list = |k: &u32| list.binary_search(k).is_ok();
    let differ: Vec<u32> = want
        .iter()
        .filter(|k| !in_list(k))
        .chain(list.iter().filter(|k| want.binary_search(k).is_err()))
        .copied()
        .collect();
    for k in &differ {
        let k = *k as usize;
        let near = (0..nf).any(|f| (cpu_nodes[(k * nf + f) * stride] - floor(m, f)).abs() <= NODE_TOL * max_mass[f]);
        assert!(
            near,
            "{what}: node {k} is a multi-field node on one path only, and no mass there is near its floor"
        );
    }
    eprintln!(
        "{what}: {} contact nodes listed of {} grid nodes; CPU {} ({} differ, at a floor)",
        list.len(),
        m.n_nodes(),
        want.len(),
        differ.len()
    );
    list.len()
}

/// The model with the CPU's particles after `steps` steps, so a stage test
/// starts from a deformed, moving state.
fn advanced(model: &Model, steps: usize) -> (Model, f64) {
    let mut cpu = CpuSolver::new(model);
    for _ in 0..steps {
        cpu.step().unwrap();
    }
    let mut m = model.clone();
    m.particles = cpu.particles().unwrap();
    (m, steps as f64 * model.dt)
}

/// Reset and P2G (with the step list's force option) on both paths from the
/// same particles; return the relative node differences.
fn p2g_diff(ctx: &Arc<GpuContext>, model: &Model, time: f64) -> Vec<f32> {
    let p2g = stages(&model.config).into_iter().find(|s| matches!(s, Stage::P2g { .. })).unwrap();
    let mut cpu = CpuSolver::new(model);
    let mut gpu = gpu_solver(ctx, model);
    for s in [&mut cpu as &mut dyn Solver, &mut gpu] {
        s.set_time(time);
        s.run_stage(Stage::ResetGrid).expect("stage");
        s.run_stage(p2g).expect("stage");
    }
    compare_nodes(model, &cpu.nodes().unwrap(), &gpu.nodes().unwrap())
}

// ---------------------------------------------------------------- tests

#[test]
fn p2g_mass_and_momentum_match_cpu() {
    for ctx in contexts() {
        for method in Method::ALL {
            for shape in ["linear", "uGIMP"] {
                let (m, t) = advanced(&single_body(method, shape), 10);
                let d = p2g_diff(&ctx, &m, t);
                assert_nodes_close(&format!("P2G {} {shape} [{}]", method.name(), ctx.atomics.name()), &d, NODE_TOL);
            }
        }
    }
}

#[test]
fn steps_match_cpu_for_every_method_and_shape() {
    for ctx in contexts() {
        for method in Method::ALL {
            for shape in ["linear", "uGIMP"] {
                let m = single_body(method, shape);
                let mut cpu = CpuSolver::new(&m);
                let mut gpu = gpu_solver(&ctx, &m);
                let (a, b) = run_both(&mut cpu, &mut gpu, 60);
                let what = format!("60 steps {} {shape} [{}] ({} particles)", method.name(), ctx.atomics.name(), a.len());
                assert_particles_close(&what, compare_particles(&m, &a, &b));
                // Something moved, so the comparison means something.
                assert!(a.iter().zip(&m.particles).any(|(p, q)| (p.u[1] - q.u[1]).abs() > 1e-3 * m.params.cell_y));
                assert!(a.iter().any(|p| p.stress[0].abs() > 0.0));
            }
        }
    }
}

#[test]
fn stick_contact_between_two_disks_matches_cpu() {
    for ctx in contexts() {
        for (method, shape) in [(Method::UsavgPlus, "uGIMP"), (Method::Usf, "linear")] {
            let m = two_disks(method, shape);
            let tag = format!("two disks {} {shape} [{}]", method.name(), ctx.atomics.name());
            // P2G with every contact quantity, from a state in contact.
            let (mc, t) = advanced(&m, 40);
            assert_nodes_close(&format!("P2G {tag}"), &p2g_diff(&ctx, &mc, t), NODE_TOL);
            let mut cpu = CpuSolver::new(&m);
            let mut gpu = gpu_solver(&ctx, &m);
            let (a, b) = run_both(&mut cpu, &mut gpu, 80);
            assert_particles_close(&format!("80 steps {tag} ({} particles)", a.len()), compare_particles(&m, &a, &b));
            compare_tallies(&tag, &cpu.take_tally().unwrap(), &gpu.take_tally().unwrap(), 4);
            // take_tally zeroes the tally.
            assert_eq!(gpu.take_tally().unwrap().contact_nodes, 0);
        }
    }
}

#[test]
fn three_fields_with_gap_check_match_cpu() {
    for ctx in contexts() {
        let m = three_fields();
        let tag = format!("three fields USL+ linear maxgrad dcheck [{}]", ctx.atomics.name());
        let mut cpu = CpuSolver::new(&m);
        let mut gpu = gpu_solver(&ctx, &m);
        let (a, b) = run_both(&mut cpu, &mut gpu, 60);
        assert_particles_close(&format!("60 steps {tag} ({} particles)", a.len()), compare_particles(&m, &a, &b));
        let tc = cpu.take_tally().unwrap();
        compare_tallies(&tag, &tc, &gpu.take_tally().unwrap(), 4);
        // The gap check saw the overlap it is there for (measured 1.2e-2 m).
        assert!(tc.max_penetration > 0.0, "{tag}: the gap check never saw an overlap");
    }
}

/// Two blocks side by side on a rigid base drawn at 30° to the grid, each
/// bonded to it with `single`, pushed together along it, frictionless
/// between them: the bond acts only within half a spacing of the base's
/// surface (`rigid_bond_holds`), and at nodes farther out, where both blocks
/// and the base meet, the blocks' own law applies (a probe counted 882 such
/// node-passes over 294 steps on the CPU).
fn blocks_bonded_at_an_angle() -> Model {
    let (s, c) = 30f64.to_radians().sin_cos();
    let rect = |x: [f64; 2], y: [f64; 2]| common::turned_rect(30.0, [0.04, 0.024], x, y);
    let v = 0.2;
    let text = format!(
        r#"
[run]
end_time = 0.004
output_interval = 0.001
cfl = 0.5

[grid]
origin = [0.0, 0.0]
size = [0.08, 0.05]
cell = 0.001

[[material]]
name = "left"
kind = "linear_elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "right"
kind = "linear_elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "base"
kind = "rigid"
velocity = [0.0, 0.0]

[[body]]
material = "base"
shape = {{ {} }}

[[body]]
material = "left"
velocity = [{}, {}]
shape = {{ {} }}

[[body]]
material = "right"
velocity = [{}, {}]
shape = {{ {} }}

[multimaterial]

[[contact]]
materials = ["left", "right"]
law = "frictionless"

[[contact]]
law = "single"
"#,
        rect([-0.02, 0.02], [-0.0025, 0.0]),
        v * c,
        v * s,
        rect([-0.0105, -0.0005], [0.0, 0.005]),
        -v * c,
        -v * s,
        rect([0.0005, 0.0105], [0.0, 0.005]),
    );
    model(&text, "bonded_at_an_angle.toml")
}

#[test]
fn single_bond_at_an_angle_matches_cpu() {
    let m = blocks_bonded_at_an_angle();
    for ctx in auto_context() {
        let tag = format!("blocks bonded to a base at 30° [{}]", ctx.atomics.name());
        let mut gpu = gpu_solver(&ctx, &m);
        let (_, tally) = compare_run(&m, &mut gpu, 150, &tag, 2);
        assert!(tally.contact_nodes > 0, "{tag}: no contact");
    }
}

#[test]
fn rigid_plate_contact_matches_cpu() {
    for ctx in contexts() {
        for law in ["stick", "single"] {
            let m = rigid_plate(law);
            let tag = format!("rigid plate, law {law} [{}]", ctx.atomics.name());
            let mut cpu = CpuSolver::new(&m);
            let mut gpu = gpu_solver(&ctx, &m);
            let (a, b) = run_both(&mut cpu, &mut gpu, 60);
            assert_particles_close(&format!("60 steps {tag} ({} particles)", a.len()), compare_particles(&m, &a, &b));
            let (tc, tg) = (cpu.take_tally().unwrap(), gpu.take_tally().unwrap());
            compare_tallies(&tag, &tc, &tg, 4);
            assert!(tc.reaction[1][1] > 0.0, "{tag}: the block should push the plate up: {:?}", tc.reaction[1]);
        }
    }
}

#[test]
fn frictionless_oblique_disks_match_cpu() {
    for ctx in contexts() {
        let m = frictionless_disks();
        let tag = format!("frictionless oblique disks USAVG+ uGIMP dcheck [{}]", ctx.atomics.name());
        let mut gpu = gpu_solver(&ctx, &m);
        let (_, tc) = compare_run(&m, &mut gpu, 80, &tag, 4);
        assert!(tc.max_penetration > 0.0, "{tag}: the gap check never saw an overlap");
        // Only the normal part is changed: no tangential work on the CPU.
        assert_eq!(tc.friction_work, 0.0, "{tag}");
    }
}

/// The same collision with the default normals, logistic regression with its
/// gap. Looser than avggrad: the regression's Gauss–Newton steps stop on a turn
/// under 1e-5 (1 − cos, ~4e-3 rad), so a node whose P2G sums differ between the
/// paths in the last bits may stop one step apart, and the gap check then takes
/// a node in or out a step earlier. Measured on lavapipe (CAS and native
/// atomics, repeated runs): |dF|/Fmax 5.8e-5–1.3e-4, |dv|/vmax 1.5e-4–2.2e-4,
/// |dx|/h 1.9e-5–2.5e-5. A tighter stop (1e-6) made it worse (8.6e-4): f32
/// cannot settle it and the steps run to their limit.
#[test]
fn frictionless_oblique_disks_logistic_match_cpu() {
    for ctx in auto_context() {
        let m = frictionless_disks_with("logistic");
        let tag = format!("frictionless oblique disks, logistic normals [{}]", ctx.atomics.name());
        let mut cpu = CpuSolver::new(&m);
        let mut gpu = gpu_solver(&ctx, &m);
        let (a, b) = run_both(&mut cpu, &mut gpu, 80);
        let d = compare_particles(&m, &a, &b);
        eprintln!("{tag}: {d:?}");
        assert!(d.x <= 2.0 * X_TOL && d.v <= 2.0 * V_TOL && d.s <= S_TOL && d.f <= 25.0 * F_TOL, "{tag}: {d:?}");
        let tc = cpu.take_tally().unwrap();
        assert!(tc.max_penetration > 0.0, "{tag}: the gap check never saw an overlap");
    }
}

/// The block under tilted gravity on the rigid floor: Coulomb sliding (μ = 0.3
/// < tan 30°), the same held by static friction (μs = 0.8), and a specified
/// normal, from a pair row and with `normals = "specified"` (NORMALS = 4).
#[test]
fn coulomb_block_on_rigid_floor_matches_cpu() {
    let cases = [
        ("coulomb 0.3", COULOMB, AVGGRAD),
        ("coulomb 0.3 static 0.8", COULOMB_STATIC, AVGGRAD),
        ("coulomb 0.3 pair normal", COULOMB_SPECIFIED, AVGGRAD),
        ("coulomb 0.3 normals=specified", COULOMB_SPECIFIED, SPECIFIED),
        ("coulomb 0.3 dcheck", COULOMB, AVGGRAD_DCHECK),
    ];
    for ctx in contexts() {
        let mut mean_vx = Vec::new();
        for (name, row, mm) in cases {
            let m = slide(row, mm);
            let tag = format!("slide, {name} [{}]", ctx.atomics.name());
            let mut gpu = gpu_solver(&ctx, &m);
            let (a, tc) = compare_run(&m, &mut gpu, 300, &tag, 4);
            assert!(tc.friction_work > 0.0, "{tag}: no friction work");
            assert_eq!(tc.max_penetration > 0.0, m.params.dcheck != 0, "{tag}: penetration {}", tc.max_penetration);
            // Field 1 is the floor: pushed down, and dragged along +x by the block.
            assert!(
                tc.reaction[1][1] < 0.0 && tc.reaction[1][0] > 0.0,
                "{tag}: the block should push the floor down and along: {:?}",
                tc.reaction[1]
            );
            let block: Vec<(&Particle, &Particle)> = a.iter().zip(&m.particles).filter(|(p, _)| !m.fields[p.field as usize].rigid).collect();
            let vx = block.iter().map(|(p, _)| p.v[0] as f64).sum::<f64>() / block.len() as f64;
            let bottom: Vec<f64> = block.iter().filter(|(_, q)| q.x0[1] < 0.005).map(|(p, q)| (p.u[0] - q.u[0]) as f64).collect();
            let ux = bottom.iter().sum::<f64>() / bottom.len() as f64;
            mean_vx.push((vx, ux, 300.0 * m.dt));
        }
        eprintln!("slide [{}]: (mean block vx, mean bottom-row ux, t) {:?}", ctx.atomics.name(), mean_vx);
        // Static friction holds the bottom back more than sliding friction.
        assert!(mean_vx[1].1 < mean_vx[0].1, "{mean_vx:?}");
        // With the floor's own normal the block slides as theory says once
        // gravity is in: v = (g_t − μ g_n)(t − T/2) for the (1 − cos) ramp over T.
        let (vx, _, t) = mean_vx[2];
        let theory = (4.9 - 0.3 * 8.5) * (t - 0.0005);
        assert!((vx - theory).abs() < 0.1 * theory, "specified normal: mean vx {vx} vs {theory}");
    }
}

/// Imperfect interfaces (Nairn 2013) across the vibrating two-material bar:
/// imperfect in every direction, bonded (all perfect), frictionless-like
/// (perfect in compression only), mixed perfect and imperfect, and too stiff
/// for the time step (every node falls back to perfect); the pair computed
/// once (avggrad) and each field against the rest (owngrad). Particles and the
/// whole tally, interface energy and fallback nodes included.
#[test]
fn interface_bar_matches_cpu() {
    let cases = [
        ("imperfect", IMPERFECT, "avggrad"),
        ("bonded", BONDED, "avggrad"),
        ("open", OPEN, "avggrad"),
        ("mixed", MIXED, "avggrad"),
        ("stiff", STIFF, "avggrad"),
        ("imperfect owngrad", IMPERFECT, "owngrad"),
    ];
    for ctx in contexts() {
        for (name, d, normals) in cases {
            let m = interface_bar(d, normals);
            let tag = format!("interface bar, {name} [{}]", ctx.atomics.name());
            let mut gpu = gpu_solver(&ctx, &m);
            let (_, tc) = compare_run(&m, &mut gpu, 120, &tag, 4);
            // What each case must exercise (on the CPU; the GPU agrees above).
            let imperfect = d.iter().any(|&v| v > 0.0);
            assert_eq!(tc.friction_work, 0.0, "{tag}: the interface law does no friction work");
            assert_eq!(tc.max_penetration, 0.0, "{tag}");
            // Every node-step of the stiff interface falls back; the imperfect
            // ones fall back only where one field's mass share is small (m_red
            // shrinks faster than A_c there), never at all nodes.
            if name == "stiff" {
                assert_eq!(tc.interface_fallback_nodes, tc.contact_nodes, "{tag}");
                assert_eq!(tc.interface_energy, 0.0, "{tag}");
            } else if imperfect {
                assert!(tc.interface_energy > 0.0, "{tag}: no interface energy");
                assert!(tc.interface_fallback_nodes < tc.contact_nodes, "{tag}: every node fell back");
            } else {
                assert_eq!((tc.interface_energy, tc.interface_fallback_nodes), (0.0, 0), "{tag}");
            }
        }
    }
}

/// An interface with a rigid partner: the block of `slide` bonded to the rigid
/// floor through an imperfect interface (the traction acts on the block alone
/// and its reaction on the floor), and through one too stiff for the step.
/// The block starts sliding at 0.2 m/s, so the interface shears open by
/// ~1e-5 m: resting on it, the block would open it by only ~1e-7 m, some 50
/// ulp of x near 0.02, and the 1-ulp position differences between the paths
/// would jump its traction by 2% (measured so: velocities 2.6e-4 of the
/// largest apart after 200 steps, and CPU against CPU with x nudged by an ulp
/// as far; sliding, ≤ 5.9e-6).
#[test]
fn interface_on_rigid_floor_matches_cpu() {
    for ctx in contexts() {
        for (name, d) in [("imperfect", IMPERFECT), ("stiff", STIFF)] {
            let mut m = slide(&interface_row("block", "floor", d), AVGGRAD);
            for p in &mut m.particles {
                if !m.fields[p.field as usize].rigid {
                    p.v = [0.2, 0.0];
                }
            }
            let tag = format!("slide, interface {name} [{}]", ctx.atomics.name());
            let mut gpu = gpu_solver(&ctx, &m);
            let (_, tc) = compare_run(&m, &mut gpu, 200, &tag, 4);
            assert!(tc.reaction[1][1] < 0.0, "{tag}: the block should push the floor down: {:?}", tc.reaction[1]);
            if name == "stiff" {
                assert_eq!(tc.interface_fallback_nodes, tc.contact_nodes, "{tag}");
                assert_eq!(tc.interface_energy, 0.0, "{tag}");
            } else {
                assert!(tc.interface_energy > 0.0 && tc.interface_fallback_nodes < tc.contact_nodes, "{tag}: {tc:?}");
            }
        }
    }
}

// ---------------------------------------------------------------- options against their defaults

/// How far, in units of the CPU-vs-GPU tolerance, an option must move the
/// CPU's particles from the same run with the option at its default: a path
/// that ignored the option would then miss the other by at least this much
/// less one tolerance, and fail its comparison.
const EFFECT: f32 = 10.0;

/// `m`, which is `base` with one option changed, on both paths for `steps`
/// steps in each atomics mode (particles and the whole tally), and the CPU's
/// run of `base`, from which `m`'s particles must differ by EFFECT times some
/// tolerance. Returns the CPU tallies of `m` and of `base` (None: no adapter).
fn option_matches_cpu(what: &str, base: &Model, m: &Model, steps: usize) -> Option<(ContactTally, ContactTally)> {
    let mut cpu = None;
    for ctx in auto_context() {
        let mut gpu = gpu_solver(&ctx, m);
        let r = compare_run(m, &mut gpu, steps, &format!("{what} [{}]", ctx.atomics.name()), 4);
        cpu.get_or_insert(r);
    }
    let (with, tally) = cpu?;
    let (without, base_tally) = cpu_run(base, steps);
    let d = compare_particles(m, &with, &without);
    let effect = [d.x / X_TOL, d.v / V_TOL, d.s / S_TOL, d.f / F_TOL];
    eprintln!(
        "{what}: the option moves the CPU's particles by x {:.0}, v {:.0}, sigma {:.0}, F {:.0} times the tolerance",
        effect[0], effect[1], effect[2], effect[3]
    );
    assert!(
        effect.iter().any(|&e| e > EFFECT),
        "{what}: the option changes the CPU's particles by only {d:?}: a path that ignored it would still pass"
    );
    Some((tally, base_tally))
}

/// `normals = "maxvol"`: between two deformable fields (the one with more
/// volume at the node gives the normal; the oblique frictionless disks, where
/// the normal decides what slips) and against a rigid floor (the block's own
/// normal unless the floor has more volume; the Coulomb slide), each against
/// the same run with the default `avggrad`.
#[test]
fn maxvol_normals_match_cpu() {
    for (name, base, steps) in [
        ("frictionless oblique disks", frictionless_disks(), 80),
        ("slide, coulomb 0.3", slide(COULOMB, AVGGRAD), 150),
    ] {
        // The rigid floor's normal from its particles, where maxvol weighs it.
        let base = with_multimaterial(&base, |mm| mm.rigid_normals = RigidNormals::Particles);
        let m = with_multimaterial(&base, |mm| mm.normals = Normals::MaxVol);
        option_matches_cpu(&format!("{name}, maxvol"), &base, &m, steps);
    }
}

/// `rigid_normals = "geometry"` (the default) against `"particles"`: a block
/// driven into rigid bodies of every surface kind (a rotated rect, a polygon,
/// a disk, an ellipse), each moving, with the position check (the exact gap)
/// and without, and the rigid plate frictionless. The GPU's geometry.wgsl must
/// give the CPU's normals and gaps.
#[test]
fn rigid_geometry_matches_cpu() {
    let shapes = rigid_shapes();
    for (name, base, steps) in [
        ("rigid shapes, coulomb", shapes.clone(), 80),
        (
            "rigid shapes, coulomb, position check",
            with_multimaterial(&shapes, |mm| {
                mm.dcheck = true;
                mm.contact_position = Some(0.8);
            }),
            80,
        ),
        ("rigid plate, frictionless", rigid_plate("frictionless"), 60),
    ] {
        assert!(base.config.rigid_geometry, "{name}: geometry is the default");
        let particles = with_multimaterial(&base, |mm| mm.rigid_normals = RigidNormals::Particles);
        option_matches_cpu(&format!("{name}, rigid_normals geometry"), &particles, &base, steps);
    }
}

/// An elastic block falling onto four rigid bodies, one of each surface kind,
/// each moving up into it: a rotated rect, a triangle, a disk, an ellipse.
fn rigid_shapes() -> Model {
    let text = r#"
[run]
end_time = 1.0
output_interval = 0.1
cfl = 0.25
method = "USAVG+"
shape = "uGIMP"

[grid]
origin = [0.0, 0.0]
size = [1.0, 0.6]
cell = 0.025

[[material]]
name = "block"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "tools"
kind = "rigid"
velocity = [0.1, 1.5]

[[material]]
name = "round"
kind = "rigid"
velocity = { table = [[0.0, 0.0, 1.0], [0.01, -0.2, 2.0]] }

[[body]]
material = "block"
shape = { rect = { min = [0.05, 0.3], max = [0.95, 0.5] } }
velocity = [0.0, -1.0]

[[body]]
material = "tools"
shape = { rect = { min = [0.08, 0.15], max = [0.22, 0.25], angle = 25.0 } }

[[body]]
material = "tools"
shape = { polygon = [[0.3, 0.1], [0.45, 0.1], [0.36, 0.27]] }

[[body]]
material = "round"
shape = { disk = { center = [0.58, 0.19], radius = 0.08 } }

[[body]]
material = "round"
shape = { ellipse = { center = [0.82, 0.2], radii = [0.1, 0.05], angle = -20.0 } }

[multimaterial]

[[contact]]
law = "coulomb"
friction = 0.3
"#;
    model(text, "rigid_shapes.toml")
}

/// `rigid_bias` 2 and 0.5 (default 1) against a rigid partner, the only place
/// it enters: the rigid plate pressed into the block, frictionless, so the
/// normal decides the whole correction, with each normal method that weighs
/// the rigid normal against the block's (avggrad, maxgrad, maxvol), each
/// against the same normals with rigid_bias = 1.
#[test]
fn rigid_bias_matches_cpu() {
    for normals in [Normals::AvgGrad, Normals::MaxGrad, Normals::MaxVol] {
        let base = with_multimaterial(&rigid_plate("frictionless"), |mm| {
            mm.normals = normals;
            mm.rigid_normals = RigidNormals::Particles;
        });
        for bias in [2.0, 0.5] {
            let m = with_multimaterial(&base, |mm| mm.rigid_bias = bias);
            option_matches_cpu(&format!("rigid plate, frictionless, {}, rigid_bias {bias}", normals.name()), &base, &m, 60);
        }
    }
}

/// `vmin = 0.5`: no contact at nodes with less than half a cell of volume, so
/// the contact node count must fall well below vmin = 0's (measured: 578 to
/// 259 node-steps for the disks, 767 to 566 for the plate), by more than the
/// comparison's allowance, so an ignored vmin on one path fails the tally too.
#[test]
fn vmin_matches_cpu() {
    for (name, base, steps) in [
        ("two disks, stick", two_disks(Method::UsavgPlus, "uGIMP"), 80),
        ("rigid plate, frictionless", rigid_plate("frictionless"), 60),
    ] {
        let m = with_multimaterial(&base, |mm| mm.vmin = 0.5);
        let what = format!("{name}, vmin 0.5");
        let Some((with, without)) = option_matches_cpu(&what, &base, &m, steps) else {
            return;
        };
        let allowance = 4 + (NODE_COUNT_TOL * with.contact_nodes as f64) as u64;
        eprintln!(
            "{what}: contact node-steps {} with vmin 0, {} with 0.5",
            without.contact_nodes, with.contact_nodes
        );
        assert!(
            with.contact_nodes + EFFECT as u64 * allowance < without.contact_nodes,
            "{what}: vmin turned off too few contact nodes: {} with it, {} without",
            with.contact_nodes,
            without.contact_nodes
        );
    }
}

/// Contact under USL− (the benchmarks' method: its stress update reads the
/// grid velocities after the contact pass, just before G2P): the benchmark
/// contact case's law (Coulomb with the floor's normal on the pair, the slide),
/// stick between the disks and the frictionless oblique disks, each against
/// the same scene under the default USAVG+.
#[test]
fn contact_under_usl_minus_matches_cpu() {
    for (name, base, steps) in [
        ("slide, coulomb 0.3 pair normal", slide(COULOMB_SPECIFIED, AVGGRAD), 150),
        ("two disks, stick", two_disks(Method::UsavgPlus, "uGIMP"), 80),
        ("frictionless oblique disks", frictionless_disks(), 80),
    ] {
        let m = edited(&base, |s| s.run.method = Method::UslMinus);
        option_matches_cpu(&format!("{name}, USL-"), &base, &m, steps);
    }
}

/// The compacted contact pass: each list is exactly the set of nodes with two
/// or more fields present after the P2G before it (pass 1 builds it, pass 2
/// reuses it, pass 3 builds a new one after the second P2G), and the CPU's set
/// up to nodes at a mass floor.
#[test]
fn compacted_contact_list_is_the_cpu_multi_field_set() {
    for ctx in contexts() {
        for m in [
            two_disks(Method::UsavgPlus, "uGIMP"),
            rigid_plate("stick"),
            three_fields(),
            slide(COULOMB, AVGGRAD),
            two_disks(Method::Usf, "linear"),
        ] {
            let (m, t) = advanced(&m, 30);
            let mut cpu = CpuSolver::new(&m);
            let mut gpu = gpu_solver(&ctx, &m);
            assert_eq!(gpu.contact_dispatch(), ContactDispatch::Compacted, "{}: no indirect dispatch", ctx.describe());
            cpu.set_time(t);
            gpu.set_time(t);
            let mut passes = 0;
            for stage in stages(&m.config) {
                cpu.run_stage(stage).expect("stage");
                gpu.run_stage(stage).expect("stage");
                if let Stage::ContactCorrect(pass) = stage {
                    let what = format!("{} {:?} [{}]", m.scene.file, pass, ctx.atomics.name());
                    let n = check_contact_list(&what, &m, &mut gpu, &cpu.nodes().unwrap());
                    assert!(n > 0 && 4 * n < m.n_nodes(), "{what}: {n} of {} nodes listed", m.n_nodes());
                    passes += 1;
                }
            }
            // One list per P2G, not per pass.
            let p2gs = stages(&m.config).iter().filter(|s| matches!(s, Stage::P2g { .. })).count() as u64;
            assert!(passes >= 2);
            assert_eq!(gpu.contact_lists_built(), p2gs, "{}", m.scene.file);
            gpu.step().unwrap();
            assert_eq!(gpu.contact_lists_built(), 2 * p2gs, "{}", m.scene.file);
        }
    }
}

/// The fallback for adapters without indirect dispatch: `contact_correct`
/// over the whole grid, as the CPU loops.
#[test]
fn full_grid_contact_fallback_matches_cpu() {
    for ctx in auto_context() {
        let m = slide(COULOMB, AVGGRAD);
        let mut gpu = GpuSolver::with_contact_dispatch(ctx.clone(), &m, ContactDispatch::FullGrid).unwrap();
        assert_eq!(gpu.contact_dispatch(), ContactDispatch::FullGrid);
        assert!(gpu.contact_list().unwrap().is_none());
        compare_run(&m, &mut gpu, 100, &format!("slide, coulomb 0.3, full grid [{}]", ctx.atomics.name()), 4);
        assert_eq!(gpu.contact_lists_built(), 0);
    }
}

/// More contact nodes than one row of workgroups holds: the indirect dispatch
/// folds into rows (here of one workgroup, as a contact surface of over
/// 65535·64 nodes would on real limits) and still reaches every listed node.
#[test]
fn compacted_contact_dispatch_folds_into_rows() {
    // A wide block on a rigid floor, 1 mm cells: about 90 contact nodes.
    let text = r#"
[run]
end_time = 1.0
output_interval = 0.1
cfl = 0.25
method = "USF"
shape = "linear"
gravity = [4.9, -8.5]

[grid]
origin = [0.0, 0.0]
size = [0.1, 0.012]
cell = 0.001

[[material]]
name = "block"
kind = "elastic"
E = 1.0e6
nu = 0.33
rho = 1000.0

[[material]]
name = "floor"
kind = "rigid"

[[body]]
material = "floor"
shape = { rect = { min = [0.0, 0.0], max = [0.1, 0.003] } }

[[body]]
material = "block"
shape = { rect = { min = [0.005, 0.003], max = [0.095, 0.008] } }

[multimaterial]

[[contact]]
law = "coulomb"
friction = 0.3
"#;
    let m = model(text, "wide_block.toml");
    for ctx in auto_context() {
        let mut gpu = GpuSolver::with_contact_rows(ctx.clone(), &m, ContactDispatch::Compacted, 1).unwrap();
        let tag = format!("wide block, rows of one workgroup [{}]", ctx.atomics.name());
        let (_, tc) = compare_run(&m, &mut gpu, 20, &tag, 4);
        let mut cpu = CpuSolver::new(&m);
        for _ in 0..20 {
            cpu.step().unwrap();
        }
        let n = check_contact_list(&tag, &m, &mut gpu, &cpu.nodes().unwrap());
        assert!(n > 64, "{tag}: {n} contact nodes fit one workgroup");
        // Every listed node was corrected in every step's post-update pass.
        assert!(tc.contact_nodes > 20 * 64, "{tag}: {} contact node-steps", tc.contact_nodes);
    }
}

/// One step of the contact scene, comparing the grid after every stage: any
/// disagreement is pinned on the stage that made it.
#[test]
fn contact_step_matches_cpu_stage_by_stage() {
    let Some(ctx) = context(AtomicsMode::Auto) else {
        return;
    };
    for m in [
        single_body(Method::UslMinus, "linear"),
        two_disks(Method::UsavgPlus, "uGIMP"),
        rigid_plate("stick"),
        three_fields(),
        frictionless_disks(),
        slide(COULOMB, AVGGRAD),
        slide(COULOMB_SPECIFIED, SPECIFIED),
        interface_bar(IMPERFECT, "avggrad"),
        interface_bar(MIXED, "owngrad"),
        slide(&interface_row("block", "floor", IMPERFECT), AVGGRAD),
        edited(&slide(COULOMB_SPECIFIED, AVGGRAD), |s| s.run.method = Method::UslMinus),
    ] {
        let (m, t) = advanced(&m, 30);
        let mut cpu = CpuSolver::new(&m);
        let mut gpu = gpu_solver(&ctx, &m);
        cpu.set_time(t);
        gpu.set_time(t);
        for stage in stages(&m.config) {
            cpu.run_stage(stage).expect("stage");
            gpu.run_stage(stage).expect("stage");
            let d = compare_nodes(&m, &cpu.nodes().unwrap(), &gpu.nodes().unwrap());
            // Forces in cells at rest are tiny sums of large terms: compare them
            // against the largest force, as every quantity.
            assert_nodes_close(&format!("{} after {stage:?}", m.scene.file), &d, NODE_TOL);
            let pd = compare_particles(&m, &cpu.particles().unwrap(), &gpu.particles().unwrap());
            assert!(pd.within_tolerance(), "{} after {stage:?}: {pd:?}", m.scene.file);
        }
    }
}

/// A particle that leaves the grid is reported at the next readback, naming the
/// same particle as the CPU.
#[test]
fn particle_fault_is_reported_like_the_cpu() {
    let Some(ctx) = context(AtomicsMode::Auto) else {
        return;
    };
    let mut m = single_body(Method::Usf, "linear");
    // Throw the block at the slip wall fast enough to leave the grid... through
    // the free top: give every particle a large upward speed.
    for p in &mut m.particles {
        p.v = [0.0, 40.0];
    }
    let mut cpu = CpuSolver::new(&m);
    let mut gpu = gpu_solver(&ctx, &m);
    let mut cpu_err = None;
    for _ in 0..400 {
        if let Err(e) = cpu.step() {
            cpu_err = Some(e);
            break;
        }
        gpu.step().unwrap();
    }
    let cpu_err = cpu_err.expect("the CPU run should have failed");
    gpu.step().unwrap();
    let gpu_err = gpu.particles().expect_err("the GPU run should report the fault");
    eprintln!("CPU: {cpu_err}\nGPU: {gpu_err}");
    match (&cpu_err, &gpu_err) {
        (SolverError::Unstable { particle: a, .. }, SolverError::Unstable { particle: b, what, .. }) => {
            assert_eq!(a, b, "CPU and GPU name different particles");
            assert!(what.contains("left the grid"), "{what}");
        }
        _ => panic!("unexpected errors: {cpu_err:?} / {gpu_err:?}"),
    }
}

/// Dispatches over 65535 workgroups fold into rows; a grid with more than
/// 65535·64 node words is reset and scattered correctly at its far corner.
#[test]
fn large_dispatch_reaches_every_node() {
    assert_eq!(dispatch_size(64, 65535).unwrap(), (1, 1));
    assert_eq!(dispatch_size(65535 * 64, 65535).unwrap(), (65535, 1));
    assert_eq!(dispatch_size(65535 * 64 + 1, 65535).unwrap(), (65535, 2));
    assert!(dispatch_size(u32::MAX, 16).is_err());
    let Some(ctx) = context(AtomicsMode::Auto) else {
        return;
    };
    let text = r#"
[run]
end_time = 1.0
output_interval = 0.1
method = "USF"
shape = "linear"

[grid]
origin = [0.0, 0.0]
size = [1.0, 1.0]
cells = [1000, 1000]

[[material]]
name = "m"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[body]]
material = "m"
shape = { rect = { min = [0.99, 0.99], max = [0.998, 0.998] } }
"#;
    let m = model(text, "large.toml");
    let words = m.n_nodes() * m.config.node_stride();
    assert!(words > 65535 * 64, "{words} words do not need a 2D dispatch");
    let mut gpu = gpu_solver(&ctx, &m);
    let p2g = Stage::P2g { forces: false };
    // Scatter twice, then reset and scatter once: a reset that missed the far
    // end of the buffer would leave twice the mass there.
    gpu.run_stage(p2g).expect("stage");
    gpu.run_stage(p2g).expect("stage");
    gpu.run_stage(Stage::ResetGrid).expect("stage");
    gpu.run_stage(p2g).expect("stage");
    let mut cpu = CpuSolver::new(&m);
    cpu.run_stage(Stage::ResetGrid).expect("stage");
    cpu.run_stage(p2g).expect("stage");
    let (a, b) = (cpu.nodes().unwrap(), gpu.nodes().unwrap());
    let total = |v: &[f32]| v.iter().step_by(m.config.node_stride()).map(|x| *x as f64).sum::<f64>();
    let (ma, mb) = (total(&a), total(&b));
    assert!(ma > 0.0 && ((ma - mb) / ma).abs() < 1e-5, "total nodal mass cpu {ma} gpu {mb}");
    assert_nodes_close("large grid P2G", &compare_nodes(&m, &a, &b), NODE_TOL);
}

/// Where the node kernels sweep the box the scatters touched: a small block
/// flying across a large grid, two fields (two bodies side by side) and every
/// method (USL+ and USAVG+ scatter twice a step): the whole node buffer read
/// back matches the CPU's after every few steps (zero outside the box, and no
/// mass left behind where the block was), and so do the particles.
#[test]
fn node_kernels_sweep_the_touched_box() {
    for ctx in auto_context() {
        for method in Method::ALL {
            let text = format!(
                r#"
[run]
end_time = 1.0
output_interval = 0.1
cfl = 0.3
method = "{}"
shape = "uGIMP"

[grid]
origin = [0.0, 0.0]
size = [2.0, 1.5]
cell = 0.02
bc = {{ bottom = "fixed", left = "slip" }}

[[material]]
name = "a"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "b"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[multimaterial]
normals = "avggrad"

[[contact]]
law = "stick"

[[body]]
material = "a"
shape = {{ rect = {{ min = [0.3, 0.3], max = [0.42, 0.4] }} }}
velocity = [25.0, 15.0]
velocity_sine = {{ amplitude = [2.0, 2.0], direction = [1.0, 0.0], wavelength = 0.24 }}

[[body]]
material = "b"
shape = {{ rect = {{ min = [0.42, 0.3], max = [0.5, 0.4] }} }}
velocity = [25.0, 15.0]
"#,
                method_name(method)
            );
            let m = model(&text, "flying_block.toml");
            let mut cpu = CpuSolver::new(&m);
            let mut gpu = gpu_solver(&ctx, &m);
            let tag = format!("{} [{}]", method.name(), ctx.describe());
            if !ctx.is_gl() {
                assert!(gpu.sweeps_region(), "{tag}: the node kernels sweep the whole grid");
            }
            for round in 0..4 {
                let (a, b) = run_both(&mut cpu, &mut gpu, 20);
                let what = format!("flying block {tag} after {} steps", 20 * (round + 1));
                assert_particles_close(&what, compare_particles(&m, &a, &b));
                let (na, nb) = (cpu.nodes().unwrap(), gpu.nodes().unwrap());
                // Nodes the CPU holds no value at are zero on the GPU, exactly.
                let len = m.fields.len() * m.config.node_stride();
                let stale = na
                    .chunks(len)
                    .zip(nb.chunks(len))
                    .filter(|(x, y)| x.iter().all(|v| *v == 0.0) && y.iter().any(|v| *v != 0.0))
                    .count();
                assert_eq!(stale, 0, "{what}: GPU values at nodes the CPU holds none at");
                // Steps apart, round-off from the atomics' order has grown past NODE_TOL.
                assert_nodes_close(&what, &compare_nodes(&m, &na, &nb), 1e-3);
            }
            // The block crossed many cells, so stale boxes would show.
            let p = gpu.particles().unwrap();
            assert!(p.iter().all(|q| q.u[0] > 5.0 * m.params.cell_x), "{tag}: the block did not move far");
        }
    }
}

/// Errors name what was wanted and what exists, instead of panicking.
#[test]
fn adapter_errors_are_clear() {
    let opts = GpuOptions {
        adapter: Some("no-such-adapter-anywhere".into()),
        ..Default::default()
    };
    match GpuContext::new(&opts) {
        Err(e @ GpuError::NoAdapter { .. }) => {
            let msg = e.to_string();
            eprintln!("{msg}");
            assert!(msg.contains("no-such-adapter-anywhere"), "{msg}");
        }
        Err(e) => panic!("expected NoAdapter, got {e}"),
        Ok(_) => panic!("an adapter matched a name that does not exist"),
    }
    eprintln!("{}", mmpm::gpu::format_adapters());
}

// ---------------------------------------------------------------- GL

/// The GL backend (Mesa llvmpipe through EGL: compute, integer atomics, no
/// float atomics) with the CAS fallback, against the CPU.
#[test]
fn gl_backend_with_cas_matches_cpu() {
    let gl = GpuOptions {
        backend: BackendChoice::Gl,
        atomics: AtomicsMode::Cas,
        ..Default::default()
    };
    let Some(ctx) = gpu_or_skip(&gl) else {
        return;
    };
    eprintln!("GL context: {}", ctx.describe());
    assert!(ctx.is_gl());
    // Native atomics on this adapter: a clear error, not a panic.
    if !ctx.adapter.features().contains(wgpu::Features::SHADER_FLOAT32_ATOMIC) {
        let e = GpuContext::new(&GpuOptions {
            atomics: AtomicsMode::Native,
            ..gl.clone()
        })
        .expect_err("native atomics on GL");
        eprintln!("{e}");
        assert!(matches!(e, GpuError::MissingFeature { .. }), "{e}");
    }
    for m in [single_body(Method::UsavgPlus, "uGIMP"), two_disks(Method::UsavgPlus, "uGIMP")] {
        let (mc, t) = advanced(&m, 20);
        assert_nodes_close(&format!("GL P2G {}", m.scene.file), &p2g_diff(&ctx, &mc, t), NODE_TOL);
        let mut cpu = CpuSolver::new(&m);
        let mut gpu = gpu_solver(&ctx, &m);
        let (a, b) = run_both(&mut cpu, &mut gpu, 30);
        assert_particles_close(&format!("GL 30 steps {}", m.scene.file), compare_particles(&m, &a, &b));
    }
    // Frictional contact through the compacted pass: the indirect dispatch
    // (and the list its arguments come from) works on GL.
    eprintln!(
        "GL limits: {} storage buffers per stage",
        ctx.device.limits().max_storage_buffers_per_shader_stage
    );
    for (m, steps) in [
        (slide(COULOMB_SPECIFIED, AVGGRAD), 150),
        (frictionless_disks(), 60),
        (interface_bar(IMPERFECT, "avggrad"), 120),
        (interface_bar(STIFF, "avggrad"), 60),
    ] {
        let mut gpu = gpu_solver(&ctx, &m);
        assert_eq!(
            gpu.contact_dispatch(),
            ContactDispatch::Compacted,
            "GL: no indirect dispatch on {}",
            ctx.describe()
        );
        compare_run(&m, &mut gpu, steps, &format!("GL {}", m.scene.file), 4);
        let (mc, t) = advanced(&m, steps);
        let mut cpu = CpuSolver::new(&mc);
        let mut gpu = gpu_solver(&ctx, &mc);
        cpu.set_time(t);
        gpu.set_time(t);
        for stage in stages(&mc.config) {
            cpu.run_stage(stage).expect("stage");
            gpu.run_stage(stage).expect("stage");
            if let Stage::ContactCorrect(pass) = stage {
                check_contact_list(&format!("GL {} {pass:?}", mc.scene.file), &mc, &mut gpu, &cpu.nodes().unwrap());
            }
        }
    }
}

#[test]
fn backend_names_the_adapter_and_mode() {
    let m = single_body(Method::Usf, "linear");
    for ctx in contexts() {
        let b = gpu_solver(&ctx, &m).backend();
        eprintln!("{b}");
        let want = if ctx.atomics == AtomicsMode::Native {
            "native f32 atomics"
        } else {
            "CAS atomics"
        };
        assert!(b.contains(want), "{b}: want '{want}'");
    }
}

/// What each atomics option opens: Auto is native f32 atomics exactly where the
/// adapter has SHADER_FLOAT32_ATOMIC (else CAS), CAS is CAS, and Native opens
/// where the adapter has the feature and is a clear error elsewhere. Under CI
/// (lavapipe) native atomics must be there: the comparisons' native half.
#[test]
fn atomics_modes_resolve_as_the_adapter_allows() {
    let (Some(auto), Some(cas)) = (context(AtomicsMode::Auto), context(AtomicsMode::Cas)) else {
        return;
    };
    // `context` has checked both on creation; check once more here, visibly.
    check_resolved(AtomicsMode::Auto, &auto);
    check_resolved(AtomicsMode::Cas, &cas);
    assert_eq!(cas.atomics, AtomicsMode::Cas);
    let float_atomics = auto.adapter.features().contains(wgpu::Features::SHADER_FLOAT32_ATOMIC);
    eprintln!("auto: {}; cas: {}; SHADER_FLOAT32_ATOMIC: {float_atomics}", auto.describe(), cas.describe());
    match GpuContext::new(&GpuOptions {
        atomics: AtomicsMode::Native,
        ..Default::default()
    }) {
        Ok(native) => {
            check_resolved(AtomicsMode::Native, &native);
            assert!(
                float_atomics,
                "native atomics opened on {}, but Auto chose an adapter without them",
                native.describe()
            );
        }
        Err(e) => {
            eprintln!("native: {e}");
            assert!(!float_atomics, "Auto found SHADER_FLOAT32_ATOMIC but Native failed: {e}");
            assert!(matches!(e, GpuError::MissingFeature { .. }), "{e}");
        }
    }
    if !float_atomics {
        skip::skip(&format!("native f32 atomics: {} lacks SHADER_FLOAT32_ATOMIC", auto.describe()));
    }
}

/// Per-stage GPU timings through timestamp queries, where the adapter has them.
#[test]
fn stage_timings_cover_the_step() {
    let opts = GpuOptions {
        timestamps: true,
        ..Default::default()
    };
    let Some(ctx) = gpu_or_skip(&opts) else {
        return;
    };
    let m = two_disks(Method::UsavgPlus, "uGIMP");
    let mut gpu = gpu_solver(&ctx, &m);
    for _ in 0..3 {
        gpu.step().unwrap();
    }
    match gpu.stage_timings().unwrap() {
        None => {
            assert!(
                !ctx.adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY),
                "timestamps asked for and available, but none taken"
            );
            eprintln!("no timestamp queries on {}", ctx.describe());
        }
        Some(t) => {
            let names: Vec<&str> = t.iter().map(|(n, _)| *n).collect();
            let want: Vec<&str> = stages(&m.config).iter().map(|s| s.name()).collect();
            assert_eq!(names, want);
            assert!(t.iter().all(|(_, s)| s.is_finite() && *s >= 0.0), "{t:?}");
            eprintln!(
                "stage timings on {}: {:?}",
                ctx.describe(),
                t.iter().map(|(n, s)| format!("{n} {:.1} us", s * 1e6)).collect::<Vec<_>>()
            );
        }
    }
}

/// Pipelines are built per distinct (kernel, constants): USAVG+ with contact
/// runs 16 stages on 12 kernels (reset_grid, p2g, update_stress and
/// swap_positions twice, keep_positions once; the
/// three contact passes on one pipeline, which reads its pass from a uniform;
/// and the two list builders of the compacted contact pass), 14 with the two
/// variants of region_args where the node kernels sweep the touched box, and
/// a second solver on the device builds none.
#[test]
fn one_pipeline_per_distinct_kernel() {
    let Some(ctx) = gpu_or_skip(&GpuOptions::default()) else {
        return;
    };
    let m = two_disks(Method::UsavgPlus, "uGIMP");
    assert_eq!(stages(&m.config).len(), 16);
    let a = gpu_solver(&ctx, &m);
    let n = if a.contact_dispatch() == ContactDispatch::Compacted { 12 } else { 10 } + if a.sweeps_region() { 2 } else { 0 };
    assert_eq!(ctx.pipelines_built(), n);
    let _b = gpu_solver(&ctx, &m);
    assert_eq!(ctx.pipelines_built(), n);
}

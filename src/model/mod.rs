//! Scene → Model: particles, fields, grid extents, material and contact tables, and
//! the `#[repr(C)]` layouts that cross the CPU/GPU boundary (each mirrored by one
//! WGSL struct in `shaders/common.wgsl`).

use crate::scene::{Bc, BodySpec, ContactLaw, Lattice, MaterialKind, Method, MultimaterialSpec, RigidNormals, Scene, SceneError, ShapeFunction};
use bytemuck::{Pod, Zeroable};

mod geometry;
mod memory;
pub use geometry::*;
pub use memory::*;

/// Most materials and field groups the kernels' fixed-size tables hold (in
/// the dense node layout every field is its own group).
pub const MAX_MATERIALS: usize = 16;
pub const MAX_FIELDS: usize = 16;
const _: () = assert!(MAX_FIELDS == crate::scene::MAX_SLOTS as usize);

/// A sparse node slot's tag: (TAG_FIELD_END − field) << TAG_GROUP_BITS |
/// group, 0 for an empty slot. Lower fields have higher tags, so
/// `claim_slots`' atomic-max insertion leaves a node's lowest fields in
/// ascending order, whatever order the particles arrive in: the slots lie as
/// the dense layout's fields do, and an overfull node drops the same fields
/// on every path.
pub const TAG_GROUP_BITS: u32 = 4;
pub const TAG_FIELD_END: u32 = (1 << (32 - TAG_GROUP_BITS)) - 1;
/// Most fields the sparse layout tells apart.
pub const MAX_SPARSE_FIELDS: usize = TAG_FIELD_END as usize - 1;

/// One material point. Mirrors `struct Particle` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Particle {
    /// Displacement from `x0`. Stored instead of the position so that slow,
    /// quasi-static motion accumulates exactly: in f32 a position near 0.02 m
    /// has a 2e-9 m resolution, and per-step moves below half of it are lost.
    pub u: [f32; 2],
    pub v: [f32; 2],
    /// Initial position, for the displacement contact vector.
    pub x0: [f32; 2],
    /// uGIMP half-width of the particle domain in x and y.
    pub half: [f32; 2],
    /// Displacement gradient H = F − I, row major: Hxx, Hxy, Hyx, Hyy (Fzz = 1 in
    /// plane strain). Stored instead of F so that small strains keep f32 precision:
    /// F itself near I would round every strain to multiples of 6e-8.
    pub disp_grad: [f32; 4],
    /// Cauchy stress: xx, yy, xy, zz.
    pub stress: [f32; 4],
    pub mass: f32,
    /// Initial volume (includes the thickness).
    pub vol0: f32,
    pub material: u32,
    pub field: u32,
}

impl Particle {
    /// Current position x0 + u (the WGSL twin is `position` in common.wgsl).
    #[inline(always)]
    pub fn position(&self) -> [f32; 2] {
        [self.x0[0] + self.u[0], self.x0[1] + self.u[1]]
    }
}

/// Material constants as the kernels see them. Mirrors `struct Material`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct MaterialGpu {
    pub lambda: f32,
    pub mu: f32,
    /// KIND_*.
    pub kind: u32,
    pub field: u32,
    /// Plastic only (0 otherwise): σ_y(ε̄) = yield_stress (1 + hard_k ε̄)^hard_n.
    pub yield_stress: f32,
    pub hard_k: f32,
    pub hard_n: f32,
    pub _pad: f32,
}

pub const KIND_NEO_HOOKEAN: u32 = 0;
pub const KIND_LINEAR: u32 = 1;
pub const KIND_RIGID: u32 = 2;
/// J2 plasticity on the neo-Hookean law; its particles carry a plastic state
/// (`PlasticState`).
pub const KIND_PLASTIC: u32 = 3;

/// Per-particle state of the plastic law: b^e_xx − 1, b^e_yy − 1, b^e_xy (the
/// elastic left Cauchy–Green tensor; b^e_zz follows from det b^e = J²) and the
/// equivalent plastic strain ε̄. Kept in a buffer of its own, only in scenes
/// with a plastic material, so other scenes keep 80 B per particle.
pub type PlasticState = [f32; 4];

/// Contact law codes in the field-pair table.
pub const LAW_SINGLE: u32 = 0;
pub const LAW_STICK: u32 = 1;
pub const LAW_FRICTIONLESS: u32 = 2;
pub const LAW_COULOMB: u32 = 3;
pub const LAW_INTERFACE: u32 = 4;

/// The contact law of one ordered field pair (a, b). Mirrors `struct PairLaw`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PairLaw {
    pub law: u32,
    /// Dynamic (sliding) and static Coulomb coefficients.
    pub friction: f32,
    pub static_friction: f32,
    /// 1 when the pair has a fixed normal (from a into b) instead of the method's.
    pub specified: u32,
    pub normal: [f32; 2],
    /// Imperfect interface stiffnesses (stress per length; −1 perfect, 0 free):
    /// tangential, normal in tension, normal in compression.
    pub dt: f32,
    pub dn_tension: f32,
    pub dn_compression: f32,
    pub _pad: [f32; 3],
}

/// Quantities stored per (field, node), in this order. Single-field scenes keep
/// only the first five: volumes, gradients and contact vectors only serve contact.
pub mod node {
    pub const MASS: usize = 0;
    pub const PX: usize = 1;
    pub const PY: usize = 2;
    pub const FX: usize = 3;
    pub const FY: usize = 4;
    pub const VOL: usize = 5;
    pub const GX: usize = 6;
    pub const GY: usize = 7;
    pub const CX: usize = 8;
    pub const CY: usize = 9;
    pub const STRIDE_SINGLE: usize = 5;
    pub const STRIDE_CONTACT: usize = 10;
}

/// Grid and run constants for every kernel. Mirrors `struct Params`. Scalars
/// only, so the uniform layout has no padding surprises.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Params {
    pub origin_x: f32,
    pub origin_y: f32,
    pub cell_x: f32,
    pub cell_y: f32,
    /// Nodes per row and column, including one ghost layer on each side.
    pub nodes_x: u32,
    pub nodes_y: u32,
    pub cells_x: u32,
    pub cells_y: u32,
    pub n_particles: u32,
    pub n_nodes: u32,
    /// Field slots per node: every field in the dense layout, a few tagged
    /// ones in the sparse layout (`sparse`).
    pub n_slots: u32,
    pub node_stride: u32,
    pub bc_left: u32,
    pub bc_right: u32,
    pub bc_bottom: u32,
    pub bc_top: u32,
    pub thickness: f32,
    pub flip: f32,
    /// Masses below this are treated as empty (relative to a full cell's mass).
    pub mass_floor: f32,
    pub vmin_volume: f32,
    pub rigid_bias: f32,
    pub contact_position: f32,
    /// Rigid fields carry volume as "mass": their emptiness threshold.
    pub volume_floor: f32,
    /// 1 when the gap check (`dcheck`) is on.
    pub dcheck: u32,
    /// Rows of the per-group tables (laws, rigid velocities).
    pub n_groups: u32,
    /// 1 when node slots are tagged with their fields (`TAG_GROUP_BITS`).
    pub sparse: u32,
    pub _pad0: u32,
    pub _pad1: u32,
}

pub const BC_FREE: u32 = 0;
pub const BC_SLIP: u32 = 1;
pub const BC_FIXED: u32 = 2;

/// What changes from step to step. Mirrors `struct StepParams`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct StepParams {
    pub time: f32,
    pub dt: f32,
    pub gravity_x: f32,
    pub gravity_y: f32,
    /// Per field group: (vx, vy, 1 if rigid else 0, 0).
    pub field_velocity: [[f32; 4]; MAX_FIELDS],
    /// Per rigid group: its displacement since time 0 (dx, dy, 0, 0), which
    /// moves its exact surfaces (physics::geometry).
    pub field_shift: [[f32; 4]; MAX_FIELDS],
}

/// `Model::particle_group` from the tables alone (for solver loops).
#[inline(always)]
pub fn particle_group(params: &Params, materials: &[MaterialGpu], p: &Particle) -> usize {
    if params.sparse != 0 {
        materials[p.material as usize].field as usize
    } else {
        p.field as usize
    }
}

/// The tag a sparse slot holding `field` of `group` carries.
#[inline(always)]
pub fn slot_tag(field: u32, group: usize) -> u32 {
    ((TAG_FIELD_END - field) << TAG_GROUP_BITS) | group as u32
}

/// The group of a tagged slot.
#[inline(always)]
pub fn tag_group(tag: u32) -> usize {
    (tag & ((1 << TAG_GROUP_BITS) - 1)) as usize
}

/// The field of a tagged slot (`None`: empty).
#[inline(always)]
pub fn tag_field(tag: u32) -> Option<u32> {
    (tag != 0).then(|| TAG_FIELD_END - (tag >> TAG_GROUP_BITS))
}

/// Where a node's fields lie in the node buffer: slot = field (dense, `tags`
/// empty), or `k` tagged slots a node followed by its overflow word
/// (`Params::sparse`). The WGSL twins are `field_slot`, `slot_group` and
/// `slot_field` in common.wgsl.
#[derive(Clone, Copy)]
pub struct NodeSlots<'a> {
    pub tags: &'a [u32],
    pub k: usize,
}

impl<'a> NodeSlots<'a> {
    pub fn new(params: &Params, tags: &'a [u32]) -> Self {
        NodeSlots {
            tags: if params.sparse != 0 { tags } else { &[] },
            k: params.n_slots as usize,
        }
    }
    /// Words of `tags` per node: the slots' tags and the overflow word.
    pub fn words(k: usize) -> usize {
        k + 1
    }
    /// The slot that holds `field` (of `group`) at `node`; `None` where the
    /// node overflowed without it.
    #[inline(always)]
    pub fn slot(&self, node: usize, field: u32, group: usize) -> Option<usize> {
        if self.tags.is_empty() {
            return Some(field as usize);
        }
        self.slot_of_tag(node, slot_tag(field, group))
    }
    /// The slot that holds `tag` (model::slot_tag) at `node` in the sparse
    /// layout, comparing 4, 8 or 16 tags at once (the fewest that cover the
    /// slots) instead of stopping at the first match: no branch on where the
    /// field is.
    #[inline(always)]
    pub fn slot_of_tag(&self, node: usize, tag: u32) -> Option<usize> {
        match self.k {
            0..=4 => self.slot_in_lanes::<4>(node, tag),
            5..=8 => self.slot_in_lanes::<8>(node, tag),
            _ => self.slot_in_lanes::<16>(node, tag),
        }
    }
    /// `slot_of_tag` with `L` ≥ k lanes: those past the node's slots (its
    /// overflow word, the next node's tags) are masked off.
    #[inline(always)]
    fn slot_in_lanes<const L: usize>(&self, node: usize, tag: u32) -> Option<usize> {
        debug_assert!(self.k <= L && !self.tags.is_empty());
        let o = node * (self.k + 1);
        let mut hits = 0u32;
        match self.tags.get(o..o + L) {
            Some(r) => {
                let r: &[u32; L] = r.try_into().expect("L tags");
                for (l, &t) in r.iter().enumerate() {
                    hits |= ((t == tag) as u32) << l;
                }
            }
            // The buffer's last nodes.
            None => {
                for (l, &t) in self.tags[o..o + self.k].iter().enumerate() {
                    hits |= ((t == tag) as u32) << l;
                }
            }
        }
        hits &= (1u32 << self.k) - 1;
        (hits != 0).then(|| hits.trailing_zeros() as usize)
    }
    /// The group of the field in `slot` (`None`: empty).
    #[inline(always)]
    pub fn group(&self, node: usize, slot: usize) -> Option<usize> {
        if self.tags.is_empty() {
            return Some(slot);
        }
        let t = self.tags[node * (self.k + 1) + slot];
        (t != 0).then(|| tag_group(t))
    }
    /// The field in `slot` (`None`: empty).
    #[inline(always)]
    pub fn field(&self, node: usize, slot: usize) -> Option<u32> {
        if self.tags.is_empty() {
            return Some(slot as u32);
        }
        tag_field(self.tags[node * (self.k + 1) + slot])
    }
}

/// One velocity field: the materials that move as one body on the grid. A
/// field group has the same description: the fields that share the rows of
/// the law table and (rigid) one prescribed velocity. In the dense layout each
/// field is its own group; in the sparse layout with `fields = "body"`, each
/// material's bodies are one group.
#[derive(Debug, Clone)]
pub struct Field {
    pub name: String,
    pub rigid: bool,
    /// The rigid material of a rigid field (its velocity in time).
    pub rigid_material: Option<usize>,
    /// Its group (a group's own index).
    pub group: u32,
}

/// Which stages the step needs, decided once from the scene so that kernels and
/// loops are built for exactly the options in use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepConfig {
    pub method: Method,
    pub shape: ShapeFunction,
    /// Field slots per node (`Params::n_slots`).
    pub n_slots: u32,
    /// Rows of the per-group tables.
    pub n_groups: u32,
    /// Node slots tagged with their fields (`Params::sparse`).
    pub sparse: bool,
    /// Multimaterial mode with contact between fields.
    pub contact: Option<MultimaterialSpec>,
    pub has_rigid: bool,
    /// Contact against rigid partners takes normals (and position-check gaps)
    /// from their exact surfaces (`Model::geometry`).
    pub rigid_geometry: bool,
    /// Contact normals from a regression of the particles a node sees
    /// (`normals = "logistic"`).
    pub regression: bool,
    /// Gaps against rigid partners from the deformable particles and the
    /// exact surfaces: `rigid_geometry` with the gap check by displacements
    /// (no `contact_position`), which a rigid field's uniform motion would
    /// otherwise make a comparison of displacements alone.
    pub rigid_particle_gap: bool,
    /// Which contact quantities P2G scatters (none without contact).
    pub scatter: ContactScatter,
    /// Some material is plastic: the mean-dilatation stages run and the cell
    /// sums (`CELL_*`) are kept.
    pub plastic: bool,
}

/// Sums per (cell, field) of the mean dilatation, in this order (cells are
/// numbered by their lower-left node): volume and volume × tr L of the
/// plastic particles (`CellDilatation`), volume and volume × in-plane mean
/// stress (`CellStress`).
pub mod cell {
    pub const DIL_VOL: usize = 0;
    pub const DIL: usize = 1;
    pub const STRESS_VOL: usize = 2;
    pub const STRESS: usize = 3;
    pub const STRIDE: usize = 4;
}

/// The contact quantities a scene's contact laws and options read; P2G
/// scatters only those (each is 9 atomic adds per particle with uGIMP).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ContactScatter {
    /// VOL: the Vmin check, volume-based normals, interface areas, the choice
    /// between several rigid fields.
    pub volume: bool,
    /// GX, GY: normals from volume gradients (pairs without a fixed normal).
    pub gradient: bool,
    /// CX, CY: the gap check and interface openings.
    pub vector: bool,
}

impl ContactScatter {
    /// Everything, for a contact scene whose needs are not worked out (tests).
    pub const ALL: ContactScatter = ContactScatter {
        volume: true,
        gradient: true,
        vector: true,
    };

    fn for_scene(mm: &MultimaterialSpec, laws: &[PairLaw], nf: usize, rigid_fields: usize) -> ContactScatter {
        // Every ordered pair of groups; a group's own pair is `single` unless
        // its bodies meet each other.
        let pairs = || 0..nf * nf;
        let interface = pairs().any(|k| laws[k].law == LAW_INTERFACE);
        // A law that moves with the centre of mass needs no normal.
        let computed_normals = pairs().any(|k| laws[k].law != LAW_SINGLE && laws[k].specified == 0);
        let volume_normals = matches!(
            mm.normals,
            crate::scene::Normals::MaxVol | crate::scene::Normals::AvgGrad | crate::scene::Normals::Logistic
        );
        ContactScatter {
            volume: mm.vmin > 0.0 || interface || rigid_fields > 1 || (computed_normals && volume_normals),
            // An interface's area at bonding comes from the volume gradients.
            gradient: computed_normals || interface,
            vector: mm.dcheck || interface,
        }
    }
}

/// Whether any pair of fields takes its normal from the regression: a pair
/// with a computed normal whose partners are both deformable (or, with
/// `rigid_normals = "particles"`, rigid too). Else no particle bins are built.
fn regression_pairs(mm: &MultimaterialSpec, laws: &[PairLaw], fields: &[Field]) -> bool {
    let nf = fields.len();
    let particles = mm.rigid_normals == crate::scene::RigidNormals::Particles;
    (0..nf).any(|a| {
        (0..nf).any(|b| {
            let l = &laws[a * nf + b];
            l.law != LAW_SINGLE && l.specified == 0 && (particles || !(fields[a].rigid || fields[b].rigid))
        })
    })
}

impl Model {
    /// Whether some material is plastic: then every particle has a plastic
    /// state (zero for the others) and the mean-dilatation stages run.
    pub fn has_plastic(&self) -> bool {
        self.config.plastic
    }

    /// f32 words of the cell sums: `cell::STRIDE` per (node, field) with a
    /// plastic material, none otherwise.
    pub fn cell_words(&self) -> usize {
        if self.has_plastic() {
            self.n_nodes() * self.config.n_groups as usize * cell::STRIDE
        } else {
            0
        }
    }

    /// The initial plastic states: one per particle where some material is
    /// plastic, none otherwise.
    pub fn initial_plastic(&self) -> Vec<PlasticState> {
        if self.has_plastic() {
            vec![[0.0; 4]; self.particles.len()]
        } else {
            Vec::new()
        }
    }

    /// Whether some pair of fields is joined by an imperfect interface.
    pub fn has_interfaces(&self) -> bool {
        self.config.contact.is_some() && self.laws.iter().any(|l| l.law == LAW_INTERFACE)
    }
}

impl StepConfig {
    pub fn node_stride(&self) -> usize {
        if self.contact.is_some() {
            node::STRIDE_CONTACT
        } else {
            node::STRIDE_SINGLE
        }
    }
    /// USL methods use the stress from the end of the last step, so the internal
    /// force scatter joins P2G; USF and USAVG+ update stress in between.
    /// Whether the particles are binned by node after each P2G (for
    /// `regression` and `rigid_particle_gap`).
    pub fn bins(&self) -> bool {
        self.regression || self.rigid_particle_gap
    }
    /// See [`Method::keeps_positions`].
    pub fn keeps_positions(&self) -> bool {
        self.method.keeps_positions()
    }
    pub fn forces_in_p2g(&self) -> bool {
        matches!(self.method, Method::UslMinus | Method::UslPlus)
    }
}

/// Bytes a particle's kept start-of-step displacement takes with USL+ and
/// USAVG+ ([`Method::keeps_positions`]), on either path.
pub const KEPT_POSITION_BYTES: usize = std::mem::size_of::<[f32; 2]>();

/// The validated, discretised problem that both solver paths start from.
#[derive(Debug, Clone)]
pub struct Model {
    pub scene: Scene,
    pub particles: Vec<Particle>,
    pub materials: Vec<MaterialGpu>,
    pub fields: Vec<Field>,
    /// The field groups: the rows of the law table and the rigid velocities.
    pub groups: Vec<Field>,
    /// Contact law for each ordered group pair, `n_groups × n_groups`.
    pub laws: Vec<PairLaw>,
    /// The rigid bodies' exact surfaces (empty without rigid bodies).
    pub geometry: RigidGeometry,
    pub params: Params,
    pub config: StepConfig,
    pub dt: f64,
    pub n_steps: u64,
    /// Output times k·interval, each taken at the nearest step.
    pub output_interval: f64,
}

impl Model {
    /// Validate the scene's tables against the kernels' limits and lay out
    /// everything a solver needs: fields, material and law tables, particles,
    /// grid parameters and the step configuration.
    pub fn build(scene: &Scene) -> Result<Model, SceneError> {
        if scene.materials.len() > MAX_MATERIALS {
            return Err(invalid(
                scene,
                "material",
                format!("{} materials, more than the {MAX_MATERIALS} mmpm supports", scene.materials.len()),
                "merge materials with equal properties",
            ));
        }
        let FieldLayout {
            fields,
            groups,
            material_group,
            body_field,
            body_group,
            slots,
        } = velocity_fields(scene)?;
        let nf = fields.len();
        let ng = groups.len();
        let materials = material_table(scene, &material_group);
        let laws = law_table(scene, &groups, &body_group)?;
        if slots.is_some() && groups.len() < nf && laws.iter().any(|l| l.law == LAW_INTERFACE) {
            return Err(invalid(
                scene,
                "contact",
                "an imperfect interface with a few slots per node: its area is summed per pair of fields, which the sparse layout does not keep (not implemented yet)".into(),
                "set slots = \"all\" in [multimaterial] (at most 16 fields), or use another law",
            ));
        }
        let geometry = rigid_geometry(scene, &body_group)?;
        crate::scene::check_step_count(scene)?;
        // Nothing large is allocated before the estimate is within the budget.
        let estimate = memory_estimate(scene);
        let budget = memory_budget(&scene.file)?;
        estimate.check(scene, &budget)?;
        let particles = fill_particles(scene, &body_field, estimate.particle_limit(&budget))?;
        let contact = scene.multimaterial.filter(|_| nf > 1);
        let config = StepConfig {
            method: scene.run.method,
            shape: scene.run.shape,
            n_slots: slots.unwrap_or(nf) as u32,
            n_groups: ng as u32,
            sparse: slots.is_some(),
            contact,
            has_rigid: fields.iter().any(|f| f.rigid),
            rigid_geometry: contact.is_some() && !geometry.surfaces.is_empty(),
            regression: contact.is_some_and(|c| c.normals == crate::scene::Normals::Logistic && regression_pairs(&c, &laws, &groups)),
            rigid_particle_gap: contact.is_some_and(|c| c.dcheck && c.contact_position.is_none()) && !geometry.surfaces.is_empty(),
            scatter: contact.map_or(ContactScatter::default(), |mm| {
                ContactScatter::for_scene(&mm, &laws, ng, groups.iter().filter(|f| f.rigid).count())
            }),
            plastic: scene.has_plastic(),
        };
        let params = grid_params(scene, &config, particles.len());
        let dt = scene.dt();
        Ok(Model {
            scene: scene.clone(),
            particles,
            materials,
            fields,
            groups,
            laws,
            geometry,
            params,
            config,
            dt,
            n_steps: (scene.run.end_time / dt).ceil() as u64,
            output_interval: scene.run.output_interval,
        })
    }

    /// Everything but the particles, for a solver that keeps its own particle
    /// state (so it does not hold a second copy of them).
    pub fn without_particles(&self) -> Model {
        Model {
            scene: self.scene.clone(),
            particles: Vec::new(),
            materials: self.materials.clone(),
            fields: self.fields.clone(),
            groups: self.groups.clone(),
            laws: self.laws.clone(),
            geometry: self.geometry.clone(),
            params: self.params,
            config: self.config,
            dt: self.dt,
            n_steps: self.n_steps,
            output_interval: self.output_interval,
        }
    }

    /// Whether the state after `step` steps is an output: the first, the last,
    /// and the step nearest each multiple of the output interval.
    pub fn is_output_step(&self, step: u64, last: u64) -> bool {
        let k = |s: u64| ((s as f64 + 0.5) * self.dt / self.output_interval).floor();
        step == 0 || step == last || k(step) > k(step - 1)
    }

    pub fn n_nodes(&self) -> usize {
        self.params.n_nodes as usize
    }

    /// Gravity at time t, with the scene's smooth ramp.
    pub fn gravity_at(&self, t: f64) -> [f64; 2] {
        let g = self.scene.run.gravity;
        let ramp = self.scene.run.gravity_ramp;
        let s = if ramp > 0.0 && t < ramp {
            0.5 * (1.0 - (std::f64::consts::PI * t / ramp).cos())
        } else {
            1.0
        };
        [g[0] * s, g[1] * s]
    }

    /// The per-step constants at time t (the start of the step).
    pub fn step_params(&self, t: f64) -> StepParams {
        let g = self.gravity_at(t);
        let mut p = StepParams {
            time: t as f32,
            dt: self.dt as f32,
            gravity_x: g[0] as f32,
            gravity_y: g[1] as f32,
            ..Default::default()
        };
        for (fi, f) in self.groups.iter().enumerate() {
            if let Some(mi) = f.rigid_material {
                if let MaterialKind::Rigid { velocity } = &self.scene.materials[mi].kind {
                    let v = velocity.at(t);
                    p.field_velocity[fi] = [v[0] as f32, v[1] as f32, 1.0, 0.0];
                    let d = velocity.displacement(t);
                    p.field_shift[fi] = [d[0] as f32, d[1] as f32, 0.0, 0.0];
                }
            }
        }
        p
    }

    /// Bytes of device memory one particle and one (field, node) pair take:
    /// 80 B a particle, 96 B with a plastic state; the node quantities, and
    /// the mean-dilatation cell sums with a plastic material.
    pub fn bytes_per_particle(&self) -> usize {
        std::mem::size_of::<Particle>() + if self.has_plastic() { std::mem::size_of::<PlasticState>() } else { 0 }
    }
    pub fn bytes_per_node_field(&self) -> usize {
        self.config.node_stride() * 4 + if self.has_plastic() { cell::STRIDE * 4 } else { 0 }
    }
    /// Per node slot: its quantities, and its tag in the sparse layout.
    pub fn bytes_per_node_slot(&self) -> usize {
        self.bytes_per_node_field() + if self.config.sparse { 4 } else { 0 }
    }
    /// Device buffers the GPU path allocates for particles and nodes.
    pub fn device_bytes(&self) -> usize {
        let overflow_word = if self.config.sparse { 4 } else { 0 };
        let kept = if self.config.keeps_positions() { KEPT_POSITION_BYTES } else { 0 };
        self.particles.len() * (self.bytes_per_particle() + kept) + self.n_nodes() * (self.config.n_slots as usize * self.bytes_per_node_slot() + overflow_word)
    }

    /// The group of a particle's field: its material's in the sparse layout
    /// (where every field holds one material), its field in the dense one.
    /// The WGSL twin is `particle_group` in common.wgsl.
    #[inline(always)]
    pub fn particle_group(&self, p: &Particle) -> usize {
        particle_group(&self.params, &self.materials, p)
    }
}

fn invalid(scene: &Scene, key: &str, problem: String, fix: &str) -> SceneError {
    SceneError::Invalid {
        file: scene.file.clone(),
        key: key.to_string(),
        problem,
        fix: fix.to_string(),
    }
}

/// Each rigid body's exact surface, for contact normals and gaps against it.
fn rigid_geometry(scene: &Scene, body_field: &[u32]) -> Result<RigidGeometry, SceneError> {
    let mut g = RigidGeometry::default();
    let rigid: Vec<&BodySpec> = scene.bodies.iter().filter(|b| scene.materials[b.material].is_rigid()).collect();
    let uses_geometry = scene.multimaterial.is_some_and(|m| m.rigid_normals == RigidNormals::Geometry);
    if uses_geometry && rigid.len() > MAX_RIGID_SURFACES {
        return Err(invalid(
            scene,
            "multimaterial.rigid_normals",
            format!(
                "{} rigid bodies, more than the {MAX_RIGID_SURFACES} exact surfaces the kernels hold",
                rigid.len()
            ),
            "merge rigid bodies into polygons, or set rigid_normals = \"particles\"",
        ));
    }
    if uses_geometry {
        for (b, &f) in scene.bodies.iter().zip(body_field).filter(|(b, _)| scene.materials[b.material].is_rigid()) {
            g.push(&b.shape, f);
        }
    }
    Ok(g)
}

/// The velocity fields (`Scene::field_names`), their groups, each
/// material's group (its first body's field in the dense layout) and each
/// body's field and group. Classic MPM (no `[multimaterial]`) has one field
/// for everything. The sparse layout is used when the scene asks for fewer
/// slots per node than it has fields; its groups are the fields with
/// `fields = "material"`, the materials with `fields = "body"`.
fn velocity_fields(scene: &Scene) -> Result<FieldLayout, SceneError> {
    let names = scene.field_names();
    let body_field: Vec<u32> = if scene.multimaterial.is_none() {
        vec![0; scene.bodies.len()]
    } else {
        scene
            .bodies
            .iter()
            .map(|b| names.iter().position(|n| *n == b.field).unwrap_or(0) as u32)
            .collect()
    };
    let material_field: Vec<u32> = (0..scene.materials.len())
        .map(|mi| scene.bodies.iter().position(|b| b.material == mi).map_or(0, |b| body_field[b]))
        .collect();
    let rigid_material_of = |fi: usize| (0..scene.materials.len()).find(|&mi| scene.materials[mi].is_rigid() && material_field[mi] as usize == fi);
    let slots = scene.multimaterial.and_then(|m| m.slots).map(|k| k as usize).filter(|&k| names.len() > k);
    let body_mode = scene.multimaterial.is_some_and(|m| m.fields == crate::scene::FieldMode::Body);
    if slots.is_none() && names.len() > MAX_FIELDS {
        let (key, fix) = if body_mode {
            (
                "multimaterial.slots",
                "remove slots = \"all\" (the default with fields = \"body\" stores a few tagged fields per node), or give bodies that never touch one field with `field = \"...\"`",
            )
        } else {
            (
                "material",
                "put materials that never touch into one field with `field = \"...\"`, or set slots = 4 in [multimaterial]",
            )
        };
        return Err(invalid(
            scene,
            key,
            format!("{} velocity fields, more than the {MAX_FIELDS} the dense node layout holds", names.len()),
            fix,
        ));
    }
    if names.len() > MAX_SPARSE_FIELDS {
        return Err(invalid(
            scene,
            "body",
            format!(
                "{} velocity fields, more than the {MAX_SPARSE_FIELDS} a node slot's tag tells apart",
                names.len()
            ),
            "give bodies that never touch one field with `field = \"...\"`",
        ));
    }
    // Sparse with a field per body: a group per material, so every field
    // must hold one material's bodies.
    let by_material = slots.is_some() && body_mode;
    let mut field_material: Vec<Option<usize>> = vec![None; names.len()];
    for (bi, b) in scene.bodies.iter().enumerate() {
        let f = body_field[bi] as usize;
        match field_material[f] {
            Some(m) if by_material && m != b.material => {
                return Err(invalid(
                    scene,
                    &format!("body[{bi}].field"),
                    format!(
                        "field '{}' holds bodies of materials '{}' and '{}'; with a few slots per node a field holds one material's bodies",
                        names[f], scene.materials[m].name, scene.materials[b.material].name
                    ),
                    "give the bodies of each material their own fields, or set slots = \"all\" in [multimaterial]",
                ));
            }
            Some(_) => {}
            None => field_material[f] = Some(b.material),
        }
    }
    // A group per material in the sparse body layout; else the fields themselves.
    let (by_material_groups, field_group, material_group): (Option<Vec<Field>>, Vec<u32>, Vec<u32>) = if by_material {
        let used: Vec<usize> = (0..scene.materials.len()).filter(|&mi| scene.bodies.iter().any(|b| b.material == mi)).collect();
        let group_of = |mi: usize| used.iter().position(|&u| u == mi).unwrap_or(0) as u32;
        let groups = used
            .iter()
            .enumerate()
            .map(|(gi, &mi)| Field {
                name: scene.materials[mi].name.clone(),
                rigid: scene.materials[mi].is_rigid(),
                rigid_material: scene.materials[mi].is_rigid().then_some(mi),
                group: gi as u32,
            })
            .collect();
        let field_group = field_material.iter().map(|m| group_of(m.unwrap_or(0))).collect();
        (Some(groups), field_group, (0..scene.materials.len()).map(group_of).collect())
    } else {
        (None, (0..names.len() as u32).collect(), material_field.clone())
    };
    let fields: Vec<Field> = names
        .iter()
        .enumerate()
        .map(|(fi, n)| {
            let rigid_material = rigid_material_of(fi);
            Field {
                name: n.to_string(),
                rigid: rigid_material.is_some(),
                rigid_material,
                group: field_group[fi],
            }
        })
        .collect();
    let groups = by_material_groups.unwrap_or_else(|| fields.clone());
    if let Some(mi) =
        (0..scene.materials.len()).find(|&mi| by_material && scene.has_plastic() && matches!(scene.materials[mi].kind, MaterialKind::Plastic { .. }))
    {
        return Err(invalid(
            scene,
            "multimaterial.slots",
            format!(
                "material '{}' is plastic: its mean-dilatation cell sums are not kept per body in the sparse layout (not implemented yet)",
                scene.materials[mi].name
            ),
            "set slots = \"all\" in [multimaterial] (at most 16 fields), or use an elastic material",
        ));
    }
    let body_group = body_field.iter().map(|&f| field_group[f as usize]).collect();
    Ok(FieldLayout {
        fields,
        groups,
        material_group,
        body_field,
        body_group,
        slots,
    })
}

struct FieldLayout {
    fields: Vec<Field>,
    groups: Vec<Field>,
    material_group: Vec<u32>,
    body_field: Vec<u32>,
    body_group: Vec<u32>,
    /// Slots per node in the sparse layout; `None`: dense.
    slots: Option<usize>,
}

/// Material constants as the kernels read them.
fn material_table(scene: &Scene, material_field: &[u32]) -> Vec<MaterialGpu> {
    scene
        .materials
        .iter()
        .zip(material_field)
        .map(|(m, &field)| match m.kind {
            MaterialKind::Elastic { e, nu, .. } | MaterialKind::LinearElastic { e, nu, .. } => {
                let (lambda, mu) = lame(e, nu);
                let kind = if matches!(m.kind, MaterialKind::Elastic { .. }) {
                    KIND_NEO_HOOKEAN
                } else {
                    KIND_LINEAR
                };
                MaterialGpu {
                    lambda: lambda as f32,
                    mu: mu as f32,
                    kind,
                    field,
                    ..Default::default()
                }
            }
            MaterialKind::Plastic {
                e,
                nu,
                yield_stress,
                hardening,
                ..
            } => {
                let (lambda, mu) = lame(e, nu);
                let (k, n) = hardening.k_n(yield_stress);
                MaterialGpu {
                    lambda: lambda as f32,
                    mu: mu as f32,
                    kind: KIND_PLASTIC,
                    field,
                    yield_stress: yield_stress as f32,
                    hard_k: k as f32,
                    hard_n: n as f32,
                    _pad: 0.0,
                }
            }
            MaterialKind::Rigid { .. } => MaterialGpu {
                kind: KIND_RIGID,
                field,
                ..Default::default()
            },
        })
        .collect()
}

/// A scene's contact law as one table entry.
fn pair_law(l: ContactLaw) -> PairLaw {
    let (law, friction, static_friction) = match l {
        ContactLaw::Single => (LAW_SINGLE, 0.0, 0.0),
        ContactLaw::Stick => (LAW_STICK, 0.0, 0.0),
        ContactLaw::Frictionless => (LAW_FRICTIONLESS, 0.0, 0.0),
        ContactLaw::Coulomb { friction, static_friction } => (LAW_COULOMB, friction as f32, static_friction as f32),
        ContactLaw::Interface { .. } => (LAW_INTERFACE, 0.0, 0.0),
    };
    let (dt, dn_tension, dn_compression) = match l {
        ContactLaw::Interface {
            dt,
            dn_tension,
            dn_compression,
        } => (dt as f32, dn_tension as f32, dn_compression as f32),
        _ => (0.0, 0.0, 0.0),
    };
    PairLaw {
        law,
        friction,
        static_friction,
        dt,
        dn_tension,
        dn_compression,
        ..Default::default()
    }
}

/// The contact law of every ordered field pair (nf × nf): pair rows override
/// the default row; every pair of a multimaterial scene must have one.
fn law_table(scene: &Scene, fields: &[Field], body_field: &[u32]) -> Result<Vec<PairLaw>, SceneError> {
    let nf = fields.len();
    // A group of several fields (bodies of one material) meets itself.
    let mut held = vec![std::collections::BTreeSet::new(); nf];
    for (bi, &g) in body_field.iter().enumerate() {
        held[g as usize].insert(scene.bodies[bi].field.as_str());
    }
    let meets_itself: Vec<bool> = held.iter().map(|h| h.len() > 1).collect();
    let unset = PairLaw {
        law: u32::MAX,
        ..Default::default()
    };
    let mut laws = vec![unset; nf * nf];
    if let Some(def) = scene.contacts.iter().find(|r| r.materials.is_none()) {
        laws.iter_mut().for_each(|l| *l = pair_law(def.law));
    }
    // A row applies to every pair of fields that hold bodies of its two
    // materials (with fields = "body", a material's bodies are many fields).
    let fields_of = |m: usize| -> Vec<usize> {
        let mut out: Vec<usize> = scene
            .bodies
            .iter()
            .zip(body_field)
            .filter(|(b, _)| b.material == m)
            .map(|(_, &f)| f as usize)
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    };
    for r in &scene.contacts {
        if let Some([a, b]) = r.materials {
            let mut ab = pair_law(r.law);
            let mut ba = ab;
            if let Some(n) = r.normal {
                ab.specified = 1;
                ab.normal = [n[0] as f32, n[1] as f32];
                ba.specified = 1;
                ba.normal = [-n[0] as f32, -n[1] as f32];
            }
            for fa in fields_of(a) {
                for fb in fields_of(b).into_iter().filter(|&fb| fb != fa || meets_itself[fa]) {
                    laws[fa * nf + fb] = ab;
                    laws[fb * nf + fa] = ba;
                }
            }
        }
    }
    if let Some(mm) = scene.multimaterial {
        for a in 0..nf {
            for b in (0..nf).filter(|&b| b != a || meets_itself[a]) {
                if laws[a * nf + b].law == u32::MAX {
                    return Err(invalid(
                        scene,
                        "contact",
                        format!("fields '{}' and '{}' have no contact law", fields[a].name, fields[b].name),
                        "add a default row [[contact]] law = \"...\" (without materials), or a row for this pair",
                    ));
                }
                if mm.normals == crate::scene::Normals::Specified && laws[a * nf + b].specified == 0 {
                    return Err(invalid(
                        scene,
                        "multimaterial.normals",
                        format!(
                            "normals = \"specified\", but fields '{}' and '{}' have no normal",
                            fields[a].name, fields[b].name
                        ),
                        "give every [[contact]] pair row a normal = [nx, ny], or choose another normal method",
                    ));
                }
            }
        }
    }
    for a in (0..nf).filter(|&a| !meets_itself[a]) {
        laws[a * nf + a] = pair_law(ContactLaw::Single);
    }
    Ok(laws)
}

/// Grid and run constants for every kernel.
fn grid_params(scene: &Scene, config: &StepConfig, n_particles: usize) -> Params {
    let g = &scene.grid;
    let rho_max = scene.materials.iter().filter_map(|m| m.density()).fold(0.0, f64::max);
    let cell_volume = g.cell[0] * g.cell[1] * g.thickness;
    let bc = |b: Bc| match b {
        Bc::Free => BC_FREE,
        Bc::Slip => BC_SLIP,
        Bc::Fixed => BC_FIXED,
    };
    let mm = scene.multimaterial;
    Params {
        origin_x: g.origin[0] as f32,
        origin_y: g.origin[1] as f32,
        cell_x: g.cell[0] as f32,
        cell_y: g.cell[1] as f32,
        nodes_x: g.cells[0] + 3,
        nodes_y: g.cells[1] + 3,
        cells_x: g.cells[0],
        cells_y: g.cells[1],
        n_particles: n_particles as u32,
        n_nodes: (g.cells[0] + 3) * (g.cells[1] + 3),
        n_slots: config.n_slots,
        node_stride: config.node_stride() as u32,
        bc_left: bc(g.bc[0]),
        bc_right: bc(g.bc[1]),
        bc_bottom: bc(g.bc[2]),
        bc_top: bc(g.bc[3]),
        thickness: g.thickness as f32,
        flip: scene.run.flip as f32,
        mass_floor: (1e-10 * rho_max * cell_volume) as f32,
        vmin_volume: mm.map_or(0.0, |m| m.vmin * cell_volume) as f32,
        rigid_bias: mm.map_or(1.0, |m| m.rigid_bias) as f32,
        contact_position: mm.and_then(|m| m.contact_position).unwrap_or(0.0) as f32,
        volume_floor: (1e-10 * cell_volume) as f32,
        dcheck: mm.map_or(0, |m| m.dcheck as u32),
        n_groups: config.n_groups,
        sparse: config.sparse as u32,
        _pad0: 0,
        _pad1: 0,
    }
}

pub fn lame(e: f64, nu: f64) -> (f64, f64) {
    let mu = e / (2.0 * (1.0 + nu));
    let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    (lambda, mu)
}

/// Particles on a lattice aligned with the grid cells, `ppc` per cell and
/// direction, kept where the lattice point lies inside the body. A point inside
/// an earlier body is an overlap and rejected.
/// Candidate particle positions of a body (inside its shape) and their spacing
/// (each particle's area is the product).
/// At most `limit` points are returned (the caller refuses a body that reaches it).
fn lattice_points(b: &BodySpec, g: &crate::scene::GridSpec, n: f64, limit: usize) -> (Vec<[f64; 2]>, [f64; 2]) {
    let d = [g.cell[0] / n, g.cell[1] / n];
    match b.lattice {
        Lattice::Polar => {
            let crate::scene::Shape::Disk { center, radius } = b.shape else {
                unreachable!("validated: polar lattices are disks")
            };
            // Rings of width w; ring k holds round(2π r_k / w) particles of equal area
            // 2π r_k w / n_k, so the spacing is reported as a square of that area.
            let w = (d[0] * d[1]).sqrt();
            let rings = (radius / w).round().max(1.0) as usize;
            let w = radius / rings as f64;
            let mut pts = Vec::new();
            let area = std::f64::consts::PI * radius * radius;
            for k in 0..rings {
                let r = (k as f64 + 0.5) * w;
                let nk = ((2.0 * std::f64::consts::PI * r / w).round() as usize).max(1);
                // Stagger the rings so no spoke of particles lines up.
                let phase = 0.5 * (k % 2) as f64;
                if pts.len() + nk > limit {
                    return (pts, [w, w]);
                }
                for i in 0..nk {
                    let a = 2.0 * std::f64::consts::PI * (i as f64 + phase) / nk as f64 - std::f64::consts::FRAC_PI_2;
                    pts.push([center[0] + r * a.cos(), center[1] + r * a.sin()]);
                }
            }
            // Equal areas that sum to the disk's.
            let s = (area / pts.len() as f64).sqrt();
            (pts, [s, s])
        }
        Lattice::Grid => {
            let (lo, hi) = b.shape.bounds();
            let i0 = ((lo[0] - g.origin[0]) / d[0]).floor().max(0.0) as i64;
            let i1 = ((hi[0] - g.origin[0]) / d[0]).ceil() as i64;
            let j0 = ((lo[1] - g.origin[1]) / d[1]).floor().max(0.0) as i64;
            let j1 = ((hi[1] - g.origin[1]) / d[1]).ceil() as i64;
            let mut pts = Vec::new();
            for j in j0..j1 {
                for i in i0..i1 {
                    let p = [g.origin[0] + (i as f64 + 0.5) * d[0], g.origin[1] + (j as f64 + 0.5) * d[1]];
                    if b.shape.contains(p) {
                        pts.push(p);
                        if pts.len() >= limit {
                            return (pts, d);
                        }
                    }
                }
            }
            (pts, d)
        }
        Lattice::Body => {
            let (origin, angle) = b.shape.frame();
            let (lo, hi) = b.shape.local_bounds();
            // A rect is filled exactly: the spacing is stretched to a whole count.
            let counts = [((hi[0] - lo[0]) / d[0]).round().max(1.0), ((hi[1] - lo[1]) / d[1]).round().max(1.0)];
            let d = if matches!(b.shape, crate::scene::Shape::Rect { .. }) {
                [(hi[0] - lo[0]) / counts[0], (hi[1] - lo[1]) / counts[1]]
            } else {
                d
            };
            let (s, c) = angle.sin_cos();
            let ni = ((hi[0] - lo[0]) / d[0]).ceil() as i64;
            let nj = ((hi[1] - lo[1]) / d[1]).ceil() as i64;
            let mut pts = Vec::new();
            for j in 0..nj {
                for i in 0..ni {
                    let q = [lo[0] + (i as f64 + 0.5) * d[0], lo[1] + (j as f64 + 0.5) * d[1]];
                    let p = [origin[0] + c * q[0] - s * q[1], origin[1] + s * q[0] + c * q[1]];
                    if b.shape.contains(p) {
                        pts.push(p);
                        if pts.len() >= limit {
                            return (pts, d);
                        }
                    }
                }
            }
            (pts, d)
        }
    }
}

/// A body thinner than the particle spacing across its thinnest part holds one
/// row of full-spacing particles (or none), so its mass and stiffness would be
/// those of a body one spacing thick: refused, naming the body and the fix. A
/// rect on its own lattice (spacing fitted to it) and a polar disk (ring areas
/// that sum to the disk's) are exact and exempt.
fn thin_body_check(scene: &Scene, bi: usize, d: [f64; 2], count: usize) -> Result<(), SceneError> {
    use crate::scene::Shape;
    let b = &scene.bodies[bi];
    if b.lattice == Lattice::Polar || (b.lattice == Lattice::Body && matches!(b.shape, Shape::Rect { .. })) {
        return Ok(());
    }
    // The thinnest width, its direction (unit normal) in the scene frame, and the area.
    let (width, normal, area) = match &b.shape {
        Shape::Rect { half, angle, .. } | Shape::Ellipse { radii: half, angle, .. } => {
            let k = if half[0] <= half[1] { 0 } else { 1 };
            let (s, c) = angle.sin_cos();
            let n = if k == 0 { [c, s] } else { [-s, c] };
            let area = if matches!(b.shape, Shape::Rect { .. }) {
                4.0 * half[0] * half[1]
            } else {
                std::f64::consts::PI * half[0] * half[1]
            };
            (2.0 * half[k], n, area)
        }
        // Every direction is the thinnest: take the coarser lattice direction.
        Shape::Disk { radius, .. } => (
            2.0 * radius,
            if d[0] >= d[1] { [1.0, 0.0] } else { [0.0, 1.0] },
            std::f64::consts::PI * radius * radius,
        ),
        Shape::Polygon(v) => {
            // Width across each edge: the farthest vertex from the edge's line.
            let mut best = (f64::INFINITY, [1.0, 0.0]);
            for i in 0..v.len() {
                let (p, q) = (v[i], v[(i + 1) % v.len()]);
                let e = [q[0] - p[0], q[1] - p[1]];
                let len = (e[0] * e[0] + e[1] * e[1]).sqrt();
                if len == 0.0 {
                    continue;
                }
                let n = [-e[1] / len, e[0] / len];
                let w = v.iter().map(|r| ((r[0] - p[0]) * n[0] + (r[1] - p[1]) * n[1]).abs()).fold(0.0, f64::max);
                if w < best.0 {
                    best = (w, n);
                }
            }
            let twice: f64 = (0..v.len())
                .map(|i| v[i][0] * v[(i + 1) % v.len()][1] - v[(i + 1) % v.len()][0] * v[i][1])
                .sum();
            (best.0, best.1, twice.abs() / 2.0)
        }
    };
    // The lattice's row spacing across that direction, in the lattice's frame.
    let lattice_angle = if b.lattice == Lattice::Body { b.shape.frame().1 } else { 0.0 };
    let (s, c) = lattice_angle.sin_cos();
    let local = [c * normal[0] + s * normal[1], -s * normal[0] + c * normal[1]];
    let spacing = (local[0].abs() * d[0]).max(local[1].abs() * d[1]);
    if width < spacing {
        let ratio = count as f64 * d[0] * d[1] / area;
        return Err(SceneError::Invalid {
            file: scene.file.clone(),
            key: format!("body[{bi}].shape"),
            problem: format!(
                "is {width:.3e} m across its thinnest part, thinner than the particle spacing {spacing:.3e} m there, \
                 so its {count} particles would carry {ratio:.2}× its mass (one row of full-spacing particles)"
            ),
            fix: format!(
                "refine grid.cell or raise body[{bi}].particles_per_cell until the spacing (cell / particles_per_cell) is below {width:.3e} m \
                 (two particles across is better), or for a rect use lattice = \"body\" (its spacing fits the thickness)"
            ),
        });
    }
    Ok(())
}

/// `limit`: the most particles the memory budget allows in all (see
/// [`MemoryEstimate::particle_limit`]); a scene that would exceed it is refused.
fn fill_particles(scene: &Scene, body_field: &[u32], limit: usize) -> Result<Vec<Particle>, SceneError> {
    let g = &scene.grid;
    let estimate: f64 = scene.bodies.iter().map(|b| estimate_body_particles(b, g)).sum();
    let mut out = Vec::with_capacity(((estimate * 1.02) as usize + 64).min(limit));
    // The overlap test against earlier bodies looks only at those whose box
    // holds the point: many bodies (a packing) stay O(points), not O(points × bodies).
    let boxes: Vec<([f64; 2], [f64; 2])> = scene.bodies.iter().map(|b| b.shape.bounds()).collect();
    let in_box = |(lo, hi): ([f64; 2], [f64; 2]), p: [f64; 2]| p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1];
    for (bi, b) in scene.bodies.iter().enumerate() {
        let n = b.particles_per_cell as f64;
        let room = limit.saturating_sub(out.len());
        let (points, d) = lattice_points(b, g, n, room.saturating_add(1));
        if points.len() > room {
            return Err(SceneError::Invalid {
                file: scene.file.clone(),
                key: format!("body[{bi}]"),
                problem: format!(
                    "the bodies hold more than the {limit} particles that fit the memory budget (body[{bi}] alone about {:.0})",
                    estimate_body_particles(b, g)
                ),
                fix: format!("use a coarser grid.cell, a lower particles_per_cell or smaller bodies; or raise the budget with the environment variable {MEMORY_LIMIT_VAR}"),
            });
        }
        let vol0 = d[0] * d[1] * g.thickness;
        let mat = &scene.materials[b.material];
        let rho = mat.density().unwrap_or(0.0);
        let start = out.len();
        {
            for p in points {
                if let Some(other) = (0..bi).find(|&o| in_box(boxes[o], p) && scene.bodies[o].shape.contains(p)) {
                    return Err(SceneError::Invalid {
                        file: scene.file.clone(),
                        key: format!("body[{bi}].shape"),
                        problem: format!("overlaps body[{other}] (for example at ({:.6}, {:.6}))", p[0], p[1]),
                        fix: "move or shrink one of the bodies so they do not overlap (bodies may touch)".into(),
                    });
                }
                let mut v = b.velocity;
                if let Some(s) = b.velocity_sine {
                    let arg = 2.0 * std::f64::consts::PI * (s.direction[0] * p[0] + s.direction[1] * p[1]) / s.wavelength + s.phase_deg.to_radians();
                    v[0] += s.amplitude[0] * arg.sin();
                    v[1] += s.amplitude[1] * arg.sin();
                }
                if let MaterialKind::Rigid { velocity } = &mat.kind {
                    v = velocity.at(0.0);
                }
                out.push(Particle {
                    u: [0.0; 2],
                    v: [v[0] as f32, v[1] as f32],
                    x0: [p[0] as f32, p[1] as f32],
                    half: [(d[0] / 2.0) as f32, (d[1] / 2.0) as f32],
                    disp_grad: [0.0; 4],
                    stress: [0.0; 4],
                    mass: (rho * vol0) as f32,
                    vol0: vol0 as f32,
                    material: b.material as u32,
                    field: body_field[bi],
                });
            }
        }
        if out.len() == start {
            return Err(SceneError::Invalid {
                file: scene.file.clone(),
                key: format!("body[{bi}].shape"),
                problem: "the body is smaller than the particle spacing, so it holds no particle".into(),
                fix: "enlarge the body, refine grid.cell, or raise particles_per_cell".into(),
            });
        }
        thin_body_check(scene, bi, d, out.len() - start)?;
    }
    Ok(out)
}

//! Contact-law arithmetic shared by the CPU path and the outputs: the pair
//! law's momentum change, surface normals, a node's fields as contact reads
//! them, and the tally. shaders/contact.wgsl has the same functions under the
//! same names (docs/physics.md §2–4).

use super::geometry::{rigid_surface, SurfacePoint};
use super::regression::{regression_normal, rigid_particle_gap, LinkedQuery, Linking};
use crate::model::{node, Model, NodeSlots, PairLaw, Params, RigidGeometry, StepParams, LAW_COULOMB, LAW_FRICTIONLESS, LAW_INTERFACE, LAW_SINGLE, MAX_FIELDS};
use crate::scene::{MultimaterialSpec, Normals};
use crate::step::ContactPass;

/// The gap check skips a node where one side holds less than this share of
/// the pair's mass: its contact vector per unit mass is noise there.
pub const LOW_MASS_FRACTION: f32 = 1e-5;

/// An imperfect interface's traction uses the area its nodes see scaled back
/// to the area they saw at bonding, by at most this factor: past it the few
/// nodes that still hold both fields would carry the whole interface.
pub const INTERFACE_AREA_CAP: f32 = 4.0;
/// Past this scale (under a third of the area at bonding) a node is counted as
/// outside the range where the interface method holds (`interface_thin_nodes`).
pub const INTERFACE_THIN_SCALE: f32 = 3.0;

/// How far outside a rigid body's exact surface a `single` bond to it still
/// holds a node, in grid spacings along the surface normal
/// (`rigid_bond_holds`): half a spacing, less a thousandth, so that a node
/// exactly half a spacing out (a surface halfway between two rows of nodes,
/// or one at 30° through a node) is outside on both paths, whichever way f32
/// rounds its distance. At exactly 0.5 the two paths took different nodes of
/// V5 drawn at 30° and their shear stresses differed by 0.9%.
pub const RIGID_BOND_REACH: f32 = 0.499;

/// What one node's correction did, summed over nodes by the caller.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactTally {
    /// Nodes where some field's momentum was changed.
    pub contact_nodes: u64,
    /// Nodes skipped because a normal was zero or not finite.
    pub no_normal_nodes: u64,
    /// Nodes skipped by the gap check's low-mass screen.
    pub low_mass_nodes: u64,
    /// Largest interpenetration (−gap, m, as it stands, not predicted over
    /// the step) at a node in contact after the momentum update (pass 2);
    /// only with `dcheck`.
    pub max_penetration: f32,
    /// Kinetic energy removed by the tangential (friction or stick) part of the
    /// corrections after the momentum update, J.
    pub friction_work: f64,
    /// Elastic energy ½ D A_c [u]² of imperfect interfaces, J, summed over the
    /// steps (divide by the steps for the mean).
    pub interface_energy: f64,
    /// Nodes whose interface was too stiff for the time step and was taken as
    /// perfect in that direction, summed over steps.
    pub interface_fallback_nodes: u64,
    /// Interface nodes whose pair saw under a third of its area at bonding
    /// (the traction scaled by more than `INTERFACE_THIN_SCALE`), summed over steps.
    pub interface_thin_nodes: u64,
    /// Largest interface area scale applied (1 where the nodes see the area at bonding).
    pub interface_max_scale: f32,
    /// Force on each rigid group from the deformable ones (pass 2 only).
    pub reaction: [[f64; 2]; MAX_FIELDS],
    /// Nodes that held more fields than their slots (sparse layout; the
    /// fields past the last slot are left out there), summed over steps.
    pub slot_overflow_nodes: u64,
}

impl ContactTally {
    pub fn add(&mut self, o: &ContactTally) {
        self.contact_nodes += o.contact_nodes;
        self.no_normal_nodes += o.no_normal_nodes;
        self.low_mass_nodes += o.low_mass_nodes;
        self.max_penetration = self.max_penetration.max(o.max_penetration);
        self.friction_work += o.friction_work;
        self.interface_energy += o.interface_energy;
        self.interface_fallback_nodes += o.interface_fallback_nodes;
        self.interface_thin_nodes += o.interface_thin_nodes;
        self.interface_max_scale = self.interface_max_scale.max(o.interface_max_scale);
        self.slot_overflow_nodes += o.slot_overflow_nodes;
        for f in 0..MAX_FIELDS {
            self.reaction[f][0] += o.reaction[f][0];
            self.reaction[f][1] += o.reaction[f][1];
        }
    }
}

/// What a contact pass reads besides the node: the grid, the method, the
/// pair laws and the step's constants.
pub struct ContactCtx<'a> {
    pub params: &'a Params,
    pub spec: MultimaterialSpec,
    /// By group pair: law(a, b) = laws[a·ng + b].
    pub laws: &'a [PairLaw],
    /// Slots per node, and groups.
    pub nf: usize,
    pub ng: usize,
    /// Which field (and group) each slot holds.
    pub slots: NodeSlots<'a>,
    pub stride: usize,
    pub pass: ContactPass,
    pub step: &'a StepParams,
    /// The rigid bodies' exact surfaces, when rigid normals come from them.
    pub geometry: Option<&'a RigidGeometry>,
    /// Per pair of groups (a·ng + b), the factor that brings the interface
    /// area its nodes see back to the area at bonding (`interface_area_scale`);
    /// applied in the post-update pass.
    pub area_scale: &'a [f32],
}

/// The area scale of an interface pair (docs/physics.md §4): `now`, the sum of
/// its nodes' areas A_c in this step's first contact pass; `now_grad`, the sum
/// of their gradient areas ½(|g_a·n| + |g_b·n|); `bond`, that gradient sum the
/// first step the pair was seen (set here then). As the fields open, each
/// node's A_c shrinks with the mass its partner still puts there, and off the
/// grid axes the A_c overcount the length (+3% at 30°, +12% at 45° on 1 mm
/// cells) where the volume gradients do not (+0.8%, +1.3%): the traction is
/// scaled by bond/now, at most `INTERFACE_AREA_CAP`.
pub fn interface_area_scale(now: f32, now_grad: f32, bond: &mut f32) -> f32 {
    if !(now > 0.0) {
        return 1.0;
    }
    if *bond == 0.0 {
        *bond = now_grad;
    }
    if !(*bond > 0.0) {
        return 1.0;
    }
    (*bond / now).min(INTERFACE_AREA_CAP)
}

impl<'a> ContactCtx<'a> {
    /// The exact surfaces of a model whose rigid normals come from geometry.
    pub fn geometry_of(model: &'a Model) -> Option<&'a RigidGeometry> {
        model.config.rigid_geometry.then_some(&model.geometry)
    }
}

/// Position of grid node `node` (index 0 is the ghost node left of and below the origin).
pub fn node_position(params: &Params, node: usize) -> [f32; 2] {
    let nx = params.nodes_x as usize;
    let (i, j) = ((node % nx) as f32 - 1.0, (node / nx) as f32 - 1.0);
    [params.origin_x + i * params.cell_x, params.origin_y + j * params.cell_y]
}

/// A rigid field's exact surface seen from node x: the normal from the
/// deformable fields into the rigid body (its outward normal nearest the
/// node reversed) and the node's signed distance to it. The same for every
/// field at the node: evaluated once.
pub fn rigid_normal(step: &StepParams, geometry: &RigidGeometry, r: usize, x: [f32; 2]) -> Option<SurfacePoint> {
    let shift = [step.field_shift[r][0], step.field_shift[r][1]];
    rigid_surface(&geometry.surfaces, &geometry.vertices, r as u32, shift, x).map(|sp| SurfacePoint {
        distance: sp.distance,
        normal: neg(sp.normal),
    })
}

/// Whether a `single` bond to a rigid field acts at a node whose exact
/// surface point is `at`: inside the body, or outside it by less than
/// `RIGID_BOND_REACH` grid spacings. The bond is the rigid velocity imposed
/// at the nodes, so the nodes that take it stand for the surface. Every node
/// the rigid particles reach takes it otherwise, up to a spacing into the
/// deformable body where the surface cuts the cells at an angle: the bonded
/// layer then lost half a cell of its thickness on average (and its
/// particles next to the surface their strain), V5 drawn at 30° −12% in the
/// mean shear stress; holding only the nodes inside, it gained as much
/// (−16%, perfect interface). Within half a spacing the nodes that take the
/// bond straddle the surface, as the grid line does when the surface lies
/// on one (docs/verification.md V5).
pub fn rigid_bond_holds(params: &Params, at: Option<SurfacePoint>) -> bool {
    at.is_none_or(|sp| sp.distance < RIGID_BOND_REACH * perp_spacing(params, sp.normal))
}

/// A field's face against its partner found from geometry rather than from
/// the node's gradients: a rigid body's exact surface (`rigid_face`) or the
/// particles' regression (`regression_normal`). Its normal replaces the
/// normal method's, and its gap, where it has one, the contact vectors'.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Face {
    pub normal: Option<[f32; 2]>,
    pub gap: Option<f32>,
    /// Whether the post-update pass predicts the gap over the step from the
    /// node's momenta (as for contact vectors). A regression gap measures the
    /// particles themselves and is taken as it is, as NairnMPM does.
    pub extrapolate: bool,
}

/// One deformable field's face against a rigid partner: the node's
/// `rigid_normal` and, with the gap check, the gap to the exact surface:
/// by displacements, from a's particles the node sees (`linked`:
/// `rigid_particle_gap`); by positions, from its centre of mass at the node
/// less half the cutoff (which spans both fields' centres of mass, of which
/// only the deformable one is not on the surface here).
pub fn rigid_face(
    params: &Params,
    step: &StepParams,
    geometry: &RigidGeometry,
    r: usize,
    normal: Option<[f32; 2]>,
    a: &Side,
    linked: Option<LinkedQuery>,
) -> Face {
    let shift = [step.field_shift[r][0], step.field_shift[r][1]];
    let gap = match (normal, linked) {
        (Some(n), Some(q)) if params.dcheck != 0 => Some(rigid_particle_gap(&q, geometry, r as u32, shift, n).unwrap_or(f32::MAX)),
        (Some(n), None) if params.dcheck != 0 && params.contact_position > 0.0 && a.m > 0.0 => {
            rigid_surface(&geometry.surfaces, &geometry.vertices, r as u32, shift, [a.c[0] / a.m, a.c[1] / a.m])
                .map(|sp| sp.distance - 0.5 * params.contact_position * perp_spacing(params, n))
        }
        _ => None,
    };
    Face {
        normal,
        gap,
        extrapolate: true,
    }
}

/// What decides a deformable field's `Face` at one node: the rigid partner
/// there with its `rigid_normal` (evaluated once per node), where rigid
/// normals come from geometry, and the particles' linking.
pub struct NodeFaces<'a> {
    pub params: &'a Params,
    pub step: &'a StepParams,
    pub linking: Option<&'a Linking<'a>>,
    pub node: usize,
    /// The rigid field's group, its exact surfaces and the node's normal and
    /// distance from them.
    pub rigid: Option<(usize, &'a RigidGeometry, Option<SurfacePoint>)>,
}

impl<'a> NodeFaces<'a> {
    /// `rigid`: the group of the rigid field present at the node, if any.
    pub fn new(
        params: &'a Params,
        step: &'a StepParams,
        geometry: Option<&'a RigidGeometry>,
        linking: Option<&'a Linking<'a>>,
        node: usize,
        rigid: Option<usize>,
    ) -> Self {
        let rigid = rigid.zip(geometry).map(|(r, g)| (r, g, rigid_normal(step, g, r, node_position(params, node))));
        NodeFaces {
            params,
            step,
            linking,
            node,
            rigid,
        }
    }

    /// Whether a `single` bond to the node's rigid field acts here
    /// (`rigid_bond_holds`; always without exact surfaces).
    pub fn rigid_bond_holds(&self) -> bool {
        self.rigid.is_none_or(|(_, _, at)| rigid_bond_holds(self.params, at))
    }

    /// The node's rigid field (slot `rigid`) as contact takes it: left out,
    /// with its surface, where a `single` bond to it does not reach the node
    /// and `bonded_to_all(rigid)` (every deformable field there is bonded to
    /// it), so that those fields take their own laws with each other.
    pub fn acting_rigid(self, rigid: Option<usize>, bonded_to_all: impl FnOnce(usize) -> bool) -> (Option<usize>, Self) {
        match rigid {
            Some(r) if !self.rigid_bond_holds() && bonded_to_all(r) => (None, NodeFaces { rigid: None, ..self }),
            _ => (rigid, self),
        }
    }

    /// The face of the field in slot a against its partner: the rigid
    /// field's exact surface, else (regression normals) the fit against the
    /// fields in the slots of `partner` (a bit each: the rigid field, or the
    /// other deformable ones); `None` leaves the normal to the normal method.
    pub fn face(&self, a: usize, side_a: &Side, partner: u32) -> Option<Face> {
        let query = |partner: u32| self.linking.map(|l| l.query(self.params, self.node, a, partner));
        match self.rigid {
            Some((r, g, at)) => {
                let linked = query(0).filter(|_| self.linking.is_some_and(|l| l.rigid_gap));
                Some(rigid_face(self.params, self.step, g, r, at.map(|sp| sp.normal), side_a, linked))
            }
            None => query(partner)
                .filter(|_| self.linking.is_some_and(|l| l.regression))
                .and_then(|q| regression_normal(&q)),
        }
    }
}

/// One (field, node) as the contact code reads it.
#[derive(Clone, Copy, Default)]
pub struct Side {
    pub m: f32,
    pub p: [f32; 2],
    pub f: [f32; 2],
    pub vol: f32,
    pub g: [f32; 2],
    pub c: [f32; 2],
}

impl Side {
    // Inlined: called, its result went through the stack, and reading it
    // back was 30% of read_node's time (a store-forwarding stall).
    #[inline(always)]
    pub fn read(q: &[f32]) -> Side {
        Side {
            m: q[node::MASS],
            p: [q[node::PX], q[node::PY]],
            f: [q[node::FX], q[node::FY]],
            vol: q[node::VOL],
            g: [q[node::GX], q[node::GY]],
            c: [q[node::CX], q[node::CY]],
        }
    }
    pub fn add(&mut self, o: &Side) {
        self.m += o.m;
        self.vol += o.vol;
        for k in 0..2 {
            self.p[k] += o.p[k];
            self.f[k] += o.f[k];
            self.g[k] += o.g[k];
            self.c[k] += o.c[k];
        }
    }
}

#[inline(always)]
pub fn dot(a: [f32; 2], b: [f32; 2]) -> f32 {
    a[0] * b[0] + a[1] * b[1]
}
#[inline(always)]
pub fn len(a: [f32; 2]) -> f32 {
    dot(a, a).sqrt()
}
#[inline(always)]
pub fn unit(a: [f32; 2]) -> Option<[f32; 2]> {
    let l = len(a);
    (l > 0.0 && l.is_finite()).then(|| [a[0] / l, a[1] / l])
}
#[inline(always)]
pub fn neg(a: [f32; 2]) -> [f32; 2] {
    [-a[0], -a[1]]
}

/// The partner's contact vector less a's, per unit mass: the jump in
/// displacement (or position) across the interface, [u] = Δx_b − Δx_a.
pub fn contact_jump(a: &Side, b: &Side) -> [f32; 2] {
    [b.c[0] / b.m - a.c[0] / a.m, b.c[1] / b.m - a.c[1] / a.m]
}

/// The gap along n between a and its partner (negative: overlap): a face's
/// own where it has one, else the jump in contact vectors less the cutoff of
/// the position check.
pub fn contact_gap(params: &Params, a: &Side, b: &Side, n: [f32; 2], face: Option<Face>) -> f32 {
    if let Some(g) = face.and_then(|f| f.gap) {
        return g;
    }
    let mut gap = dot(contact_jump(a, b), n);
    if params.contact_position > 0.0 {
        gap -= params.contact_position * perp_spacing(params, n);
    }
    gap
}

/// The grid spacing along the normal, h⊥.
pub fn perp_spacing(params: &Params, n: [f32; 2]) -> f32 {
    ((params.cell_x * n[0]).powi(2) + (params.cell_y * n[1]).powi(2)).sqrt()
}

/// The surface normal from material a into its partner b (docs/physics.md §2).
pub fn contact_normals(method: Normals, rigid_bias: f32, a: &Side, b: &Side, b_rigid: bool) -> Option<[f32; 2]> {
    let (ga, gb) = (a.g, b.g);
    if b_rigid {
        // Rigid particles do not deform: their normal wins unless a's is clearly better.
        let rigid_n = || unit(neg(gb));
        return match method {
            Normals::OwnGrad | Normals::Specified => unit(ga),
            Normals::MaxGrad => {
                if len(ga) >= rigid_bias * len(gb) {
                    unit(ga)
                } else {
                    rigid_n()
                }
            }
            Normals::MaxVol => {
                if a.vol >= rigid_bias * b.vol {
                    unit(ga)
                } else {
                    rigid_n()
                }
            }
            Normals::AvgGrad | Normals::Logistic => {
                let d = [ga[0] - gb[0], ga[1] - gb[1]];
                if len(d) / (a.vol + b.vol) >= rigid_bias * len(gb) / b.vol {
                    unit(d)
                } else {
                    rigid_n()
                }
            }
        };
    }
    match method {
        Normals::MaxGrad => {
            if len(ga) >= len(gb) {
                unit(ga)
            } else {
                unit(neg(gb))
            }
        }
        Normals::MaxVol => {
            if a.vol >= b.vol {
                unit(ga)
            } else {
                unit(neg(gb))
            }
        }
        // Logistic: where a node's particles give no fit (regression_normal).
        Normals::AvgGrad | Normals::Logistic => unit([ga[0] - gb[0], ga[1] - gb[1]]),
        Normals::OwnGrad | Normals::Specified => unit(ga),
    }
}

/// The normal a pair's correction uses: the law's specified one, else the
/// face's (a rigid partner's exact surface, or the particles' regression),
/// else the normal method's.
pub fn pair_normal(method: Normals, params: &Params, law: &PairLaw, face: Option<Face>, a: &Side, b: &Side, b_rigid: bool) -> Option<[f32; 2]> {
    if law.specified != 0 {
        Some(law.normal)
    } else if let Some(f) = face {
        f.normal
    } else {
        contact_normals(method, params.rigid_bias, a, b, b_rigid)
    }
}

pub enum PairResult {
    /// The momentum change of a, and the kinetic energy its tangential part removes.
    Apply {
        dp: [f32; 2],
        friction_work: f32,
        penetration: f32,
    },
    /// An imperfect interface: the momentum change of its perfect directions,
    /// the traction force on a (−force on the partner) from its imperfect ones,
    /// their elastic energy, and whether a direction too stiff for the time step
    /// fell back to perfect.
    Interface {
        dp: [f32; 2],
        force: [f32; 2],
        energy: f32,
        fallback: bool,
        /// The node's interface area A_c before scaling, and its gradient
        /// area ½(|g_a·n| + |g_b·n|) (both summed in pass 1).
        area: f32,
        grad_area: f32,
        /// The scale applied to it.
        scale: f32,
    },
    Separate,
    NoNormal,
    LowMass,
}

/// The momentum change of `a` against partner `b` (a rigid field, or the lumped
/// rest of the deformable fields) under the pair's law.
pub fn contact_pair(ctx: &ContactCtx, a: &Side, b: &Side, b_rigid: Option<[f32; 2]>, face: Option<Face>, law: &PairLaw, area_scale: f32) -> PairResult {
    let (dp, m_red, df, big_m) = match b_rigid {
        Some(vr) => ([a.m * vr[0] - a.p[0], a.m * vr[1] - a.p[1]], a.m, neg(a.f), a.m),
        None => {
            // (m_a/M) P − p_a written as (m_a p_b − m_b p_a)/M: the same in exact
            // arithmetic, but without the cancellation that ruins a field with a
            // tiny mass share when m_a/M rounds near 1 in f32.
            let big_m = a.m + b.m;
            (
                [(a.m * b.p[0] - b.m * a.p[0]) / big_m, (a.m * b.p[1] - b.m * a.p[1]) / big_m],
                a.m * b.m / big_m,
                [(a.m * b.f[0] - b.m * a.f[0]) / big_m, (a.m * b.f[1] - b.m * a.f[1]) / big_m],
                big_m,
            )
        }
    };
    if law.law == LAW_SINGLE {
        return PairResult::Apply {
            dp,
            friction_work: 0.0,
            penetration: 0.0,
        };
    }
    let Some(n) = pair_normal(ctx.spec.normals, ctx.params, law, face, a, b, b_rigid.is_some()) else {
        return PairResult::NoNormal;
    };
    if law.law == LAW_INTERFACE {
        return interface_pair(ctx, a, b, dp, m_red, n, law, area_scale);
    }
    // In contact only while approaching (and overlapping, when checked).
    let dn = dot(dp, n);
    if !(dn < 0.0) {
        return PairResult::Separate;
    }
    let mut penetration = 0.0f32;
    if ctx.params.dcheck != 0 {
        if b_rigid.is_none() {
            let frac = a.m / big_m;
            if !(LOW_MASS_FRACTION..=1.0 - LOW_MASS_FRACTION).contains(&frac) {
                return PairResult::LowMass;
            }
        }
        let now = contact_gap(ctx.params, a, b, n, face);
        let mut gap = now;
        let extrapolate = face.is_none_or(|f| f.gap.is_none() || f.extrapolate);
        if ctx.pass == ContactPass::PostUpdate && extrapolate {
            let dt = ctx.step.dt;
            gap += dt * (dn - 0.5 * dot(df, n) * dt) / m_red;
        }
        if !(gap < 0.0) {
            return PairResult::Separate;
        }
        // The overlap as it is, not as predicted: at a node where one side
        // has a sliver of mass the prediction's acceleration is unbounded.
        penetration = (-now).max(0.0);
    }
    // Tangential part of the stick change, and the change the law allows.
    let tan = [dp[0] - dn * n[0], dp[1] - dn * n[1]];
    let dt_mag = len(tan);
    let change = match law.law {
        LAW_FRICTIONLESS => [dn * n[0], dn * n[1]],
        LAW_COULOMB if dt_mag > law.static_friction * -dn => {
            let s = law.friction * -dn / dt_mag;
            [dn * n[0] + s * tan[0], dn * n[1] + s * tan[1]]
        }
        _ => dp,
    };
    // Kinetic energy the tangential part removes from the pair: (Δt·dpt − |Δt|²/2)/m_red.
    let ct = [change[0] - dn * n[0], change[1] - dn * n[1]];
    let friction_work = (dot(ct, tan) - 0.5 * dot(ct, ct)) / m_red;
    PairResult::Apply {
        dp: change,
        friction_work,
        penetration,
    }
}

/// An imperfect interface (Nairn 2013, docs/physics.md §4) between a and its partner:
/// no detection (the bodies are joined). A perfect direction (D = −1) takes the
/// stick change in that direction: the normal one in compression (approaching)
/// when `dn_compression` is −1 and in tension (separating) when `dn_tension` is;
/// an imperfect one (D ≥ 0) gets no momentum change but, after the momentum
/// update, the traction D·[u]·A_c from the opening [u] = Δx_b − Δx_a, with
/// `dn_tension` or `dn_compression` by the sign of the normal opening, and A_c
/// the node's area times the pair's `area_scale`. Where D A_c Δt²/m_red > 1.5²
/// the explicit traction would be unstable: that direction is taken as
/// perfect instead, and the node is counted.
#[allow(clippy::too_many_arguments)]
pub fn interface_pair(ctx: &ContactCtx, a: &Side, b: &Side, dp: [f32; 2], m_red: f32, n: [f32; 2], law: &PairLaw, area_scale: f32) -> PairResult {
    let dn = dot(dp, n);
    let tan = [dp[0] - dn * n[0], dp[1] - dn * n[1]];
    let normal_perfect = if dn < 0.0 { law.dn_compression == -1.0 } else { law.dn_tension == -1.0 };
    let mut change = [0.0f32; 2];
    let mut take_normal = normal_perfect;
    let mut take_tangent = law.dt == -1.0;
    let (mut force, mut energy, mut fallback) = ([0.0f32; 2], 0.0f32, false);
    let node_area = (2.0 * a.vol.min(b.vol) * (a.vol + b.vol)).sqrt() / perp_spacing(ctx.params, n);
    if ctx.pass == ContactPass::PostUpdate {
        let delta = contact_jump(a, b);
        let open_n = dot(delta, n);
        let open_t = [delta[0] - open_n * n[0], delta[1] - open_n * n[1]];
        let area = node_area * area_scale;
        let limit = 2.25 * m_red / (ctx.step.dt * ctx.step.dt);
        if !normal_perfect {
            let d = if open_n > 0.0 { law.dn_tension } else { law.dn_compression };
            if d > 0.0 {
                if d * area > limit {
                    take_normal = true;
                    fallback = true;
                } else {
                    let s = d * open_n * area;
                    force = [s * n[0], s * n[1]];
                    energy += 0.5 * d * area * open_n * open_n;
                }
            }
        }
        if law.dt > 0.0 {
            if law.dt * area > limit {
                take_tangent = true;
                fallback = true;
            } else {
                let s = law.dt * area;
                force = [force[0] + s * open_t[0], force[1] + s * open_t[1]];
                energy += 0.5 * s * dot(open_t, open_t);
            }
        }
    }
    if take_normal {
        change = [dn * n[0], dn * n[1]];
    }
    if take_tangent {
        change = [change[0] + tan[0], change[1] + tan[1]];
    }
    PairResult::Interface {
        dp: change,
        force,
        energy,
        fallback,
        area: node_area,
        grad_area: 0.5 * (dot(a.g, n).abs() + dot(b.g, n).abs()),
        scale: area_scale,
    }
}

/// One node's fields as the contact code reads them: present where above its
/// emptiness floor (volume for rigid fields, mass otherwise), and the rigid
/// field with the largest volume, if any. Only the node's `nf` slots are
/// meaningful.
#[derive(Default)]
pub struct NodeFields {
    pub side: [Side; MAX_FIELDS],
    pub present: [bool; MAX_FIELDS],
    pub rigid: Option<usize>,
}

/// Read a node into `n`, which the caller reuses from node to node (the
/// contact pass meets tens of thousands of multi-field nodes: clearing a
/// fresh one and copying it out cost 1.2 of the bodies bench case's 6.8 ms
/// a step of contact_correct); false unless two or more fields are present
/// and together fill Vmin.
pub fn read_node(params: &Params, nf: usize, stride: usize, fields: &[f32], is_rigid: impl Fn(usize) -> bool, n: &mut NodeFields) -> bool {
    // Most nodes hold one field or none: decide that from the masses alone,
    // before reading every field's quantities.
    let floor = |f: usize| if is_rigid(f) { params.volume_floor } else { params.mass_floor };
    if (0..nf).filter(|&f| fields[f * stride + node::MASS] > floor(f)).nth(1).is_none() {
        return false;
    }
    n.rigid = None;
    let (mut count, mut total_vol) = (0, 0.0f32);
    for f in 0..nf {
        n.side[f] = Side::read(&fields[f * stride..(f + 1) * stride]);
        n.present[f] = n.side[f].m > floor(f);
        if n.present[f] {
            count += 1;
            total_vol += n.side[f].vol;
            if is_rigid(f) && n.rigid.is_none_or(|r| n.side[f].vol > n.side[r].vol) {
                n.rigid = Some(f);
            }
        }
    }
    !(count < 2 || total_vol < params.vmin_volume)
}

/// Three or more deformable fields, each corrected against the lumped rest of
/// the others: those changes (and interface forces) need not sum to zero, so
/// their sum is taken back from every field in proportion to its mass, the
/// least change of kinetic energy that conserves momentum. Measured on three
/// disks meeting at a point: without it the total momentum drifted by 11% of
/// one disk's (tests/verification/bodies.rs).
pub fn conserve_momentum(side: &[Side; MAX_FIELDS], fields: &[usize], change: &mut [[f32; 2]; MAX_FIELDS], force: &mut [[f32; 2]; MAX_FIELDS]) {
    let mt: f32 = fields.iter().map(|&a| side[a].m).sum();
    let (mut sd, mut sf) = ([0.0f32; 2], [0.0f32; 2]);
    for &a in fields {
        for k in 0..2 {
            sd[k] += change[a][k];
            sf[k] += force[a][k];
        }
    }
    for &a in fields {
        let w = side[a].m / mt;
        for k in 0..2 {
            change[a][k] -= w * sd[k];
            force[a][k] -= w * sf[k];
        }
    }
}

/// The fields of `others` except `a`, lumped into one partner, and the one
/// with the most mass (whose law with `a` applies).
pub fn lumped_rest(side: &[Side; MAX_FIELDS], a: usize, others: impl Iterator<Item = usize>) -> (Side, usize) {
    let mut rest = Side::default();
    let mut main = a;
    for b in others.filter(|&b| b != a) {
        rest.add(&side[b]);
        if main == a || side[b].m > side[main].m {
            main = b;
        }
    }
    (rest, main)
}

/// What the contact code sees at one node, for outputs (VTK): which slots'
/// fields are present, and each deformable field's surface normal and gap
/// against its partner, computed by the same rules as `correct_node` from the
/// node state; by slot, as the node holds them.
#[derive(Debug, Clone, Copy, Default)]
pub struct NodeContact {
    /// The field each slot holds (`None`: empty).
    pub field: [Option<u32>; MAX_FIELDS],
    pub present: [bool; MAX_FIELDS],
    /// Normal out of each deformable field into its partner (None: rigid, absent
    /// or no normal).
    pub normal: [Option<[f32; 2]>; MAX_FIELDS],
    /// Gap along the normal (negative: overlap), when the scene checks gaps.
    pub gap: [Option<f32>; MAX_FIELDS],
}

/// `None` unless the node holds two or more fields above the emptiness floors
/// and the Vmin volume, i.e. unless `contact_correct` would look at it.
pub fn node_contact(model: &Model, step: &StepParams, linking: Option<&Linking>, slots: &NodeSlots, node: usize, fields: &[f32]) -> Option<NodeContact> {
    let spec = model.config.contact?;
    let params = &model.params;
    let geometry = ContactCtx::geometry_of(model);
    let (nf, ng, stride) = (params.n_slots as usize, params.n_groups as usize, params.node_stride as usize);
    let group = |s: usize| slots.group(node, s).unwrap_or(0);
    let is_rigid = |s: usize| slots.group(node, s).is_some_and(|g| model.groups[g].rigid);
    let mut node_fields = NodeFields::default();
    if !read_node(params, nf, stride, fields, is_rigid, &mut node_fields) {
        return None;
    }
    let NodeFields { side, present, rigid } = node_fields;
    let mut out = NodeContact {
        present,
        field: std::array::from_fn(|s| if s < nf { slots.field(node, s) } else { None }),
        ..Default::default()
    };
    let deformable = |f: &usize| present[*f] && !is_rigid(*f);
    let law = |a: usize, b: usize| &model.laws[group(a) * ng + group(b)];
    let faces = NodeFaces::new(params, step, geometry, linking, node, rigid.map(group));
    let (rigid, faces) = faces.acting_rigid(rigid, |r| (0..nf).filter(deformable).all(|a| law(a, r).law == LAW_SINGLE));
    if rigid.is_none() && (0..nf).filter(deformable).count() < 2 {
        return None;
    }
    let bond_holds = faces.rigid_bond_holds();
    for a in (0..nf).filter(deformable) {
        let (partner, main) = match rigid {
            Some(r) => (side[r], r),
            None => lumped_rest(&side, a, (0..nf).filter(deformable)),
        };
        let law = law(a, main);
        if rigid.is_some() && law.law == LAW_SINGLE && !bond_holds {
            continue;
        }
        let others = match rigid {
            Some(r) => 1 << r,
            None => (0..nf).filter(|&b| b != a && deformable(&b)).fold(0u32, |m, b| m | 1 << b),
        };
        let face = faces.face(a, &side[a], others);
        let n = pair_normal(spec.normals, params, law, face, &side[a], &partner, rigid.is_some());
        out.normal[a] = n;
        if let (Some(n), true) = (n, params.dcheck != 0 && side[a].m > 0.0 && partner.m > 0.0) {
            out.gap[a] = Some(contact_gap(params, &side[a], &partner, n, face));
        }
    }
    Some(out)
}

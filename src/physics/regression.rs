//! Regression normals (`normals = "logistic"`, NairnMPM 19's default; Nairn,
//! Hammerquist & Smith 2020): at a node where field a meets its partner, fit
//! a line between the particles of the two sides the node sees, and take as
//! gap the distance between a's farthest particle surface and the partner's
//! nearest one along its normal. Unlike volume gradients this sees the
//! particles themselves, so a face drawn at an angle to the grid keeps its
//! angle. shaders/regression.wgsl has the same functions under the same names.
//!
//! The fit is a nonlinear least-squares logistic regression of the side
//! (−1 for a, +1 for the partner) on the particle's offset from the node in
//! cells, f(x) = 2σ(β·(x, 1)) − 1, started from twice the linear least-squares
//! fit and iterated with Gauss–Newton steps until the normal turns by less
//! than `REGRESSION_TOLERANCE` (1 − cos) or `REGRESSION_ITERATIONS` steps.
//!
//! The same bins give the gap against a rigid body's exact surface
//! (`rigid_particle_gap`): how far the particles of a, across the node, are
//! from touching it.

use super::contact::{unit, Face};
use super::geometry::rigid_surface;
use crate::model::{particle_group, MaterialGpu, NodeSlots, Params, Particle, RigidGeometry, StepConfig};
use crate::scene::ShapeFunction;

/// Most Gauss–Newton steps of one fit.
pub const REGRESSION_ITERATIONS: u32 = 15;
/// The fit has converged when its normal turned by less than this (1 − cos).
pub const REGRESSION_TOLERANCE: f32 = 1e-5;
/// Ridge on the two normal coefficients (offsets in cells): keeps the fit
/// finite where the two sides separate perfectly, as they do at a surface.
pub const REGRESSION_RIDGE: f32 = 1e-7;
/// The logistic fit starts from the linear one times this.
pub const REGRESSION_START: f32 = 2.0;
/// |β·x| is clamped here before the exponential (σ is 1 − 4e-18 there).
pub const REGRESSION_EXP_LIMIT: f32 = 40.0;

/// Particles listed under their nearest node, so that a contact node finds
/// the particles it sees in the 3 × 3 nodes around it: `head[node]` is
/// 1 + the first particle of the node's list (0: empty), `next[p]` 1 + the
/// one after p. The GPU keeps both in one buffer (binding 10).
#[derive(Debug, Clone, Default)]
pub struct ParticleBins {
    pub head: Vec<u32>,
    pub next: Vec<u32>,
}

/// The grid index (ghost layer included) of the node nearest to x, or `None`
/// outside the region the stencils cover (those particles are faulted).
pub fn nearest_node(params: &Params, x: [f32; 2]) -> Option<usize> {
    let xi = [(x[0] - params.origin_x) / params.cell_x, (x[1] - params.origin_y) / params.cell_y];
    let inside = xi[0] >= -0.5 && xi[0] < params.cells_x as f32 + 0.5 && xi[1] >= -0.5 && xi[1] < params.cells_y as f32 + 0.5;
    if !inside {
        return None;
    }
    let i = (xi[0] + 0.5).floor() as usize + 1;
    let j = (xi[1] + 0.5).floor() as usize + 1;
    Some(j * params.nodes_x as usize + i)
}

impl ParticleBins {
    /// `bin_particles`: list every particle under its nearest node, in
    /// particle order (each list runs from the last particle added).
    pub fn build(&mut self, params: &Params, particles: &[Particle]) {
        self.head.clear();
        self.head.resize(params.n_nodes as usize, 0);
        self.next.clear();
        self.next.resize(particles.len(), 0);
        for (p, part) in particles.iter().enumerate() {
            if let Some(k) = nearest_node(params, part.position()) {
                self.next[p] = self.head[k];
                self.head[k] = p as u32 + 1;
            }
        }
    }
}

/// What the regression and the rigid particle gap read besides the node: the
/// particles, their bins (built from the same positions), the shape
/// function's reach, and which of the two the model uses.
pub struct Linking<'a> {
    pub particles: &'a [Particle],
    pub bins: &'a ParticleBins,
    /// Which slot each particle's field has at a node.
    pub materials: &'a [MaterialGpu],
    pub slots: NodeSlots<'a>,
    pub ugimp: bool,
    /// Regression normals for deformable partners (`StepConfig::regression`).
    pub regression: bool,
    /// Particle gaps against rigid exact surfaces (`StepConfig::rigid_particle_gap`).
    pub rigid_gap: bool,
}

impl<'a> Linking<'a> {
    /// The linking of a model whose step bins the particles (`None` otherwise).
    pub fn of(
        config: &StepConfig,
        particles: &'a [Particle],
        bins: &'a ParticleBins,
        materials: &'a [MaterialGpu],
        slots: NodeSlots<'a>,
    ) -> Option<Linking<'a>> {
        config.bins().then_some(Linking {
            particles,
            bins,
            materials,
            slots,
            ugimp: config.shape == ShapeFunction::Ugimp,
            regression: config.regression,
            rigid_gap: config.rigid_particle_gap,
        })
    }
}

impl Linking<'_> {
    /// The particles of the field in slot a and of the fields in the slots
    /// of `partner` (a bit each) that node `node` sees.
    pub fn query<'q>(&'q self, params: &'q Params, node: usize, a: usize, partner: u32) -> LinkedQuery<'q> {
        LinkedQuery {
            params,
            particles: self.particles,
            bins: self.bins,
            materials: self.materials,
            slots: self.slots,
            ugimp: self.ugimp,
            node,
            a,
            partner,
        }
    }
}

/// One particle a contact node sees, as the regression reads it.
#[derive(Debug, Clone, Copy)]
pub struct Linked {
    /// Offset from the node, m.
    pub rel: [f32; 2],
    /// −1 for field a, +1 for its partner.
    pub side: f32,
    pub half: [f32; 2],
    pub disp_grad: [f32; 4],
}

/// Which particles take part in node `node`'s fit: those of the field in
/// slot `a` and of the fields in the slots of `partner` (a bit per slot),
/// whose shape function at the node is not zero (within a cell, plus the
/// uGIMP half-width when `ugimp`).
pub struct LinkedQuery<'a> {
    pub params: &'a Params,
    pub particles: &'a [Particle],
    pub bins: &'a ParticleBins,
    pub materials: &'a [MaterialGpu],
    pub slots: NodeSlots<'a>,
    pub ugimp: bool,
    pub node: usize,
    pub a: usize,
    pub partner: u32,
}

impl LinkedQuery<'_> {
    /// Call `f` for each particle the node sees on either side, walking the
    /// lists of the 3 × 3 nodes around it.
    pub fn for_each(&self, mut f: impl FnMut(&Linked)) {
        let p = self.params;
        let (nx, ny) = (p.nodes_x as usize, p.nodes_y as usize);
        let (ki, kj) = (self.node % nx, self.node / nx);
        let x_node = super::contact::node_position(p, self.node);
        for bj in kj.saturating_sub(1)..=(kj + 1).min(ny - 1) {
            for bi in ki.saturating_sub(1)..=(ki + 1).min(nx - 1) {
                let mut q = self.bins.head[bj * nx + bi];
                while q != 0 {
                    let part = &self.particles[q as usize - 1];
                    q = self.bins.next[q as usize - 1];
                    // A field that overflowed the node's slots has none there.
                    let side = match self.slots.slot(self.node, part.field, particle_group(p, self.materials, part)) {
                        Some(s) if s == self.a => -1.0,
                        Some(s) if self.partner & (1 << s) != 0 => 1.0,
                        _ => continue,
                    };
                    let x = part.position();
                    let rel = [x[0] - x_node[0], x[1] - x_node[1]];
                    let reach = if self.ugimp {
                        [p.cell_x + part.half[0], p.cell_y + part.half[1]]
                    } else {
                        [p.cell_x, p.cell_y]
                    };
                    if rel[0].abs() < reach[0] && rel[1].abs() < reach[1] {
                        f(&Linked {
                            rel,
                            side,
                            half: part.half,
                            disp_grad: part.disp_grad,
                        });
                    }
                }
            }
        }
    }
}

/// The normal equations of one fit step: the symmetric matrix (xx, xy, x,
/// yy, y, 1) weighted, and the right-hand side (x, y, 1) weighted.
#[derive(Debug, Clone, Copy, Default)]
pub struct RegressionSums {
    pub m: [f32; 6],
    pub r: [f32; 3],
    /// Particles on a's side and on the partner's.
    pub count: [u32; 2],
}

/// Add one particle (offset `x` in cells, side ±1) to a step's sums: the
/// linear fit's (weight 1, target the side) when `beta` is `None`, else the
/// Gauss–Newton step's at the current coefficients.
pub fn regression_add(s: &mut RegressionSums, x: [f32; 2], side: f32, beta: Option<[f32; 3]>) {
    let (w, r) = match beta {
        None => (1.0, side),
        Some(b) => {
            let z = (b[0] * x[0] + b[1] * x[1] + b[2]).clamp(-REGRESSION_EXP_LIMIT, REGRESSION_EXP_LIMIT);
            let sigma = 1.0 / (1.0 + (-z).exp());
            // f = 2σ − 1 and its derivative φ = 2σ(1 − σ).
            let phi = 2.0 * sigma * (1.0 - sigma);
            (phi * phi, (side - (2.0 * sigma - 1.0)) * phi)
        }
    };
    s.m[0] += w * x[0] * x[0];
    s.m[1] += w * x[0] * x[1];
    s.m[2] += w * x[0];
    s.m[3] += w * x[1] * x[1];
    s.m[4] += w * x[1];
    s.m[5] += w;
    s.r[0] += r * x[0];
    s.r[1] += r * x[1];
    s.r[2] += r;
    s.count[(side > 0.0) as usize] += 1;
}

/// Solve (M + ridge on the normal terms) d = r − ridge·β: the step (or,
/// with β = 0, the linear fit). `None` where the system is singular.
pub fn regression_solve(s: &RegressionSums, beta: [f32; 3]) -> Option<[f32; 3]> {
    let a = s.m[0] + REGRESSION_RIDGE;
    let (b, c) = (s.m[1], s.m[2]);
    let d = s.m[3] + REGRESSION_RIDGE;
    let (e, f) = (s.m[4], s.m[5]);
    let r = [s.r[0] - REGRESSION_RIDGE * beta[0], s.r[1] - REGRESSION_RIDGE * beta[1], s.r[2]];
    // Cofactors of the symmetric matrix [[a b c] [b d e] [c e f]].
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let c11 = a * f - c * c;
    let c12 = b * c - a * e;
    let c22 = a * d - b * b;
    let det = a * c00 + b * c01 + c * c02;
    if !(det.abs() > 0.0 && det.is_finite()) {
        return None;
    }
    let x = [
        (c00 * r[0] + c01 * r[1] + c02 * r[2]) / det,
        (c01 * r[0] + c11 * r[1] + c12 * r[2]) / det,
        (c02 * r[0] + c12 * r[1] + c22 * r[2]) / det,
    ];
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The physical normal of coefficients fitted in cell offsets.
fn beta_normal(params: &Params, beta: [f32; 3]) -> Option<[f32; 2]> {
    unit([beta[0] / params.cell_x, beta[1] / params.cell_y])
}

/// The unit vector from a's particle centroid to the partner's, from the
/// linear pass's sums (Σx over both sides and Σ side·x, in cells); `None`
/// where the centroids coincide.
fn centroid_normal(params: &Params, s: &RegressionSums) -> Option<[f32; 2]> {
    let (na, nb) = (s.count[0] as f32, s.count[1] as f32);
    let a = [(s.m[2] - s.r[0]) / (2.0 * na), (s.m[4] - s.r[1]) / (2.0 * na)];
    let b = [(s.m[2] + s.r[0]) / (2.0 * nb), (s.m[4] + s.r[1]) / (2.0 * nb)];
    unit([(b[0] - a[0]) * params.cell_x, (b[1] - a[1]) * params.cell_y])
}

/// One pass of the fit over the linked particles.
pub fn regression_sums(q: &LinkedQuery, beta: Option<[f32; 3]>) -> RegressionSums {
    let mut s = RegressionSums::default();
    let inv_h = [1.0 / q.params.cell_x, 1.0 / q.params.cell_y];
    q.for_each(|l| regression_add(&mut s, [l.rel[0] * inv_h[0], l.rel[1] * inv_h[1]], l.side, beta));
    s
}

/// A particle's extent from its centre along n: the radius in direction n
/// of the ellipse inscribed in its deformed domain, F (the ellipse of
/// half-axes `half`), with F = I + H. (NairnMPM's choice: the domain's own
/// corners would reach farther at an angle to its sides.)
pub fn particle_radius(n: [f32; 2], half: [f32; 2], h: [f32; 4]) -> f32 {
    let f = [1.0 + h[0], h[1], h[2], 1.0 + h[3]];
    let det = f[0] * f[3] - f[1] * f[2];
    // F⁻¹ n: the direction in the undeformed domain.
    let n0 = [(f[3] * n[0] - f[1] * n[1]) / det, (f[0] * n[1] - f[2] * n[0]) / det];
    let (u, v) = (n0[0] / half[0], n0[1] / half[1]);
    1.0 / (u * u + v * v).sqrt()
}

/// The gap along n from a's particles to the partner's: the partner's
/// nearest surface min(x·n − R) less a's farthest max(x·n + R), R each
/// particle's `particle_radius` (negative: the domains overlap).
pub fn regression_separation(q: &LinkedQuery, n: [f32; 2]) -> f32 {
    let (mut a_far, mut b_near) = (f32::NEG_INFINITY, f32::INFINITY);
    q.for_each(|l| {
        let t = l.rel[0] * n[0] + l.rel[1] * n[1];
        let r = particle_radius(n, l.half, l.disp_grad);
        if l.side < 0.0 {
            a_far = a_far.max(t + r);
        } else {
            b_near = b_near.min(t - r);
        }
    });
    b_near - a_far
}

/// The regression face of field a against its partner at a node: normal
/// from a into the partner and the gap between their particles. Where the fit
/// has no solution (a few particles at a body's edge) the normal is the line
/// between the two sides' centroids: the gap still comes from the particles,
/// not from contact vectors, which measure a gap only between bodies that
/// started touching. `None` where a side has no particle the node sees or
/// the centroids coincide: the caller falls back to volume-gradient normals.
pub fn regression_normal(q: &LinkedQuery) -> Option<Face> {
    let s = regression_sums(q, None);
    if s.count[0] == 0 || s.count[1] == 0 {
        return None;
    }
    let fit = regression_solve(&s, [0.0; 3]).and_then(|lin| beta_normal(q.params, lin).map(|n| (lin, n)));
    let Some((lin, linear_normal)) = fit else {
        // No fit (too few particles, or sides without a line between them):
        // the line between the sides' centroids, and the particles' gap along it.
        let n = centroid_normal(q.params, &s)?;
        return Some(Face {
            normal: Some(n),
            gap: Some(regression_separation(q, n)),
            extrapolate: false,
        });
    };
    let mut beta = lin.map(|b| b * REGRESSION_START);
    let mut n = linear_normal;
    for _ in 0..REGRESSION_ITERATIONS {
        let step = regression_sums(q, Some(beta));
        let Some(d) = regression_solve(&step, beta) else {
            break;
        };
        let next = [beta[0] + d[0], beta[1] + d[1], beta[2] + d[2]];
        let Some(m) = beta_normal(q.params, next) else {
            break;
        };
        beta = next;
        let turned = 1.0 - (m[0] * n[0] + m[1] * n[1]);
        n = m;
        if !(turned > REGRESSION_TOLERANCE) {
            break;
        }
    }
    Some(Face {
        normal: Some(n),
        gap: Some(regression_separation(q, n)),
        extrapolate: false,
    })
}

/// The gap at a node between field a's particles and rigid field r's exact
/// surface (physics::geometry), along the node's normal n (from a into the
/// rigid body): the least signed distance of a particle's centre from the
/// surface less its radius along n, over a's particles that the node sees
/// within half a cell of the node across the normal (the strip of material
/// the node stands for; a particle beside it, touching, does not close this
/// node's gap). `None` where no particle of a is in the strip.
pub fn rigid_particle_gap(q: &LinkedQuery, geometry: &RigidGeometry, r: u32, shift: [f32; 2], n: [f32; 2]) -> Option<f32> {
    let x_node = super::contact::node_position(q.params, q.node);
    let t = [-n[1], n[0]];
    let strip = 0.5 * super::contact::perp_spacing(q.params, t);
    let mut gap = f32::INFINITY;
    q.for_each(|l| {
        if l.side < 0.0 && (l.rel[0] * t[0] + l.rel[1] * t[1]).abs() < strip {
            let x = [x_node[0] + l.rel[0], x_node[1] + l.rel[1]];
            if let Some(sp) = rigid_surface(&geometry.surfaces, &geometry.vertices, r, shift, x) {
                gap = gap.min(sp.distance - particle_radius(n, l.half, l.disp_grad));
            }
        }
    });
    gap.is_finite().then_some(gap)
}

//! `contact_correct` at nodes with several fields (docs/physics.md §2–3): detection, `contact_normals`
//! and the law's momentum change (the arithmetic is in physics::contact). The
//! WGSL twin is shaders/contact.wgsl with the same functions in the same order.

use super::CpuSolver;
use crate::model::{node, NodeSlots, LAW_SINGLE, MAX_FIELDS};
use crate::physics::contact::{
    conserve_momentum, contact_pair, interface_area_scale, lumped_rest, neg, read_node, ContactCtx, ContactTally, NodeFaces, NodeFields, PairResult,
    INTERFACE_THIN_SCALE,
};
use crate::physics::regression::Linking;
use crate::scene::Normals;
use crate::step::ContactPass;
use rayon::prelude::*;

/// Correct one node's fields in place. In the first pass `areas` (two per pair
/// of fields, empty where no pair is an interface) sums the interface areas
/// A_c and the gradient areas.
fn correct_node(
    ctx: &ContactCtx,
    linking: Option<&Linking>,
    node: usize,
    fields: &mut [f32],
    read: &mut NodeFields,
    tally: &mut ContactTally,
    areas: &mut [f32],
) {
    let (nf, ng) = (ctx.nf, ctx.ng);
    // Slots are fields; the tables are by the fields' groups.
    let group = |s: usize| ctx.slots.group(node, s).unwrap_or(0);
    let is_rigid = |s: usize| ctx.slots.group(node, s).is_some_and(|g| ctx.step.field_velocity[g][2] != 0.0);
    if !read_node(ctx.params, nf, ctx.stride, fields, is_rigid, read) {
        return;
    }
    let NodeFields { side, present, rigid } = &*read;
    let rigid = *rigid;
    // On the stack: this runs for every multi-field node of every pass.
    let mut buf = [0usize; MAX_FIELDS];
    let mut nd = 0;
    for f in (0..nf).filter(|&f| present[f] && !is_rigid(f)) {
        buf[nd] = f;
        nd += 1;
    }
    let deformable = &buf[..nd];
    if deformable.is_empty() {
        return;
    }
    let mut change = [[0.0f32; 2]; MAX_FIELDS];
    let mut force = [[0.0f32; 2]; MAX_FIELDS];
    let (mut applied, mut no_normal, mut low_mass, mut fallback, mut thin) = (false, false, false, false, false);
    let (mut work, mut penetration, mut energy, mut max_scale) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    let first_pass = ctx.pass == ContactPass::PostExtrapolation;
    let mut record = |r: PairResult, key: usize, out: &mut [f32; 2], out_force: &mut [f32; 2]| match r {
        PairResult::Apply {
            dp,
            friction_work,
            penetration: pen,
        } => {
            *out = dp;
            applied = true;
            work += friction_work;
            penetration = penetration.max(pen);
        }
        PairResult::Interface {
            dp,
            force,
            energy: e,
            fallback: fb,
            area,
            grad_area,
            scale,
        } => {
            *out = dp;
            *out_force = force;
            applied = true;
            energy += e;
            fallback |= fb;
            thin |= scale > INTERFACE_THIN_SCALE;
            max_scale = max_scale.max(scale);
            if first_pass && !areas.is_empty() {
                areas[2 * key] += area;
                areas[2 * key + 1] += grad_area;
            }
        }
        PairResult::NoNormal => no_normal = true,
        PairResult::LowMass => low_mass = true,
        PairResult::Separate => {}
    };
    let faces = NodeFaces::new(ctx.params, ctx.step, ctx.geometry, linking, node, rigid.map(group));
    let (rigid, faces) = faces.acting_rigid(rigid, |r| deformable.iter().all(|&a| ctx.laws[group(a) * ng + group(r)].law == LAW_SINGLE));
    if rigid.is_none() && deformable.len() < 2 {
        return;
    }
    if let Some(r) = rigid {
        let vr = ctx.step.field_velocity[group(r)];
        let bond_holds = faces.rigid_bond_holds();
        for &a in deformable {
            let k = group(a) * ng + group(r);
            if ctx.laws[k].law == LAW_SINGLE && !bond_holds {
                continue;
            }
            let face = faces.face(a, &side[a], 1 << r);
            let res = contact_pair(ctx, &side[a], &side[r], Some([vr[0], vr[1]]), face, &ctx.laws[k], ctx.area_scale[k]);
            record(res, k, &mut change[a], &mut force[a]);
        }
    } else if deformable.len() == 2 && ctx.spec.normals != Normals::OwnGrad {
        // One pair, computed once and applied with opposite signs: momentum is
        // conserved to round-off.
        let (a, b) = (deformable[0], deformable[1]);
        let (mut d, mut fa) = ([0.0f32; 2], [0.0f32; 2]);
        let face = faces.face(a, &side[a], 1 << b);
        let k = group(a) * ng + group(b);
        record(
            contact_pair(ctx, &side[a], &side[b], None, face, &ctx.laws[k], ctx.area_scale[k]),
            k,
            &mut d,
            &mut fa,
        );
        change[a] = d;
        change[b] = neg(d);
        force[a] = fa;
        force[b] = neg(fa);
    } else {
        // Each against the lumped rest, from the uncorrected momenta.
        for &a in deformable {
            let (rest, main) = lumped_rest(side, a, deformable.iter().copied());
            let others = deformable.iter().filter(|&&b| b != a).fold(0u32, |m, &b| m | 1 << b);
            let face = faces.face(a, &side[a], others);
            let k = group(a) * ng + group(main);
            let res = contact_pair(ctx, &side[a], &rest, None, face, &ctx.laws[k], ctx.area_scale[k]);
            record(res, k, &mut change[a], &mut force[a]);
        }
        // Not for owngrad, which by its definition (NairnMPM's) leaves each
        // field to its own normal.
        if ctx.spec.normals != Normals::OwnGrad {
            conserve_momentum(side, deformable, &mut change, &mut force);
        }
    }
    if no_normal {
        tally.no_normal_nodes += 1;
    }
    if low_mass {
        tally.low_mass_nodes += 1;
    }
    if !applied {
        return;
    }
    tally.contact_nodes += 1;
    tally.max_penetration = tally.max_penetration.max(penetration);
    if ctx.pass == ContactPass::PostUpdate {
        tally.friction_work += work as f64;
        tally.interface_energy += energy as f64;
        if fallback {
            tally.interface_fallback_nodes += 1;
        }
        if thin {
            tally.interface_thin_nodes += 1;
        }
        tally.interface_max_scale = tally.interface_max_scale.max(max_scale);
    }
    let dt = ctx.step.dt;
    for &a in deformable {
        let q = &mut fields[a * ctx.stride..(a + 1) * ctx.stride];
        if ctx.pass == ContactPass::PostUpdate {
            // The momentum change and, for interfaces, the traction over the step.
            let (d, fi) = (change[a], force[a]);
            let f = [d[0] / dt + fi[0], d[1] / dt + fi[1]];
            q[node::PX] += d[0] + fi[0] * dt;
            q[node::PY] += d[1] + fi[1] * dt;
            q[node::FX] += f[0];
            q[node::FY] += f[1];
            if let Some(r) = rigid {
                tally.reaction[group(r)][0] -= f[0] as f64;
                tally.reaction[group(r)][1] -= f[1] as f64;
            }
        } else {
            q[node::PX] += change[a][0];
            q[node::PY] += change[a][1];
        }
    }
}

impl CpuSolver {
    pub fn contact_correct(&mut self, pass: ContactPass) {
        let Some(spec) = self.model.config.contact else {
            return;
        };
        let params = self.model.params;
        // The area scale applies to the post-update traction and is 1 in the
        // other passes, as the WGSL `interface_area_scale` returns.
        if !self.interface_bond.is_empty() {
            for (k, scale) in self.interface_scale.iter_mut().enumerate() {
                *scale = match pass {
                    ContactPass::PostUpdate => interface_area_scale(self.interface_now[2 * k], self.interface_now[2 * k + 1], &mut self.interface_bond[k]),
                    _ => 1.0,
                };
            }
        }
        let ctx = ContactCtx {
            params: &params,
            spec,
            laws: &self.model.laws,
            nf: params.n_slots as usize,
            ng: params.n_groups as usize,
            slots: NodeSlots::new(&params, &self.tags),
            stride: params.node_stride as usize,
            pass,
            step: &self.step_params,
            geometry: ContactCtx::geometry_of(&self.model),
            area_scale: &self.interface_scale,
        };
        let linking = Linking::of(&self.model.config, &self.particles, &self.bins, &self.model.materials, ctx.slots);
        let node_len = ctx.nf * ctx.stride;
        // One tally per row of the active region, summed in row order: the
        // tally does not depend on threads.
        let sum_areas = pass == ContactPass::PostExtrapolation && !self.interface_bond.is_empty();
        let n_keys = if sum_areas { 2 * ctx.ng * ctx.ng } else { 0 };
        let parts: Vec<(ContactTally, Vec<f32>)> = self
            .active
            .rows(&mut self.nodes, params.nodes_x as usize, node_len)
            .map(|(first, row)| {
                let mut t = ContactTally::default();
                let mut areas = vec![0.0f32; n_keys];
                let mut read = NodeFields::default();
                for (k, fields) in row.chunks_mut(node_len).enumerate() {
                    correct_node(&ctx, linking.as_ref(), first + k, fields, &mut read, &mut t, &mut areas);
                }
                (t, areas)
            })
            .collect();
        if sum_areas {
            self.interface_now.iter_mut().for_each(|a| *a = 0.0);
            for (_, areas) in &parts {
                self.interface_now.iter_mut().zip(areas).for_each(|(s, a)| *s += a);
            }
        }
        if pass == ContactPass::PostUpdate {
            let mut t = ContactTally::default();
            parts.iter().for_each(|p| t.add(&p.0));
            self.tally.add(&t);
        }
    }
}

//! Particle → grid scatters: `p2g` (mass, momentum, contact quantities, and the
//! internal force for USL methods) and `grid_forces` (internal force alone).

use super::grid::{slot_weight, NodeBox, Region};
use super::stress::{cell_offset, force_stress, velocity_gradient};
use super::CpuSolver;
use crate::model::{cell, node, particle_group, NodeSlots, Particle, KIND_PLASTIC, KIND_RIGID};
use crate::physics::materials::jacobian;
use crate::physics::shape::{with_stencil_size, GridFrame};
use glam::Vec4;
use rayon::prelude::*;

impl CpuSolver {
    /// Each thread scatters a fixed slice of particles: the first into the
    /// grid itself, thread t > 0 into scratch copy t (copy 0 holds the gathers'
    /// node rates), which is all zeros; then the copies are added to the grid
    /// one after another in thread order, each zeroed as it is read (one pass
    /// over them, not two: the bodies bench case's copies are 5 MB). The sums
    /// are therefore the same for a given thread count, and with one thread
    /// there is nothing to add. `add` gets each particle's index too.
    fn scatter(&mut self, add: impl Fn(usize, &Particle, &mut [f32], &mut Region) + Sync) {
        let (nx, len) = (self.model.params.nodes_x as usize, self.node_len());
        let n_threads = self.scratch.len();
        let chunk = self.particles.len().div_ceil(n_threads).max(1);
        let particles = &self.particles;
        let range = |t: usize| (t * chunk).min(particles.len())..((t + 1) * chunk).min(particles.len());
        let (grid, scratch) = (&mut self.nodes, &mut self.scratch[1..]);
        let targets: Vec<&mut [f32]> = std::iter::once(grid.as_mut_slice())
            .chain(scratch.iter_mut().map(|b| b.as_mut_slice()))
            .collect();
        let regions: Vec<Region> = targets
            .into_par_iter()
            .enumerate()
            .map(|(t, buf)| {
                let mut region = Region::EMPTY;
                for i in range(t) {
                    add(i, &particles[i], buf, &mut region);
                }
                region
            })
            .collect();
        let copies = regions[1..].iter().fold(Region::EMPTY, |a, &b| a.union(b));
        if !copies.is_empty() {
            // Each grid row of the copies' box, with the same row of every copy.
            let (row_len, span) = (nx * len, copies.i0 * len..copies.i1 * len);
            let rows = copies.j0 * row_len..copies.j1 * row_len;
            let mut theirs: Vec<_> = scratch.iter_mut().map(|b| b[rows.clone()].chunks_mut(row_len)).collect();
            let pairs: Vec<(&mut [f32], Vec<&mut [f32]>)> = grid[rows]
                .chunks_mut(row_len)
                .map(|row| {
                    (
                        &mut row[span.clone()],
                        theirs.iter_mut().map(|c| &mut c.next().expect("a row a copy")[span.clone()]).collect(),
                    )
                })
                .collect();
            pairs.into_par_iter().for_each(|(out, theirs)| {
                // Copy by copy, in thread order: each node's sum is the same.
                for copy in theirs {
                    for (o, c) in out.iter_mut().zip(copy.iter_mut()) {
                        *o += *c;
                        *c = 0.0;
                    }
                }
            });
        }
        self.active = self.active.union(copies).union(regions[0]);
    }

    pub fn p2g(&mut self, forces: bool) {
        let contact = self.model.config.node_stride() == node::STRIDE_CONTACT;
        // The sparse layout has contact quantities (it needs several fields).
        let sparse = self.model.config.sparse;
        with_stencil_size!(self.model.config.shape, N => match (forces, contact, sparse) {
            (true, false, _) => self.p2g_n::<N, true, { node::STRIDE_SINGLE }, false>(),
            (false, false, _) => self.p2g_n::<N, false, { node::STRIDE_SINGLE }, false>(),
            (true, true, false) => self.p2g_n::<N, true, { node::STRIDE_CONTACT }, false>(),
            (false, true, false) => self.p2g_n::<N, false, { node::STRIDE_CONTACT }, false>(),
            (true, true, true) => self.p2g_n::<N, true, { node::STRIDE_CONTACT }, true>(),
            (false, true, true) => self.p2g_n::<N, false, { node::STRIDE_CONTACT }, true>(),
        })
    }

    /// `N` × `N` stencils, internal forces when `FORCES`, `S` quantities per
    /// node and slot, tagged slots when `SPARSE`: each a constant, so the node
    /// loop is straight-line code.
    // The stencil loops index several arrays (weights, gradients, slots) by node.
    #[allow(clippy::needless_range_loop)]
    fn p2g_n<const N: usize, const FORCES: bool, const S: usize, const SPARSE: bool>(&mut self) {
        let params = self.model.params;
        let frame = GridFrame::new(&params);
        let nf = params.n_slots as usize;
        debug_assert_eq!(S, params.node_stride as usize);
        let contact = self.model.config.contact;
        let position_vector = contact.is_some_and(|c| c.contact_position.is_some());
        let sc = self.model.config.scatter;
        let materials = self.model.materials.clone();
        let rigid_v = self.step_params.field_velocity;
        if SPARSE {
            self.find_slots::<N>();
        }
        // The scatter borrows the solver; the cell sums and slots are only read.
        let cells = std::mem::take(&mut self.cells);
        let found = std::mem::take(&mut self.particle_slots);
        let plastic = FORCES && self.model.config.plastic;
        self.scatter(|pi, p, buf, region| {
            let Some(st) = frame.stencil::<N>(p) else {
                return;
            };
            region.add(st.base, N);
            let rigid = materials[p.material as usize].kind == KIND_RIGID;
            let vol = jacobian(p.disp_grad) * p.vol0;
            let group = particle_group(&params, &materials, p);
            // A rigid particle carries its volume as mass and moves at the field's velocity.
            let (m, v) = if rigid {
                let fv = rigid_v[group];
                (p.vol0, [fv[0], fv[1]])
            } else {
                (p.mass, p.v)
            };
            let c = if position_vector { p.position() } else { p.u };
            let s = force_stress(plastic, &materials, &frame, &cells, p, params.n_groups as usize, group);
            // Each node gets S·(m, m v) + ∂S/∂x·fx + ∂S/∂y·fy over (MASS, PX, PY,
            // FX) in four lanes, and FY apart.
            let forces = FORCES && !rigid;
            let (fx, fy) = if forces {
                (Vec4::new(0.0, 0.0, 0.0, -vol * s[0]), Vec4::new(0.0, 0.0, 0.0, -vol * s[2]))
            } else {
                (Vec4::ZERO, Vec4::ZERO)
            };
            let mv = Vec4::new(m, m * v[0], m * v[1], 0.0);
            let (fy_x, fy_y) = if forces { (-vol * s[2], -vol * s[1]) } else { (0.0, 0.0) };
            let vol_v = if sc.volume { vol } else { 0.0 };
            let vol_g = if sc.gradient { vol } else { 0.0 };
            let field = p.field as usize;
            let (mut nodes, at): (_, &[u8]) = if SPARSE {
                (NodeBox::<N, S>::slots(buf, st.base, frame.nx, nf), &found[pi * N * N..][..N * N])
            } else {
                (NodeBox::<N, S>::new(buf, st.base, frame.nx, nf, field), &[])
            };
            for b in 0..N {
                let (wy, dwy) = (st.w[1][b], st.dw[1][b]);
                for a in 0..N {
                    let (w, gx, gy) = (st.w[0][a] * wy, st.dw[0][a] * wy, st.w[0][a] * dwy);
                    let (q, w, gx, gy) = if SPARSE {
                        // An overflowed node without this field (counted in
                        // claim_slots) gets zeros added to its slot 0.
                        let (slot, keep) = slot_weight(at[b * N + a]);
                        (nodes.get_slot_mut(a, b, slot), w * keep, gx * keep, gy * keep)
                    } else {
                        (nodes.get_mut(a, b), w, gx, gy)
                    };
                    let q4 = Vec4::from_slice(&q[..4]) + mv * w + fx * gx + fy * gy;
                    q4.write_to_slice(&mut q[..4]);
                    let f_y = if FORCES { gx * fy_x + gy * fy_y } else { 0.0 };
                    if S == node::STRIDE_CONTACT {
                        // (FY, VOL, GX, GY) in four lanes; zeros added where
                        // the scene needs no such quantity.
                        let hi = Vec4::from_slice(&q[node::FY..node::FY + 4]) + Vec4::new(f_y, w * vol_v, gx * vol_g, gy * vol_g);
                        hi.write_to_slice(&mut q[node::FY..node::FY + 4]);
                        if sc.vector {
                            q[node::CX] += w * m * c[0];
                            q[node::CY] += w * m * c[1];
                        }
                    } else if FORCES {
                        q[node::FY] += f_y;
                    }
                }
            }
        });
        self.cells = cells;
        self.particle_slots = found;
    }

    pub fn grid_forces(&mut self) {
        with_stencil_size!(self.model.config.shape, N => self.grid_forces_n::<N>())
    }

    fn grid_forces_n<const N: usize>(&mut self) {
        let params = self.model.params;
        let frame = GridFrame::new(&params);
        let nf = params.n_slots as usize;
        let stride = params.node_stride as usize;
        let materials = self.model.materials.clone();
        let cells = std::mem::take(&mut self.cells);
        let tags = std::mem::take(&mut self.tags);
        let slots = NodeSlots::new(&params, &tags);
        let plastic = self.model.config.plastic;
        // The scatter zeroes its buffers and adds into the grid: keep the grid.
        self.scatter(|_, p, buf, region| {
            if materials[p.material as usize].kind == KIND_RIGID {
                return;
            }
            let Some(st) = frame.stencil::<N>(p) else {
                return;
            };
            region.add(st.base, N);
            let vol = jacobian(p.disp_grad) * p.vol0;
            let group = particle_group(&params, &materials, p);
            let s = force_stress(plastic, &materials, &frame, &cells, p, params.n_groups as usize, group);
            st.for_each(&params, |n, _w, gx, gy| {
                let Some(slot) = slots.slot(n, p.field, group) else {
                    return;
                };
                let o = (n * nf + slot) * stride;
                buf[o + node::FX] -= vol * (s[0] * gx + s[2] * gy);
                buf[o + node::FY] -= vol * (s[2] * gx + s[1] * gy);
            });
        });
        self.cells = cells;
        self.tags = tags;
    }

    /// `cell_dilatation`: each plastic particle adds its volume and volume ×
    /// tr L to its cell's sums (the particles in parallel, the sums in
    /// particle order, so the result does not depend on the thread count).
    pub fn cell_dilatation(&mut self) {
        with_stencil_size!(self.model.config.shape, N => self.cell_dilatation_n::<N>())
    }

    fn cell_dilatation_n<const N: usize>(&mut self) {
        let params = self.model.params;
        let frame = GridFrame::new(&params);
        let ng = params.n_groups as usize;
        let materials = &self.model.materials;
        let nodes = &self.nodes;
        let slots = NodeSlots::new(&params, &self.tags);
        let adds: Vec<Option<(usize, f32, f32)>> = self
            .particles
            .par_iter()
            .map(|p| {
                if materials[p.material as usize].kind != KIND_PLASTIC {
                    return None;
                }
                let st = frame.stencil::<N>(p)?;
                let group = particle_group(&params, materials, p);
                let l = velocity_gradient(&params, nodes, &slots, &st, p.field, group);
                let vol = jacobian(p.disp_grad) * p.vol0;
                Some((cell_offset(&frame, p, ng, group), vol, vol * (l[0] + l[3])))
            })
            .collect();
        for (o, vol, d) in adds.into_iter().flatten() {
            self.cells[o + cell::DIL_VOL] += vol;
            self.cells[o + cell::DIL] += d;
        }
    }

    /// `cell_stress`: each plastic particle adds its volume and volume × its
    /// in-plane mean stress to its cell's sums.
    pub fn cell_stress(&mut self) {
        let params = self.model.params;
        let frame = GridFrame::new(&params);
        let ng = params.n_groups as usize;
        for p in &self.particles {
            if self.model.materials[p.material as usize].kind != KIND_PLASTIC || frame.stencil::<2>(p).is_none() {
                continue;
            }
            let vol = jacobian(p.disp_grad) * p.vol0;
            let o = cell_offset(&frame, p, ng, particle_group(&params, &self.model.materials, p));
            self.cells[o + cell::STRESS_VOL] += vol;
            self.cells[o + cell::STRESS] += vol * 0.5 * (p.stress[0] + p.stress[1]);
        }
    }
}

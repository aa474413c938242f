//! Node stages: `reset_grid`, `update_momenta`, `grid_bc`, and the velocity
//! boundary conditions that the stress update reads through.

use super::CpuSolver;
use crate::model::{node, particle_group, slot_tag, NodeSlots, Params, Particle, BC_FIXED, BC_FREE, BC_SLIP};
use crate::physics::shape::{with_stencil_size, GridFrame};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

/// Which velocity components a node's boundary conditions hold at zero:
/// (x held, y held). Walls sit on the first and last real node rows; the ghost
/// layer beyond them is held the same way.
#[inline(always)]
pub fn bc_mask(params: &Params, node_index: usize) -> (bool, bool) {
    let nx = params.nodes_x as usize;
    bc_mask_ij(params, (node_index % nx) as i64 - 1, (node_index / nx) as i64 - 1)
}

/// `bc_mask` for a node given by its grid indices (ghost layer at −1).
#[inline(always)]
pub fn bc_mask_ij(params: &Params, i: i64, j: i64) -> (bool, bool) {
    if i > 0 && j > 0 && i < params.cells_x as i64 && j < params.cells_y as i64 {
        return (false, false);
    }
    let (mut hx, mut hy) = (false, false);
    let mut apply = |bc: u32, normal_is_x: bool| match bc {
        BC_FIXED => {
            hx = true;
            hy = true;
        }
        BC_SLIP => {
            if normal_is_x {
                hx = true
            } else {
                hy = true
            }
        }
        BC_FREE => {}
        _ => {}
    };
    if i <= 0 {
        apply(params.bc_left, true);
    }
    if i >= params.cells_x as i64 {
        apply(params.bc_right, true);
    }
    if j <= 0 {
        apply(params.bc_bottom, false);
    }
    if j >= params.cells_y as i64 {
        apply(params.bc_top, false);
    }
    (hx, hy)
}

/// Velocity of one (field, node) with the boundary conditions applied; zero on
/// nodes without mass.
#[inline(always)]
pub fn node_velocity(params: &Params, q: &[f32], i: i64, j: i64) -> [f32; 2] {
    let m = q[node::MASS];
    if !(m > params.mass_floor) {
        return [0.0, 0.0];
    }
    let (hx, hy) = bc_mask_ij(params, i, j);
    [if hx { 0.0 } else { q[node::PX] / m }, if hy { 0.0 } else { q[node::PY] / m }]
}

/// The box of nodes (grid indices with the ghost layer, half-open) that the
/// scatters touched since the last reset. Every node outside it is zero, so the
/// node stages sweep only it: their cost follows the particles, not the grid box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Region {
    pub i0: usize,
    pub i1: usize,
    pub j0: usize,
    pub j1: usize,
}

impl Region {
    pub const EMPTY: Region = Region {
        i0: usize::MAX,
        i1: 0,
        j0: usize::MAX,
        j1: 0,
    };
    pub fn is_empty(&self) -> bool {
        self.i0 >= self.i1 || self.j0 >= self.j1
    }
    pub fn union(self, o: Region) -> Region {
        Region {
            i0: self.i0.min(o.i0),
            i1: self.i1.max(o.i1),
            j0: self.j0.min(o.j0),
            j1: self.j1.max(o.j1),
        }
    }
    /// Grow to hold an `n` × `n` stencil from grid index `base`.
    #[inline(always)]
    pub fn add(&mut self, base: [i32; 2], n: usize) {
        let (i, j) = (base[0] as usize, base[1] as usize);
        self.i0 = self.i0.min(i);
        self.i1 = self.i1.max(i + n);
        self.j0 = self.j0.min(j);
        self.j1 = self.j1.max(j + n);
    }
    /// Each row's part of the region in a node buffer (`node_len` values a
    /// node, `nx` nodes a row), with the index of its first node, in row order.
    pub fn rows<'a>(&self, buf: &'a mut [f32], nx: usize, node_len: usize) -> impl ParallelIterator<Item = (usize, &'a mut [f32])> + 'a {
        let r = *self;
        buf.par_chunks_mut(nx * node_len)
            .enumerate()
            .filter(move |(j, _)| !r.is_empty() && (r.j0..r.j1).contains(j))
            .map(move |(j, row)| (j * nx + r.i0, &mut row[r.i0 * node_len..r.i1 * node_len]))
    }
}

/// Values per node and field of the packed rates the gathers read
/// (`node_rates`): vx, vy, ax, ay.
pub(crate) const RATES: usize = 4;

/// Where one field's quantities at the `N` × `N` nodes of a stencil from grid
/// index `base` lie in a node-major buffer of `len` values (`nf` fields × `S`
/// quantities per node, `nx` nodes per row): the whole span is bounds-checked
/// once, so the stencil loops index without checks.
#[derive(Clone, Copy)]
struct BoxLayout<const N: usize, const S: usize> {
    /// Buffer index of node (0, 0)'s first quantity.
    start: usize,
    /// Offsets of the next node in a row and of the next row.
    node: usize,
    row: usize,
}

impl<const N: usize, const S: usize> BoxLayout<N, S> {
    #[inline(always)]
    fn new(len: usize, base: [i32; 2], nx: usize, nf: usize, field: usize) -> Self {
        Self::spanning(len, base, nx, nf, field, field)
    }

    /// The span from slot `first_slot` of the first node to slot `last_slot`
    /// of the last, checked once.
    #[inline(always)]
    fn spanning(len: usize, base: [i32; 2], nx: usize, nf: usize, first_slot: usize, last_slot: usize) -> Self {
        let first = base[1] as usize * nx + base[0] as usize;
        let last = first + (N - 1) * nx + (N - 1);
        let (start, end) = ((first * nf + first_slot) * S, (last * nf + last_slot) * S + S);
        assert!(first_slot <= last_slot && last_slot < nf && end <= len, "stencil outside the node buffer");
        BoxLayout {
            start,
            node: nf * S,
            row: nx * nf * S,
        }
    }

    /// Offset from `start` of node (a, b)'s quantities, both < N: b·row + a·node
    /// + S ≤ end − start, inside the span `new` checked.
    #[inline(always)]
    fn offset(&self, a: usize, b: usize) -> usize {
        assert!(a < N && b < N);
        b * self.row + a * self.node
    }

    /// Offset of node (a, b)'s slot `slot` (< the node's slots) in a layout
    /// spanning every slot from 0.
    #[inline(always)]
    fn slot_offset(&self, a: usize, b: usize, slot: usize) -> usize {
        assert!(slot * S < self.node);
        self.offset(a, b) + slot * S
    }
}

/// The quantities of a stencil's nodes, for writing ([`BoxLayout`]).
pub(crate) struct NodeBox<'a, const N: usize, const S: usize> {
    ptr: *mut f32,
    layout: BoxLayout<N, S>,
    _buf: std::marker::PhantomData<&'a mut [f32]>,
}

impl<'a, const N: usize, const S: usize> NodeBox<'a, N, S> {
    #[inline(always)]
    pub fn new(buf: &'a mut [f32], base: [i32; 2], nx: usize, nf: usize, field: usize) -> Self {
        let layout = BoxLayout::new(buf.len(), base, nx, nf, field);
        NodeBox {
            // SAFETY: start ≤ end ≤ len, checked by BoxLayout::new.
            ptr: unsafe { buf.as_mut_ptr().add(layout.start) },
            layout,
            _buf: std::marker::PhantomData,
        }
    }

    /// The quantities of the stencil's node (a, b), both < N.
    #[inline(always)]
    pub fn get_mut(&mut self, a: usize, b: usize) -> &mut [f32; S] {
        // SAFETY: the offset is inside the span checked in `new`, which
        // `self` borrows exclusively.
        unsafe { &mut *(self.ptr.add(self.layout.offset(a, b)) as *mut [f32; S]) }
    }

    /// Every slot of the stencil's nodes (the sparse layout, where a field's
    /// slot differs from node to node).
    #[inline(always)]
    pub fn slots(buf: &'a mut [f32], base: [i32; 2], nx: usize, nf: usize) -> Self {
        let layout = BoxLayout::spanning(buf.len(), base, nx, nf, 0, nf - 1);
        NodeBox {
            // SAFETY: as in `new`.
            ptr: unsafe { buf.as_mut_ptr().add(layout.start) },
            layout,
            _buf: std::marker::PhantomData,
        }
    }

    /// Slot `slot` of node (a, b), of a box made by `slots`.
    #[inline(always)]
    pub fn get_slot_mut(&mut self, a: usize, b: usize, slot: usize) -> &mut [f32; S] {
        // SAFETY: as get_mut; slot_offset keeps inside the node's slots.
        unsafe { &mut *(self.ptr.add(self.layout.slot_offset(a, b, slot)) as *mut [f32; S]) }
    }
}

/// [`NodeBox`] for reading.
pub(crate) struct NodeBoxRef<'a, const N: usize, const S: usize> {
    ptr: *const f32,
    layout: BoxLayout<N, S>,
    _buf: std::marker::PhantomData<&'a [f32]>,
}

impl<'a, const N: usize, const S: usize> NodeBoxRef<'a, N, S> {
    #[inline(always)]
    pub fn new(buf: &'a [f32], base: [i32; 2], nx: usize, nf: usize, field: usize) -> Self {
        let layout = BoxLayout::new(buf.len(), base, nx, nf, field);
        NodeBoxRef {
            // SAFETY: start ≤ end ≤ len, checked by BoxLayout::new.
            ptr: unsafe { buf.as_ptr().add(layout.start) },
            layout,
            _buf: std::marker::PhantomData,
        }
    }

    #[inline(always)]
    pub fn get(&self, a: usize, b: usize) -> &[f32; S] {
        // SAFETY: as NodeBox::get_mut.
        unsafe { &*(self.ptr.add(self.layout.offset(a, b)) as *const [f32; S]) }
    }

    /// As [`NodeBox::slots`], for reading.
    #[inline(always)]
    pub fn slots(buf: &'a [f32], base: [i32; 2], nx: usize, nf: usize) -> Self {
        let layout = BoxLayout::spanning(buf.len(), base, nx, nf, 0, nf - 1);
        NodeBoxRef {
            // SAFETY: as in `new`.
            ptr: unsafe { buf.as_ptr().add(layout.start) },
            layout,
            _buf: std::marker::PhantomData,
        }
    }

    #[inline(always)]
    pub fn get_slot(&self, a: usize, b: usize, slot: usize) -> &[f32; S] {
        // SAFETY: as NodeBox::get_slot_mut.
        unsafe { &*(self.ptr.add(self.layout.slot_offset(a, b, slot)) as *const [f32; S]) }
    }
}

/// Particles a task of `claim_slots` takes in order.
const CLAIM_CHUNK: usize = 4096;

/// A particle's entry in `CpuSolver::particle_slots` for a node that
/// overflowed without its field.
pub(crate) const NO_SLOT: u8 = u8::MAX;

/// A particle's entry in `CpuSolver::particle_stencils` when it is outside
/// the grid.
pub(crate) const OUTSIDE: [u32; 2] = [u32::MAX, 0];

/// A particle's entry in `CpuSolver::particle_stencils`: the first node of
/// its `N` × `N` stencil and its field's slot tag (`group`: its field's
/// group), or [`OUTSIDE`].
#[inline(always)]
pub(crate) fn stencil_record<const N: usize>(frame: &GridFrame, p: &Particle, group: usize) -> [u32; 2] {
    frame
        .stencil_base::<N>(p)
        .map_or(OUTSIDE, |b| [b[1] as u32 * frame.nx as u32 + b[0] as u32, slot_tag(p.field, group)])
}

/// The slot of a particle's field (`tag`) at each node of its `N` × `N`
/// stencil from node `first`, by [b][a] ([`NO_SLOT`] where the node
/// overflowed without it).
#[inline(always)]
pub(crate) fn stencil_slots<const N: usize>(slots: &NodeSlots, first: usize, nx: usize, tag: u32) -> [[u8; N]; N] {
    // Loops, not array::from_fn, which was left out of line here (5.8% of
    // the bodies bench case's time).
    let mut at = [[NO_SLOT; N]; N];
    for (b, row) in at.iter_mut().enumerate() {
        for (a, s) in row.iter_mut().enumerate() {
            if let Some(slot) = slots.slot_of_tag(first + b * nx + a, tag) {
                *s = slot as u8;
            }
        }
    }
    at
}

/// A stencil node's slot and weight from its [`stencil_slots`] entry: the
/// slot and 1.0, or slot 0 and 0.0 where the node has none, so that the
/// stencil loops multiply instead of branching and stay straight-line code.
#[inline(always)]
pub(crate) fn slot_weight(entry: u8) -> (usize, f32) {
    let found = entry != NO_SLOT;
    (if found { entry as usize } else { 0 }, found as u32 as f32)
}

impl CpuSolver {
    pub(crate) fn node_len(&self) -> usize {
        self.model.params.n_slots as usize * self.model.params.node_stride as usize
    }

    /// `claim_slots`: every particle puts its field's tag into the slots of
    /// the nodes its stencil reaches by an atomic-max cascade (model::slot_tag),
    /// which leaves each node's lowest fields in ascending order whatever the
    /// order the particles come in; a field that finds every slot taken by
    /// lower ones marks the node as overflowed, counted once. The stencils
    /// come from `particle_stencils`, which the last gather wrote.
    pub fn claim_slots(&mut self) {
        with_stencil_size!(self.model.config.shape, N => self.claim_slots_n::<N>())
    }

    fn claim_slots_n<const N: usize>(&mut self) {
        self.slots_found = false;
        let params = self.model.params;
        let frame = GridFrame::new(&params);
        let k = params.n_slots as usize;
        let words = NodeSlots::words(k);
        let materials = &self.model.materials;
        // SAFETY: AtomicU32 has u32's layout, and `self.tags` is borrowed
        // exclusively for the pass.
        let tags: &[AtomicU32] = unsafe { &*(self.tags.as_mut_slice() as *mut [u32] as *const [AtomicU32]) };
        let overflowed = AtomicU64::new(0);
        if !self.stencils_recorded {
            let stencils = self.particles.par_iter().zip(self.particle_stencils.par_iter_mut());
            stencils.for_each(|(p, out)| {
                *out = stencil_record::<N>(&frame, p, particle_group(&params, materials, p));
            });
            self.stencils_recorded = true;
        }
        // Neighbouring particles of a body often share a stencil: a particle
        // whose stencil and field are the last one's (in its chunk) has
        // nothing to claim.
        self.particle_stencils.par_chunks(CLAIM_CHUNK).for_each(|stencils| {
            let mut last = OUTSIDE;
            for &st in stencils {
                if st == OUTSIDE || st == last {
                    continue;
                }
                last = st;
                let (first, tag) = (st[0] as usize, st[1]);
                for b in 0..N {
                    for a in 0..N {
                        let row = &tags[(first + b * frame.nx + a) * words..][..words];
                        let mut t = tag;
                        for slot in &row[..k] {
                            // Most particles find their field there already: a
                            // load, not a read-modify-write (a compare-exchange loop).
                            let seen = slot.load(Ordering::Relaxed);
                            if seen == t {
                                t = 0;
                                break;
                            }
                            if seen > t {
                                continue;
                            }
                            let old = slot.fetch_max(t, Ordering::Relaxed);
                            if old == t || old == 0 {
                                t = 0;
                                break;
                            }
                            t = t.min(old);
                        }
                        if t != 0 && row[k].fetch_max(1, Ordering::Relaxed) == 0 {
                            overflowed.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                }
            }
        });
        self.tally.slot_overflow_nodes += overflowed.into_inner();
    }

    /// The sparse layout's `particle_slots`: each particle's slot at each node
    /// of its stencil, found once for P2G and the gathers after it, from the
    /// stencils claim_slots recorded (the particles themselves are not read
    /// again: 2 MB instead of 21 in the bodies bench case). A particle whose
    /// stencil and field are the last one's (in its chunk) copies its slots.
    pub(crate) fn find_slots<const N: usize>(&mut self) {
        let nx = self.model.params.nodes_x as usize;
        let slots = NodeSlots::new(&self.model.params, &self.tags);
        self.particle_slots
            .par_chunks_mut(CLAIM_CHUNK * N * N)
            .zip(self.particle_stencils.par_chunks(CLAIM_CHUNK))
            .for_each(|(found, stencils)| {
                let mut last = (OUTSIDE, [[NO_SLOT; N]; N]);
                for (&st, out) in stencils.iter().zip(found.chunks_exact_mut(N * N)) {
                    if st == OUTSIDE {
                        continue;
                    }
                    if last.0 != st {
                        last = (st, stencil_slots::<N>(&slots, st[0] as usize, nx, st[1]));
                    }
                    out.copy_from_slice(last.1.as_flattened());
                }
            });
        self.slots_found = true;
    }

    /// The velocity and acceleration (p/m, f/m) of every node and field of the
    /// active region, packed as [`RATES`] values per node and field (node-major,
    /// as the node buffer) into scratch copy 0, which no scatter uses (the first
    /// thread scatters into the grid itself) and whose other words nothing
    /// reads: a gather reads only nodes its particle's own P2G touched at the
    /// same position, all inside the active region. Nodes at or below the mass
    /// floor are at rest. The gathers read these 16 bytes instead of a node's whole
    /// record and a division at each of their N² nodes; the arithmetic is the
    /// GPU's (inv_m = 1/m, p·inv_m), done once per node.
    pub(crate) fn node_rates(&mut self) {
        let (nx, len) = (self.model.params.nodes_x as usize, self.node_len());
        let stride = self.model.params.node_stride as usize;
        let nf = self.model.params.n_slots as usize;
        let floor = self.model.params.mass_floor;
        let active = self.active;
        let nodes = &self.nodes;
        active.rows(&mut self.scratch[0], nx, nf * RATES).for_each(|(first, row)| {
            let src = &nodes[first * len..first * len + (row.len() / RATES) * stride];
            for (q, r) in src.chunks_exact(stride).zip(row.chunks_exact_mut(RATES)) {
                let m = q[node::MASS];
                let inv_m = if m > floor { 1.0 / m } else { 0.0 };
                for k in 0..RATES {
                    r[k] = q[node::PX + k] * inv_m;
                }
            }
        });
    }

    pub fn reset_grid(&mut self) {
        let (nx, len) = (self.model.params.nodes_x as usize, self.node_len());
        self.active.rows(&mut self.nodes, nx, len).for_each(|(_, row)| row.fill(0.0));
        if !self.tags.is_empty() {
            let words = NodeSlots::words(self.model.params.n_slots as usize);
            let a = self.active;
            if !a.is_empty() {
                for j in a.j0..a.j1 {
                    self.tags[(j * nx + a.i0) * words..(j * nx + a.i1) * words].fill(0);
                }
            }
        }
        self.active = Region::EMPTY;
        self.cells.fill(0.0);
    }

    pub fn update_momenta(&mut self) {
        let stride = self.model.params.node_stride as usize;
        let dt = self.step_params.dt;
        let g = [self.step_params.gravity_x, self.step_params.gravity_y];
        let fv = self.step_params.field_velocity;
        let nf = self.model.params.n_slots as usize;
        let nx = self.model.params.nodes_x as usize;
        let slots = NodeSlots::new(&self.model.params, &self.tags);
        self.active
            .rows(&mut self.nodes, nx, stride * nf)
            .flat_map_iter(|(first, row)| row.chunks_mut(stride * nf).enumerate().map(move |(k, n)| (first + k, n)))
            .for_each(|(n, fields)| {
                for (s, q) in fields.chunks_mut(stride).enumerate() {
                    let m = q[node::MASS];
                    if m == 0.0 {
                        continue;
                    }
                    let group = slots.group(n, s).unwrap_or(0);
                    if fv[group][2] != 0.0 {
                        // Rigid fields move as prescribed; their "mass" is volume.
                        q[node::PX] = m * fv[group][0];
                        q[node::PY] = m * fv[group][1];
                        q[node::FX] = 0.0;
                        q[node::FY] = 0.0;
                        continue;
                    }
                    q[node::FX] += m * g[0];
                    q[node::FY] += m * g[1];
                    q[node::PX] += q[node::FX] * dt;
                    q[node::PY] += q[node::FY] * dt;
                }
            });
    }

    pub fn grid_bc(&mut self) {
        let params = self.model.params;
        let stride = params.node_stride as usize;
        let nf = params.n_slots as usize;
        let dt = self.step_params.dt;
        let fv = self.step_params.field_velocity;
        let nx = params.nodes_x as usize;
        let active = self.active;
        let slots = NodeSlots::new(&params, &self.tags);
        active.rows(&mut self.nodes, nx, stride * nf).for_each(|(first, row)| {
            for (k, fields) in row.chunks_mut(stride * nf).enumerate() {
                let (hx, hy) = bc_mask(&params, first + k);
                if !(hx || hy) {
                    continue;
                }
                for (s, q) in fields.chunks_mut(stride).enumerate() {
                    // An empty slot holds zeros, which the update leaves so.
                    if slots.group(first + k, s).is_some_and(|g| fv[g][2] != 0.0) {
                        continue;
                    }
                    // Zero the held momentum and give the force that change, so the
                    // FLIP update sees the same acceleration the grid did.
                    if hx {
                        q[node::FX] -= q[node::PX] / dt;
                        q[node::PX] = 0.0;
                    }
                    if hy {
                        q[node::FY] -= q[node::PY] / dt;
                        q[node::PY] = 0.0;
                    }
                }
            }
        });
    }
}

//! Shape functions and their gradients at a particle (linear and uGIMP), the
//! same arithmetic as `stencil` in shaders/common.wgsl.

use crate::model::{Params, Particle};
use glam::Vec4;

/// The nodes a particle touches, `N` × `N` from grid index `base` (ghost layer
/// included, so index 0 is the node left of the origin), with 1D weights and
/// their derivatives per direction. `N` is the shape function: 2 linear, 3 uGIMP
/// (see [`GridFrame::stencil`]); a constant so that the hot loops unroll.
#[derive(Debug, Clone, Copy)]
pub struct StencilN<const N: usize> {
    pub base: [i32; 2],
    pub w: [[f32; N]; 2],
    pub dw: [[f32; N]; 2],
}

impl<const N: usize> StencilN<N> {
    /// Like `for_each`, also passing the node's grid indices (i, j), ghost
    /// layer at −1, so callers need no division to find a node's position.
    #[inline(always)]
    pub fn for_each_ij(&self, params: &Params, mut f: impl FnMut(usize, i64, i64, f32, f32, f32)) {
        let nx = params.nodes_x as usize;
        for b in 0..N {
            let jj = self.base[1] as usize + b;
            let row = jj * nx;
            for a in 0..N {
                let ii = self.base[0] as usize + a;
                let s = self.w[0][a] * self.w[1][b];
                f(
                    row + ii,
                    ii as i64 - 1,
                    jj as i64 - 1,
                    s,
                    self.dw[0][a] * self.w[1][b],
                    self.w[0][a] * self.dw[1][b],
                );
            }
        }
    }

    /// Linear node index and (S, ∂S/∂x, ∂S/∂y) for each touched node.
    #[inline(always)]
    pub fn for_each(&self, params: &Params, mut f: impl FnMut(usize, f32, f32, f32)) {
        let nx = params.nodes_x as usize;
        for b in 0..N {
            let row = (self.base[1] as usize + b) * nx;
            for a in 0..N {
                let node = row + self.base[0] as usize + a;
                let s = self.w[0][a] * self.w[1][b];
                f(node, s, self.dw[0][a] * self.w[1][b], self.w[0][a] * self.dw[1][b]);
            }
        }
    }
}

/// Run `$body` with the const `$n` set to the stencil size of `$shape`
/// (2 linear, 3 uGIMP): how a stage picks its unrolled loops once per pass.
macro_rules! with_stencil_size {
    ($shape:expr, $n:ident => $body:expr) => {
        match $shape {
            $crate::scene::ShapeFunction::Linear => {
                const $n: usize = $crate::scene::ShapeFunction::Linear.stencil_width();
                $body
            }
            $crate::scene::ShapeFunction::Ugimp => {
                const $n: usize = $crate::scene::ShapeFunction::Ugimp.stencil_width();
                $body
            }
        }
    };
}
pub(crate) use with_stencil_size;

/// floor for the range stencils use (x ≥ −1): a cast and a fix-up instead of
/// libm's `floorf` call on CPUs without SSE4.1 rounding.
#[inline(always)]
fn floor(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// What every stencil of a pass shares, worked out once per pass.
#[derive(Debug, Clone, Copy)]
pub struct GridFrame {
    pub origin: [f32; 2],
    pub h: [f32; 2],
    pub inv_h: [f32; 2],
    /// Cells per direction, as f32 for the range check.
    pub cells: [f32; 2],
    /// Nodes per row (ghost layer included).
    pub nx: usize,
}

impl GridFrame {
    pub fn new(params: &Params) -> GridFrame {
        GridFrame {
            origin: [params.origin_x, params.origin_y],
            h: [params.cell_x, params.cell_y],
            inv_h: [1.0 / params.cell_x, 1.0 / params.cell_y],
            cells: [params.cells_x as f32, params.cells_y as f32],
            nx: params.nodes_x as usize,
        }
    }

    /// Grid indices (ghost layer included) of the lower-left node of the cell
    /// holding `p`; valid wherever `stencil` is (the cell's four nodes are in
    /// every stencil of the particle).
    #[inline(always)]
    pub fn cell(&self, p: &Particle) -> [usize; 2] {
        let x = p.position();
        [
            (floor((x[0] - self.origin[0]) * self.inv_h[0]) + 1.0) as usize,
            (floor((x[1] - self.origin[1]) * self.inv_h[1]) + 1.0) as usize,
        ]
    }

    /// The particle's position in cells from the origin; `None` outside the
    /// region the ghost layer covers.
    #[inline(always)]
    fn cells_from_origin(&self, p: &Particle) -> Option<[f32; 2]> {
        let x = p.position();
        let xi = [(x[0] - self.origin[0]) * self.inv_h[0], (x[1] - self.origin[1]) * self.inv_h[1]];
        (xi[0] >= -0.5 && xi[0] < self.cells[0] + 0.5 && xi[1] >= -0.5 && xi[1] < self.cells[1] + 0.5).then_some(xi)
    }

    /// [`stencil`](Self::stencil)'s `base` alone, without the weights.
    #[inline(always)]
    pub fn stencil_base<const N: usize>(&self, p: &Particle) -> Option<[i32; 2]> {
        let xi = self.cells_from_origin(p)?;
        // +1: node index 0 is the ghost node left of the origin; uGIMP's
        // first node is the one below the nearest, as in ugimp_weights.
        Some(xi.map(|x| if N == 2 { floor(x) as i32 + 1 } else { (floor(x + 0.5) - 1.0) as i32 + 1 }))
    }

    /// The stencil of the shape `N` names (2 linear, 3 uGIMP) at a particle;
    /// `None` when the particle is outside the region the ghost layer covers.
    #[inline(always)]
    pub fn stencil<const N: usize>(&self, p: &Particle) -> Option<StencilN<N>> {
        let xi = self.cells_from_origin(p)?;
        let mut st = StencilN::<N> {
            base: [0; 2],
            w: [[0.0; N]; 2],
            dw: [[0.0; N]; 2],
        };
        if N == 2 {
            for (k, &xk) in xi.iter().enumerate() {
                let i = floor(xk);
                let fr = xk - i;
                // +1: node index 0 is the ghost node left of the origin.
                st.base[k] = i as i32 + 1;
                st.w[k][0] = 1.0 - fr;
                st.w[k][1] = fr;
                st.dw[k][0] = -self.inv_h[k];
                st.dw[k][1] = self.inv_h[k];
            }
        } else {
            let (base, w, dw) = ugimp_weights(xi, p.half, self.inv_h);
            st.base = base;
            for k in 0..2 {
                for a in 0..N {
                    st.w[k][a] = w[k][a];
                    st.dw[k][a] = dw[k][a];
                }
            }
        }
        Some(st)
    }
}

/// The uGIMP stencil of a particle at `xi` cells from the origin with domain
/// half-widths `half` (m): grid index of the first node (ghost layer included)
/// and the weights and derivatives of the three nodes per direction. Both
/// directions at once, in four lanes: (x, y) of the left/lower neighbour and of
/// the right/upper one, and (x, y) of the nearest node twice.
#[inline(always)]
fn ugimp_weights(xi: [f32; 2], half: [f32; 2], inv_h: [f32; 2]) -> ([i32; 2], [[f32; 3]; 2], [[f32; 3]; 2]) {
    let xi4 = Vec4::new(xi[0], xi[1], xi[0], xi[1]);
    let inv_h4 = Vec4::new(inv_h[0], inv_h[1], inv_h[0], inv_h[1]);
    // The nearest node is i + 1; the particle is within half a cell of it.
    let i = (xi4 + 0.5).floor() - 1.0;
    let lam = Vec4::new(half[0], half[1], half[0], half[1]) * inv_h4;
    let inv_lam = Vec4::ONE / lam;
    let r = xi4 - (i + 1.0);
    let (ws, ds) = ugimp_side(r + Vec4::new(1.0, 1.0, -1.0, -1.0), lam, inv_lam);
    let (wc, dc) = ugimp_centre(r, lam, inv_lam);
    let (ds, dc) = (ds * inv_h4, dc * inv_h4);
    (
        // +1: node index 0 is the ghost node left of the origin.
        [i.x as i32 + 1, i.y as i32 + 1],
        [[ws.x, wc.x, ws.z], [ws.y, wc.y, ws.w]],
        [[ds.x, dc.x, ds.z], [ds.y, dc.y, ds.w]],
    )
}

/// |ξ| ≤ 1/2, per lane: inside the particle's domain (quadratic) or past it
/// (linear). Both pieces are computed and one is selected: no branch.
#[inline(always)]
fn ugimp_centre(xi: Vec4, lam: Vec4, inv_lam: Vec4) -> (Vec4, Vec4) {
    let t = xi.abs();
    // The sign matters only off the quadratic piece, where ξ ≠ 0.
    let sg = Vec4::ONE.copysign(xi);
    let inner = (Vec4::ONE - (xi * xi + lam * lam) * (inv_lam * 0.5), -xi * inv_lam);
    let mid = (Vec4::ONE - t, -sg);
    let quad = t.cmplt(lam);
    (Vec4::select(quad, inner.0, mid.0), Vec4::select(quad, inner.1, mid.1))
}

/// 1/2 ≤ |ξ| ≤ 3/2, per lane: linear, the domain's overlap of the node's edge
/// (quadratic), or beyond the node's reach (zero).
#[inline(always)]
fn ugimp_side(xi: Vec4, lam: Vec4, inv_lam: Vec4) -> (Vec4, Vec4) {
    let t = xi.abs();
    let sg = Vec4::ONE.copysign(xi);
    let d = (Vec4::ONE + lam - t).max(Vec4::ZERO);
    let mid = (Vec4::ONE - t, -sg);
    let outer = (d * d * (inv_lam * 0.25), -sg * d * (inv_lam * 0.5));
    let lin = t.cmple(Vec4::ONE - lam);
    (Vec4::select(lin, mid.0, outer.0), Vec4::select(lin, mid.1, outer.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `stencil_base` (what claim_slots and the gathers record) is the base
    /// `stencil` finds, for both shapes, at positions across the grid and its
    /// ghost layer, on and around cell and half-cell lines.
    #[test]
    fn stencil_base_is_the_stencils_base() {
        let frame = GridFrame {
            origin: [-0.013, 0.02],
            h: [0.003, 0.0025],
            inv_h: [1.0 / 0.003, 1.0 / 0.0025],
            cells: [40.0, 50.0],
            nx: 43,
        };
        let mut checked = 0;
        for k in -40..1700 {
            for (dx, dy) in [(0.0, 0.0), (1e-6, -1e-6), (0.5, 0.25)] {
                let xi = [k as f32 * 0.025 + dx, 50.0 - k as f32 * 0.031 + dy];
                let p = Particle {
                    x0: [frame.origin[0] + xi[0] * frame.h[0], frame.origin[1] + xi[1] * frame.h[1]],
                    half: [0.00075, 0.000625],
                    ..Default::default()
                };
                assert_eq!(frame.stencil::<2>(&p).map(|s| s.base), frame.stencil_base::<2>(&p), "linear at {xi:?}");
                assert_eq!(frame.stencil::<3>(&p).map(|s| s.base), frame.stencil_base::<3>(&p), "uGIMP at {xi:?}");
                checked += frame.stencil_base::<3>(&p).is_some() as u32;
            }
        }
        assert!(checked > 3000, "{checked} positions inside the grid");
    }

    /// The weights the stencils use (`ugimp_weights`, both axes at once) sum
    /// to one and their derivatives to zero, wherever the particle is and
    /// whatever its size.
    #[test]
    fn ugimp_partition_of_unity_and_zero_gradient_sum() {
        let h = 0.1f32;
        for ppc in 1..=4 {
            let lp = h / (2.0 * ppc as f32);
            for k in 0..200 {
                let x = 0.05 + k as f32 * 0.00173;
                let xi = x / h;
                // The y axis sees the same particle shifted by a third of a cell.
                let (_, w, dw) = ugimp_weights([xi, xi + 0.33], [lp, lp], [1.0 / h, 1.0 / h]);
                for axis in 0..2 {
                    let s: f32 = w[axis].iter().sum();
                    let ds: f32 = dw[axis].iter().sum();
                    assert!((s - 1.0).abs() < 1e-5, "sum {s} at x={x} ppc={ppc} axis {axis}");
                    assert!(ds.abs() < 1e-3, "grad sum {ds} at x={x} ppc={ppc} axis {axis}");
                }
            }
        }
    }
}

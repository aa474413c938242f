//! The rigid bodies' exact surfaces as both paths read them (evaluated by
//! physics::geometry and shaders/geometry.wgsl).

use crate::scene::{polygon_area, Shape};
use bytemuck::{Pod, Zeroable};

/// Most rigid bodies whose exact surfaces the kernels' table holds.
pub const MAX_RIGID_SURFACES: usize = 64;

/// `RigidSurface::kind`, in WGSL too (gpu::prelude).
pub const SURFACE_POLYGON: u32 = 0;
pub const SURFACE_DISK: u32 = 1;
pub const SURFACE_ELLIPSE: u32 = 2;

/// One rigid body's shape at time 0. Mirrors `struct RigidSurface` in
/// shaders/geometry.wgsl. Polygons (rects included) keep their vertices
/// counter-clockwise in `RigidGeometry::vertices[first..first + count]`,
/// relative to `center`, so that f32 keeps the resolution of the offsets.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct RigidSurface {
    pub kind: u32,
    pub field: u32,
    pub first: u32,
    pub count: u32,
    pub center: [f32; 2],
    /// Disk: (r, r); ellipse: semi-axes along its own axes.
    pub radii: [f32; 2],
    /// (cos, sin) of an ellipse's angle.
    pub rot: [f32; 2],
    pub _pad: [f32; 2],
}

/// Every rigid body's surface, in body order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RigidGeometry {
    pub surfaces: Vec<RigidSurface>,
    pub vertices: Vec<[f32; 2]>,
}

impl RigidGeometry {
    /// Add a body of rigid field `field`.
    pub fn push(&mut self, shape: &Shape, field: u32) {
        let f = |v: f64| v as f32;
        let mut s = RigidSurface {
            field,
            rot: [1.0, 0.0],
            ..Default::default()
        };
        let polygon = |s: &mut RigidSurface, verts: &mut Vec<[f32; 2]>, pts: Vec<[f64; 2]>| {
            // Drop repeated vertices (a closing vertex equal to the first): a
            // zero-length edge has no direction.
            let n = pts.len();
            let mut pts: Vec<[f64; 2]> = (0..n).filter(|&i| pts[i] != pts[(i + 1) % n]).map(|i| pts[i]).collect();
            if polygon_area(&pts) < 0.0 {
                pts.reverse();
            }
            let (lo, hi) = shape.bounds();
            let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
            s.kind = SURFACE_POLYGON;
            s.center = [f(c[0]), f(c[1])];
            s.first = verts.len() as u32;
            s.count = pts.len() as u32;
            verts.extend(pts.iter().map(|p| [f(p[0] - c[0]), f(p[1] - c[1])]));
        };
        match shape {
            Shape::Rect { center, half, angle } => {
                let (sn, cs) = angle.sin_cos();
                let corner = |x: f64, y: f64| [center[0] + cs * x - sn * y, center[1] + sn * x + cs * y];
                let (hx, hy) = (half[0], half[1]);
                let pts = vec![corner(-hx, -hy), corner(hx, -hy), corner(hx, hy), corner(-hx, hy)];
                polygon(&mut s, &mut self.vertices, pts);
            }
            Shape::Polygon(v) => polygon(&mut s, &mut self.vertices, v.clone()),
            Shape::Disk { center, radius } => {
                s.kind = SURFACE_DISK;
                s.center = [f(center[0]), f(center[1])];
                s.radii = [f(*radius); 2];
            }
            Shape::Ellipse { center, radii, angle } => {
                s.kind = SURFACE_ELLIPSE;
                s.center = [f(center[0]), f(center[1])];
                s.radii = [f(radii[0]), f(radii[1])];
                s.rot = [f(angle.cos()), f(angle.sin())];
            }
        }
        self.surfaces.push(s);
    }
}

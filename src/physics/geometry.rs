//! Exact rigid surfaces. A rigid body's shape as the scene draws it
//! (`model::RigidGeometry`), moved by
//! its material's prescribed displacement, gives the true outward normal and
//! signed distance at any point: contact against a rigid partner takes its
//! normal (and, with the position check, its gap) from here instead of from
//! the rigid particles' staircase (docs/physics.md §2). shaders/geometry.wgsl
//! has the same functions under the same names, on the same f32 data.

use crate::model::{RigidSurface, SURFACE_DISK, SURFACE_ELLIPSE};

/// The rigid field's surface nearest a point: signed distance (negative
/// inside) and outward unit normal there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    pub distance: f32,
    pub normal: [f32; 2],
}

#[inline(always)]
fn dot(a: [f32; 2], b: [f32; 2]) -> f32 {
    a[0] * b[0] + a[1] * b[1]
}

/// Signed distance from p (relative to the polygon's centre) to a
/// counter-clockwise polygon, and the outward normal: the nearest edge's
/// where the nearest point is inside that edge, else the direction from the
/// nearest vertex (the distance's gradient).
pub fn polygon_surface(verts: &[[f32; 2]], p: [f32; 2]) -> SurfacePoint {
    let n = verts.len();
    let (mut best, mut inside) = (f32::INFINITY, false);
    let (mut edge, mut diff, mut at_vertex) = ([1.0f32, 0.0], [0.0f32, 0.0], false);
    for i in 0..n {
        let (a, b) = (verts[i], verts[(i + 1) % n]);
        let e = [b[0] - a[0], b[1] - a[1]];
        let w = [p[0] - a[0], p[1] - a[1]];
        let t = (dot(w, e) / dot(e, e)).clamp(0.0, 1.0);
        let q = [w[0] - e[0] * t, w[1] - e[1] * t];
        let d2 = dot(q, q);
        if d2 < best {
            best = d2;
            edge = e;
            diff = q;
            at_vertex = t <= 0.0 || t >= 1.0;
        }
        // Even–odd crossing, as scene::Shape::contains.
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    let d = best.sqrt();
    let sign = if inside { -1.0 } else { 1.0 };
    let el = dot(edge, edge).sqrt();
    let normal = if at_vertex && d > 0.0 {
        [sign * diff[0] / d, sign * diff[1] / d]
    } else {
        [edge[1] / el, -edge[0] / el]
    };
    SurfacePoint { distance: sign * d, normal }
}

/// Disk of radius r about the origin.
pub fn disk_surface(r: f32, p: [f32; 2]) -> SurfacePoint {
    let l = dot(p, p).sqrt();
    SurfacePoint {
        distance: l - r,
        normal: [p[0] / l, p[1] / l],
    }
}

/// Ellipse of semi-axes (a, b) about the origin, turned by rot = (cos, sin):
/// the nearest point by three fixed-point iterations on the quarter ellipse
/// (C. Chatfield's trig-free method, converged to f32 for axis ratios within
/// 1:100), the normal of the ellipse there.
pub fn ellipse_surface(radii: [f32; 2], rot: [f32; 2], p: [f32; 2]) -> SurfacePoint {
    let (a, b) = (radii[0], radii[1]);
    let l = [rot[0] * p[0] + rot[1] * p[1], -rot[1] * p[0] + rot[0] * p[1]];
    let (px, py) = (l[0].abs(), l[1].abs());
    let (mut tx, mut ty) = (std::f32::consts::FRAC_1_SQRT_2, std::f32::consts::FRAC_1_SQRT_2);
    for _ in 0..3 {
        let (x, y) = (a * tx, b * ty);
        let ex = (a * a - b * b) * tx * tx * tx / a;
        let ey = (b * b - a * a) * ty * ty * ty / b;
        let (rx, ry) = (x - ex, y - ey);
        let (qx, qy) = (px - ex, py - ey);
        let r = (rx * rx + ry * ry).sqrt();
        let q = (qx * qx + qy * qy).sqrt();
        tx = ((qx * r / q + ex) / a).clamp(0.0, 1.0);
        ty = ((qy * r / q + ey) / b).clamp(0.0, 1.0);
        let t = (tx * tx + ty * ty).sqrt();
        tx /= t;
        ty /= t;
    }
    let c = [(a * tx).copysign(l[0]), (b * ty).copysign(l[1])];
    let d = [l[0] - c[0], l[1] - c[1]];
    let inside = (l[0] / a) * (l[0] / a) + (l[1] / b) * (l[1] / b) < 1.0;
    let dist = if inside { -dot(d, d).sqrt() } else { dot(d, d).sqrt() };
    let g = [c[0] / (a * a), c[1] / (b * b)];
    let gl = dot(g, g).sqrt();
    let nl = [g[0] / gl, g[1] / gl];
    SurfacePoint {
        distance: dist,
        normal: [rot[0] * nl[0] - rot[1] * nl[1], rot[1] * nl[0] + rot[0] * nl[1]],
    }
}

/// The surface of rigid field `field`, moved by `shift` (its displacement
/// since time 0), nearest point x: of its bodies, the one with the least
/// signed distance (their union). `None` when the field has no surface here
/// or the normal is not finite (x at a disk's centre, say).
pub fn rigid_surface(surfaces: &[RigidSurface], vertices: &[[f32; 2]], field: u32, shift: [f32; 2], x: [f32; 2]) -> Option<SurfacePoint> {
    let mut best: Option<SurfacePoint> = None;
    for s in surfaces.iter().filter(|s| s.field == field) {
        let p = [x[0] - shift[0] - s.center[0], x[1] - shift[1] - s.center[1]];
        let sp = match s.kind {
            SURFACE_DISK => disk_surface(s.radii[0], p),
            SURFACE_ELLIPSE => ellipse_surface(s.radii, s.rot, p),
            _ => polygon_surface(&vertices[s.first as usize..(s.first + s.count) as usize], p),
        };
        if best.is_none_or(|b| sp.distance < b.distance) {
            best = Some(sp);
        }
    }
    best.filter(|b| b.distance.is_finite() && b.normal[0].is_finite() && b.normal[1].is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RigidGeometry;
    use crate::scene::Shape;

    fn geometry(shape: Shape) -> RigidGeometry {
        let mut g = RigidGeometry::default();
        g.push(&shape, 0);
        g
    }

    fn at(g: &RigidGeometry, x: [f32; 2]) -> SurfacePoint {
        rigid_surface(&g.surfaces, &g.vertices, 0, [0.0; 2], x).unwrap()
    }

    #[test]
    fn rotated_rect_distance_and_normal() {
        let a = 25f64.to_radians();
        let g = geometry(Shape::Rect {
            center: [0.04, 0.025],
            half: [0.035, 0.002],
            angle: a,
        });
        let (s, c) = (a.sin() as f32, a.cos() as f32);
        // 1 mm above the top face's middle, and 0.5 mm below it (inside).
        for off in [0.001f32, -0.0005] {
            let top = [0.04 - s * (0.002 + off), 0.025 + c * (0.002 + off)];
            let sp = at(&g, top);
            assert!((sp.distance - off).abs() < 2e-7, "{sp:?}");
            assert!((sp.normal[0] + s).abs() < 1e-5 && (sp.normal[1] - c).abs() < 1e-5, "{sp:?}");
        }
        // Beyond a corner: the normal points from the corner.
        let corner = [0.04 + c * 0.035 - s * 0.002, 0.025 + s * 0.035 + c * 0.002];
        let sp = at(&g, [corner[0] + 0.001, corner[1] + 0.001]);
        assert!((sp.distance - 0.001 * 2f32.sqrt()).abs() < 2e-7);
        assert!((sp.normal[0] - sp.normal[1]).abs() < 1e-4);
    }

    #[test]
    fn clockwise_polygon_is_turned() {
        let g = geometry(Shape::Polygon(vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]));
        assert_eq!(g.surfaces[0].count, 4);
        let sp = at(&g, [0.5, 1.25]);
        assert!((sp.distance - 0.25).abs() < 1e-6 && (sp.normal[1] - 1.0).abs() < 1e-6);
        let sp = at(&g, [0.5, 0.9]);
        assert!((sp.distance + 0.1).abs() < 1e-6 && (sp.normal[1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn disk_and_ellipse() {
        let g = geometry(Shape::Disk {
            center: [1.0, 2.0],
            radius: 0.5,
        });
        let sp = at(&g, [1.0, 2.75]);
        assert!((sp.distance - 0.25).abs() < 1e-6 && (sp.normal[1] - 1.0).abs() < 1e-6);
        // An ellipse equal to that disk, and a flat one turned by 90°.
        let e = geometry(Shape::Ellipse {
            center: [1.0, 2.0],
            radii: [0.5, 0.5],
            angle: 0.3,
        });
        let sp = at(&e, [1.0, 2.75]);
        assert!((sp.distance - 0.25).abs() < 1e-6 && (sp.normal[1] - 1.0).abs() < 1e-5, "{sp:?}");
        let e = geometry(Shape::Ellipse {
            center: [0.0, 0.0],
            radii: [2.0, 0.5],
            angle: std::f64::consts::FRAC_PI_2,
        });
        // Along its long axis (now y) and off it: distance to the nearest point,
        // checked against a brute-force search over the rim.
        for x in [[0.0f32, 2.5], [0.3, 1.0], [-1.0, -0.5], [0.1, 0.2]] {
            let sp = at(&e, x);
            let brute = (0..200_000)
                .map(|k| {
                    let t = k as f64 / 200_000.0 * std::f64::consts::TAU;
                    let (px, py) = (-0.5 * t.sin(), 2.0 * t.cos());
                    ((x[0] as f64 - px).powi(2) + (x[1] as f64 - py).powi(2)).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            assert!((sp.distance.abs() as f64 - brute).abs() < 2e-5, "{x:?}: {sp:?} vs {brute}");
        }
    }

    #[test]
    fn union_takes_the_nearest_body_and_the_shift_moves_it() {
        let mut g = RigidGeometry::default();
        g.push(
            &Shape::Disk {
                center: [0.0, 0.0],
                radius: 1.0,
            },
            1,
        );
        g.push(
            &Shape::Disk {
                center: [3.0, 0.0],
                radius: 1.0,
            },
            1,
        );
        let sp = rigid_surface(&g.surfaces, &g.vertices, 1, [0.0; 2], [2.5, 0.0]).unwrap();
        assert!((sp.distance + 0.5).abs() < 1e-6 && (sp.normal[0] + 1.0).abs() < 1e-6);
        let sp = rigid_surface(&g.surfaces, &g.vertices, 1, [0.0, 1.0], [0.0, 2.5]).unwrap();
        assert!((sp.distance - 0.5).abs() < 1e-6);
        assert!(rigid_surface(&g.surfaces, &g.vertices, 0, [0.0; 2], [0.0, 0.0]).is_none());
    }
}

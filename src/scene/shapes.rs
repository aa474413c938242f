//! Body shapes: inside tests and bounds, all in the scene's coordinates.

use super::raw::RawShape;

#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Centre, half extents, angle (radians) about the centre.
    Rect {
        center: [f64; 2],
        half: [f64; 2],
        angle: f64,
    },
    Disk {
        center: [f64; 2],
        radius: f64,
    },
    Ellipse {
        center: [f64; 2],
        radii: [f64; 2],
        angle: f64,
    },
    /// Vertices in order (either winding).
    Polygon(Vec<[f64; 2]>),
}

type ShapeErr = (&'static str, String, String);

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Most vertices a polygon may have (the simplicity check compares every pair of edges).
pub const MAX_POLYGON_VERTICES: usize = 10_000;

fn bad_point(key: &'static str, v: [f64; 2]) -> ShapeErr {
    let name = key.rsplit('.').next().unwrap_or(key);
    (
        key,
        format!("must be finite numbers, got {v:?}"),
        format!("give {name} = [x, y] as two finite numbers"),
    )
}

fn bad_angle(key: &'static str, a: f64) -> ShapeErr {
    (
        key,
        format!("must be a finite angle in degrees, got {a}"),
        "give the rotation in degrees, e.g. angle = 30, or remove it".into(),
    )
}

impl Shape {
    pub(super) fn from_raw(raw: RawShape) -> Result<Shape, ShapeErr> {
        match raw {
            RawShape::Rect { min, max, angle } => {
                let fix = "give rect = { min = [x0, y0], max = [x1, y1] } with x1 > x0 and y1 > y0";
                if !finite(&min) {
                    return Err(bad_point("rect.min", min));
                }
                if !finite(&max) {
                    return Err(bad_point("rect.max", max));
                }
                if max[0] <= min[0] || max[1] <= min[1] {
                    return Err((
                        "rect",
                        format!("needs min < max in both directions, got min = {min:?}, max = {max:?}"),
                        fix.into(),
                    ));
                }
                let angle = angle.unwrap_or(0.0);
                if !angle.is_finite() {
                    return Err(bad_angle("rect.angle", angle));
                }
                let center = [(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0];
                let half = [(max[0] - min[0]) / 2.0, (max[1] - min[1]) / 2.0];
                Ok(Shape::Rect {
                    center,
                    half,
                    angle: angle.to_radians(),
                })
            }
            RawShape::Disk { center, radius } => {
                let fix = "give disk = { center = [x, y], radius = r } with r > 0";
                if !finite(&center) {
                    return Err(bad_point("disk.center", center));
                }
                if !(radius.is_finite() && radius > 0.0) {
                    return Err(("disk.radius", format!("must be positive, got {radius}"), fix.into()));
                }
                Ok(Shape::Disk { center, radius })
            }
            RawShape::Ellipse { center, radii, angle } => {
                let fix = "give ellipse = { center = [x, y], radii = [a, b], angle = deg } with a, b > 0";
                if !finite(&center) {
                    return Err(bad_point("ellipse.center", center));
                }
                if !finite(&radii) || radii[0] <= 0.0 || radii[1] <= 0.0 {
                    return Err(("ellipse.radii", format!("must be positive, got {radii:?}"), fix.into()));
                }
                let angle = angle.unwrap_or(0.0);
                if !angle.is_finite() {
                    return Err(bad_angle("ellipse.angle", angle));
                }
                Ok(Shape::Ellipse {
                    center,
                    radii,
                    angle: angle.to_radians(),
                })
            }
            RawShape::Polygon(v) => {
                let fix = "give polygon = [[x, y], [x, y], [x, y], ...]";
                if v.len() < 3 {
                    return Err(("polygon", format!("needs at least 3 vertices, got {}", v.len()), fix.into()));
                }
                if v.len() > MAX_POLYGON_VERTICES {
                    return Err((
                        "polygon",
                        format!("has {} vertices, more than the {MAX_POLYGON_VERTICES} mmpm checks", v.len()),
                        "simplify the outline, or split the body into several polygons".into(),
                    ));
                }
                if let Some(k) = v.iter().position(|p| !finite(p)) {
                    return Err((
                        "polygon",
                        format!("vertex {k} is {:?}: vertices must be finite numbers", v[k]),
                        "give every vertex as two finite numbers [x, y]".into(),
                    ));
                }
                let area = polygon_area(&v);
                if area.abs() <= 0.0 {
                    return Err((
                        "polygon",
                        "has zero area".into(),
                        "give the vertices of a non-degenerate polygon in order".into(),
                    ));
                }
                if let Some((i, j)) = first_crossing(&v) {
                    let n = v.len();
                    return Err((
                        "polygon",
                        format!(
                            "is self-intersecting: edge {i} ({:?} → {:?}) meets edge {j} ({:?} → {:?})",
                            v[i],
                            v[(i + 1) % n],
                            v[j],
                            v[(j + 1) % n]
                        ),
                        "give the vertices in order around the outline (a simple polygon), or split the body into several polygons".into(),
                    ));
                }
                Ok(Shape::Polygon(v))
            }
        }
    }

    /// The area the body covers.
    pub fn area(&self) -> f64 {
        match self {
            Shape::Rect { half, .. } => 4.0 * half[0] * half[1],
            Shape::Disk { radius, .. } => std::f64::consts::PI * radius * radius,
            Shape::Ellipse { radii, .. } => std::f64::consts::PI * radii[0] * radii[1],
            Shape::Polygon(v) => polygon_area(v).abs(),
        }
    }

    pub fn contains(&self, p: [f64; 2]) -> bool {
        match self {
            Shape::Rect { center, half, angle } => {
                let l = to_local(p, *center, *angle);
                l[0].abs() <= half[0] && l[1].abs() <= half[1]
            }
            Shape::Disk { center, radius } => {
                let d = [p[0] - center[0], p[1] - center[1]];
                d[0] * d[0] + d[1] * d[1] <= radius * radius
            }
            Shape::Ellipse { center, radii, angle } => {
                let l = to_local(p, *center, *angle);
                (l[0] / radii[0]).powi(2) + (l[1] / radii[1]).powi(2) <= 1.0
            }
            Shape::Polygon(v) => {
                // Even–odd ray casting.
                let mut inside = false;
                let n = v.len();
                for i in 0..n {
                    let (a, b) = (v[i], v[(i + n - 1) % n]);
                    if (a[1] > p[1]) != (b[1] > p[1]) {
                        let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                        if p[0] < x {
                            inside = !inside;
                        }
                    }
                }
                inside
            }
        }
    }

    /// The body frame for a body-aligned lattice: (origin, angle in radians).
    pub fn frame(&self) -> ([f64; 2], f64) {
        match self {
            Shape::Rect { center, angle, .. } | Shape::Ellipse { center, angle, .. } => (*center, *angle),
            Shape::Disk { center, .. } => (*center, 0.0),
            Shape::Polygon(v) => {
                let i = Self::polygon_frame_edge(v);
                let (p, q) = (v[i], v[(i + 1) % v.len()]);
                (p, (q[1] - p[1]).atan2(q[0] - p[0]))
            }
        }
    }

    /// The edge a polygon's own lattice lines up with: its longest edge at an
    /// angle to the grid (the face a staircase would spoil), else its longest.
    fn polygon_frame_edge(v: &[[f64; 2]]) -> usize {
        let edge = |i: usize| {
            let (p, q) = (v[i], v[(i + 1) % v.len()]);
            [q[0] - p[0], q[1] - p[1]]
        };
        let len = |e: [f64; 2]| e[0].hypot(e[1]);
        let slanted = |e: [f64; 2]| e[0].abs() > 1e-9 * len(e) && e[1].abs() > 1e-9 * len(e);
        let longest = |keep: &dyn Fn([f64; 2]) -> bool| (0..v.len()).filter(|&i| keep(edge(i))).max_by(|&a, &b| len(edge(a)).total_cmp(&len(edge(b))));
        longest(&slanted).or_else(|| longest(&|_| true)).unwrap_or(0)
    }

    /// Whether a face of the shape lies at an angle to the grid's axes, so that
    /// a grid-aligned lattice would give it a staircase.
    pub fn has_slanted_face(&self) -> bool {
        let off_axis = |a: f64| (a / std::f64::consts::FRAC_PI_2 - (a / std::f64::consts::FRAC_PI_2).round()).abs() > 1e-9;
        match self {
            Shape::Rect { angle, .. } => off_axis(*angle),
            Shape::Ellipse { .. } | Shape::Disk { .. } => false,
            Shape::Polygon(v) => {
                let i = Self::polygon_frame_edge(v);
                let (p, q) = (v[i], v[(i + 1) % v.len()]);
                off_axis((q[1] - p[1]).atan2(q[0] - p[0]))
            }
        }
    }

    /// Bounding box (min, max) in the frame of `frame()`.
    pub fn local_bounds(&self) -> ([f64; 2], [f64; 2]) {
        match self {
            Shape::Rect { half, .. } => ([-half[0], -half[1]], *half),
            Shape::Ellipse { radii, .. } => ([-radii[0], -radii[1]], *radii),
            Shape::Disk { radius, .. } => ([-radius, -radius], [*radius, *radius]),
            Shape::Polygon(v) => {
                let (o, a) = self.frame();
                let mut lo = [f64::INFINITY; 2];
                let mut hi = [f64::NEG_INFINITY; 2];
                for p in v {
                    let l = to_local(*p, o, a);
                    for k in 0..2 {
                        lo[k] = lo[k].min(l[k]);
                        hi[k] = hi[k].max(l[k]);
                    }
                }
                (lo, hi)
            }
        }
    }

    /// Axis-aligned bounding box (min, max).
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        match self {
            Shape::Rect { center, half, angle } => {
                let (s, c) = angle.sin_cos();
                let ex = half[0] * c.abs() + half[1] * s.abs();
                let ey = half[0] * s.abs() + half[1] * c.abs();
                ([center[0] - ex, center[1] - ey], [center[0] + ex, center[1] + ey])
            }
            Shape::Disk { center, radius } => ([center[0] - radius, center[1] - radius], [center[0] + radius, center[1] + radius]),
            Shape::Ellipse { center, radii, angle } => {
                let (s, c) = angle.sin_cos();
                let ex = ((radii[0] * c).powi(2) + (radii[1] * s).powi(2)).sqrt();
                let ey = ((radii[0] * s).powi(2) + (radii[1] * c).powi(2)).sqrt();
                ([center[0] - ex, center[1] - ey], [center[0] + ex, center[1] + ey])
            }
            Shape::Polygon(v) => {
                let mut lo = [f64::INFINITY; 2];
                let mut hi = [f64::NEG_INFINITY; 2];
                for p in v {
                    for k in 0..2 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                (lo, hi)
            }
        }
    }
}

fn to_local(p: [f64; 2], center: [f64; 2], angle: f64) -> [f64; 2] {
    let (s, c) = angle.sin_cos();
    let d = [p[0] - center[0], p[1] - center[1]];
    [c * d[0] + s * d[1], -s * d[0] + c * d[1]]
}

/// Signed area (shoelace; positive counter-clockwise).
pub(crate) fn polygon_area(v: &[[f64; 2]]) -> f64 {
    0.5 * (0..v.len())
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// The first pair of edges (i, i+1) and (j, j+1), i < j, that cross or touch
/// other than at the vertex adjacent edges share; `None` for a simple polygon.
/// A vertex repeated right after itself (a closing vertex equal to the first,
/// say) is a zero-length edge and is skipped, as the inside test ignores it.
fn first_crossing(v: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = v.len();
    let edges: Vec<usize> = (0..n).filter(|&i| v[i] != v[(i + 1) % n]).collect();
    let m = edges.len();
    let seg = |i: usize| (v[i], v[(i + 1) % n]);
    for a in 0..m {
        for b in a + 1..m {
            let (p, q) = seg(edges[a]);
            let (r, s) = seg(edges[b]);
            // Quick reject on the bounding boxes.
            if p[0].max(q[0]) < r[0].min(s[0]) || r[0].max(s[0]) < p[0].min(q[0]) || p[1].max(q[1]) < r[1].min(s[1]) || r[1].max(s[1]) < p[1].min(q[1]) {
                continue;
            }
            let next = b == a + 1;
            let wrap = a == 0 && b == m - 1;
            if next || wrap {
                // Neighbours share one vertex; they cross only when they fold back along each other.
                let (shared, u, w) = if next { (q, p, s) } else { (p, q, r) };
                let d1 = [u[0] - shared[0], u[1] - shared[1]];
                let d2 = [w[0] - shared[0], w[1] - shared[1]];
                if d1[0] * d2[1] - d1[1] * d2[0] == 0.0 && d1[0] * d2[0] + d1[1] * d2[1] > 0.0 {
                    return Some((edges[a], edges[b]));
                }
                continue;
            }
            if segments_meet(p, q, r, s) {
                return Some((edges[a], edges[b]));
            }
        }
    }
    None
}

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    if d > 0.0 {
        1.0
    } else if d < 0.0 {
        -1.0
    } else {
        0.0
    }
}

fn on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    p[0] >= a[0].min(b[0]) && p[0] <= a[0].max(b[0]) && p[1] >= a[1].min(b[1]) && p[1] <= a[1].max(b[1])
}

/// Whether segments pq and rs share a point.
fn segments_meet(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> bool {
    let (o1, o2, o3, o4) = (orient(p, q, r), orient(p, q, s), orient(r, s, p), orient(r, s, q));
    if o1 != o2 && o3 != o4 {
        return true;
    }
    (o1 == 0.0 && on_segment(p, q, r)) || (o2 == 0.0 && on_segment(p, q, s)) || (o3 == 0.0 && on_segment(r, s, p)) || (o4 == 0.0 && on_segment(r, s, q))
}

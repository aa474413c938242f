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

impl Shape {
    pub(super) fn from_raw(raw: RawShape) -> Result<Shape, ShapeErr> {
        match raw {
            RawShape::Rect { min, max, angle } => {
                if !finite(&min) || !finite(&max) || max[0] <= min[0] || max[1] <= min[1] {
                    return Err((
                        "rect",
                        format!("needs min < max in both directions, got min = {min:?}, max = {max:?}"),
                        "give rect = { min = [x0, y0], max = [x1, y1] } with x1 > x0 and y1 > y0".into(),
                    ));
                }
                let center = [(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0];
                let half = [(max[0] - min[0]) / 2.0, (max[1] - min[1]) / 2.0];
                Ok(Shape::Rect {
                    center,
                    half,
                    angle: angle.unwrap_or(0.0).to_radians(),
                })
            }
            RawShape::Disk { center, radius } => {
                if !finite(&center) || !(radius.is_finite() && radius > 0.0) {
                    return Err((
                        "disk.radius",
                        format!("must be positive, got {radius}"),
                        "give disk = { center = [x, y], radius = r } with r > 0".into(),
                    ));
                }
                Ok(Shape::Disk { center, radius })
            }
            RawShape::Ellipse { center, radii, angle } => {
                if !finite(&center) || !finite(&radii) || radii[0] <= 0.0 || radii[1] <= 0.0 {
                    return Err((
                        "ellipse.radii",
                        format!("must be positive, got {radii:?}"),
                        "give ellipse = { center = [x, y], radii = [a, b], angle = deg } with a, b > 0".into(),
                    ));
                }
                Ok(Shape::Ellipse {
                    center,
                    radii,
                    angle: angle.unwrap_or(0.0).to_radians(),
                })
            }
            RawShape::Polygon(v) => {
                if v.len() < 3 || v.iter().any(|p| !finite(p)) {
                    return Err((
                        "polygon",
                        format!("needs at least 3 finite vertices, got {}", v.len()),
                        "give polygon = [[x, y], [x, y], [x, y], ...]".into(),
                    ));
                }
                let area: f64 = (0..v.len())
                    .map(|i| {
                        let (a, b) = (v[i], v[(i + 1) % v.len()]);
                        a[0] * b[1] - b[0] * a[1]
                    })
                    .sum();
                if area.abs() <= 0.0 {
                    return Err((
                        "polygon",
                        "has zero area".into(),
                        "give the vertices of a non-degenerate polygon in order".into(),
                    ));
                }
                Ok(Shape::Polygon(v))
            }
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
            Shape::Polygon(v) => (v[0], (v[1][1] - v[0][1]).atan2(v[1][0] - v[0][0])),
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

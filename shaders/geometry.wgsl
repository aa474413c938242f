// geometry.wgsl: exact rigid surfaces, mirroring src/physics/geometry.rs
// function for function (`polygon_surface`, `disk_surface`, `ellipse_surface`,
// `rigid_surface`) on the same f32 data: the contact module's normals and gaps
// against a rigid partner when RIGID_GEOMETRY is set.

// model::RigidSurface (48 bytes).
struct RigidSurface {
    kind: u32,
    field: u32,
    first: u32,
    count: u32,
    center: vec2<f32>,
    radii: vec2<f32>,
    rot: vec2<f32>,
    _pad: vec2<f32>,
}

// gpu::buffers::GeometryGpu: every rigid body's surface, then the polygons'
// vertices (counter-clockwise, relative to their surface's centre).
struct Geometry {
    surfaces: array<RigidSurface, MAX_RIGID_SURFACES>,
    n_surfaces: u32,
    _pad: u32,
    vertices: array<vec2<f32>>,
}

@group(0) @binding(9) var<storage, read> geometry: Geometry;

// physics::geometry::SurfacePoint.
struct SurfacePoint {
    distance: f32,
    normal: vec2<f32>,
}

fn polygon_surface(first: u32, count: u32, p: vec2<f32>) -> SurfacePoint {
    var best = 3.4028235e38f;
    var inside = false;
    var edge = vec2<f32>(1.0, 0.0);
    var diff = vec2<f32>(0.0, 0.0);
    var at_vertex = false;
    for (var i = 0u; i < count; i++) {
        let a = geometry.vertices[first + i];
        var j = i + 1u;
        if j == count {
            j = 0u;
        }
        let b = geometry.vertices[first + j];
        let e = vec2<f32>(b.x - a.x, b.y - a.y);
        let w = vec2<f32>(p.x - a.x, p.y - a.y);
        let t = clamp(dot2(w, e) / dot2(e, e), 0.0, 1.0);
        let q = vec2<f32>(w.x - e.x * t, w.y - e.y * t);
        let d2 = dot2(q, q);
        if d2 < best {
            best = d2;
            edge = e;
            diff = q;
            at_vertex = t <= 0.0 || t >= 1.0;
        }
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    let d = sqrt(best);
    let sg = select(1.0, -1.0, inside);
    let el = sqrt(dot2(edge, edge));
    var normal = vec2<f32>(edge.y / el, -edge.x / el);
    if at_vertex && d > 0.0 {
        normal = vec2<f32>(sg * diff.x / d, sg * diff.y / d);
    }
    return SurfacePoint(sg * d, normal);
}

fn disk_surface(r: f32, p: vec2<f32>) -> SurfacePoint {
    let l = sqrt(dot2(p, p));
    return SurfacePoint(l - r, vec2<f32>(p.x / l, p.y / l));
}

fn ellipse_surface(radii: vec2<f32>, rot: vec2<f32>, p: vec2<f32>) -> SurfacePoint {
    let a = radii.x;
    let b = radii.y;
    let l = vec2<f32>(rot.x * p.x + rot.y * p.y, -rot.y * p.x + rot.x * p.y);
    let px = abs(l.x);
    let py = abs(l.y);
    var tx = 0.70710677f;
    var ty = 0.70710677f;
    for (var k = 0u; k < 3u; k++) {
        let x = a * tx;
        let y = b * ty;
        let ex = (a * a - b * b) * tx * tx * tx / a;
        let ey = (b * b - a * a) * ty * ty * ty / b;
        let rx = x - ex;
        let ry = y - ey;
        let qx = px - ex;
        let qy = py - ey;
        let r = sqrt(rx * rx + ry * ry);
        let q = sqrt(qx * qx + qy * qy);
        tx = clamp((qx * r / q + ex) / a, 0.0, 1.0);
        ty = clamp((qy * r / q + ey) / b, 0.0, 1.0);
        let t = sqrt(tx * tx + ty * ty);
        tx /= t;
        ty /= t;
    }
    // copysign: the sign bit of l on the magnitude.
    let cx = bitcast<f32>((bitcast<u32>(a * tx) & 0x7fffffffu) | (bitcast<u32>(l.x) & 0x80000000u));
    let cy = bitcast<f32>((bitcast<u32>(b * ty) & 0x7fffffffu) | (bitcast<u32>(l.y) & 0x80000000u));
    let d = vec2<f32>(l.x - cx, l.y - cy);
    let inside = (l.x / a) * (l.x / a) + (l.y / b) * (l.y / b) < 1.0;
    var dist = sqrt(dot2(d, d));
    if inside {
        dist = -dist;
    }
    let g = vec2<f32>(cx / (a * a), cy / (b * b));
    let gl = sqrt(dot2(g, g));
    let nl = vec2<f32>(g.x / gl, g.y / gl);
    return SurfacePoint(dist, vec2<f32>(rot.x * nl.x - rot.y * nl.y, rot.y * nl.x + rot.x * nl.y));
}

// The surface of rigid field `field`, moved by `shift`, nearest x (the
// union of its bodies: the least signed distance); ok = false where it has
// none or the normal is not finite.
struct MaybeSurface {
    s: SurfacePoint,
    ok: bool,
}

fn rigid_surface(field: u32, shift: vec2<f32>, x: vec2<f32>) -> MaybeSurface {
    var best = MaybeSurface(SurfacePoint(0.0, vec2<f32>(0.0, 0.0)), false);
    for (var k = 0u; k < geometry.n_surfaces; k++) {
        let s = geometry.surfaces[k];
        if s.field != field {
            continue;
        }
        let p = vec2<f32>(x.x - shift.x - s.center.x, x.y - shift.y - s.center.y);
        var sp: SurfacePoint;
        if s.kind == SURFACE_DISK {
            sp = disk_surface(s.radii.x, p);
        } else if s.kind == SURFACE_ELLIPSE {
            sp = ellipse_surface(s.radii, s.rot, p);
        } else {
            sp = polygon_surface(s.first, s.count, p);
        }
        if !best.ok || sp.distance < best.s.distance {
            best = MaybeSurface(sp, true);
        }
    }
    if best.ok && !(is_finite_f32(best.s.distance) && is_finite_f32(best.s.normal.x) && is_finite_f32(best.s.normal.y)) {
        best.ok = false;
    }
    return best;
}

//! Headless PNG snapshots of particle states, for inspection and paper figures.
//!
//! The picture, top to bottom:
//! - the whole grid domain (`scene.grid` origin..max), `width` pixels wide with
//!   a small white margin, aspect ratio kept (to half a pixel, so that the
//!   domain fills a whole-pixel box exactly), y axis up, a thin light-grey frame
//!   just outside it and light cell lines when cells are at least 8 px;
//! - each particle as its current domain: the uGIMP square of half-widths
//!   `half` mapped by the deformation gradient, i.e. the parallelogram
//!   `x + F·[-hx, hx]×[-hy, hy]` (an axis-aligned rectangle when F's shear is
//!   below 1/64 px, which is the fast path), with exact area coverage per
//!   pixel. Coverages are summed, not layered with "over", so particles that
//!   tile a body at rest give a solid region with no seams, and where domains
//!   overlap the colours are averaged;
//! - in `Speed` and `Stress` modes, a vertical colour bar (viridis) on the
//!   right with its unit on top and min/max labels;
//! - a label strip below: material names with swatches (Material mode) or the
//!   coloured quantity and the rigid materials (other modes), and the time
//!   `t = 1.234e-3 s` in the right corner.
//!
//! Text uses an embedded 5×7 bitmap font (with descenders), scaled by
//! `round(width / 400)` (2× at 800 px). Rendering is deterministic: rows are
//! split in bands and each pixel sums its particles in index order, so the
//! same particles give the same bytes whatever the thread count.

use super::font::glyph;
use crate::model::{Model, Particle, PlasticState, KIND_PLASTIC};
use crate::scene::{OutputSpec, SnapshotColor};
use image::RgbImage;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// How a snapshot is coloured and sized.
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotStyle {
    pub color: SnapshotColor,
    /// Image width in pixels.
    pub width: u32,
    /// Fixed colour-bar limits for `Speed` (m/s); `None`: this frame's min/max.
    pub speed_range: Option<(f32, f32)>,
    /// Fixed colour-bar limits for `Stress` (von Mises, Pa); `None`: this frame's min/max.
    pub stress_range: Option<(f32, f32)>,
}

impl SnapshotStyle {
    pub fn from_output(output: &OutputSpec) -> SnapshotStyle {
        SnapshotStyle {
            color: output.color,
            width: output.width,
            speed_range: None,
            stress_range: None,
        }
    }
}

impl Default for SnapshotStyle {
    fn default() -> Self {
        SnapshotStyle {
            color: SnapshotColor::Material,
            width: 800,
            speed_range: None,
            stress_range: None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    #[error("cannot write snapshot {}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("cannot encode snapshot {}: {source}", path.display())]
    Encode { path: PathBuf, source: image::ImageError },
}

/// Okabe–Ito qualitative palette (black left out, it is too close to the
/// rigid grey), assigned to the non-rigid materials in scene order. From the
/// eighth non-rigid material on, the palette repeats as 45 % tints.
pub const PALETTE: [[u8; 3]; 7] = [
    [0, 114, 178],   // blue
    [230, 159, 0],   // orange
    [0, 158, 115],   // bluish green
    [213, 94, 0],    // vermilion
    [86, 180, 233],  // sky blue
    [204, 121, 167], // reddish purple
    [240, 228, 66],  // yellow
];
/// Materials that do not yield, in `PlasticStrain` mode.
pub const ELASTIC_COLOR: [u8; 3] = [200, 200, 200];

/// Rigid materials, in every colouring mode.
pub const RIGID_COLOR: [u8; 3] = [77, 77, 77];
/// Particles with a non-finite value or an unknown material index.
pub const BAD_COLOR: [u8; 3] = [255, 0, 255];
pub const BACKGROUND: [u8; 3] = [255, 255, 255];
const FRAME_COLOR: [u8; 3] = [185, 185, 185];
const CELL_LINE_COLOR: [u8; 3] = [236, 236, 236];
const TEXT_COLOR: [u8; 3] = [30, 30, 30];
const OUTLINE_COLOR: [u8; 3] = [110, 110, 110];

/// Viridis at 0, 0.1, …, 1 (matplotlib's colormap, CC0), interpolated linearly.
const VIRIDIS: [[u8; 3]; 11] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x24, 0x75],
    [0x41, 0x44, 0x87],
    [0x35, 0x5f, 0x8d],
    [0x2a, 0x78, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x22, 0xa8, 0x84],
    [0x44, 0xbf, 0x70],
    [0x7a, 0xd1, 0x51],
    [0xbd, 0xdf, 0x26],
    [0xfd, 0xe7, 0x25],
];

/// The colormap of the `Speed` and `Stress` modes at t ∈ [0, 1] (clamped).
pub fn colormap(t: f64) -> [u8; 3] {
    let c = colormap_f(t);
    [c[0].round() as u8, c[1].round() as u8, c[2].round() as u8]
}

fn colormap_f(t: f64) -> [f32; 3] {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let pos = t * 10.0;
    let i = (pos.floor() as usize).min(9);
    let f = (pos - i as f64) as f32;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    [0, 1, 2].map(|k| a[k] as f32 + f * (b[k] as f32 - a[k] as f32))
}

/// The colour of each material in `Material` mode (index = material index).
pub fn material_colors(model: &Model) -> Vec<[u8; 3]> {
    let mut n = 0usize;
    model
        .scene
        .materials
        .iter()
        .map(|m| {
            if m.is_rigid() {
                return RIGID_COLOR;
            }
            n += 1;
            palette_entry(n - 1)
        })
        .collect()
}

/// The n-th deformable colour: the palette in turn, tinted on every second
/// round so that neighbours in a long list still differ.
fn palette_entry(n: usize) -> [u8; 3] {
    let c = PALETTE[n % PALETTE.len()];
    if (n / PALETTE.len()) % 2 == 1 {
        c.map(|v| (v as f32 + 0.45 * (255.0 - v as f32)).round() as u8)
    } else {
        c
    }
}

/// Bodies the `color = "body"` legend names one by one.
const MAX_LEGEND_BODIES: usize = 16;

/// A colour per velocity field for `color = "body"`: rigid fields grey, the
/// others through the material palette in turn.
pub fn field_colors(model: &Model) -> Vec<[u8; 3]> {
    let mut n = 0usize;
    model
        .fields
        .iter()
        .map(|f| {
            if f.rigid {
                return RIGID_COLOR;
            }
            n += 1;
            palette_entry(n - 1)
        })
        .collect()
}

/// Von Mises stress in plane strain from (xx, yy, xy, zz).
pub fn von_mises(s: [f32; 4]) -> f64 {
    let [xx, yy, xy, zz] = s.map(|v| v as f64);
    (0.5 * ((xx - yy).powi(2) + (yy - zz).powi(2) + (zz - xx).powi(2)) + 3.0 * xy * xy).sqrt()
}

fn speed(v: [f32; 2]) -> f64 {
    let (a, b) = (v[0] as f64, v[1] as f64);
    (a * a + b * b).sqrt()
}

/// Where everything goes in the picture, in pixels (pixel (i, j) covers
/// [i, i+1) × [j, j+1), rows counted from the top).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    pub width: u32,
    pub height: u32,
    /// The box the grid domain fills exactly; the frame is drawn just outside.
    pub plot_x: u32,
    pub plot_y: u32,
    pub plot_w: u32,
    pub plot_h: u32,
    /// Pixels per metre along x and y (equal to within half a pixel over the domain).
    pub scale: [f64; 2],
    /// The colour bar (x, y, w, h), in `Speed` and `Stress` modes.
    pub colorbar: Option<[u32; 4]>,
    /// First row of the label strip.
    pub strip_y: u32,
    /// Bitmap font scale: each font pixel is `text_scale` × `text_scale` pixels.
    pub text_scale: u32,
    origin: [f64; 2],
    top: f64,
}

/// One legend entry: an optional swatch and a text.
struct Item {
    swatch: Option<[u8; 3]>,
    text: String,
}

const BAND: usize = 8;
/// Characters reserved for the colour-bar labels and the time label.
const BAR_LABEL_CHARS: u32 = 9;
const TIME_CHARS: u32 = 16;

fn text_scale(width: u32) -> u32 {
    ((width as f64 / 400.0).round() as u32).clamp(1, 8)
}

fn text_width(s: &str, k: u32) -> u32 {
    let n = s.chars().count() as u32;
    if n == 0 {
        0
    } else {
        n * 6 * k - k
    }
}

fn item_width(it: &Item, k: u32) -> u32 {
    it.swatch.map_or(0, |_| 7 * k + 3 * k) + text_width(&it.text, k)
}

fn legend_items(model: &Model, style: &SnapshotStyle) -> Vec<Item> {
    let colors = material_colors(model);
    let mats = &model.scene.materials;
    match style.color {
        SnapshotColor::Material => mats
            .iter()
            .zip(&colors)
            .map(|(m, &c)| Item {
                swatch: Some(c),
                text: m.name.clone(),
            })
            .collect(),
        // Each body named while the legend stays short; past that, by group.
        SnapshotColor::Body if model.fields.len() > MAX_LEGEND_BODIES => model
            .groups
            .iter()
            .enumerate()
            .map(|(gi, g)| {
                let n = model.fields.iter().filter(|f| f.group as usize == gi).count();
                Item {
                    swatch: g.rigid.then_some(RIGID_COLOR),
                    text: if n > 1 {
                        format!("{}: {n} bodies, a colour each", g.name)
                    } else {
                        g.name.clone()
                    },
                }
            })
            .collect(),
        SnapshotColor::Body => model
            .fields
            .iter()
            .zip(field_colors(model))
            .map(|(f, c)| Item {
                swatch: Some(c),
                text: f.name.clone(),
            })
            .collect(),
        mode => {
            let label = match mode {
                SnapshotColor::Speed => "speed |v|",
                SnapshotColor::PlasticStrain => "equivalent plastic strain",
                _ => "von Mises stress (plane strain)",
            };
            let mut items = vec![Item {
                swatch: None,
                text: label.to_string(),
            }];
            items.extend(mats.iter().filter(|m| m.is_rigid()).map(|m| Item {
                swatch: Some(RIGID_COLOR),
                text: format!("{} (rigid)", m.name),
            }));
            if mode == SnapshotColor::PlasticStrain {
                items.extend(mats.iter().filter(|m| !m.is_rigid() && !m.is_plastic()).map(|m| Item {
                    swatch: Some(ELASTIC_COLOR),
                    text: format!("{} (elastic)", m.name),
                }));
            }
            items
        }
    }
}

/// Items flowed into rows: (item index, x offset from the left margin). Row 0
/// leaves room for the time label on the right.
fn flow(items: &[Item], k: u32, first_w: u32, row_w: u32) -> Vec<Vec<(usize, u32)>> {
    let gap = 18 * k;
    let mut rows: Vec<Vec<(usize, u32)>> = vec![Vec::new()];
    let mut x = 0u32;
    for (i, it) in items.iter().enumerate() {
        let w = item_width(it, k);
        let avail = if rows.len() == 1 { first_w } else { row_w };
        let row = rows.last_mut().expect("one row");
        if !row.is_empty() && x + gap + w > avail {
            rows.push(vec![(i, 0)]);
            x = w;
        } else {
            let at = if row.is_empty() { 0 } else { x + gap };
            row.push((i, at));
            x = at + w;
        }
    }
    rows
}

impl Layout {
    pub fn new(model: &Model, style: &SnapshotStyle) -> Layout {
        let g = &model.scene.grid;
        let max = g.max();
        let (lx, ly) = (max[0] - g.origin[0], max[1] - g.origin[1]);
        let width = style.width.max(16);
        let k = text_scale(width);
        let m = 4 * k;
        let lh = 12 * k;
        let bar = !matches!(style.color, SnapshotColor::Material | SnapshotColor::Body);
        let panel = if bar { 4 * k + 8 * k + 4 * k + BAR_LABEL_CHARS * 6 * k } else { 0 };
        let mut plot_w = (width as i64 - 2 * m as i64 - panel as i64).max(width as i64 / 2) as u32;
        let mut plot_h = ((ly * plot_w as f64 / lx).round() as u32).max(1);
        const MAX_H: u32 = 16384;
        if plot_h > MAX_H {
            plot_h = MAX_H;
            plot_w = ((lx * plot_h as f64 / ly).round() as u32).max(1);
        }
        let top_h = if bar { plot_h.max(lh + 48 * k) } else { plot_h };
        let (plot_x, plot_y) = (m, m);
        let colorbar = bar.then(|| {
            let x = plot_x + plot_w + 1 + 4 * k;
            let y0 = plot_y + lh + 4 * k;
            let y1 = plot_y + top_h - 4 * k;
            [x, y0, 8 * k, y1 - y0]
        });
        let strip_y = plot_y + top_h + m + 2 * k;
        let items = legend_items(model, style);
        let row_w = width - 2 * m;
        let first_w = row_w.saturating_sub(TIME_CHARS * 6 * k + 6 * k);
        let rows = flow(&items, k, first_w, row_w).len() as u32;
        let height = strip_y + rows * lh + m;
        Layout {
            width,
            height,
            plot_x,
            plot_y,
            plot_w,
            plot_h,
            scale: [plot_w as f64 / lx, plot_h as f64 / ly],
            colorbar,
            strip_y,
            text_scale: k,
            origin: g.origin,
            top: max[1],
        }
    }

    /// Continuous pixel coordinates of a point of the domain.
    pub fn to_pixel(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.plot_x as f64 + (p[0] - self.origin[0]) * self.scale[0],
            self.plot_y as f64 + (self.top - p[1]) * self.scale[1],
        ]
    }
}

/// A particle's domain in pixel coordinates: centre and the two half-edge vectors.
#[derive(Clone, Copy)]
struct Geom {
    c: [f64; 2],
    a: [f64; 2],
    b: [f64; 2],
    /// Axis-aligned to within 1/64 px: a = (ex, 0), b = (0, ey).
    rect: bool,
    /// Pixel bounding box, clipped to the plot: x0..x1, y0..y1.
    bbox: [u32; 4],
}

fn geometry(p: &Particle, lay: &Layout) -> Option<Geom> {
    // F = I + H (the particle stores the displacement gradient H).
    let h = p.disp_grad;
    let f = [1.0 + h[0], h[1], h[2], 1.0 + h[3]];
    let x = p.position();
    if !(x.iter().chain(&p.half).chain(&f).all(|v| v.is_finite())) {
        return None;
    }
    let c = lay.to_pixel([x[0] as f64, x[1] as f64]);
    let (hx, hy) = (p.half[0] as f64 * lay.scale[0], p.half[1] as f64 * lay.scale[1]);
    // Columns of F (row major Fxx, Fxy, Fyx, Fyy) map the square's edges; y flips.
    let mut a = [f[0] as f64 * hx, -(f[2] as f64) * hx];
    let mut b = [f[1] as f64 * hy, -(f[3] as f64) * hy];
    let rect = a[1].abs() < 1.0 / 64.0 && b[0].abs() < 1.0 / 64.0;
    if rect {
        a = [a[0].abs(), 0.0];
        b = [0.0, b[1].abs()];
    }
    let ex = a[0].abs() + b[0].abs();
    let ey = a[1].abs() + b[1].abs();
    if !(ex > 0.0 && ey > 0.0) {
        return None;
    }
    let clampx = |v: f64| v.clamp(lay.plot_x as f64, (lay.plot_x + lay.plot_w) as f64);
    let clampy = |v: f64| v.clamp(lay.plot_y as f64, (lay.plot_y + lay.plot_h) as f64);
    let x0 = clampx((c[0] - ex).floor()) as u32;
    let x1 = clampx((c[0] + ex).ceil()) as u32;
    let y0 = clampy((c[1] - ey).floor()) as u32;
    let y1 = clampy((c[1] + ey).ceil()) as u32;
    if x0 >= x1 || y0 >= y1 {
        return None;
    }
    Some(Geom {
        c,
        a,
        b,
        rect,
        bbox: [x0, x1, y0, y1],
    })
}

/// A convex polygon of at most 8 vertices (a quadrilateral clipped by four
/// axis-aligned half-planes).
#[derive(Clone, Copy)]
struct Poly {
    n: usize,
    p: [[f64; 2]; 8],
}

impl Poly {
    /// Keeps the part with `q[axis] >= bound` (`upper == false`) or `<= bound`.
    fn clip(&self, axis: usize, bound: f64, upper: bool) -> Poly {
        let mut out = Poly { n: 0, p: [[0.0; 2]; 8] };
        let inside = |q: &[f64; 2]| {
            if upper {
                q[axis] <= bound
            } else {
                q[axis] >= bound
            }
        };
        for i in 0..self.n {
            let cur = self.p[i];
            let prev = self.p[(i + self.n - 1) % self.n];
            let (ci, pi) = (inside(&cur), inside(&prev));
            if ci != pi && out.n < 8 {
                let t = (bound - prev[axis]) / (cur[axis] - prev[axis]);
                let mut q = [prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])];
                q[axis] = bound;
                out.p[out.n] = q;
                out.n += 1;
            }
            if ci && out.n < 8 {
                out.p[out.n] = cur;
                out.n += 1;
            }
        }
        out
    }
    fn area(&self) -> f64 {
        let mut s = 0.0;
        for i in 0..self.n {
            let (p, q) = (self.p[i], self.p[(i + 1) % self.n]);
            s += p[0] * q[1] - q[0] * p[1];
        }
        0.5 * s.abs()
    }
    fn x_range(&self) -> (f64, f64) {
        let mut r = (f64::INFINITY, f64::NEG_INFINITY);
        for q in &self.p[..self.n] {
            r = (r.0.min(q[0]), r.1.max(q[0]));
        }
        r
    }
}

fn overlap(lo: f64, hi: f64, i: u32) -> f64 {
    (hi.min(i as f64 + 1.0) - lo.max(i as f64)).max(0.0)
}

/// Adds the particle's coverage × colour to the band's accumulator (rows
/// `y0..y0 + rows` of the plot, columns from `plot_x`).
fn rasterise(g: &Geom, color: [f32; 3], lay: &Layout, acc: &mut [[f32; 4]], y0: u32, rows: u32) {
    let w = lay.plot_w as usize;
    let [bx0, bx1, by0, by1] = g.bbox;
    let (r0, r1) = (by0.max(y0), by1.min(y0 + rows));
    let mut add = |i: u32, j: u32, cov: f64| {
        if cov > 0.0 {
            let cov = cov as f32;
            let px = &mut acc[(j - y0) as usize * w + (i - lay.plot_x) as usize];
            px[0] += cov * color[0];
            px[1] += cov * color[1];
            px[2] += cov * color[2];
            px[3] += cov;
        }
    };
    if g.rect {
        let (xl, xr) = (g.c[0] - g.a[0], g.c[0] + g.a[0]);
        let (yt, yb) = (g.c[1] - g.b[1], g.c[1] + g.b[1]);
        for j in r0..r1 {
            let cy = overlap(yt, yb, j);
            for i in bx0..bx1 {
                add(i, j, cy * overlap(xl, xr, i));
            }
        }
        return;
    }
    let (c, a, b) = (g.c, g.a, g.b);
    let quad = Poly {
        n: 4,
        p: [
            [c[0] - a[0] - b[0], c[1] - a[1] - b[1]],
            [c[0] + a[0] - b[0], c[1] + a[1] - b[1]],
            [c[0] + a[0] + b[0], c[1] + a[1] + b[1]],
            [c[0] - a[0] + b[0], c[1] - a[1] + b[1]],
            [0.0; 2],
            [0.0; 2],
            [0.0; 2],
            [0.0; 2],
        ],
    };
    for j in r0..r1 {
        let row = quad.clip(1, j as f64, false).clip(1, j as f64 + 1.0, true);
        if row.n < 3 {
            continue;
        }
        let (lo, hi) = row.x_range();
        let i0 = (lo.floor().max(bx0 as f64)) as u32;
        let i1 = (hi.ceil().min(bx1 as f64)) as u32;
        for i in i0..i1 {
            let cell = row.clip(0, i as f64, false).clip(0, i as f64 + 1.0, true);
            if cell.n >= 3 {
                add(i, j, cell.area());
            }
        }
    }
}

/// Draws into the raw RGB buffer, clipped to the image.
struct Canvas<'a> {
    buf: &'a mut [u8],
    w: u32,
    h: u32,
}

impl Canvas<'_> {
    fn fill(&mut self, x: i64, y: i64, w: i64, h: i64, c: [u8; 3]) {
        let (x0, x1) = (x.max(0), (x + w).min(self.w as i64));
        let (y0, y1) = (y.max(0), (y + h).min(self.h as i64));
        for yy in y0..y1 {
            for xx in x0..x1 {
                let o = (yy as usize * self.w as usize + xx as usize) * 3;
                self.buf[o..o + 3].copy_from_slice(&c);
            }
        }
    }
    fn outline(&mut self, x: i64, y: i64, w: i64, h: i64, t: i64, c: [u8; 3]) {
        self.fill(x, y, w, t, c);
        self.fill(x, y + h - t, w, t, c);
        self.fill(x, y, t, h, c);
        self.fill(x + w - t, y, t, h, c);
    }
    /// Text with its cap top at row y; `k` pixels per font pixel.
    fn text(&mut self, x: i64, y: i64, s: &str, k: u32, c: [u8; 3]) {
        let k = k as i64;
        for (n, ch) in s.chars().enumerate() {
            let g = glyph(ch);
            let gx = x + n as i64 * 6 * k;
            for (r, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0x10 >> col) != 0 {
                        self.fill(gx + col * k, y + r as i64 * k, k, k, c);
                    }
                }
            }
        }
    }
}

fn fmt_value(v: f64) -> String {
    format!("{v:.2e}")
}

/// The per-particle colour source, resolved once per frame.
struct Colouring<'a> {
    mode: SnapshotColor,
    /// The plastic states (`PlasticStrain` mode; empty without plastic materials).
    plastic: &'a [PlasticState],
    mat: Vec<[f32; 3]>,
    /// Colours per field (`Body` mode).
    field: Vec<[f32; 3]>,
    rigid: Vec<bool>,
    plastic_mat: Vec<bool>,
    range: (f64, f64),
}

impl Colouring<'_> {
    /// The coloured value of particle `i` (`p`), `None` for rigid materials
    /// and, in `PlasticStrain` mode, for materials that are not plastic.
    fn value(&self, i: usize, p: &Particle) -> Option<f64> {
        let m = p.material as usize;
        if m >= self.rigid.len() || self.rigid[m] {
            return None;
        }
        match self.mode {
            SnapshotColor::Material | SnapshotColor::Body => None,
            SnapshotColor::Speed => Some(speed(p.v)),
            SnapshotColor::Stress => Some(von_mises(p.stress)),
            SnapshotColor::PlasticStrain => self.plastic_strain(i, p),
        }
    }
    fn plastic_strain(&self, i: usize, p: &Particle) -> Option<f64> {
        self.plastic.get(i).filter(|_| self.plastic_mat[p.material as usize]).map(|s| s[3] as f64)
    }
    fn color(&self, i: usize, p: &Particle) -> [f32; 3] {
        let m = p.material as usize;
        let bad = BAD_COLOR.map(|v| v as f32);
        if m >= self.mat.len() {
            return bad;
        }
        if self.mode == SnapshotColor::Body {
            return self.field.get(p.field as usize).copied().unwrap_or(bad);
        }
        if self.mode == SnapshotColor::Material || self.rigid[m] {
            return self.mat[m];
        }
        if self.mode == SnapshotColor::PlasticStrain && !self.plastic_mat[m] {
            return ELASTIC_COLOR.map(|v| v as f32);
        }
        let v = self.value(i, p).unwrap_or(f64::NAN);
        if !v.is_finite() {
            return bad;
        }
        let (lo, hi) = self.range;
        let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.0 };
        colormap_f(t)
    }
}

/// Renders the particles over the model's grid domain. `particles` may be the
/// model's own or a solver's current state (same materials).
pub fn render(model: &Model, particles: &[Particle], plastic: &[PlasticState], time: f64, style: &SnapshotStyle) -> RgbImage {
    let lay = Layout::new(model, style);
    let (w, h) = (lay.width, lay.height);
    let col = colouring(model, particles, plastic, style);
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    draw_grid(&mut Canvas { buf: &mut buf, w, h }, model, &lay);
    draw_particles(&mut buf, particles, &col, &lay);
    let mut cv = Canvas { buf: &mut buf, w, h };
    draw_colorbar(&mut cv, &col, style, &lay);
    draw_labels(&mut cv, model, style, time, &lay);
    RgbImage::from_raw(w, h, buf).expect("buffer matches the image size")
}

/// How particles are coloured, with the value range of a colour bar (fixed by
/// the style, else the particles' own range).
fn colouring<'a>(model: &Model, particles: &[Particle], plastic: &'a [PlasticState], style: &SnapshotStyle) -> Colouring<'a> {
    let mats = &model.scene.materials;
    let mut col = Colouring {
        mode: style.color,
        plastic,
        mat: material_colors(model).into_iter().map(|c| c.map(|v| v as f32)).collect(),
        field: field_colors(model).into_iter().map(|c| c.map(|v| v as f32)).collect(),
        rigid: mats.iter().map(|m| m.is_rigid()).collect(),
        plastic_mat: model.materials.iter().map(|m| m.kind == KIND_PLASTIC).collect(),
        range: (0.0, 0.0),
    };
    if !matches!(style.color, SnapshotColor::Material | SnapshotColor::Body) {
        let fixed = match style.color {
            SnapshotColor::Speed => style.speed_range,
            SnapshotColor::Stress => style.stress_range,
            _ => None,
        };
        col.range = match fixed {
            Some((lo, hi)) => (lo as f64, hi as f64),
            None => {
                let (lo, hi) = particles
                    .par_iter()
                    .enumerate()
                    .filter_map(|(i, p)| col.value(i, p).filter(|v| v.is_finite()))
                    .fold(|| (f64::INFINITY, f64::NEG_INFINITY), |r, v| (r.0.min(v), r.1.max(v)))
                    .reduce(|| (f64::INFINITY, f64::NEG_INFINITY), |a, b| (a.0.min(b.0), a.1.max(b.1)));
                if lo <= hi {
                    (lo, hi)
                } else {
                    (0.0, 0.0)
                }
            }
        };
    }
    col
}

/// Cell lines (where cells are large enough to see), then the frame just
/// outside the domain.
fn draw_grid(cv: &mut Canvas, model: &Model, lay: &Layout) {
    let k = lay.text_scale;
    let (px, py, pw, ph) = (lay.plot_x as i64, lay.plot_y as i64, lay.plot_w as i64, lay.plot_h as i64);
    let g = &model.scene.grid;
    let cell_px = [g.cell[0] * lay.scale[0], g.cell[1] * lay.scale[1]];
    if cell_px[0] >= 8.0 && cell_px[1] >= 8.0 {
        for i in 1..g.cells[0] {
            let x = px + (i as f64 * cell_px[0]).floor() as i64;
            cv.fill(x, py, 1, ph, CELL_LINE_COLOR);
        }
        for j in 1..g.cells[1] {
            let y = py + ph - 1 - (j as f64 * cell_px[1]).floor() as i64;
            cv.fill(px, y, pw, 1, CELL_LINE_COLOR);
        }
    }
    let t = (k as i64 / 2).max(1);
    cv.outline(px - t, py - t, pw + 2 * t, ph + 2 * t, t, FRAME_COLOR);
}

/// Particles: binned by band of rows (in index order), bands rasterised in
/// parallel and blended over the background by coverage.
fn draw_particles(buf: &mut [u8], particles: &[Particle], col: &Colouring, lay: &Layout) {
    let w = lay.width;
    let nb = (lay.plot_h as usize).div_ceil(BAND);
    let spans: Vec<[u32; 2]> = particles
        .par_iter()
        .map(|p| match geometry(p, lay) {
            Some(g) => [(g.bbox[2] - lay.plot_y) / BAND as u32, (g.bbox[3] - 1 - lay.plot_y) / BAND as u32 + 1],
            None => [0, 0],
        })
        .collect();
    let mut start = vec![0usize; nb + 1];
    for s in &spans {
        for b in s[0]..s[1] {
            start[b as usize + 1] += 1;
        }
    }
    for b in 0..nb {
        start[b + 1] += start[b];
    }
    let mut fill = start.clone();
    let mut index = vec![0u32; start[nb]];
    for (i, s) in spans.iter().enumerate() {
        for b in s[0]..s[1] {
            index[fill[b as usize]] = i as u32;
            fill[b as usize] += 1;
        }
    }
    drop(spans);
    let row_bytes = w as usize * 3;
    let plot_rows = &mut buf[lay.plot_y as usize * row_bytes..(lay.plot_y + lay.plot_h) as usize * row_bytes];
    plot_rows.par_chunks_mut(BAND * row_bytes).enumerate().for_each(|(b, rows)| {
        let nrows = (rows.len() / row_bytes) as u32;
        let y0 = lay.plot_y + (b * BAND) as u32;
        let mut acc = vec![[0f32; 4]; nrows as usize * lay.plot_w as usize];
        for &i in &index[start[b]..start[b + 1]] {
            let p = &particles[i as usize];
            if let Some(g) = geometry(p, lay) {
                rasterise(&g, col.color(i as usize, p), lay, &mut acc, y0, nrows);
            }
        }
        for r in 0..nrows as usize {
            for c in 0..lay.plot_w as usize {
                let [sr, sg, sb, a] = acc[r * lay.plot_w as usize + c];
                if a <= 0.0 {
                    continue;
                }
                let o = r * row_bytes + (lay.plot_x as usize + c) * 3;
                let px = &mut rows[o..o + 3];
                let out = if a >= 1.0 {
                    [sr / a, sg / a, sb / a]
                } else {
                    [0, 1, 2].map(|q| [sr, sg, sb][q] + (1.0 - a) * px[q] as f32)
                };
                for q in 0..3 {
                    px[q] = out[q].round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    });
}

/// The colour bar with its unit and end values, when the style has one.
fn draw_colorbar(cv: &mut Canvas, col: &Colouring, style: &SnapshotStyle, lay: &Layout) {
    let k = lay.text_scale;
    let py = lay.plot_y as i64;
    let ch = 7 * k as i64;
    if let Some([bx, by, bw, bh]) = lay.colorbar {
        let (bx, by, bw, bh) = (bx as i64, by as i64, bw as i64, bh as i64);
        for r in 0..bh {
            let t = if bh > 1 { (bh - 1 - r) as f64 / (bh - 1) as f64 } else { 0.0 };
            cv.fill(bx, by + r, bw, 1, colormap(t));
        }
        cv.outline(bx - 1, by - 1, bw + 2, bh + 2, 1, OUTLINE_COLOR);
        let unit = match style.color {
            SnapshotColor::Speed => "|v| (m/s)",
            SnapshotColor::PlasticStrain => "e_p (-)",
            _ => "vM (Pa)",
        };
        cv.text(bx, py, unit, k, TEXT_COLOR);
        let lx = bx + bw + 4 * k as i64;
        let (lo, hi) = col.range;
        cv.text(lx, by - ch / 2, &fmt_value(hi), k, TEXT_COLOR);
        cv.text(lx, by + bh - 1 - ch / 2, &fmt_value(lo), k, TEXT_COLOR);
        // Ticks at the labelled ends.
        cv.fill(bx + bw, by, k as i64, 1, OUTLINE_COLOR);
        cv.fill(bx + bw, by + bh - 1, k as i64, 1, OUTLINE_COLOR);
    }
}

/// The label strip: legend rows, and the time in the right corner.
fn draw_labels(cv: &mut Canvas, model: &Model, style: &SnapshotStyle, time: f64, lay: &Layout) {
    let (k, w) = (lay.text_scale, lay.width);
    let lh = 12 * k as i64;
    let ch = 7 * k as i64;
    let m = 4 * k;
    let items = legend_items(model, style);
    let row_w = w - 2 * m;
    let first_w = row_w.saturating_sub(TIME_CHARS * 6 * k + 6 * k);
    for (r, row) in flow(&items, k, first_w, row_w).iter().enumerate() {
        let y = lay.strip_y as i64 + r as i64 * lh;
        for &(i, x) in row {
            let it = &items[i];
            let mut x = m as i64 + x as i64;
            if let Some(c) = it.swatch {
                cv.fill(x, y, ch, ch, c);
                cv.outline(x, y, ch, ch, 1, OUTLINE_COLOR);
                x += ch + 3 * k as i64;
            }
            cv.text(x, y, &it.text, k, TEXT_COLOR);
        }
    }
    let tlabel = format!("t = {time:.3e} s");
    let tx = (w - m) as i64 - text_width(&tlabel, k) as i64;
    cv.text(tx, lay.strip_y as i64, &tlabel, k, TEXT_COLOR);
}

/// Encodes the image as PNG next to `path` and renames it into place, so a
/// reader never sees a partial file.
pub fn write_png(path: &Path, img: &RgbImage) -> Result<(), SnapshotError> {
    use image::ImageEncoder;
    use std::sync::atomic::{AtomicU64, Ordering};
    static SERIAL: AtomicU64 = AtomicU64::new(0);
    let io = |source| SnapshotError::Io {
        path: path.to_path_buf(),
        source,
    };
    let name = path
        .file_name()
        .ok_or_else(|| io(std::io::Error::new(std::io::ErrorKind::InvalidInput, "the path names no file")))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let tmp = dir.join(format!(
        ".{}.{}-{}.tmp",
        name.to_string_lossy(),
        std::process::id(),
        SERIAL.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let file = std::fs::File::create(&tmp).map_err(io)?;
        let mut out = std::io::BufWriter::new(file);
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
            .map_err(|source| SnapshotError::Encode {
                path: path.to_path_buf(),
                source,
            })?;
        let file = out.into_inner().map_err(|e| io(e.into_error()))?;
        file.sync_all().map_err(io)?;
        drop(file);
        std::fs::rename(&tmp, path).map_err(io)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

//! Small line charts as PNG: benchmark scaling curves, convergence studies.
//!
//! ```no_run
//! use mmpm::output::chart::{LineChart, Series};
//! let chart = LineChart {
//!     title: "Throughput\nadapter llvmpipe, 2026-01-01".into(),
//!     x_label: "particles".into(),
//!     y_label: "particle-steps/s".into(),
//!     x_log: true,
//!     y_log: true,
//!     series: vec![Series::new("cpu", vec![(1e3, 2e6), (1e6, 5e6)])],
//!     ..Default::default()
//! };
//! chart.save(std::path::Path::new("chart.png"), 1000, 640).unwrap();
//! ```
//!
//! The picture: the title on top (one line per `\n`, each shrunk to fit the
//! width), the plot box with light grid lines at the major ticks, tick labels
//! on both axes (log axes: decades `1e3`, with unlabelled minor ticks at 2..9,
//! plus labels at 2 and 5 when the axis spans under three decades), the axis
//! labels (the y label turned to read upwards), and the legend to the right of
//! the plot: a line, marker and name per series. Series `i` takes colour
//! [`COLORS`]`[i % 8]` and marker [`Marker::ALL`]`[i % 5]` unless it sets its own.
//! Points that are not finite (or not positive on a log axis) are left out and
//! break the line.
//!
//! Rendering is plain integer/f64 arithmetic on one thread: the same chart
//! gives the same bytes every time.

use super::font::{self, draw_text, draw_text_vertical, text_width};
use image::{Rgb, RgbImage};
use std::path::Path;

/// Series colours: Okabe–Ito (as the snapshots use), then black.
pub const COLORS: [[u8; 3]; 8] = [
    [0, 114, 178],   // blue
    [230, 159, 0],   // orange
    [0, 158, 115],   // bluish green
    [213, 94, 0],    // vermilion
    [204, 121, 167], // reddish purple
    [86, 180, 233],  // sky blue
    [0, 0, 0],       // black
    [240, 228, 66],  // yellow
];
const BACKGROUND: [u8; 3] = [255, 255, 255];
const TEXT: [u8; 3] = [30, 30, 30];
const AXIS: [u8; 3] = [60, 60, 60];
const GRID: [u8; 3] = [225, 225, 225];

/// The marker drawn at each point of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    Cross,
    None,
}

impl Marker {
    /// The markers series take in turn.
    pub const ALL: [Marker; 5] = [Marker::Circle, Marker::Square, Marker::Triangle, Marker::Diamond, Marker::Cross];
}

/// One line of the chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The legend text.
    pub name: String,
    /// (x, y) in data units, drawn in this order.
    pub points: Vec<(f64, f64)>,
    /// `None`: [`COLORS`] by position.
    pub color: Option<[u8; 3]>,
    /// `None`: [`Marker::ALL`] by position.
    pub marker: Option<Marker>,
    /// Markers only, no connecting line (for example measured points beside a
    /// theory curve).
    pub points_only: bool,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.into(),
            points,
            color: None,
            marker: None,
            points_only: false,
        }
    }
}

/// A line chart; fill the fields (`..Default::default()` for the rest) and
/// [`render`](LineChart::render) or [`save`](LineChart::save) it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineChart {
    /// Printed on top; `\n` starts another line (for example adapter, CPU, date, command).
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Logarithmic axes (base 10).
    pub x_log: bool,
    pub y_log: bool,
    pub series: Vec<Series>,
    /// Fixed axis ranges in data units; `None`: from the data (log axes to
    /// whole decades, linear axes to "nice" tick values).
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
}

#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    #[error("cannot encode chart {path}: {message}")]
    Encode { path: String, message: String },
    #[error("cannot write chart {path}: {source}\n  fix: check that the folder exists and is writable")]
    Io { path: String, source: std::io::Error },
}

/// One axis: where data values land on it.
#[derive(Debug, Clone, Copy)]
struct Axis {
    log: bool,
    /// Range in axis units (log10 of the data on a log axis).
    lo: f64,
    hi: f64,
}

impl Axis {
    fn new(values: impl Iterator<Item = f64>, log: bool, fixed: Option<(f64, f64)>) -> Axis {
        let t = |v: f64| if log { v.log10() } else { v };
        if let Some((a, b)) = fixed {
            let (lo, hi) = (t(a.min(b)), t(a.max(b)));
            if lo.is_finite() && hi.is_finite() && hi > lo {
                return Axis { log, lo, hi };
            }
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.map(t).filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !lo.is_finite() {
            return Axis { log, lo: 0.0, hi: 1.0 };
        }
        if log {
            // A little room around the data, snapped out to a decade when one is near.
            let span = (hi - lo).max(0.5);
            let (mut a, mut b) = (lo - 0.04 * span, hi + 0.04 * span);
            if lo - lo.floor() < 0.25 {
                a = lo.floor();
            }
            if hi.ceil() - hi < 0.25 {
                b = hi.ceil();
            }
            return Axis { log, lo: a, hi: b };
        }
        if hi - lo < 1e-300 {
            let d = if lo.abs() > 0.0 { lo.abs() * 0.1 } else { 1.0 };
            lo -= d;
            hi += d;
        }
        let step = nice_step((hi - lo) / 5.0);
        Axis {
            log,
            lo: (lo / step).floor() * step,
            hi: (hi / step).ceil() * step,
        }
    }

    /// Position in [0, 1] along the axis, or `None` where the value cannot be drawn.
    fn frac(&self, v: f64) -> Option<f64> {
        let u = if self.log {
            if !(v > 0.0) {
                return None;
            }
            v.log10()
        } else {
            v
        };
        u.is_finite().then(|| (u - self.lo) / (self.hi - self.lo))
    }

    /// Major ticks (data value, label) and minor ticks (data value).
    fn ticks(&self) -> (Vec<(f64, String)>, Vec<f64>) {
        let mut major = Vec::new();
        let mut minor = Vec::new();
        let eps = 1e-9 * (self.hi - self.lo);
        if self.log {
            let span = self.hi - self.lo;
            let labelled: &[f64] = if span < 3.0 { &[1.0, 2.0, 5.0] } else { &[1.0] };
            // Every decade step when they fit, else every 2nd, 3rd, ... decade.
            let every = ((span / 8.0).ceil() as i64).max(1);
            for d in (self.lo.floor() as i64)..=(self.hi.ceil() as i64) {
                for m in 1..10 {
                    let u = d as f64 + (m as f64).log10();
                    if u < self.lo - eps || u > self.hi + eps {
                        continue;
                    }
                    let v = 10f64.powf(u);
                    if m == 1 && d.rem_euclid(every) == 0 || m > 1 && labelled.contains(&(m as f64)) && every == 1 {
                        major.push((v, log_label(m, d)));
                    } else {
                        minor.push(v);
                    }
                }
            }
        } else {
            let step = nice_step((self.hi - self.lo) / 5.0);
            let k0 = (self.lo / step - 1e-9).ceil() as i64;
            let k1 = (self.hi / step + 1e-9).floor() as i64;
            for k in k0..=k1 {
                let v = k as f64 * step;
                major.push((v, lin_label(v, step)));
            }
        }
        (major, minor)
    }
}

/// 1, 2 or 5 times a power of ten, at least `raw`.
fn nice_step(raw: f64) -> f64 {
    if !(raw > 0.0) || !raw.is_finite() {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    let f = raw / p;
    let m = if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    };
    m * p
}

/// "1e6", "2e6", "100", "0.01": short labels for m·10^d.
fn log_label(m: i32, d: i64) -> String {
    if (-2..=3).contains(&d) {
        let v = m as f64 * 10f64.powi(d as i32);
        let s = format!("{v:.*}", (-d).max(0) as usize);
        return s;
    }
    format!("{m}e{d}")
}

/// Fixed-point labels with as many decimals as the step needs, or `1.5e6`
/// style when the values are very large or small.
fn lin_label(v: f64, step: f64) -> String {
    if v.abs() < step * 1e-6 {
        return "0".into();
    }
    let mag = v.abs().log10().floor();
    if mag >= 6.0 || mag <= -4.0 {
        let digits = ((mag - step.log10().floor()).max(0.0) as usize).min(6);
        let s = format!("{v:.digits$e}");
        return s;
    }
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    format!("{v:.decimals$}")
}

/// Pixel drawing on an RGB image, clipped.
struct Pen<'a> {
    img: &'a mut RgbImage,
}

impl Pen<'_> {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.img.width() && (y as u32) < self.img.height() {
            self.img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }
    fn fill(&mut self, x: i64, y: i64, w: i64, h: i64, c: [u8; 3]) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.put(xx, yy, c);
            }
        }
    }
    /// A line `t` pixels thick from (x0, y0) to (x1, y1) (pixel centres).
    fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), t: i64, c: [u8; 3]) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as i64).max(1);
        let r = t as f64 / 2.0;
        for i in 0..=n {
            let s = i as f64 / n as f64;
            let (x, y) = (x0 + s * (x1 - x0), y0 + s * (y1 - y0));
            let (xa, ya) = ((x - r + 0.5).floor() as i64, (y - r + 0.5).floor() as i64);
            self.fill(xa, ya, t, t, c);
        }
    }
    fn marker(&mut self, m: Marker, x: f64, y: f64, r: i64, c: [u8; 3]) {
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        for dy in -r..=r {
            for dx in -r..=r {
                let inside = match m {
                    Marker::Circle => dx * dx + dy * dy <= r * r + r / 2,
                    Marker::Square => dx.abs() < r && dy.abs() < r,
                    Marker::Diamond => dx.abs() + dy.abs() <= r,
                    // Point up: width grows linearly from the top row to the base.
                    Marker::Triangle => dy >= -r && dy <= r - r / 3 && 2 * dx.abs() <= dy + r,
                    Marker::Cross => (dx - dy).abs() <= r / 3 || (dx + dy).abs() <= r / 3,
                    Marker::None => false,
                };
                if inside {
                    self.put(cx + dx, cy + dy, c);
                }
            }
        }
    }
}

impl LineChart {
    /// The colour series `i` is drawn in.
    pub fn color(&self, i: usize) -> [u8; 3] {
        self.series.get(i).and_then(|s| s.color).unwrap_or(COLORS[i % COLORS.len()])
    }

    fn marker_of(&self, i: usize) -> Marker {
        self.series.get(i).and_then(|s| s.marker).unwrap_or(Marker::ALL[i % Marker::ALL.len()])
    }

    /// Draw the chart on a `width × height` white image (at least 200 × 150).
    pub fn render(&self, width: u32, height: u32) -> RgbImage {
        let (w, h) = (width.max(200), height.max(150));
        let mut img = RgbImage::from_pixel(w, h, Rgb(BACKGROUND));
        let k = ((w.min(h * 3 / 2) as f64 / 500.0).round() as u32).clamp(1, 6);
        let xs = self.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
        let ys = self.series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
        let xa = Axis::new(xs, self.x_log, self.x_range);
        let ya = Axis::new(ys, self.y_log, self.y_range);
        let (x_ticks, y_ticks) = (xa.ticks(), ya.ticks());
        let title_bottom = self.draw_title(&mut img, k);
        let fr = self.frame(w, h, k, title_bottom, &x_ticks.0, &y_ticks.0, xa, ya);
        self.draw_grid_and_series(&mut img, &fr, &x_ticks.0, &y_ticks.0);
        draw_axes(&mut img, &fr, &x_ticks, &y_ticks);
        self.draw_labels(&mut img, &fr);
        self.draw_legend(&mut img, &fr, &x_ticks.0);
        img
    }

    /// Title lines, centred: the first at the largest scale up to k that fits,
    /// the others (labels) all at the one scale that fits the longest of them.
    /// Returns the y below the last line.
    fn draw_title(&self, img: &mut RgbImage, k: u32) -> i64 {
        let w = img.width();
        let margin = 8 * k as i64;
        let mut y = margin;
        let title_lines: Vec<&str> = if self.title.is_empty() { Vec::new() } else { self.title.lines().collect() };
        let fit = |line: &str| {
            let mut s = k;
            while s > 1 && text_width(line, s) as i64 > w as i64 - 2 * margin {
                s -= 1;
            }
            s
        };
        let sub_scale = title_lines.iter().skip(1).map(|l| fit(l)).min().unwrap_or(k);
        for (i, line) in title_lines.iter().enumerate() {
            let s = if i == 0 { fit(line) } else { sub_scale };
            let tw = text_width(line, s) as i64;
            draw_text(img, ((w as i64 - tw) / 2).max(margin), y, line, s, TEXT);
            y += (font::LINE * s) as i64;
        }
        let line_h = (font::LINE * k) as i64;
        y + if title_lines.is_empty() { 0 } else { line_h / 2 } + 2 * k as i64
    }

    /// The plot box: left, y label and tick labels; bottom, tick labels and x
    /// label; right, the legend column.
    #[allow(clippy::too_many_arguments)]
    fn frame(&self, w: u32, h: u32, k: u32, top: i64, x_major: &[(f64, String)], y_major: &[(f64, String)], xa: Axis, ya: Axis) -> Frame {
        let ki = k as i64;
        let line_h = (font::LINE * k) as i64;
        let margin = 8 * ki;
        let y_tick_w = y_major.iter().map(|(_, l)| text_width(l, k)).max().unwrap_or(0) as i64;
        let left = margin + if self.y_label.is_empty() { 0 } else { line_h } + y_tick_w + 4 * ki;
        let bottom = h as i64 - margin - if self.x_label.is_empty() { 0 } else { line_h } - line_h - 2 * ki;
        let legend_w = if self.series.is_empty() {
            0
        } else {
            self.series.iter().map(|s| text_width(&s.name, k)).max().unwrap_or(0) as i64 + 16 * ki + 6 * ki
        };
        let legend_w = legend_w.min(w as i64 / 3);
        let right = w as i64 - margin - legend_w - if legend_w > 0 { 4 * ki } else { 0 };
        // Room for the last x tick label to overhang the plot.
        let right = right - x_major.last().map_or(0, |(_, l)| text_width(l, k) as i64 / 2).min(legend_w.max(0) / 4 + 2 * ki);
        let (pw, ph) = ((right - left).max(20), (bottom - top).max(20));
        Frame {
            k,
            margin,
            line_h,
            left,
            right,
            top,
            bottom,
            pw,
            ph,
            legend_w,
            xa,
            ya,
        }
    }

    /// Grid lines at the major ticks, then each series clipped to the plot box.
    fn draw_grid_and_series(&self, img: &mut RgbImage, fr: &Frame, x_major: &[(f64, String)], y_major: &[(f64, String)]) {
        let ki = fr.k as i64;
        let (left, right, top, bottom, pw, ph) = (fr.left, fr.right, fr.top, fr.bottom, fr.pw, fr.ph);
        let mut pen = Pen { img };
        for (v, _) in x_major {
            if let Some(x) = fr.px(*v) {
                pen.fill(x.round() as i64, top, 1, ph, GRID);
            }
        }
        for (v, _) in y_major {
            if let Some(y) = fr.py(*v) {
                pen.fill(left, y.round() as i64, pw, 1, GRID);
            }
        }
        let t = ki.max(2);
        let inside = |x: f64, y: f64| x >= left as f64 - 0.5 && x <= right as f64 + 0.5 && y >= top as f64 - 0.5 && y <= bottom as f64 + 0.5;
        for (i, s) in self.series.iter().enumerate() {
            let c = self.color(i);
            let mut prev: Option<(f64, f64)> = None;
            for &(x, y) in &s.points {
                let p = match (fr.px(x), fr.py(y)) {
                    (Some(a), Some(b)) => Some((a, b)),
                    _ => None,
                };
                if let (Some(a), Some(b)) = (prev, p) {
                    if !s.points_only {
                        clip_line(&mut pen, a, b, (left as f64, top as f64, right as f64, bottom as f64), t, c);
                    }
                }
                prev = p;
            }
            let m = self.marker_of(i);
            for &(x, y) in &s.points {
                if let (Some(a), Some(b)) = (fr.px(x), fr.py(y)) {
                    if inside(a, b) {
                        pen.marker(m, a, b, 3 * ki, c);
                    }
                }
            }
        }
    }

    /// The axis labels: x centred below, y vertical at the left.
    fn draw_labels(&self, img: &mut RgbImage, fr: &Frame) {
        let (k, ki) = (fr.k, fr.k as i64);
        if !self.x_label.is_empty() {
            let tw = text_width(&self.x_label, k) as i64;
            draw_text(img, fr.left + (fr.pw - tw) / 2, fr.bottom + 3 * ki + fr.line_h + ki, &self.x_label, k, TEXT);
        }
        if !self.y_label.is_empty() {
            let tw = text_width(&self.y_label, k) as i64;
            draw_text_vertical(img, fr.margin, fr.top + (fr.ph + tw) / 2, &self.y_label, k, TEXT);
        }
    }

    /// Legend: line, marker and name per series, from the top of the plot.
    fn draw_legend(&self, img: &mut RgbImage, fr: &Frame, x_major: &[(f64, String)]) {
        if fr.legend_w <= 0 {
            return;
        }
        let (k, ki) = (fr.k, fr.k as i64);
        let cap = (font::CAP_HEIGHT * k) as i64;
        let t = ki.max(2);
        let lx = fr.right + 4 * ki + x_major.last().map_or(0, |(_, l)| text_width(l, k) as i64 / 2).min(fr.legend_w / 4 + 2 * ki);
        for (i, s) in self.series.iter().enumerate() {
            let c = self.color(i);
            let ly = fr.top + i as i64 * (fr.line_h + 2 * ki);
            let mid = (ly + cap / 2) as f64;
            let mut pen = Pen { img };
            if !s.points_only {
                pen.line((lx as f64, mid), ((lx + 16 * ki) as f64, mid), t, c);
            }
            pen.marker(self.marker_of(i), (lx + 8 * ki) as f64, mid, 3 * ki, c);
            draw_text(img, lx + 16 * ki + 6 * ki, ly, &s.name, k, TEXT);
        }
    }

    /// Render and encode as PNG.
    pub fn png(&self, width: u32, height: u32) -> Result<Vec<u8>, ChartError> {
        encode_png(&self.render(width, height)).map_err(|message| ChartError::Encode {
            path: "(memory)".into(),
            message,
        })
    }

    /// Render and write a PNG whole or not at all (see [`super::write_atomic`]).
    pub fn save(&self, path: &Path, width: u32, height: u32) -> Result<(), ChartError> {
        let bytes = encode_png(&self.render(width, height)).map_err(|message| ChartError::Encode {
            path: path.display().to_string(),
            message,
        })?;
        super::write_atomic(path, &bytes).map_err(|source| ChartError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

/// PNG bytes of an RGB image.
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>, String> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

/// Where a chart's plot box lies on the image, and the axes that map data into it.
struct Frame {
    k: u32,
    margin: i64,
    line_h: i64,
    left: i64,
    right: i64,
    top: i64,
    bottom: i64,
    pw: i64,
    ph: i64,
    legend_w: i64,
    xa: Axis,
    ya: Axis,
}

impl Frame {
    fn px(&self, v: f64) -> Option<f64> {
        self.xa.frac(v).map(|f| self.left as f64 + f * self.pw as f64)
    }
    fn py(&self, v: f64) -> Option<f64> {
        self.ya.frac(v).map(|f| self.bottom as f64 - f * self.ph as f64)
    }
}

type Ticks = (Vec<(f64, String)>, Vec<f64>);

/// The axes box, major and minor ticks, and the tick labels.
fn draw_axes(img: &mut RgbImage, fr: &Frame, (x_major, x_minor): &Ticks, (y_major, y_minor): &Ticks) {
    let (k, ki) = (fr.k, fr.k as i64);
    let (left, right, top, bottom, pw, ph) = (fr.left, fr.right, fr.top, fr.bottom, fr.pw, fr.ph);
    let mut pen = Pen { img };
    pen.fill(left, top, pw + 1, 1, AXIS);
    pen.fill(left, bottom, pw + 1, 1, AXIS);
    pen.fill(left, top, 1, ph + 1, AXIS);
    pen.fill(right, top, 1, ph + 1, AXIS);
    let tick = 4 * ki;
    for (v, minor) in x_major.iter().map(|(v, _)| (*v, false)).chain(x_minor.iter().map(|v| (*v, true))) {
        if let Some(x) = fr.px(v) {
            let l = if minor { tick / 2 } else { tick };
            pen.fill(x.round() as i64, bottom - l + 1, 1, l, AXIS);
        }
    }
    for (v, minor) in y_major.iter().map(|(v, _)| (*v, false)).chain(y_minor.iter().map(|v| (*v, true))) {
        if let Some(y) = fr.py(v) {
            let l = if minor { tick / 2 } else { tick };
            pen.fill(left, y.round() as i64, l, 1, AXIS);
        }
    }
    for (v, l) in x_major {
        if let Some(x) = fr.px(*v) {
            let tw = text_width(l, k) as i64;
            draw_text(img, x.round() as i64 - tw / 2, bottom + 3 * ki, l, k, TEXT);
        }
    }
    let cap = (font::CAP_HEIGHT * k) as i64;
    for (v, l) in y_major {
        if let Some(y) = fr.py(*v) {
            let tw = text_width(l, k) as i64;
            draw_text(img, left - 3 * ki - tw, y.round() as i64 - cap / 2, l, k, TEXT);
        }
    }
}

/// Draw the part of segment a–b inside the box (x0, y0, x1, y1) (Liang–Barsky).
fn clip_line(pen: &mut Pen, a: (f64, f64), b: (f64, f64), (x0, y0, x1, y1): (f64, f64, f64, f64), t: i64, c: [u8; 3]) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a.0 - x0), (dx, x1 - a.0), (-dy, a.1 - y0), (dy, y1 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 <= t1 {
        pen.line((a.0 + t0 * dx, a.1 + t0 * dy), (a.0 + t1 * dx, a.1 + t1 * dy), t, c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(0.3), 0.5);
        assert_eq!(nice_step(1.0), 1.0);
        assert_eq!(nice_step(1.1), 2.0);
        assert_eq!(nice_step(700.0), 1000.0);
    }

    #[test]
    fn log_axis_ticks_are_decades() {
        let a = Axis::new([1e3, 1e6].into_iter(), true, None);
        assert_eq!((a.lo, a.hi), (3.0, 6.0));
        let (major, minor) = a.ticks();
        let labels: Vec<&str> = major.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["1000", "1e4", "1e5", "1e6"]);
        assert_eq!(minor.len(), 8 * 3);
    }

    #[test]
    fn png_has_the_size_and_the_series_colours() {
        let chart = LineChart {
            title: "t\nsecond line".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            x_log: true,
            y_log: false,
            series: vec![
                Series::new("a", vec![(1e3, 1.0), (1e4, 2.0), (1e5, 1.5)]),
                Series::new("b", vec![(1e3, 0.5), (1e5, 0.7)]),
            ],
            ..Default::default()
        };
        let bytes = chart.png(640, 400).unwrap();
        let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (640, 400));
        for c in [COLORS[0], COLORS[1]] {
            assert!(img.pixels().filter(|p| p.0 == c).count() > 50, "{c:?}");
        }
        assert_eq!(bytes, chart.png(640, 400).unwrap(), "deterministic");
    }

    #[test]
    fn linear_labels() {
        assert_eq!(lin_label(0.0, 0.5), "0");
        assert_eq!(lin_label(1.5, 0.5), "1.5");
        assert_eq!(lin_label(200.0, 50.0), "200");
        assert_eq!(lin_label(2.5e7, 5e6), "2.5e7");
    }
}

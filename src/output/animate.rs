//! Animations (GIF or APNG) of a run's `snap_NNNNN.png` snapshots.
//!
//! Frames are taken as they are: each snapshot already carries its `t = … s`
//! label, so nothing is drawn on them. APNG is lossless and the smaller file;
//! GIF has a 256-colour palette per frame, so a frame with at most 256 colours
//! (material colouring) stays exact, and one with more (speed or stress
//! colouring) is quantised, losing a little on rare edge colours.
//!
//! The output is encoded in memory and written whole or not at all (see
//! [`super::write_atomic`]), so a failed or interrupted run never leaves a
//! truncated animation that looks valid.

use std::path::{Path, PathBuf};

/// Highest frame rate: APNG viewers and GIF (centisecond delays) cannot show
/// shorter frames.
pub const MAX_FPS: f64 = 100.0;
/// Lowest frame rate, so that one frame's delay fits both formats (GIF: 655 s
/// at most; APNG: a 16-bit fraction).
pub const MIN_FPS: f64 = 0.01;
/// Highest GIF frame rate: browsers show delays under 2 cs as 10 cs, so a
/// faster GIF would play far slower than asked.
pub const MAX_GIF_FPS: f64 = 50.0;

/// NeuQuant sampling speed (1 best … 30 fastest). Measured on 800 px speed
/// snapshots (820 colours): 10 costs 50 ms a frame against 320 ms for 1, with
/// a mean error of 0.24 against 0.15 levels; flat colours stay exact.
const GIF_QUANT_SPEED: i32 = 10;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AnimationFormat {
    Gif,
    /// Animated PNG: lossless, any number of colours.
    Apng,
}

impl AnimationFormat {
    /// The format an output file name asks for (`.gif`, `.png` or `.apng`,
    /// any case); `None` for anything else, so that a typo is not silently
    /// written as some default format.
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "gif" => Some(AnimationFormat::Gif),
            "png" | "apng" => Some(AnimationFormat::Apng),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct AnimateOptions {
    /// Frames per second of playback, in [`MIN_FPS`]..=[`MAX_FPS`]
    /// ([`MAX_GIF_FPS`] for GIF).
    pub fps: f64,
    pub format: AnimationFormat,
    /// Loop forever; otherwise play once and stop on the last frame.
    pub loop_forever: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum AnimateError {
    #[error("{}: fps {fps} is out of range\n  fix: pass an fps from {MIN_FPS} to {MAX_FPS}, e.g. 10", path.display())]
    Fps { path: PathBuf, fps: f64 },
    #[error("{}: a GIF cannot play at {fps} fps (browsers show frames shorter than 0.02 s as 0.1 s)\n  fix: use at most {MAX_GIF_FPS} fps, or write an APNG (.png) instead", path.display())]
    GifFps { path: PathBuf, fps: f64 },
    #[error("{}: cannot list snapshots: {source}\n  fix: check that the folder exists and is readable", dir.display())]
    ReadDir { dir: PathBuf, source: std::io::Error },
    #[error("{}: no snapshots (snap_NNNNN.png) to animate\n  fix: run the scene without --no-snapshots, or with [output] snapshots = true", dir.display())]
    NoSnapshots { dir: PathBuf },
    #[error("{}: no frames to animate\n  fix: pass at least one snapshot (see snapshot_frames)", out.display())]
    NoFrames { out: PathBuf },
    #[error("{}: cannot read frame: {source}\n  fix: re-run the scene to rewrite its snapshots, or remove the broken file", path.display())]
    Decode { path: PathBuf, source: image::ImageError },
    #[error("{}: frame is {width}×{height} but {} is {first_width}×{first_height}\n  fix: animate the snapshots of one run only (all frames must have the same size)", path.display(), first.display())]
    SizeMismatch {
        path: PathBuf,
        width: u32,
        height: u32,
        first: PathBuf,
        first_width: u32,
        first_height: u32,
    },
    #[error("{}: frame is {width}×{height}, larger than a GIF allows (65535×65535)\n  fix: write an APNG (.png) instead, or render smaller snapshots", path.display())]
    GifTooLarge { path: PathBuf, width: u32, height: u32 },
    #[error("{}: the output would overwrite one of its own frames\n  fix: choose another output name (not snap_NNNNN.png)", path.display())]
    OutputIsFrame { path: PathBuf },
    #[error("{}: cannot encode animation: {message}\n  fix: this is a bug if the frames are valid PNGs; please report it", path.display())]
    Encode { path: PathBuf, message: String },
    #[error("{}: cannot write animation: {source}\n  fix: check that the folder exists, is writable and has free space", path.display())]
    Write { path: PathBuf, source: std::io::Error },
}

/// The frame number of a `snap_NNNNN.png` name; `None` for any other file, so
/// that charts, CSVs or an earlier animation in the same folder are skipped.
fn frame_number(name: &str) -> Option<u64> {
    let digits = name.strip_prefix("snap_")?.strip_suffix(".png")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// The snapshots of a run folder in frame order. Sorted by frame number, not
/// by name, so that a run past frame 99999 (six digits) still plays in order.
pub fn snapshot_frames(dir: &Path) -> Result<Vec<PathBuf>, AnimateError> {
    let read_err = |source| AnimateError::ReadDir {
        dir: dir.to_path_buf(),
        source,
    };
    let mut found: Vec<(u64, String, PathBuf)> = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(read_err)? {
        let entry = entry.map_err(read_err)?;
        let Some(name) = entry.file_name().to_str().map(str::to_owned) else {
            continue;
        };
        let Some(n) = frame_number(&name) else { continue };
        if entry.path().is_file() {
            found.push((n, name, entry.path()));
        }
    }
    if found.is_empty() {
        return Err(AnimateError::NoSnapshots { dir: dir.to_path_buf() });
    }
    // The name breaks ties (snap_1.png vs snap_00001.png) so the order never
    // depends on the file system's listing order.
    found.sort();
    Ok(found.into_iter().map(|(_, _, p)| p).collect())
}

/// Encode `frames` into one animation at `out`; returns the number of frames
/// written. Sizes are checked from the PNG headers before any encoding, so a
/// stray frame from another run fails at once rather than after minutes.
pub fn animate(frames: &[PathBuf], out: &Path, opts: &AnimateOptions) -> Result<usize, AnimateError> {
    if !(opts.fps >= MIN_FPS && opts.fps <= MAX_FPS) {
        return Err(AnimateError::Fps {
            path: out.to_path_buf(),
            fps: opts.fps,
        });
    }
    if opts.format == AnimationFormat::Gif && opts.fps > MAX_GIF_FPS {
        return Err(AnimateError::GifFps {
            path: out.to_path_buf(),
            fps: opts.fps,
        });
    }
    let first = frames.first().ok_or_else(|| AnimateError::NoFrames { out: out.to_path_buf() })?;
    if let Ok(out_abs) = out.canonicalize() {
        if frames.iter().any(|f| f.canonicalize().is_ok_and(|f| f == out_abs)) {
            return Err(AnimateError::OutputIsFrame { path: out.to_path_buf() });
        }
    }
    let dims = |path: &Path| {
        image::image_dimensions(path).map_err(|source| AnimateError::Decode {
            path: path.to_path_buf(),
            source,
        })
    };
    let (width, height) = dims(first)?;
    for path in &frames[1..] {
        let (w, h) = dims(path)?;
        if (w, h) != (width, height) {
            return Err(AnimateError::SizeMismatch {
                path: path.clone(),
                width: w,
                height: h,
                first: first.clone(),
                first_width: width,
                first_height: height,
            });
        }
    }
    if opts.format == AnimationFormat::Gif && (width > u16::MAX as u32 || height > u16::MAX as u32) {
        return Err(AnimateError::GifTooLarge {
            path: first.clone(),
            width,
            height,
        });
    }

    let bytes = match opts.format {
        AnimationFormat::Gif => encode_gif(frames, out, opts, (width, height))?,
        AnimationFormat::Apng => encode_apng(frames, out, opts, (width, height))?,
    };
    super::write_atomic(out, &bytes).map_err(|source| AnimateError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    Ok(frames.len())
}

/// Decode one frame as RGB, re-checking its size: the file may have changed
/// since its header was read.
fn load_rgb(path: &Path, (width, height): (u32, u32), first: &Path) -> Result<image::RgbImage, AnimateError> {
    let img = image::open(path)
        .map_err(|source| AnimateError::Decode {
            path: path.to_path_buf(),
            source,
        })?
        .into_rgb8();
    if img.dimensions() != (width, height) {
        return Err(AnimateError::SizeMismatch {
            path: path.to_path_buf(),
            width: img.width(),
            height: img.height(),
            first: first.to_path_buf(),
            first_width: width,
            first_height: height,
        });
    }
    Ok(img)
}

/// GIF delays in centiseconds. Each frame ends at the rounded time of its
/// ideal end, so the rounding errors do not add up: at 30 fps the delays run
/// 3, 4, 3, 3, 4, 3, … and the whole animation lasts `n / fps` to 5 ms.
fn gif_delays_cs(n: usize, fps: f64) -> impl Iterator<Item = u16> {
    let end = move |i: usize| (100.0 * i as f64 / fps).round();
    (0..n).map(move |i| (end(i + 1) - end(i)).clamp(1.0, u16::MAX as f64) as u16)
}

fn encode_gif(frames: &[PathBuf], out: &Path, opts: &AnimateOptions, size: (u32, u32)) -> Result<Vec<u8>, AnimateError> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let enc_err = |e: image::ImageError| AnimateError::Encode {
        path: out.to_path_buf(),
        message: e.to_string(),
    };
    let mut bytes = Vec::new();
    {
        let mut encoder = GifEncoder::new_with_speed(&mut bytes, GIF_QUANT_SPEED);
        // Finite(0) writes no loop extension at all: play once.
        encoder
            .set_repeat(if opts.loop_forever { Repeat::Infinite } else { Repeat::Finite(0) })
            .map_err(enc_err)?;
        for (path, delay) in frames.iter().zip(gif_delays_cs(frames.len(), opts.fps)) {
            let rgba = image::DynamicImage::ImageRgb8(load_rgb(path, size, &frames[0])?).into_rgba8();
            let delay = image::Delay::from_numer_denom_ms(10 * delay as u32, 1);
            encoder.encode_frame(image::Frame::from_parts(rgba, 0, 0, delay)).map_err(enc_err)?;
        }
    }
    Ok(bytes)
}

/// The best fraction `num / den` for `x` with both at most `max`
/// (continued-fraction convergents), so that e.g. 29.97 fps is 2997/100
/// exactly rather than a rounded millisecond delay.
fn fraction(x: f64, max: u64) -> (u64, u64) {
    let (mut h0, mut h1) = (0u64, 1u64);
    let (mut k0, mut k1) = (1u64, 0u64);
    let mut best = (x.round().max(1.0) as u64, 1u64);
    let mut r = x;
    for _ in 0..64 {
        let a = r.floor();
        let Some(h) = (a as u64).checked_mul(h1).and_then(|v| v.checked_add(h0)) else {
            break;
        };
        let Some(k) = (a as u64).checked_mul(k1).and_then(|v| v.checked_add(k0)) else {
            break;
        };
        if h > max || k > max {
            break;
        }
        (h0, h1, k0, k1) = (h1, h, k1, k);
        if h > 0 {
            best = (h, k);
            if (h as f64 / k as f64 - x).abs() <= x * 1e-9 {
                break;
            }
        }
        let frac = r - a;
        if frac < 1e-12 {
            break;
        }
        r = 1.0 / frac;
    }
    best
}

fn encode_apng(frames: &[PathBuf], out: &Path, opts: &AnimateOptions, (width, height): (u32, u32)) -> Result<Vec<u8>, AnimateError> {
    let enc_err = |e: png::EncodingError| AnimateError::Encode {
        path: out.to_path_buf(),
        message: e.to_string(),
    };
    let num_frames = u32::try_from(frames.len()).map_err(|_| AnimateError::Encode {
        path: out.to_path_buf(),
        message: "more than 2^32 frames".into(),
    })?;
    // One frame lasts 1/fps s = den/num for fps ≈ num/den.
    let (fps_num, fps_den) = fraction(opts.fps, u16::MAX as u64);
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_animated(num_frames, if opts.loop_forever { 0 } else { 1 }).map_err(enc_err)?;
        encoder.set_frame_delay(fps_den as u16, fps_num as u16).map_err(enc_err)?;
        // Every frame is whole and opaque: replace, never blend with the last.
        encoder.set_blend_op(png::BlendOp::Source).map_err(enc_err)?;
        encoder.set_dispose_op(png::DisposeOp::None).map_err(enc_err)?;
        let mut writer = encoder.write_header().map_err(enc_err)?;
        for path in frames {
            let img = load_rgb(path, (width, height), &frames[0])?;
            writer.write_image_data(img.as_raw()).map_err(enc_err)?;
        }
        writer.finish().map_err(enc_err)?;
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_numbers() {
        assert_eq!(frame_number("snap_00042.png"), Some(42));
        assert_eq!(frame_number("snap_123456.png"), Some(123456));
        assert_eq!(frame_number("snap_.png"), None);
        assert_eq!(frame_number("snap_0001a.png"), None);
        assert_eq!(frame_number("snap_00001.png.partial"), None);
        assert_eq!(frame_number("chart.png"), None);
    }

    #[test]
    fn fractions() {
        assert_eq!(fraction(30.0, 65535), (30, 1));
        assert_eq!(fraction(29.97, 65535), (2997, 100));
        assert_eq!(fraction(0.01, 65535), (1, 100));
        assert_eq!(fraction(100.0, 65535), (100, 1));
        // The next convergent, 103993/33102, does not fit in 16 bits.
        assert_eq!(fraction(std::f64::consts::PI, 65535), (355, 113));
    }

    #[test]
    fn gif_delays_do_not_drift() {
        let d: Vec<u16> = gif_delays_cs(6, 30.0).collect();
        assert_eq!(d, [3, 4, 3, 3, 4, 3]);
        assert!(gif_delays_cs(1000, 50.0).all(|d| d == 2));
        let total: u32 = gif_delays_cs(1000, 7.0).map(u32::from).sum();
        assert_eq!(total, (100_000.0f64 / 7.0).round() as u32);
    }
}

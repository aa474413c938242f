//! Animations of snapshots: frame order, APNG exact round trip, GIF close
//! round trip, delays, and errors that leave no file behind.

use image::{AnimationDecoder, Rgb, RgbImage};
use mmpm::output::animate::{animate, snapshot_frames, AnimateError, AnimateOptions, AnimationFormat};
use std::path::{Path, PathBuf};

const W: u32 = 64;
const H: u32 = 48;

/// A flat background with a frame-specific pattern in a second colour, like a
/// snapshot's flat materials on white.
fn synthetic(k: u32) -> RgbImage {
    let bg = [[255, 255, 255], [0, 114, 178], [230, 159, 0]][k as usize % 3];
    let fg = [[213, 94, 0], [0, 158, 115], [86, 180, 233]][k as usize % 3];
    RgbImage::from_fn(W, H, |x, y| {
        let on = match k {
            0 => x < W / 2,                                                 // left half
            1 => (x / 8 + y / 8) % 2 == 0,                                  // checkerboard
            _ => (x as i32 - 32).pow(2) + (y as i32 - 24).pow(2) < 15 * 15, // disc
        };
        Rgb(if on { fg } else { bg })
    })
}

/// Three frames numbered 0, 1, 10 (a gap, as after a removed frame) plus
/// files that must be skipped.
fn run_folder() -> (tempfile::TempDir, Vec<RgbImage>) {
    let dir = tempfile::tempdir().unwrap();
    let imgs: Vec<RgbImage> = (0..3).map(synthetic).collect();
    imgs[0].save(dir.path().join("snap_00000.png")).unwrap();
    imgs[1].save(dir.path().join("snap_00001.png")).unwrap();
    imgs[2].save(dir.path().join("snap_00010.png")).unwrap();
    std::fs::write(dir.path().join("history.csv"), "t\n0\n").unwrap();
    imgs[0].save(dir.path().join("chart.png")).unwrap();
    std::fs::write(dir.path().join("snap_00002.png.partial"), b"junk").unwrap();
    (dir, imgs)
}

fn opts(format: AnimationFormat, fps: f64) -> AnimateOptions {
    AnimateOptions {
        fps,
        format,
        loop_forever: true,
    }
}

/// Names in the folder, sorted, to check that nothing was left behind.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    v.sort();
    v
}

#[test]
fn frames_in_numeric_order_and_others_ignored() {
    let (dir, _) = run_folder();
    let frames = snapshot_frames(dir.path()).unwrap();
    let got: Vec<&str> = frames.iter().map(|p| p.file_name().unwrap().to_str().unwrap()).collect();
    assert_eq!(got, ["snap_00000.png", "snap_00001.png", "snap_00010.png"]);
    // Past five digits the number, not the name, decides.
    synthetic(0).save(dir.path().join("snap_100000.png")).unwrap();
    synthetic(0).save(dir.path().join("snap_99999.png")).unwrap();
    let frames = snapshot_frames(dir.path()).unwrap();
    let last: Vec<&str> = frames[3..].iter().map(|p| p.file_name().unwrap().to_str().unwrap()).collect();
    assert_eq!(last, ["snap_99999.png", "snap_100000.png"]);
}

#[test]
fn format_from_extension() {
    assert_eq!(AnimationFormat::from_path(Path::new("a/run.gif")), Some(AnimationFormat::Gif));
    assert_eq!(AnimationFormat::from_path(Path::new("run.GIF")), Some(AnimationFormat::Gif));
    assert_eq!(AnimationFormat::from_path(Path::new("run.png")), Some(AnimationFormat::Apng));
    assert_eq!(AnimationFormat::from_path(Path::new("run.apng")), Some(AnimationFormat::Apng));
    assert_eq!(AnimationFormat::from_path(Path::new("run.mp4")), None);
    assert_eq!(AnimationFormat::from_path(Path::new("run")), None);
}

#[test]
fn apng_is_lossless_with_fps_delays() {
    let (dir, imgs) = run_folder();
    let frames = snapshot_frames(dir.path()).unwrap();
    let out = dir.path().join("anim.png");
    assert_eq!(animate(&frames, &out, &opts(AnimationFormat::Apng, 10.0)).unwrap(), 3);
    assert!(!names(dir.path()).iter().any(|n| n.starts_with("anim.png.")), "{:?}", names(dir.path()));

    let file = std::io::BufReader::new(std::fs::File::open(&out).unwrap());
    let mut reader = png::Decoder::new(file).read_info().unwrap();
    let actl = reader.info().animation_control.expect("acTL chunk");
    assert_eq!(actl.num_frames, 3);
    assert_eq!(actl.num_plays, 0, "loops forever");
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    for img in &imgs {
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (W, H));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        let fctl = reader.info().frame_control.expect("fcTL chunk");
        assert_eq!((fctl.delay_num, fctl.delay_den), (1, 10));
        assert_eq!((fctl.x_offset, fctl.y_offset, fctl.width, fctl.height), (0, 0, W, H));
        assert!(buf[..info.buffer_size()] == *img.as_raw(), "frame pixels differ");
    }

    // A plain PNG viewer still shows the first frame.
    assert_eq!(image::open(&out).unwrap().into_rgb8(), imgs[0]);

    // Play once, and a frame rate that is not a whole number stays exact.
    let once = AnimateOptions {
        loop_forever: false,
        ..opts(AnimationFormat::Apng, 29.97)
    };
    animate(&frames, &out, &once).unwrap();
    let mut reader = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap()))
        .read_info()
        .unwrap();
    assert_eq!(reader.info().animation_control.unwrap().num_plays, 1);
    reader.next_frame(&mut buf).unwrap();
    let fctl = reader.info().frame_control.unwrap();
    assert_eq!((fctl.delay_num, fctl.delay_den), (100, 2997));
}

fn gif_frames(path: &Path) -> Vec<image::Frame> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    image::codecs::gif::GifDecoder::new(file).unwrap().into_frames().collect_frames().unwrap()
}

#[test]
fn gif_round_trip() {
    let (dir, imgs) = run_folder();
    let frames = snapshot_frames(dir.path()).unwrap();
    let out = dir.path().join("anim.gif");
    assert_eq!(animate(&frames, &out, &opts(AnimationFormat::Gif, 10.0)).unwrap(), 3);
    assert!(!names(dir.path()).iter().any(|n| n.starts_with("anim.gif.")), "{:?}", names(dir.path()));

    let decoded = gif_frames(&out);
    assert_eq!(decoded.len(), 3);
    for (frame, img) in decoded.iter().zip(&imgs) {
        assert_eq!(frame.delay().numer_denom_ms(), (100, 1));
        let buf = frame.buffer();
        assert_eq!(buf.dimensions(), (W, H));
        let worst = buf
            .pixels()
            .zip(img.pixels())
            .flat_map(|(a, b)| (0..3).map(move |c| (a[c] as i32 - b[c] as i32).abs()))
            .max()
            .unwrap();
        assert!(worst <= 3, "GIF colour off by {worst} levels");
        assert!(buf.pixels().all(|p| p[3] == 255), "GIF frames are opaque");
    }
    // The loop extension is there (NETSCAPE2.0, 0 = forever).
    let bytes = std::fs::read(&out).unwrap();
    assert!(bytes.windows(11).any(|w| w == b"NETSCAPE2.0"));

    // 30 fps: centisecond delays alternate so that the total stays n / fps.
    let once = AnimateOptions {
        loop_forever: false,
        ..opts(AnimationFormat::Gif, 30.0)
    };
    animate(&frames, &out, &once).unwrap();
    let bytes = std::fs::read(&out).unwrap();
    assert!(!bytes.windows(11).any(|w| w == b"NETSCAPE2.0"), "play once: no loop extension");
    let ms: Vec<u32> = gif_frames(&out).iter().map(|f| f.delay().numer_denom_ms().0).collect();
    assert_eq!(ms, [30, 40, 30]);
}

/// The error, checked to leave neither the output nor its `.partial`.
fn fails(frames: &[PathBuf], out: &Path, opts: &AnimateOptions) -> AnimateError {
    let err = animate(frames, out, opts).unwrap_err();
    let dir = out.parent().unwrap();
    let stem = out.file_name().unwrap().to_str().unwrap();
    let left: Vec<String> = names(dir).into_iter().filter(|n| n.starts_with(stem)).collect();
    assert!(left.is_empty(), "left behind after error: {left:?}");
    let msg = err.to_string();
    assert!(msg.contains("\n  fix: "), "no fix in: {msg}");
    err
}

#[test]
fn errors_name_the_file_and_leave_nothing() {
    // Empty folder (or one with only other files).
    let empty = tempfile::tempdir().unwrap();
    std::fs::write(empty.path().join("history.csv"), "t\n").unwrap();
    let err = snapshot_frames(empty.path()).unwrap_err();
    assert!(matches!(err, AnimateError::NoSnapshots { .. }));
    let msg = err.to_string();
    assert!(msg.contains(&empty.path().display().to_string()), "{msg}");
    assert!(msg.contains("--no-snapshots") && msg.contains("[output] snapshots = true"), "{msg}");
    assert!(matches!(snapshot_frames(&empty.path().join("missing")), Err(AnimateError::ReadDir { .. })));

    let (dir, _) = run_folder();
    let frames = snapshot_frames(dir.path()).unwrap();
    for format in [AnimationFormat::Gif, AnimationFormat::Apng] {
        let out = dir.path().join(if format == AnimationFormat::Gif { "anim.gif" } else { "anim.png" });

        // Frame rates out of range, NaN included.
        for fps in [0.0, -1.0, 100.5, f64::NAN, f64::INFINITY] {
            let err = fails(&frames, &out, &opts(format, fps));
            assert!(matches!(err, AnimateError::Fps { .. }), "{fps}: {err}");
        }
        // No frames at all.
        assert!(matches!(fails(&[], &out, &opts(format, 10.0)), AnimateError::NoFrames { .. }));

        // A frame of another size, named in the error.
        let odd = dir.path().join("snap_00011.png");
        RgbImage::new(W + 1, H).save(&odd).unwrap();
        let mut mixed = frames.clone();
        mixed.push(odd.clone());
        let err = fails(&mixed, &out, &opts(format, 10.0));
        assert!(matches!(err, AnimateError::SizeMismatch { .. }), "{err}");
        let msg = err.to_string();
        assert!(
            msg.starts_with(&odd.display().to_string()) && msg.contains("65×48") && msg.contains("64×48"),
            "{msg}"
        );
        std::fs::remove_file(&odd).unwrap();

        // A broken frame, named in the error.
        let broken = dir.path().join("snap_00012.png");
        std::fs::write(&broken, b"not a png").unwrap();
        let mut with_broken = frames.clone();
        with_broken.push(broken.clone());
        let err = fails(&with_broken, &out, &opts(format, 10.0));
        assert!(matches!(err, AnimateError::Decode { .. }), "{err}");
        assert!(err.to_string().starts_with(&broken.display().to_string()));
        std::fs::remove_file(&broken).unwrap();
    }

    // GIF delays under 2 cs are stretched by browsers: refused.
    let out = dir.path().join("anim.gif");
    assert!(matches!(fails(&frames, &out, &opts(AnimationFormat::Gif, 60.0)), AnimateError::GifFps { .. }));
    animate(&frames, &dir.path().join("anim.png"), &opts(AnimationFormat::Apng, 60.0)).unwrap();

    // Writing over one of the frames is refused, and the frame is untouched.
    let before = std::fs::read(&frames[1]).unwrap();
    let err = animate(&frames, &frames[1], &opts(AnimationFormat::Apng, 10.0)).unwrap_err();
    assert!(matches!(err, AnimateError::OutputIsFrame { .. }), "{err}");
    assert_eq!(std::fs::read(&frames[1]).unwrap(), before);

    // An output folder that does not exist: a write error, nothing created.
    let out = dir.path().join("no_such_dir").join("anim.gif");
    let err = animate(&frames, &out, &opts(AnimationFormat::Gif, 10.0)).unwrap_err();
    assert!(matches!(err, AnimateError::Write { .. }), "{err}");
    assert!(!dir.path().join("no_such_dir").exists());
}

#[test]
fn gif_keeps_flat_colours_when_quantising() {
    // Over 256 colours (a 2-D gradient like a colour bar plus anti-aliased
    // edges) forces NeuQuant; the flat regions must still come out close.
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (200u32, 120u32);
    let img = RgbImage::from_fn(w, h, |x, y| {
        if x >= 150 {
            let (s, t) = ((x - 150) as f32 / 49.0, y as f32 / 119.0);
            Rgb([(68.0 + 185.0 * t) as u8, (1.0 + 230.0 * s * t) as u8, (84.0 + 60.0 * s) as u8])
        } else if x < 75 {
            Rgb([0, 114, 178])
        } else {
            Rgb([255, 255, 255])
        }
    });
    img.save(dir.path().join("snap_00000.png")).unwrap();
    img.save(dir.path().join("snap_00001.png")).unwrap();
    let frames = snapshot_frames(dir.path()).unwrap();
    let out = dir.path().join("anim.gif");
    animate(&frames, &out, &opts(AnimationFormat::Gif, 10.0)).unwrap();
    let decoded = gif_frames(&out);
    assert_eq!(decoded.len(), 2);
    let (mut flat, mut bar, mut sum, mut n) = (0, 0, 0, 0);
    for ((x, _, a), b) in decoded[0].buffer().enumerate_pixels().zip(img.pixels()) {
        let d = (0..3).map(|c| (a[c] as i32 - b[c] as i32).abs()).max().unwrap();
        if x >= 150 {
            bar = bar.max(d);
            sum += d;
            n += 1;
        } else {
            flat = flat.max(d);
        }
    }
    let mean = sum as f64 / n as f64;
    eprintln!("GIF quantisation error: flat {flat}, gradient max {bar}, mean {mean:.1} levels");
    assert!(flat <= 3, "flat colours off by {flat} levels");
    // Measured: speed 10 gives max 47, mean 10.5 on this harsh 2-D gradient
    // (speed 1: 19 / 6.5; speed 30: 78 / 18.3).
    assert!(bar <= 64 && mean <= 14.0, "gradient off by {bar} levels (mean {mean:.1})");
}

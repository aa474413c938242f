//! PNG snapshots: layout, palette colours, solid bodies, colour bars,
//! determinism, atomic writes and a million particles (their render time is
//! measured in `cli/benches/snapshot.rs`, not asserted here). Set
//! MMPM_SNAPSHOT_OUT=dir to keep the pictures for a look.

#[path = "common/lattice.rs"]
mod lattice;

use lattice::lattice;
use mmpm::model::Particle;
use mmpm::output::snapshot::{self, Layout, SnapshotStyle};
use mmpm::scene::SnapshotColor;
use mmpm::{Model, Scene};
use std::path::Path;

const SCENE: &str = r#"
[run]
end_time = 1e-3
output_interval = 1e-3
[grid]
origin = [0.0, 0.0]
size = [1.0, 0.5]
cell = 0.05
[[material]]
name = "steel"
kind = "elastic"
E = 1e6
nu = 0.3
rho = 1000
[[material]]
name = "rubber"
kind = "elastic"
E = 1e5
nu = 0.3
rho = 1000
[[body]]
material = "steel"
shape = { rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }
[[body]]
material = "rubber"
shape = { disk = { center = [0.7, 0.25], radius = 0.15 } }
# Filled cells: the solid-colour checks below need squares that tile the disk.
lattice = "grid"
"#;

const BLUE: [u8; 3] = [0, 114, 178];
const ORANGE: [u8; 3] = [230, 159, 0];
const WHITE: [u8; 3] = [255, 255, 255];

fn model() -> Model {
    let scene = Scene::parse(SCENE, "snap.toml").expect("scene parses");
    Model::build(&scene).expect("model builds")
}

fn style(color: SnapshotColor) -> SnapshotStyle {
    SnapshotStyle {
        color,
        width: 800,
        speed_range: None,
        stress_range: None,
    }
}

fn keep(name: &str, img: &image::RgbImage) {
    if let Some(dir) = std::env::var_os("MMPM_SNAPSHOT_OUT") {
        let dir = Path::new(&dir);
        std::fs::create_dir_all(dir).unwrap();
        snapshot::write_png(&dir.join(name), img).unwrap();
    }
}

fn pixel_at(img: &image::RgbImage, lay: &Layout, p: [f64; 2]) -> [u8; 3] {
    let q = lay.to_pixel(p);
    img.get_pixel(q[0] as u32, q[1] as u32).0
}

/// Every pixel whose square lies inside [lo, hi] (domain coordinates) has colour c.
fn assert_solid(img: &image::RgbImage, lay: &Layout, lo: [f64; 2], hi: [f64; 2], c: [u8; 3], what: &str) {
    let a = lay.to_pixel([lo[0], hi[1]]);
    let b = lay.to_pixel([hi[0], lo[1]]);
    let mut n = 0;
    for j in a[1].ceil() as u32..b[1].floor() as u32 {
        for i in a[0].ceil() as u32..b[0].floor() as u32 {
            assert_eq!(img.get_pixel(i, j).0, c, "{what}: pixel ({i}, {j}) inside the body");
            n += 1;
        }
    }
    assert!(n > 100, "{what}: only {n} pixels checked");
}

#[test]
fn material_snapshot_layout_colours_and_png() {
    let model = model();
    assert_eq!(snapshot::material_colors(&model), vec![BLUE, ORANGE]);
    let st = SnapshotStyle::from_output(&model.scene.output);
    assert_eq!(st, style(SnapshotColor::Material));
    let lay = Layout::new(&model, &st);
    let img = snapshot::render(&model, &model.particles, &[], 1.234e-3, &st);
    keep("material.png", &img);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("snap_00000.png");
    snapshot::write_png(&path, &img).unwrap();
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("snap_00000.png")], "no temporary file left behind");
    let back = image::open(&path).unwrap().to_rgb8();
    assert_eq!(back, img);

    // Size: 800 wide; the domain box keeps the 2:1 aspect ratio; a label strip below.
    assert_eq!((back.width(), back.height()), (800, lay.height));
    assert_eq!(lay.width, 800);
    assert!(lay.plot_w >= 760 && lay.plot_w <= 800, "plot width {}", lay.plot_w);
    assert!(
        (lay.plot_w as f64 / 2.0 - lay.plot_h as f64).abs() <= 0.5,
        "aspect: {} x {}",
        lay.plot_w,
        lay.plot_h
    );
    assert!(lay.strip_y > lay.plot_y + lay.plot_h);
    assert!(
        lay.height > lay.strip_y + 7 * lay.text_scale && lay.height < lay.strip_y + 60,
        "strip of one row: height {}",
        lay.height
    );
    assert!(lay.colorbar.is_none());

    // Body centres have their palette colour; a point between the bodies is background.
    assert_eq!(pixel_at(&back, &lay, [0.25, 0.2]), BLUE);
    assert_eq!(pixel_at(&back, &lay, [0.7, 0.25]), ORANGE);
    assert_eq!(pixel_at(&back, &lay, [0.525, 0.425]), WHITE);
    assert_eq!(pixel_at(&back, &lay, [0.025, 0.025]), WHITE);
    // Solid: no seam between particles anywhere inside the rectangle.
    let px = 1.0 / lay.scale[0];
    assert_solid(&back, &lay, [0.1 + px, 0.1 + px], [0.4 - px, 0.3 - px], BLUE, "steel");
    assert_solid(&back, &lay, [0.62, 0.17], [0.78, 0.33], ORANGE, "rubber");
    // The legend strip holds the swatches.
    let strip: Vec<[u8; 3]> = (lay.strip_y..lay.height)
        .flat_map(|j| (0..800).map(move |i| (i, j)))
        .map(|(i, j)| back.get_pixel(i, j).0)
        .collect();
    assert!(strip.contains(&BLUE) && strip.contains(&ORANGE), "legend swatches");
    assert!(strip.iter().filter(|c| c[0] < 60 && c[1] < 60 && c[2] < 60).count() > 200, "legend text");
}

fn excited(model: &Model) -> Vec<Particle> {
    model
        .particles
        .iter()
        .map(|p| {
            let mut p = *p;
            let x = p.position();
            p.v = [x[0] * 2.0, -x[1]];
            p.stress = [1e4 * x[0], -2e3 * x[1], 5e2 * (x[0] - x[1]), 3e3];
            p
        })
        .collect()
}

#[test]
fn speed_and_stress_modes_have_a_colour_bar() {
    let model = model();
    let parts = excited(&model);
    for (mode, name) in [(SnapshotColor::Speed, "speed.png"), (SnapshotColor::Stress, "stress.png")] {
        let st = style(mode);
        let lay = Layout::new(&model, &st);
        let img = snapshot::render(&model, &parts, &[], 5e-4, &st);
        keep(name, &img);
        assert_eq!((img.width(), img.height()), (800, lay.height));
        assert!((lay.plot_w as f64 / 2.0 - lay.plot_h as f64).abs() <= 0.5);
        let [bx, by, bw, bh] = lay.colorbar.expect("colour bar");
        assert!(bx > lay.plot_x + lay.plot_w && bx + bw < 800 && bh > 100);
        let mid = bx + bw / 2;
        assert_eq!(img.get_pixel(mid, by).0, snapshot::colormap(1.0), "{name}: bar top");
        assert_eq!(img.get_pixel(mid, by + bh - 1).0, snapshot::colormap(0.0), "{name}: bar bottom");
        // Bodies are drawn in colormap colours, none in the material palette.
        let c = pixel_at(&img, &lay, [0.25, 0.2]);
        assert!(c != BLUE && c != WHITE, "{name}: steel centre {c:?}");
        // Both ends of the colour map occur in the bodies (the range is this frame's).
        let plot: Vec<[u8; 3]> = (lay.plot_y..lay.plot_y + lay.plot_h)
            .flat_map(|j| (lay.plot_x..lay.plot_x + lay.plot_w).map(move |i| (i, j)))
            .map(|(i, j)| img.get_pixel(i, j).0)
            .collect();
        let near = |a: [u8; 3], b: [u8; 3]| a.iter().zip(b).all(|(x, y)| (*x as i32 - y as i32).abs() <= 12);
        assert!(plot.iter().any(|&p| near(p, snapshot::colormap(0.0))), "{name}: low end used");
        assert!(plot.iter().any(|&p| near(p, snapshot::colormap(1.0))), "{name}: high end used");
    }
    // Fixed limits clamp: everything above the range is the top colour.
    let st = SnapshotStyle {
        color: SnapshotColor::Speed,
        width: 800,
        speed_range: Some((0.0, 1e-6)),
        stress_range: None,
    };
    let lay = Layout::new(&model, &st);
    let img = snapshot::render(&model, &parts, &[], 5e-4, &st);
    assert_eq!(pixel_at(&img, &lay, [0.25, 0.2]), snapshot::colormap(1.0));
    // At rest, a per-frame range is degenerate: still renders, all at the low end.
    let img = snapshot::render(&model, &model.particles, &[], 0.0, &style(SnapshotColor::Stress));
    assert_eq!(
        pixel_at(&img, &Layout::new(&model, &style(SnapshotColor::Stress)), [0.7, 0.25]),
        snapshot::colormap(0.0)
    );
}

#[test]
fn rendering_is_deterministic() {
    let model = model();
    let parts = excited(&model);
    let dir = tempfile::tempdir().unwrap();
    for mode in [SnapshotColor::Material, SnapshotColor::Speed, SnapshotColor::Stress] {
        let st = style(mode);
        let a = snapshot::render(&model, &parts, &[], 1e-3, &st);
        let b = snapshot::render(&model, &parts, &[], 1e-3, &st);
        assert_eq!(a.as_raw(), b.as_raw());
        let (pa, pb) = (dir.path().join("a.png"), dir.path().join("b.png"));
        snapshot::write_png(&pa, &a).unwrap();
        snapshot::write_png(&pb, &b).unwrap();
        assert_eq!(std::fs::read(&pa).unwrap(), std::fs::read(&pb).unwrap(), "{mode:?}: PNG bytes");
    }
    // The same on a one-thread pool: the band split, not the thread count, fixes the order.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let st = style(SnapshotColor::Stress);
    let one = pool.install(|| snapshot::render(&model, &parts, &[], 1e-3, &st));
    assert_eq!(one, snapshot::render(&model, &parts, &[], 1e-3, &st));
}

#[test]
fn deformed_particles_tile_without_gaps() {
    // Rotate and shear the steel block about its centre: F = R·S, positions x0 → c + F(x0 − c).
    let model = model();
    let (ang, shear) = (25f32.to_radians(), 0.3f32);
    let f = {
        let (c, s) = (ang.cos(), ang.sin());
        // R · [[1, shear], [0, 1]], row major.
        [c, c * shear - s, s, s * shear + c]
    };
    let centre = [0.25f32, 0.2];
    let parts: Vec<Particle> = model
        .particles
        .iter()
        .map(|p| {
            let mut p = *p;
            if p.material == 0 {
                let x = p.position();
                let d = [x[0] - centre[0], x[1] - centre[1]];
                let nx = [centre[0] + f[0] * d[0] + f[1] * d[1], centre[1] + f[2] * d[0] + f[3] * d[1]];
                p.u = [nx[0] - p.x0[0], nx[1] - p.x0[1]];
                p.disp_grad = [f[0] - 1.0, f[1], f[2], f[3] - 1.0];
            }
            p
        })
        .collect();
    let st = style(SnapshotColor::Material);
    let lay = Layout::new(&model, &st);
    let img = snapshot::render(&model, &parts, &[], 0.0, &st);
    keep("deformed.png", &img);
    // A disk well inside the deformed block is solid blue.
    let r = 0.06;
    let c = lay.to_pixel([centre[0] as f64, centre[1] as f64]);
    let rp = r * lay.scale[0];
    let mut n = 0;
    for j in (c[1] - rp) as u32..(c[1] + rp) as u32 {
        for i in (c[0] - rp) as u32..(c[0] + rp) as u32 {
            if (i as f64 + 0.5 - c[0]).hypot(j as f64 + 0.5 - c[1]) < rp {
                assert_eq!(img.get_pixel(i, j).0, BLUE, "pixel ({i}, {j})");
                n += 1;
            }
        }
    }
    assert!(n > 1000);
    // The block's area is kept: count blue-ish coverage against det F · area (det = 1).
    let cov: f64 = img.pixels().map(|p| p.0).filter(|p| p[2] > p[0] + 40 && p[2] > p[1]).count() as f64;
    let expect = 0.3 * 0.2 * lay.scale[0] * lay.scale[1];
    assert!((cov / expect - 1.0).abs() < 0.03, "blue pixels {cov} vs area {expect}");
}

#[test]
fn write_png_errors_name_the_path() {
    let model = model();
    let img = snapshot::render(&model, &model.particles, &[], 0.0, &style(SnapshotColor::Material));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("missing").join("snap.png");
    let err = snapshot::write_png(&path, &img).unwrap_err();
    assert!(err.to_string().contains(&path.display().to_string()), "{err}");
    // Overwriting an existing snapshot replaces it whole.
    let ok = dir.path().join("snap.png");
    std::fs::write(&ok, b"old").unwrap();
    snapshot::write_png(&ok, &img).unwrap();
    assert_eq!(image::open(&ok).unwrap().to_rgb8(), img);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn renders_a_million_particles() {
    // No timing here (a loaded machine would fail it): `cargo bench -p mmpm-cli --bench snapshot`.
    for n in [316usize, 1000] {
        let (model, parts) = lattice(n);
        for mode in [SnapshotColor::Material, SnapshotColor::Stress] {
            let st = style(mode);
            let img = snapshot::render(&model, &parts, &[], 0.0, &st);
            let lay = Layout::new(&model, &st);
            assert_eq!((img.width(), img.height()), (lay.width, lay.height), "{n} {mode:?}");
            if n == 1000 {
                keep(&format!("lattice_{mode:?}.png"), &img);
                // A full lattice leaves no white pixel in the domain box.
                for j in lay.plot_y..lay.plot_y + lay.plot_h {
                    for i in lay.plot_x..lay.plot_x + lay.plot_w {
                        assert_ne!(img.get_pixel(i, j).0, WHITE, "({i}, {j})");
                    }
                }
            }
        }
    }
}

#[test]
fn odd_sizes_and_shapes_render() {
    // Tall, wide and tiny pictures, and particles with broken values.
    for (size, cell, width) in [
        ("[0.2, 1.0]", 0.05, 800u32),
        ("[2.0, 0.1]", 0.05, 800),
        ("[1.0, 0.5]", 0.05, 64),
        ("[1.0, 0.5]", 0.05, 3000),
    ] {
        let text = SCENE.replace("size = [1.0, 0.5]\ncell = 0.05", &format!("size = {size}\ncell = {cell}"));
        let text = text.replace("rect = { min = [0.1, 0.1], max = [0.4, 0.3] }", "rect = { min = [0.0, 0.0], max = [0.1, 0.1] }");
        let text = text.replace(
            "disk = { center = [0.7, 0.25], radius = 0.15 }",
            "disk = { center = [0.15, 0.05], radius = 0.05 }",
        );
        let scene = Scene::parse(&text, "odd.toml").expect("scene parses");
        let model = Model::build(&scene).expect("model builds");
        let mut parts = model.particles.clone();
        parts[0].u = [f32::NAN, 0.0];
        parts[1].stress = [f32::INFINITY, 0.0, 0.0, 0.0];
        parts[2].disp_grad = [1e3 - 1.0, 0.0, 0.0, 1e3 - 1.0];
        parts[3].material = 99;
        for mode in [SnapshotColor::Material, SnapshotColor::Speed, SnapshotColor::Stress] {
            let st = SnapshotStyle {
                color: mode,
                width,
                speed_range: None,
                stress_range: None,
            };
            let lay = Layout::new(&model, &st);
            let img = snapshot::render(&model, &parts, &[], 2.5e-2, &st);
            assert_eq!((img.width(), img.height()), (width, lay.height), "{size} {width} {mode:?}");
            // The domain keeps its aspect: pixels per metre along x and y agree to
            // within the half pixel that rounding the derived side leaves over the
            // domain, and the plot box lies inside the picture.
            let g = &model.scene.grid;
            let (lx, ly) = (g.max()[0] - g.origin[0], g.max()[1] - g.origin[1]);
            let px = (lay.scale[0] - lay.scale[1]).abs() * lx.min(ly);
            assert!(
                px <= 0.5 + 1e-9,
                "{size} {width} {mode:?}: scales {:?} differ by {px} px over the domain",
                lay.scale
            );
            assert!(
                lay.plot_x + lay.plot_w <= img.width() && lay.plot_y + lay.plot_h <= img.height(),
                "{size} {width} {mode:?}"
            );
            if width == 800 {
                keep(&format!("odd_{}_{mode:?}.png", size.replace([',', ' ', '[', ']', '.'], "")), &img);
            }
        }
    }
}

/// `plastic_strain` colouring: plastic particles by their equivalent plastic
/// strain (the colour bar's ends at the frame's least and most), the others
/// grey.
#[test]
fn plastic_strain_colouring() {
    let text = SCENE.replacen("kind = \"elastic\"", "kind = \"plastic\"\nyield_stress = 1e4", 1);
    let model = Model::build(&Scene::parse(&text, "snap.toml").unwrap()).unwrap();
    assert!(model.has_plastic());
    // ε̄ grows with x over the plastic block.
    let plastic: Vec<[f32; 4]> = model.particles.iter().map(|p| [0.0, 0.0, 0.0, p.x0[0]]).collect();
    let st = style(SnapshotColor::PlasticStrain);
    let lay = Layout::new(&model, &st);
    let img = snapshot::render(&model, &model.particles, &plastic, 0.0, &st);
    assert!(lay.colorbar.is_some(), "plastic_strain mode has a colour bar");
    let near = |a: [u8; 3], b: [u8; 3]| a.iter().zip(b).all(|(x, y)| (*x as i32 - y as i32).abs() <= 12);
    // The block's left end is near the low end of the colour map, its right end near the high end.
    assert!(
        near(pixel_at(&img, &lay, [0.11, 0.2]), snapshot::colormap(0.0)),
        "{:?}",
        pixel_at(&img, &lay, [0.11, 0.2])
    );
    assert!(
        near(pixel_at(&img, &lay, [0.39, 0.2]), snapshot::colormap(1.0)),
        "{:?}",
        pixel_at(&img, &lay, [0.39, 0.2])
    );
    // The elastic disk is grey.
    assert_eq!(pixel_at(&img, &lay, [0.7, 0.25]), snapshot::ELASTIC_COLOR);
}

/// `body` colouring: two bodies of one material in their own fields
/// (`fields = "body"`) get the palette's first two colours, where colouring
/// by material paints both with the first; no colour bar.
#[test]
fn body_colouring_tells_bodies_of_one_material_apart() {
    let text = SCENE.replacen("material = \"rubber\"", "material = \"steel\"", 1).replacen(
        "[[material]]\nname = \"rubber\"\nkind = \"elastic\"\nE = 1e5\nnu = 0.3\nrho = 1000\n",
        "",
        1,
    ) + "[multimaterial]\nfields = \"body\"\n[[contact]]\nlaw = \"frictionless\"\n";
    let model = Model::build(&Scene::parse(&text, "snap.toml").unwrap()).unwrap();
    assert_eq!(model.fields.len(), 2);
    assert_eq!(model.scene.materials.len(), 1);
    for (mode, disk) in [(SnapshotColor::Body, ORANGE), (SnapshotColor::Material, BLUE)] {
        let st = style(mode);
        let lay = Layout::new(&model, &st);
        assert!(lay.colorbar.is_none(), "{mode:?} has no colour bar");
        let img = snapshot::render(&model, &model.particles, &[], 0.0, &st);
        keep(&format!("body_{mode:?}"), &img);
        assert_solid(&img, &lay, [0.12, 0.12], [0.38, 0.28], BLUE, "block");
        assert_solid(&img, &lay, [0.62, 0.18], [0.78, 0.32], disk, "disk");
    }
}

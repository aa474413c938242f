//! The memory budget (issue 11, item 1): a scene's memory is estimated from the
//! scene alone, before anything large is allocated, and a scene over the budget
//! is refused with the estimate, the budget, the main consumer and the fix.

mod common;

use common::GOOD;

use mmpm::model::{memory_estimate, parse_memory_size, MemoryBudget, KEPT_POSITION_BYTES, MEMORY_LIMIT_VAR};
use mmpm::{Model, Scene, SceneError};
use std::sync::Mutex;
use std::time::Instant;

/// Tests that read or set MMPM_MEMORY_LIMIT (or build models, which read it) hold this.
static ENV: Mutex<()> = Mutex::new(());

fn env_lock() -> std::sync::MutexGuard<'static, ()> {
    ENV.lock().unwrap_or_else(|e| e.into_inner())
}

fn budget(bytes: u64) -> MemoryBudget {
    MemoryBudget {
        bytes,
        source: "a test budget".into(),
    }
}

fn assert_refusal(e: &SceneError, key: &str, words: &[&str]) {
    let msg = e.to_string();
    eprintln!("{msg}\n");
    assert_eq!(e.key(), Some(key), "{msg}");
    assert!(msg.contains("\n  fix: "), "{msg}");
    for w in words {
        assert!(msg.contains(w), "'{w}' missing from: {msg}");
    }
}

#[test]
fn the_estimate_matches_the_built_models() {
    let _env = env_lock();
    let mut names: Vec<String> = std::fs::read_dir(common::scene_path(""))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 10);
    let mut scenes: Vec<(String, Scene)> = names.iter().map(|n| (n.clone(), common::load(n))).collect();
    let xml = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/nairnmpm/disks_mm.xml");
    scenes.push(("disks_mm.xml".into(), Scene::load(&xml).unwrap()));
    for (name, scene) in scenes {
        let est = memory_estimate(&scene);
        let model = common::model(&scene);
        let n = model.particles.len() as f64;
        let err = (est.particles as f64 - n) / n;
        eprintln!("{name}: {} particles, estimate {} ({:+.2}%); {est}", n, est.particles, 100.0 * err);
        assert!(err.abs() < 0.05, "{name}: estimate {} against {n} particles", est.particles);
        assert_eq!(est.nodes, model.n_nodes() as u64, "{name}");
        // Field slots a node: every field in the dense layout, a few tagged
        // ones (and an overflow word a node) in the sparse one.
        let slots = model.params.n_slots as usize;
        assert_eq!(est.fields, slots as u64, "{name}");
        assert_eq!(est.node_stride, model.config.node_stride() as u64, "{name}");
        let overflow_word = if model.config.sparse { 4 } else { 0 };
        assert_eq!(
            est.grid_bytes,
            (model.n_nodes() * (slots * model.bytes_per_node_slot() + overflow_word)) as u64,
            "{name}"
        );
        assert_eq!(est.particle_bytes, est.particles * est.bytes_per_particle);
        let device = est.gpu_device_bytes as f64;
        assert!(
            (device - model.device_bytes() as f64).abs() <= 0.05 * device + 4.0 * model.n_nodes() as f64,
            "{name}"
        );
        assert!(est.cpu_bytes >= est.particle_bytes * 3 + est.grid_bytes * (1 + est.threads));
    }
}

/// ~1.6·10¹⁰ particles (about 1.3 TB): refused at once, without allocating them.
#[test]
fn a_scene_of_ten_billion_particles_is_refused_before_filling() {
    let _env = env_lock();
    std::env::remove_var(MEMORY_LIMIT_VAR);
    let text = GOOD
        .replace("size = [1.0, 0.5]", "size = [16.0, 16.0]")
        .replace("cell = 0.05", "cell = 0.001")
        .replace("max = [0.4, 0.3] } }", "max = [15.9, 15.9] } }\nparticles_per_cell = 8")
        .replace("end_time = 0.01\noutput_interval = 0.001", "end_time = 1e-4\noutput_interval = 1e-4");
    let scene = Scene::parse(&text, "huge.toml").unwrap();
    let est = memory_estimate(&scene);
    let exact = 15.8f64 * 15.8 / (0.001f64 / 8.0).powi(2);
    assert!((est.particles as f64 / exact - 1.0).abs() < 0.01, "{} vs {exact}", est.particles);
    assert_eq!(est.main_consumer(), "particles");
    let start = Instant::now();
    let e = Model::build(&scene).expect_err("refused");
    assert!(start.elapsed().as_secs_f64() < 2.0, "took {:?}", start.elapsed());
    assert_refusal(
        &e,
        "body[0]",
        &["huge.toml", "main consumer: particles", "particles_per_cell", MEMORY_LIMIT_VAR, "budget of"],
    );
}

/// A 16 m × 16 m grid of 1 mm cells: 5.1 GB per copy of the grid.
#[test]
fn a_grid_of_a_quarter_billion_nodes_is_refused() {
    let _env = env_lock();
    let text = GOOD.replace("size = [1.0, 0.5]", "size = [16.0, 16.0]").replace("cell = 0.05", "cell = 0.001");
    let scene = Scene::parse(&text, "grid.toml").unwrap();
    let est = memory_estimate(&scene);
    assert_eq!(est.nodes, 16003 * 16003);
    assert_eq!(est.grid_bytes, 16003 * 16003 * 5 * 4);
    assert_eq!(est.main_consumer(), "grid");
    assert!(est.cpu_bytes >= est.grid_bytes * (1 + est.threads));
    let e = est.check(&scene, &budget(8 << 30)).unwrap_err();
    assert_refusal(
        &e,
        "grid.cell",
        &[
            "grid.toml",
            "main consumer: grid",
            "16000 × 16000 cells",
            "coarser grid.cell",
            MEMORY_LIMIT_VAR,
            "8.00 GiB",
        ],
    );
    // Enough budget: accepted (checked only, not built).
    est.check(&scene, &budget(est.host_bytes())).unwrap();
    // And through Model::build with the limit set (whatever this machine has).
    std::env::set_var(MEMORY_LIMIT_VAR, "4GiB");
    let e = Model::build(&scene).expect_err("refused");
    std::env::remove_var(MEMORY_LIMIT_VAR);
    assert_refusal(&e, "grid.cell", &["MMPM_MEMORY_LIMIT=4GiB", "main consumer: grid"]);
}

/// Outputs kept in memory count too: 10⁸ outputs of one material.
#[test]
fn a_history_of_a_hundred_million_rows_is_refused() {
    let text = GOOD.replace("end_time = 0.01", "end_time = 1e5");
    let scene = Scene::parse(&text, "long.toml").unwrap();
    let est = memory_estimate(&scene);
    assert!(est.history_bytes > 100_000_000 * 100, "{est}");
    let e = est.check(&scene, &budget(16 << 30)).unwrap_err();
    assert_refusal(&e, "run.output_interval", &["main consumer: history", "output_interval"]);
}

#[test]
fn the_environment_variable_sets_the_budget() {
    let _env = env_lock();
    let fine = GOOD.replace("cell = 0.05", "cell = 0.001");
    let scene = Scene::parse(&fine, "fine.toml").unwrap();
    std::env::set_var(MEMORY_LIMIT_VAR, "1MiB");
    let small = Model::build(&scene).err();
    std::env::set_var(MEMORY_LIMIT_VAR, "lots");
    let bad = Model::build(&scene).err();
    std::env::set_var(MEMORY_LIMIT_VAR, "16GiB");
    let ok = Model::build(&scene);
    std::env::remove_var(MEMORY_LIMIT_VAR);
    assert_refusal(
        &small.expect("refused under 1 MiB"),
        "body[0]",
        &["fine.toml", "main consumer: particles", "MMPM_MEMORY_LIMIT=1MiB", "1.00 MiB"],
    );
    assert_refusal(
        &bad.expect("a bad value is refused"),
        MEMORY_LIMIT_VAR,
        &["'lots' is not a memory size", "2GiB"],
    );
    ok.unwrap();
}

#[test]
fn memory_sizes_and_the_default_budget() {
    assert_eq!(parse_memory_size("2GiB"), Some(2 << 30));
    assert_eq!(parse_memory_size("2G"), Some(2 << 30));
    assert_eq!(parse_memory_size("500MB"), Some(500_000_000));
    assert_eq!(parse_memory_size("1.5 KiB"), Some(1536));
    assert_eq!(parse_memory_size("1073741824"), Some(1 << 30));
    assert_eq!(parse_memory_size(" 3 tb "), Some(3_000_000_000_000));
    assert_eq!(parse_memory_size("unlimited"), Some(u64::MAX));
    for bad in ["", "lots", "-1G", "1 parsec", "0", "1e400", "G"] {
        assert_eq!(parse_memory_size(bad), None, "{bad}");
    }
    let meminfo = "MemTotal:       16384000 kB\nMemFree:         1000000 kB\nMemAvailable:   10485760 kB\n";
    let b = MemoryBudget::from_sources(None, Some(meminfo)).unwrap();
    assert_eq!(b.bytes, (10485760u64 * 1024) * 8 / 10);
    assert!(b.source.contains("80%") && b.source.contains("MemAvailable"), "{}", b.source);
    let d = MemoryBudget::from_sources(None, None).unwrap();
    assert_eq!(d.bytes, 8 << 30);
    assert!(d.source.contains("default"), "{}", d.source);
    let o = MemoryBudget::from_sources(Some("500MB"), Some(meminfo)).unwrap();
    assert_eq!(o.bytes, 500_000_000);
    assert!(MemoryBudget::from_sources(Some("much"), None).is_err());
}

/// 1,000 bodies on about 262,144 particles (the benchmark's `bodies` case,
/// written as a scene): the grid holds 4 slots of 40 B a node and their tags,
/// however many fields there are.
#[test]
fn a_thousand_bodies_take_four_slots_a_node() {
    let _env = env_lock();
    let mut text = String::from(
        "[run]\nend_time = 0.001\noutput_interval = 0.001\n\n[grid]\norigin = [0.0, 0.0]\nsize = [0.26, 0.27]\ncell = 0.001\n\n\
         [[material]]\nname = \"block\"\nkind = \"elastic\"\nE = 1.0e6\nnu = 0.3\nrho = 1000.0\n\n\
         [multimaterial]\nfields = \"body\"\nslots = 4\nnormals = \"avggrad\"\n\n[[contact]]\nlaw = \"frictionless\"\n",
    );
    for j in 0..25 {
        for i in 0..40 {
            let (x, y) = (0.002 + 0.0064 * i as f64, 0.002 + 0.0102 * j as f64);
            text.push_str(&format!(
                "\n[[body]]\nmaterial = \"block\"\nshape = {{ rect = {{ min = [{x:.4}, {y:.4}], max = [{:.4}, {:.4}] }} }}\n",
                x + 0.0064,
                y + 0.0102
            ));
        }
    }
    let model = common::model(&Scene::parse(&text, "bodies.toml").unwrap());
    assert_eq!(model.fields.len(), 1000);
    assert!(model.config.sparse && model.params.n_slots == 4);
    let nodes = model.n_nodes();
    let particles = model.particles.len();
    // USL+ and USAVG+ keep each particle's start-of-step displacement.
    let kept = if model.config.keeps_positions() { KEPT_POSITION_BYTES } else { 0 };
    let per_node = (model.device_bytes() - particles * (model.bytes_per_particle() + kept)) as f64 / nodes as f64;
    eprintln!(
        "{} particles, {nodes} nodes: {per_node} B a node (4 slots × 40 B, their tags and an overflow word)",
        particles
    );
    assert!((250_000..275_000).contains(&particles), "{particles}");
    assert!(per_node <= (4 * 40 + 4 * 4 + 4) as f64, "{per_node} B a node");
}

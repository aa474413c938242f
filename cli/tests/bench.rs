//! `mmpm bench` and its library: the table fields on tiny generated cases (CPU
//! path, and the GPU where an adapter exists), the scaling CSV and charts, and
//! the CLI. No timing assertions: only that the numbers are there and sane.

#[path = "../../tests/common/skip.rs"]
mod skip;

use mmpm::gpu::GpuOptions;
use mmpm::output::chart::{LineChart, Series, COLORS};
use mmpm_cli::bench::{self, BenchOptions, Case, CaseSpec, StageSource, SweepPoint, Target};
use skip::gpu_or_skip;
use std::process::Command;

const OPTS: BenchOptions = BenchOptions {
    steps: 4,
    warmup: 2,
    repeats: 2,
    profile_steps: 2,
};

fn model(case: Case, particles: usize) -> mmpm::Model {
    bench::case_model(&CaseSpec::new(case, particles), 20).unwrap_or_else(|e| panic!("{e}"))
}

/// The stages a USL− step runs, in order.
fn usl_stages(contact: bool) -> Vec<&'static str> {
    if contact {
        vec!["reset_grid", "p2g", "contact_correct", "update_momenta", "grid_bc", "stress_g2p"]
    } else {
        vec!["reset_grid", "p2g", "update_momenta", "grid_bc", "stress_g2p"]
    }
}

fn check(r: &bench::BenchResult, m: &mmpm::Model, case: Case) {
    assert_eq!(r.case, case.name());
    assert_eq!(r.particles, m.particles.len());
    assert_eq!(r.grid_nodes, m.n_nodes());
    assert_eq!(r.fields, if case == Case::Contact { 2 } else { 1 });
    assert_eq!(r.steps, OPTS.steps);
    assert_eq!(r.rounds.len(), OPTS.repeats);
    assert_eq!(r.method, "USL-");
    assert!(r.wall_seconds > 0.0 && r.rounds.iter().all(|&w| w >= r.wall_seconds));
    assert!(r.particle_steps_per_second > 0.0 && r.particle_steps_per_second.is_finite());
    let rate = r.particles as f64 * r.steps as f64 / r.wall_seconds;
    assert!((rate / r.particle_steps_per_second - 1.0).abs() < 1e-9);
    assert_eq!(r.bytes_per_particle, 80);
    assert_eq!(r.bytes_per_node_field, if case == Case::Contact { 40 } else { 20 });
    assert!(r.gpu_bytes_per_node_field() <= 48.0);
    // The block and its neighbours hold mass; the empty margin does not.
    assert!(r.active_nodes > 0 && r.active_nodes < r.grid_nodes, "{} of {}", r.active_nodes, r.grid_nodes);
}

#[test]
fn cpu_table_fields() {
    for case in [Case::Single, Case::Contact] {
        let m = model(case, 1000);
        let r = bench::bench(&m, &Target::Cpu, case.name(), &OPTS).unwrap_or_else(|e| panic!("{e}"));
        check(&r, &m, case);
        assert!(r.adapter.is_none() && r.backend.starts_with("cpu"));
        assert_eq!(r.stage_source, StageSource::CpuTimers);
        let names: Vec<&str> = r.stages.iter().map(|s| s.0).collect();
        assert_eq!(names, usl_stages(case == Case::Contact));
        assert!(r.stages.iter().all(|s| s.1 >= 0.0));
        let table = bench::format_table(&[r]);
        assert!(table.contains("particle-steps/s") && table.contains("| 80 |"), "{table}");
    }
}

/// The bodies case runs `claim_slots`, which the stage table must show with
/// the rest: the table's columns are the stages a result ran, and its stage
/// sum is every timed stage.
#[test]
fn cpu_table_shows_every_stage_of_the_bodies_case() {
    let m = model(Case::Bodies, 4000);
    let r = bench::bench(&m, &Target::Cpu, Case::Bodies.name(), &OPTS).unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<&str> = r.stages.iter().map(|s| s.0).collect();
    assert_eq!(
        names,
        ["reset_grid", "claim_slots", "p2g", "contact_correct", "update_momenta", "grid_bc", "stress_g2p"]
    );
    let table = bench::format_table(std::slice::from_ref(&r));
    let header = table.lines().find(|l| l.starts_with("| case | backend | particles")).expect("a stage table");
    for s in &names {
        assert!(header.contains(&format!(" {s} |")), "{s} missing from {header}");
    }
    assert!(!header.contains("update_stress") && !header.contains("grid_forces"), "{header}");
    let row = table.lines().last().expect("a stage row");
    let sum: f64 = r.stages.iter().map(|s| s.1).sum::<f64>() * 1e3;
    assert!(row.contains(&format!(" {sum:.3} |")), "sum {sum:.3} ms not in {row}");
}

#[test]
fn gpu_table_fields() {
    let Some(ctx) = gpu_or_skip(&GpuOptions {
        timestamps: true,
        ..GpuOptions::from_env().expect("MMPM_* options")
    }) else {
        return;
    };
    let has_timestamps = ctx.timestamps;
    let backend = Target::gpu(ctx);
    for case in [Case::Single, Case::Contact] {
        let m = model(case, 1000);
        let r = bench::bench(&m, &backend, case.name(), &OPTS).unwrap_or_else(|e| panic!("{e}"));
        check(&r, &m, case);
        assert!(r.adapter.is_some());
        if has_timestamps {
            assert_eq!(r.stage_source, StageSource::GpuTimestamps);
            let names: Vec<&str> = r.stages.iter().map(|s| s.0).collect();
            assert_eq!(names, usl_stages(case == Case::Contact));
        } else {
            assert_eq!(r.stage_source, StageSource::None);
        }
    }
}

#[test]
fn cpu_and_gpu_count_the_same_active_nodes() {
    let Some(ctx) = gpu_or_skip(&GpuOptions::from_env().expect("MMPM_* options")) else {
        return;
    };
    let m = model(Case::Contact, 1000);
    let a = bench::bench(&m, &Target::Cpu, "contact", &OPTS).unwrap();
    let b = bench::bench(&m, &Target::gpu(ctx), "contact", &OPTS).unwrap();
    // The same steps (warm-up, rounds, no profile steps on the CPU): allow a few
    // nodes at the edge of the support where f32 sums differ.
    assert!(
        (a.active_nodes as i64 - b.active_nodes as i64).abs() <= a.active_nodes as i64 / 50 + 2,
        "{} vs {}",
        a.active_nodes,
        b.active_nodes
    );
}

#[test]
fn scaling_csv_and_charts() {
    let opts = bench::ScalingOptions {
        sizes: vec![256, 1024],
        grid_particles: 256,
        grid_scales: vec![1.0, 2.0],
        work: 1e3,
        min_steps: 2,
        max_steps: 3,
        warmup: 1,
        repeats: 1,
        profile_steps: 1,
    };
    let mut lines = Vec::new();
    let pts: Vec<SweepPoint> = bench::scaling(&[Case::Single], mmpm::scene::Method::UslMinus, &[Target::Cpu], &opts, &mut |l| {
        lines.push(l.to_string())
    })
    .unwrap();
    assert_eq!(pts.len(), 4);
    assert_eq!(lines.len(), 4);
    let csv = bench::scaling_csv(&pts);
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 5);
    let header: Vec<&str> = rows[0].split(',').collect();
    assert!(header.contains(&"particle_steps_per_second") && header.contains(&"p2g_s"));
    for r in &rows[1..] {
        assert_eq!(r.split(',').count(), header.len(), "{r}");
    }
    // The grid sweep keeps the particles and grows the grid.
    let grid: Vec<&SweepPoint> = pts.iter().filter(|p| p.sweep == "grid").collect();
    assert_eq!(grid[0].result.particles, grid[1].result.particles);
    assert!(grid[1].result.grid_nodes > 3 * grid[0].result.grid_nodes);

    let chart = bench::scaling_chart(&pts, "test");
    assert_eq!(chart.series.len(), 1);
    assert_eq!(chart.series[0].points.len(), 2);
    let img = image::load_from_memory(&chart.png(800, 500).unwrap()).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (800, 500));
    assert!(img.pixels().any(|p| p.0 == COLORS[0]));
}

#[test]
fn date_label() {
    let d = mmpm_cli::common::today_utc();
    assert_eq!(d.len(), 10, "{d}");
    assert!(d.starts_with("20") && d.as_bytes()[4] == b'-' && d.as_bytes()[7] == b'-', "{d}");
}

#[test]
fn chart_png_size_and_series_colours() {
    let chart = LineChart {
        title: "throughput\nadapter X, CPU Y, 2026-01-01, mmpm bench --scaling".into(),
        x_label: "particles".into(),
        y_label: "particle-steps/s".into(),
        x_log: true,
        y_log: true,
        series: (0..3)
            .map(|i| {
                Series::new(
                    format!("s{i}"),
                    vec![(1e3, 1e6 * (i + 1) as f64), (1e4, 2e6 * (i + 1) as f64), (1e6, 3e6 * (i + 1) as f64)],
                )
            })
            .collect(),
        ..Default::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.png");
    chart.save(&path, 900, 600).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (900, 600));
    for i in 0..3 {
        let n = img.pixels().filter(|p| p.0 == chart.color(i)).count();
        assert!(n > 100, "series {i}: {n} pixels");
    }
    assert_eq!(std::fs::read(&path).unwrap(), chart.png(900, 600).unwrap(), "same chart, same bytes");
}

#[test]
fn cli_prints_the_table_and_writes_the_sweep() {
    let exe = env!("CARGO_BIN_EXE_mmpm");
    let out = Command::new(exe)
        .args([
            "bench",
            "--backend",
            "cpu",
            "--case",
            "contact",
            "--particles",
            "1000",
            "--steps",
            "3",
            "--warmup",
            "1",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        stdout.contains("particle-steps/s") && stdout.contains("contact_correct") && stdout.contains("cpu ("),
        "{stdout}"
    );

    let dir = tempfile::tempdir().unwrap();
    let args = [
        "bench",
        "--scaling",
        "--backend",
        "cpu",
        "--case",
        "single",
        "--sizes",
        "256,1024",
        "--grid-scales",
        "1,2",
        "--particles",
        "256",
        "--steps",
        "2",
        "--warmup",
        "1",
    ];
    let out = Command::new(exe).args(args).arg("--out").arg(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["bench_scaling.csv", "bench_scaling.png", "bench_grid.png"] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }

    let bad = Command::new(exe).args(["bench", "--backend", "cpu", "--method", "XYZ"]).output().unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown method"));
}

#[test]
fn cli_writes_the_results_as_csv() {
    let exe = env!("CARGO_BIN_EXE_mmpm");
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("r.csv");
    let out = Command::new(exe)
        .args([
            "bench",
            "--backend",
            "cpu",
            "--case",
            "both",
            "--particles",
            "1000",
            "--steps",
            "3",
            "--warmup",
            "1",
            "--csv",
        ])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}: {header:?}"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2, "{text}");
    for (row, case) in rows.iter().zip(["single", "contact"]) {
        assert_eq!(row.len(), header.len(), "{text}");
        assert_eq!(row[col("sweep")], "none");
        assert_eq!(row[col("case")], case);
        assert!(row[col("backend")].starts_with("cpu ("), "{text}");
        let n: f64 = row[col("particles")].parse().unwrap();
        let steps: f64 = row[col("steps")].parse().unwrap();
        let wall: f64 = row[col("wall_seconds")].parse().unwrap();
        let rate: f64 = row[col("particle_steps_per_second")].parse().unwrap();
        assert_eq!(steps, 3.0);
        assert!(rate > 0.0 && ((rate * wall) / (n * steps) - 1.0).abs() < 1e-3, "{text}");
    }
}

//! `mmpm study`: the quick study on the CPU path writes its CSV files with the
//! expected columns and charts that decode, and fits finite convergence orders;
//! the stability map tells a failed time step from a stable one on V3.
//! (No timing assertions: wall times are recorded, not checked.)

use mmpm_cli::common::Backends;
use mmpm_cli::study::*;

/// Split one CSV line, honouring double-quoted fields.
fn fields(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    out.push(cur);
    out
}

fn check_csv(path: &std::path::Path, header: &str, required: &[&str]) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let head = fields(lines.next().expect("a header line"));
    assert_eq!(head.join(","), header, "{}", path.display());
    for col in required {
        assert!(head.iter().any(|c| c == col), "{} lacks column {col}", path.display());
    }
    let rows: Vec<Vec<String>> = lines.map(fields).collect();
    assert!(!rows.is_empty(), "{} has no rows", path.display());
    for r in &rows {
        assert_eq!(r.len(), head.len(), "{}: row {r:?}", path.display());
    }
    rows
}

#[test]
fn quick_study_writes_csv_charts_and_orders() {
    let dir = tempfile::tempdir().unwrap();
    let opts = StudyOptions {
        quick: true,
        backends: Backends::Cpu,
        gpu: Default::default(),
        out_dir: dir.path().to_path_buf(),
        command: "mmpm study --quick --backend cpu (tests/study.rs)".into(),
    };
    let report = run_study(&opts, &mut |line| eprintln!("{line}")).expect("the quick study runs");
    let runs = check_csv(
        &dir.path().join("study_runs.csv"),
        RUNS_HEADER,
        &["problem", "measure", "method", "backend", "h", "value", "exact", "error", "wall_s", "status"],
    );
    assert!(runs.iter().all(|r| r[3] == "cpu"));
    // Three halving cell sizes for V3.
    let mut hs: Vec<f64> = runs.iter().filter(|r| r[0] == "V3 contact").map(|r| r[4].parse().unwrap()).collect();
    hs.dedup();
    assert_eq!(hs.len(), 3, "{hs:?}");
    assert!((hs[0] / hs[1] - 2.0).abs() < 1e-9 && (hs[1] / hs[2] - 2.0).abs() < 1e-9);
    check_csv(&dir.path().join("study_orders.csv"), ORDERS_HEADER, &["order"]);
    let map = check_csv(&dir.path().join("study_stability.csv"), STABILITY_HEADER, &["dt_factor", "class", "reason"]);
    assert!(map.iter().all(|r| ["stable", "inaccurate", "failed"].contains(&r[5].as_str())));

    let pngs: Vec<_> = report.files.iter().filter(|p| p.extension().is_some_and(|e| e == "png")).collect();
    assert!(
        pngs.iter().any(|p| p.to_string_lossy().contains("_time.png")),
        "no error-against-wall-time chart"
    );
    assert!(pngs.iter().any(|p| p.to_string_lossy().contains("_h.png")), "no error-against-cell-size chart");
    assert!(pngs.iter().any(|p| p.to_string_lossy().contains("study_stability_")), "no stability grid");
    for p in &pngs {
        let img = image::open(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(img.width() >= 200 && img.height() >= 100, "{}", p.display());
    }

    assert!(!report.orders.is_empty());
    for o in &report.orders {
        eprintln!("order {} {} {}: {:.3}", o.problem.id(), o.measure, o.method, o.order);
        assert!(o.order.is_finite(), "{o:?}");
    }
    let single = report
        .orders
        .iter()
        .find(|o| o.problem == Problem::V3Single && o.measure == "first_contact")
        .expect("a fitted order for the single-field first contact");
    assert!(single.order > 0.0, "single-field early contact should shrink with h: {single:?}");
    assert!(report.to_string().contains("order p"));
}

#[test]
fn stability_map_v3_time_step_factor_2_fails_and_0_25_is_stable() {
    let failed = stability_run(Problem::V3Contact, &Variant::BUNDLED, 0.05, 2.0).unwrap();
    eprintln!("factor 2: {} ({})", failed.class.name(), failed.reason);
    assert_eq!(failed.class, Class::Failed, "{failed:?}");
    let stable = stability_run(Problem::V3Contact, &Variant::BUNDLED, 0.05, 0.25).unwrap();
    eprintln!("factor 0.25: {} ({})", stable.class.name(), stable.reason);
    assert_eq!(stable.class, Class::Stable, "{stable:?}");
}

#[test]
fn fitted_order_of_exact_power_laws() {
    let h = [0.04, 0.02, 0.01];
    assert!((fit_order(&h, &[1.6e-3, 4e-4, 1e-4]) - 2.0).abs() < 1e-12);
    assert!((fit_order(&h, &[-0.4, -0.2, -0.1]) - 1.0).abs() < 1e-12);
    assert!(fit_order(&h[..1], &[1.0]).is_nan());
}

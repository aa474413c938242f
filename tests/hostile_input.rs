//! Hostile and meaningless input (issue 11, items 5, 7 and 8): every case is
//! refused with an error naming the file, the key (or XML element) and a fix,
//! or read the way it is written; nothing is silently changed.

mod common;

use common::GOOD;

use mmpm::sim::{run, NoProgress, RunOptions};
use mmpm::{Model, Scene, SceneError};
use std::path::PathBuf;

/// GOOD with a rigid second material in multimaterial mode (for rigid velocities).
fn with_rigid(velocity: &str) -> String {
    format!(
        "{GOOD}\n[multimaterial]\n[[contact]]\nlaw = \"frictionless\"\n[[material]]\nname = \"wall\"\nkind = \"rigid\"\nvelocity = {velocity}\n[[body]]\nmaterial = \"wall\"\nshape = {{ rect = {{ min = [0.5, 0.0], max = [0.6, 0.1] }} }}\n"
    )
}

fn edit(from: &str, to: &str) -> String {
    assert!(GOOD.contains(from), "GOOD has no '{from}'");
    GOOD.replacen(from, to, 1)
}

fn err(text: &str) -> SceneError {
    match Scene::parse(text, "bad.toml").and_then(|s| Model::build(&s).map_err(|e| s.locate(e))) {
        Ok(_) => panic!("accepted a bad scene:\n{text}"),
        Err(e) => e,
    }
}

/// An `Invalid` error for `key` whose message holds `words` and a fix.
fn check(text: &str, key: &str, words: &[&str]) -> String {
    let e = err(text);
    let msg = e.to_string();
    eprintln!("{msg}\n");
    assert!(msg.starts_with("bad.toml"), "no file name in: {msg}");
    assert!(msg.contains("\n  fix: "), "no fix in: {msg}");
    assert_eq!(e.key(), Some(key), "wrong key in: {msg}");
    for w in words {
        assert!(msg.contains(w), "'{w}' missing from: {msg}");
    }
    msg
}

/// A TOML error at the line of `needle`, whose message holds `words`.
fn check_syntax(text: &str, needle: &str, words: &[&str]) -> String {
    let e = err(text);
    let msg = e.to_string();
    eprintln!("{msg}\n");
    let line = text.lines().position(|l| l.contains(needle)).expect("needle") + 1;
    assert!(
        matches!(e, SceneError::Syntax { line: l, .. } if l == line),
        "not a syntax error at line {line}: {msg}"
    );
    assert!(msg.contains("\n  fix: "), "no fix in: {msg}");
    for w in words {
        assert!(msg.contains(w), "'{w}' missing from: {msg}");
    }
    msg
}

fn nairn(name: &str) -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/nairnmpm").join(name);
    std::fs::read_to_string(p).unwrap()
}

fn xml_edit(from: &str, to: &str) -> String {
    let text = nairn("slide_ramp_mu030.xml");
    assert!(text.contains(from), "the XML has no '{from}'");
    text.replacen(from, to, 1)
}

fn xml_result(text: &str) -> Result<(Scene, Model), SceneError> {
    let s = Scene::parse(text, "in.xml")?;
    let m = Model::build(&s).map_err(|e| s.locate(e))?;
    Ok((s, m))
}

/// An XML error at the element `element` on the line of `needle`, holding `words`.
fn check_xml(text: &str, needle: &str, element: &str, words: &[&str]) -> String {
    let msg = match xml_result(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    };
    eprintln!("{msg}\n");
    let line = text.lines().position(|l| l.contains(needle)).expect("needle") + 1;
    assert!(
        msg.starts_with(&format!("in.xml:{line}: <{element}>")),
        "expected in.xml:{line}: <{element}>, got\n{msg}"
    );
    assert!(msg.contains("\n  fix: "), "no fix in: {msg}");
    for w in words {
        assert!(msg.contains(w), "'{w}' missing from: {msg}");
    }
    msg
}

// ---- history.csv -------------------------------------------------------------

/// RFC 4180 records: fields split at commas and line breaks outside quotes, "" a quote.
fn parse_csv(text: &str) -> Vec<Vec<String>> {
    let (mut rows, mut row, mut field) = (Vec::new(), Vec::new(), String::new());
    let mut chars = text.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => field.push(c),
            (false, '"') => quoted = true,
            (false, ',') => row.push(std::mem::take(&mut field)),
            (false, '\r') => {}
            (false, '\n') => {
                row.push(std::mem::take(&mut field));
                rows.push(std::mem::take(&mut row));
            }
            (false, c) => field.push(c),
        }
    }
    assert!(!quoted, "unterminated quote");
    if !field.is_empty() || !row.is_empty() {
        row.push(field);
        rows.push(row);
    }
    rows
}

#[test]
fn history_csv_quotes_material_names() {
    let name = "a,\"b\"\nc";
    let text = edit("name = \"steel\"", "name = \"a,\\\"b\\\"\\nc\"").replace("material = \"steel\"", "material = \"a,\\\"b\\\"\\nc\"");
    let scene = common::parse(&text);
    assert_eq!(scene.materials[0].name, name);
    let model = common::model(&scene);
    let mut solver = mmpm::cpu::CpuSolver::new(&model);
    let opts = RunOptions {
        out_dir: None,
        snapshots: false,
        vtk: false,
        max_steps: Some(3),
    };
    let outcome = run(&model, &mut solver, &opts, &NoProgress).unwrap();
    let csv = mmpm::output::history::to_csv(&model, &outcome.history);
    let rows = parse_csv(&csv);
    let width = rows[0].len();
    assert_eq!(width, mmpm::output::history::HEADER.split(',').count(), "header: {:?}", rows[0]);
    assert!(rows.len() >= 3, "{csv}");
    assert_eq!(rows.len(), outcome.history.len() + 1, "{csv}");
    for r in &rows[1..] {
        assert_eq!(r.len(), width, "row {r:?} in\n{csv}");
        assert_eq!(r[2], name, "{csv}");
        r[1].parse::<f64>().unwrap();
    }
    // Ordinary names are written as they are.
    assert_eq!(mmpm::output::history::csv_field("steel"), "steel");
    assert_eq!(mmpm::output::history::csv_field("a,\"b\"\nc"), "\"a,\"\"b\"\"\nc\"");
}

// ---- XML entities ------------------------------------------------------------

#[test]
fn one_large_entity_used_many_times_is_refused_before_expansion() {
    // 1 MiB used 10,000 times: 10 GiB if expanded.
    let big = "x".repeat(1 << 20);
    let text = xml_edit(
        "<!ENTITY root \"Slide_ramp_mu030/slide.\">",
        &format!("<!ENTITY root \"Slide_ramp_mu030/slide.\">\n <!ENTITY big \"{big}\">"),
    )
    .replacen("<Description>", &format!("<Description>{}", "&big;".repeat(10_000)), 1);
    let start = std::time::Instant::now();
    let e = Scene::parse(&text, "bomb.xml").expect_err("refused");
    let msg = e.to_string();
    eprintln!("{}", &msg[..msg.len().min(600)]);
    assert!(start.elapsed().as_secs_f64() < 5.0, "took {:?}", start.elapsed());
    assert!(msg.starts_with("bomb.xml:"), "{msg}");
    for w in ["&big;", "10000 times", "16 MiB", "fix:"] {
        assert!(msg.contains(w), "'{w}' missing from {msg}");
    }
    // Nested entities count their expansion: 64 KiB × 16 × 20 uses = 20 MiB.
    let nested = xml_edit(
        "<!ENTITY root \"Slide_ramp_mu030/slide.\">",
        &format!(
            "<!ENTITY root \"Slide_ramp_mu030/slide.\">\n <!ENTITY a \"{}\">\n <!ENTITY b \"{}\">",
            "y".repeat(1 << 16),
            "&a;".repeat(16)
        ),
    )
    .replacen("<Description>", &format!("<Description>{}", "&b;".repeat(20)), 1);
    let msg = Scene::parse(&nested, "nested.xml").expect_err("refused").to_string();
    assert!(msg.contains("&b;") && msg.contains("16 MiB"), "{msg}");
    // Ordinary entities are unaffected, also a moderate one used a few times (1 MiB in all).
    let fine = xml_edit(
        "<!ENTITY root \"Slide_ramp_mu030/slide.\">",
        &format!("<!ENTITY root \"Slide_ramp_mu030/slide.\">\n <!ENTITY c \"{}\">", "z".repeat(1 << 18)),
    )
    .replacen("<Description>", "<Description>&c;&c;&c;&c;", 1);
    Scene::parse(&fine, "fine.xml").unwrap();
}

// ---- meaningless input (item 7) ----------------------------------------------

#[test]
fn values_that_overflow_f32_are_refused() {
    check(&edit("E = 1.0e6", "E = 1e308"), "material[0].E", &["32-bit", "1e308"]);
    check(&edit("E = 1.0e6", "E = 1e39"), "material[0].E", &["32-bit"]);
    check(&edit("rho = 1000.0", "rho = 1e-50"), "material[0].rho", &["rounds to 0"]);
}

#[test]
fn values_that_overflow_f32_elsewhere() {
    // λ + 2μ overflows although E fits.
    check(
        &edit("E = 1.0e6", "E = 1e30").replace("nu = 0.3", "nu = 0.4999999999"),
        "material[0].nu",
        &["P-wave modulus", "32-bit"],
    );
    check(&edit("end_time = 0.01", "end_time = 0.01\ngravity = [0.0, -1e39]"), "run.gravity", &["32-bit"]);
    check(&format!("{GOOD}velocity = [1e40, 0.0]\n"), "body[0].velocity", &["32-bit"]);
    check(&edit("cell = 0.05", "cell = 0.05\nthickness = 1e-60"), "grid.thickness", &["rounds to 0"]);
    check(
        &format!("{GOOD}\n[multimaterial]\n[[contact]]\nlaw = \"coulomb\"\nfriction = 1e39\n"),
        "contact[0].friction",
        &["32-bit"],
    );
    check(
        &format!("{GOOD}\n[multimaterial]\n[[contact]]\nlaw = \"interface\"\ndt = 1e-60\ndn_tension = -1.0\ndn_compression = -1.0\n"),
        "contact[0].dt",
        &["rounds to 0"],
    );
    check(&with_rigid("[1e39, 0.0]"), "material[1].velocity", &["32-bit"]);
}

#[test]
fn absurd_step_counts_are_refused() {
    // 1e6 s at dt = 1e-9 s: 1e15 steps.
    let msg = check(
        &edit("end_time = 0.01\noutput_interval = 0.001", "end_time = 1e6\noutput_interval = 1e3\ndt = 1e-9"),
        "run.end_time",
        &["1.0000e15 steps", "run.max_steps = 1000000000", "run.max_steps = 1000000000000000"],
    );
    assert!(msg.contains("fix:"));
    // 2⁶⁴ and beyond.
    check(&edit("end_time = 0.01", "end_time = 1e300"), "run.end_time", &["steps", "run.max_steps"]);
    // run.max_steps raises the limit: the scene is accepted (and not run here).
    let s = Scene::parse(
        &edit(
            "end_time = 0.01\noutput_interval = 0.001",
            "end_time = 2.0\noutput_interval = 1.0\ndt = 1e-9\nmax_steps = 3000000000",
        ),
        "ok.toml",
    )
    .unwrap();
    assert_eq!(s.run.max_steps, 3_000_000_000);
    // Lowering it is allowed too; an absurd value is not.
    check(
        &edit("end_time = 0.01", "end_time = 0.01\nmax_steps = 10"),
        "run.end_time",
        &["more than run.max_steps = 10"],
    );
    check(&edit("end_time = 0.01", "end_time = 0.01\nmax_steps = 0"), "run.max_steps", &["at least 1"]);
}

#[test]
fn vectors_need_exactly_two_elements() {
    let cases = [
        ("origin = [0.0, 0.0]", "origin = [0.0, 0.0, 0.0]", "`origin`"),
        ("size = [1.0, 0.5]", "size = [1.0, 0.5, 0.5]", "`size`"),
        ("end_time = 0.01", "end_time = 0.01\ngravity = [0.0, -9.8, 1.0]", "`gravity`"),
        ("min = [0.1, 0.1]", "min = [0.1, 0.1, 0.1]", "`min`"),
        ("max = [0.4, 0.3]", "max = [0.4, 0.3, 9.0]", "`max`"),
        ("cell = 0.05", "cells = [20, 10, 5]", "`cells`"),
    ];
    for (from, to, key) in cases {
        check_syntax(&edit(from, to), to.lines().last().unwrap(), &[key, "3", "exactly 2"]);
    }
    let body = |line: &str| format!("{GOOD}{line}\n");
    check_syntax(&body("velocity = [1.0, 0.0, 5.0]"), "velocity = [1.0", &["`velocity`", "exactly 2"]);
    check_syntax(
        &body("velocity_sine = { amplitude = [1.0, 0.0, 0.0], direction = [1.0, 0.0], wavelength = 1.0 }"),
        "velocity_sine",
        &["`amplitude`", "exactly 2"],
    );
    let disk = edit(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ disk = { center = [0.3, 0.2, 7.0], radius = 0.1 } }",
    );
    check_syntax(&disk, "disk", &["`center`", "exactly 2"]);
    let ellipse = edit(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ ellipse = { center = [0.3, 0.2], radii = [0.1, 0.05, 0.01] } }",
    );
    check_syntax(&ellipse, "ellipse", &["`radii`", "exactly 2"]);
    let polygon = edit(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ polygon = [[0.1, 0.1], [0.4, 0.1, 0.0], [0.4, 0.3]] }",
    );
    check_syntax(&polygon, "polygon", &["polygon vertex 1 has 3 values", "exactly 2"]);
    let contact = format!("{GOOD}\n[multimaterial]\n[[contact]]\nlaw = \"stick\"\nnormal = [0.0, 1.0, 0.0]\n");
    check_syntax(&contact, "normal =", &["`normal`", "exactly 2"]);
    let materials = format!("{GOOD}\n[multimaterial]\n[[contact]]\nmaterials = [\"steel\", \"steel\", \"x\"]\nlaw = \"stick\"\n");
    check_syntax(&materials, "materials =", &["`materials`", "exactly 2"]);
    // The rigid velocity and its table rows: checked in validation with the key.
    check(&with_rigid("[1.0, 0.0, 0.0]"), "material[1].velocity", &["3 numbers, not 2"]);
    check(
        &with_rigid("{ table = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0, 4.0]] }"),
        "material[1].velocity.table[1]",
        &["row 1 has 4 numbers, not 3"],
    );
    // Two elements still read as before.
    common::model(&common::parse(&with_rigid("{ table = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0]] }")));
}

#[test]
fn self_intersecting_polygons_are_refused() {
    let bowtie = edit(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ polygon = [[0.1, 0.1], [0.4, 0.3], [0.4, 0.1], [0.1, 0.3]] }",
    );
    check(&bowtie, "body[0].shape.polygon", &["self-intersecting", "edge 0", "edge 2"]);
    // A spike that folds back along itself.
    let spike = edit(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ polygon = [[0.1, 0.1], [0.4, 0.1], [0.4, 0.3], [0.4, 0.2], [0.1, 0.3]] }",
    );
    check(&spike, "body[0].shape.polygon", &["self-intersecting"]);
    // A closing vertex equal to the first is still a simple polygon.
    let closed = edit(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ polygon = [[0.1, 0.1], [0.4, 0.1], [0.4, 0.3], [0.1, 0.3], [0.1, 0.1]] }",
    );
    assert_eq!(common::model(&common::parse(&closed)).particles.len(), 6 * 4 * 4);
    // Concave but simple (an L): accepted.
    let l = edit(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ polygon = [[0.1, 0.1], [0.4, 0.1], [0.4, 0.2], [0.2, 0.2], [0.2, 0.3], [0.1, 0.3]] }",
    );
    common::model(&common::parse(&l));
}

#[test]
fn xml_value_split_by_a_comment_is_read_whole() {
    let text = xml_edit("<nu>0.3</nu>", "<nu>0.<!-- c -->3</nu>");
    let (scene, _) = xml_result(&text).unwrap();
    let block = &scene.materials[scene.material_index("Block").unwrap()];
    assert_eq!(block.kind, mmpm::scene::MaterialKind::LinearElastic { e: 1e6, nu: 0.3, rho: 1000.0 });
    // And a processing instruction, for the same reason.
    let text = xml_edit("<rho>1.0</rho>", "<rho>1.<?pi x?>0</rho>");
    xml_result(&text).unwrap();
}

#[test]
fn inverted_xml_boxes_are_refused() {
    check_xml(
        &xml_edit("<Rect xmin=\"10\" xmax=\"50\"", "<Rect xmin=\"50\" xmax=\"10\""),
        "xmin=\"50\"",
        "Rect",
        &["xmax=\"10\" is below xmin=\"50\"", "does not swap"],
    );
    check_xml(
        &xml_edit(
            "<Grid xmin=\"-4\" xmax=\"104\" ymin=\"-4\" ymax=\"20\">",
            "<Grid xmin=\"-4\" xmax=\"104\" ymin=\"20\" ymax=\"-4\">",
        ),
        "<Grid",
        "Grid",
        &["ymax=\"-4\" is not above ymin=\"20\"", "does not swap"],
    );
}

#[test]
fn xml_interface_code_without_stiffnesses_is_refused() {
    check_xml(
        &xml_edit("<Friction>&mu;</Friction>", "<Friction>11</Friction>"),
        "<Friction>11",
        "Friction",
        &["imperfect interface", "Dn", "Dt", "bonded"],
    );
    // With a stiffness it is an interface; the missing direction is noted.
    let text = xml_edit("<Friction>&mu;</Friction>", "<Friction Dn=\"1e3\">11</Friction>");
    let (scene, _) = xml_result(&text).unwrap();
    assert!(matches!(scene.contacts[0].law, mmpm::scene::ContactLaw::Interface { dt, .. } if dt == -1.0));
    assert!(
        scene.notices.iter().any(|n| n.contains("<Friction>") && n.contains("no Dt")),
        "{:?}",
        scene.notices
    );
}

// ---- messages that mislead (item 8) ------------------------------------------

#[test]
fn nan_disk_centre_names_the_centre() {
    let text = edit(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ disk = { center = [nan, 0.2], radius = 0.1 } }",
    );
    let msg = check(&text, "body[0].shape.disk.center", &["finite"]);
    assert!(!msg.contains("radius"), "{msg}");
}

#[test]
fn nan_angle_names_the_angle() {
    let text = edit("max = [0.4, 0.3] }", "max = [0.4, 0.3], angle = nan }");
    let msg = check(&text, "body[0].shape.rect.angle", &["finite angle", "NaN"]);
    assert!(!msg.contains("smaller than the particle spacing"), "{msg}");
    let text = edit(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ ellipse = { center = [0.3, 0.2], radii = [0.1, 0.05], angle = inf } }",
    );
    check(&text, "body[0].shape.ellipse.angle", &["finite angle"]);
}

#[test]
fn nan_polygon_vertex_names_the_vertex() {
    let text = edit(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ polygon = [[0.1, 0.1], [0.4, nan], [0.4, 0.3]] }",
    );
    let msg = check(&text, "body[0].shape.polygon", &["vertex 1", "NaN", "finite"]);
    assert!(!msg.contains("got 3"), "{msg}");
}

#[test]
fn xml_negative_thickness_says_so() {
    let text = nairn("slide_ramp_mu030.xml").replace("thick=\"1\"", "thick=\"-1\"");
    let msg = check_xml(&text, "matname=\"Floor\" thick", "Body", &["thick=\"-1\" must be positive"]);
    assert!(!msg.contains("differs"), "{msg}");
}

#[test]
fn xml_missing_ymax_names_ymax() {
    let text = xml_edit(
        "<Rect xmin=\"10\" xmax=\"50\" ymin=\"2\" ymax=\"12\"/>",
        "<Rect xmin=\"10\" xmax=\"50\" ymin=\"2\"/>",
    );
    let msg = check_xml(&text, "<Rect xmin=\"10\"", "Rect", &["no ymax"]);
    assert!(!msg.contains("no y2"), "{msg}");
}

#[test]
fn short_table_row_names_the_row() {
    let msg = check(
        &with_rigid("{ table = [[0.0, 1.0, 0.0], [1.0, 2.0]] }"),
        "material[1].velocity.table[1]",
        &["row 1 has 2 numbers, not 3", "[t, vx, vy]"],
    );
    assert!(!msg.contains("untagged"), "{msg}");
    // A velocity of the wrong type says what it must be.
    let msg = check_syntax(&with_rigid("\"fast\""), "velocity = \"fast\"", &["`velocity` must be [vx, vy]"]);
    assert!(!msg.contains("untagged"), "{msg}");
}

#[test]
fn empty_xml_file_is_not_read_as_toml() {
    for (text, file) in [("", "empty.xml"), ("\n  \n", "empty.xml"), ("", "empty.toml")] {
        let msg = Scene::parse(text, file).expect_err("refused").to_string();
        eprintln!("{msg}");
        assert!(msg.starts_with(file) && msg.contains("empty"), "{msg}");
        assert!(!msg.contains("run"), "{msg}");
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.xml");
    std::fs::write(&p, "").unwrap();
    let msg = Scene::load(&p).expect_err("refused").to_string();
    assert!(msg.contains("NairnMPM") && msg.contains("empty"), "{msg}");
    // A file named .xml that holds TOML is read as XML, and says so.
    let msg = Scene::parse(GOOD, "scene.xml").expect_err("refused").to_string();
    assert!(msg.starts_with("scene.xml:"), "{msg}");
}

#[test]
fn too_soft_material_fix_is_possible() {
    // c ≈ 1.2e-3 m/s: the CFL step (≈ 21 s) is longer than the whole run (0.01 s).
    let msg = check(
        &edit("E = 1.0e6", "E = 1.0e-3"),
        "run.output_interval",
        &["longer than the whole run", "run.dt = "],
    );
    assert!(!msg.contains("make the interval at least one time step"), "{msg}");
    // The suggested fixed step is accepted.
    let dt = msg
        .split("run.dt = ")
        .nth(1)
        .unwrap()
        .split(|c: char| c.is_whitespace() || c == ',' || c == ')')
        .next()
        .unwrap();
    let fixed = edit("E = 1.0e6", "E = 1.0e-3").replace("output_interval = 0.001", &format!("output_interval = 0.001\ndt = {dt}"));
    common::model(&common::parse(&fixed));
}

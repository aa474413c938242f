//! Hostile and meaningless input (issue 11, items 5, 7 and 8): every case is
//! refused with an error naming the file, the key (or XML element) and a fix,
//! or read the way it is written; nothing is silently changed.
#![allow(dead_code)] // helpers for the cases of the next commits

mod common;

use mmpm::sim::{run, NoProgress, RunOptions};
use mmpm::{Model, Scene, SceneError};
use std::path::PathBuf;

const GOOD: &str = r#"
[run]
end_time = 0.01
output_interval = 0.001

[grid]
origin = [0.0, 0.0]
size = [1.0, 0.5]
cell = 0.05

[[material]]
name = "steel"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[body]]
material = "steel"
shape = { rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }
"#;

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
    assert_eq!(width, 23, "header: {:?}", rows[0]);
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

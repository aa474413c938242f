//! One-off proof (removed in the next commit): the models built from the
//! study's and the bench's typed scene edits equal those the old text edits
//! built, for every problem, variant and cell size the study runs and for the
//! bench cases over sizes, grid scales and methods.

use mmpm::scene::{Method, Scene};
use mmpm::Model;
use mmpm_cli::bench::{case_model, Case, CaseSpec};
use mmpm_cli::study::*;
use std::fmt::Write as _;

macro_rules! bundled {
    ($file:literal) => {
        include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/", $file))
    };
}
const SLIDE_FLAT: &str = bundled!("slide_flat.toml");
const SLIDE_RAMP: &str = bundled!("slide_ramp.toml");
const ROLL_FLAT: &str = bundled!("roll_flat.toml");
const DISKS_CONTACT: &str = bundled!("disks_contact.toml");
const DISKS_SINGLE: &str = bundled!("disks_single_field.toml");
const INTERFACE_TENSION: &str = bundled!("interface_tension.toml");
const INTERFACE_SHEAR: &str = bundled!("interface_shear.toml");

type StudyError = String;

fn replace(text: &mut String, from: &str, to: &str, problem: Problem, variant: &Variant) -> Result<(), StudyError> {
    if !text.contains(from) {
        return Err(format!("{} {} has no '{from}'", problem.id(), variant.label(problem)));
    }
    *text = text.replace(from, to);
    Ok(())
}

/// Drop every line that starts with `prefix` (after indentation).
fn drop_lines(text: &mut String, prefix: &str) {
    *text = text.lines().filter(|l| !l.trim_start().starts_with(prefix)).map(|l| format!("{l}\n")).collect();
}

/// The scene text of one run: the bundled file with the study's edits.
pub fn scene_text(problem: Problem, variant: &Variant, h: f64) -> Result<String, StudyError> {
    let mut t = match problem {
        Problem::V1Flat => SLIDE_FLAT,
        Problem::V1Ramp => SLIDE_RAMP,
        Problem::V2Roll | Problem::V2Slip => ROLL_FLAT,
        Problem::V3Contact => DISKS_CONTACT,
        Problem::V3Single => DISKS_SINGLE,
        Problem::V4Tension => INTERFACE_TENSION,
        Problem::V5Shear => INTERFACE_SHEAR,
    }
    .to_string();
    let r = |t: &mut String, a: &str, b: &str| replace(t, a, b, problem, variant);
    match problem {
        Problem::V1Flat => {
            r(&mut t, "size = [0.05, 0.026]", "size = [0.048, 0.028]")?;
            r(&mut t, "cell = 0.001", &format!("cell = {h}"))?;
            r(&mut t, "min = [0.0, 0.0], max = [0.05, 0.003]", "min = [0.0, 0.0], max = [0.048, 0.004]")?;
            r(
                &mut t,
                "min = [0.005, 0.003], max = [0.025, 0.023]",
                "min = [0.004, 0.004], max = [0.024, 0.024]",
            )?;
            r(&mut t, "end_time = 0.06", "end_time = 0.045")?;
        }
        Problem::V1Ramp => {
            r(&mut t, "size = [0.06, 0.05]", "size = [0.06, 0.052]")?;
            r(&mut t, "cell = 0.001", &format!("cell = {h}"))?;
            r(
                &mut t,
                "min = [0.0, 0.0155], max = [0.06, 0.0185]",
                "min = [0.002, 0.014], max = [0.058, 0.022]",
            )?;
            r(
                &mut t,
                "min = [0.024642304845, 0.022959292144], max = [0.044642304845, 0.042959292144]",
                "min = [0.023392304845, 0.026124355653], max = [0.043392304845, 0.046124355653]",
            )?;
            r(&mut t, "end_time = 0.06", "end_time = 0.045")?;
        }
        Problem::V2Roll | Problem::V2Slip => {
            r(&mut t, "cell = 0.0005", &format!("cell = {h}"))?;
            if problem == Problem::V2Slip {
                r(&mut t, "friction = 0.5", "friction = 0.1")?;
            }
        }
        Problem::V3Contact | Problem::V3Single => {
            let n = (1.0 / h).round() as u32;
            r(&mut t, "cells = [20, 20]", &format!("cells = [{n}, {n}]"))?;
            drop_lines(&mut t, "output_interval");
            r(&mut t, "[run]\n", &format!("[run]\noutput_interval = {}\n", 0.4 * h))?;
        }
        Problem::V4Tension => {
            r(&mut t, "size = [0.05, 0.004]", "size = [0.048, 0.004]")?;
            r(&mut t, "cell = 0.001", &format!("cell = {h}"))?;
            // The constants the measures use (a presence check).
            r(
                &mut t,
                "dn_tension = 5.0e6\ndn_compression = 5.0e6",
                "dn_tension = 5.0e6\ndn_compression = 5.0e6",
            )?;
        }
        Problem::V5Shear => {
            r(&mut t, "size = [0.06, 0.013]", "size = [0.06, 0.015]")?;
            r(&mut t, "cell = 0.001", &format!("cell = {h}"))?;
            r(&mut t, "min = [0.0, 0.01], max = [0.06, 0.012]", "min = [0.0, 0.01], max = [0.06, 0.0125]")?;
            r(&mut t, "dt = 1.0e7", "dt = 1.0e7")?;
        }
    }
    if let NormalChoice::Method(m, rb) = variant.normals {
        if problem == Problem::V3Single {
            return Err("a single field has no contact normals".into());
        }
        drop_lines(&mut t, "normal =");
        r(&mut t, "[multimaterial]\n", &format!("[multimaterial]\nnormals = \"{m}\"\nrigid_bias = {rb}\n"))?;
    }
    if variant.linear {
        if t.contains("shape = \"uGIMP\"") {
            r(&mut t, "shape = \"uGIMP\"", "shape = \"linear\"")?;
        } else {
            r(&mut t, "[run]\n", "[run]\nshape = \"linear\"\n")?;
        }
    }
    if variant.detection != Detection::Bundled {
        if problem == Problem::V3Single {
            return Err("a single field has no contact detection".into());
        }
        drop_lines(&mut t, "dcheck");
        drop_lines(&mut t, "contact_position");
        let add = match variant.detection {
            Detection::Approach | Detection::Bundled => "",
            Detection::Displacement => "dcheck = true\n",
            Detection::Position => "dcheck = true\ncontact_position = 0.8\n",
        };
        r(&mut t, "[multimaterial]\n", &format!("[multimaterial]\n{add}"))?;
    }
    if variant.grid_lattice {
        match problem {
            Problem::V1Ramp => r(&mut t, "lattice = \"body\"", "lattice = \"grid\"")?,
            Problem::V2Roll | Problem::V2Slip => r(&mut t, "lattice = \"polar\"", "lattice = \"grid\"")?,
            _ => {} // already on the grid lattice
        }
    }
    Ok(t)
}

fn old_study_model(problem: Problem, variant: &Variant, h: f64) -> Result<Model, String> {
    let text = scene_text(problem, variant, h)?;
    let file = format!("{} (study: h = {h:.4e} m, {})", problem.file(), variant.label(problem));
    let scene = Scene::parse(&text, &file).map_err(|e| e.to_string())?;
    Model::build(&scene).map_err(|e| e.to_string())
}

const CELL: f64 = 0.001;
const PPC: usize = 2;
const FLOOR_CELLS: usize = 3;
const MARGIN: usize = 2;
/// Block size in cells (nx, ny) for about `particles` particles.
fn block_cells(spec: &CaseSpec) -> (usize, usize) {
    let per_cell = PPC * PPC;
    let cells = (spec.particles / per_cell).max(1) as f64;
    let nx = cells.sqrt().round().max(1.0) as usize;
    let floor = match spec.case {
        Case::Single => 0.0,
        Case::Contact => ((nx + 2 * MARGIN) * FLOOR_CELLS) as f64,
    };
    let ny = ((cells - floor) / nx as f64).round().max(1.0) as usize;
    (nx, ny)
}

/// The TOML text of a generated case. `end_time` and the output interval are
/// set to `steps` time steps of `dt` (pass any positive value to learn dt).
pub fn case_toml(spec: &CaseSpec, end_time: f64) -> String {
    let (nx, ny) = block_cells(spec);
    let floor = if spec.case == Case::Contact { FLOOR_CELLS } else { 0 };
    let tight = [nx + 2 * MARGIN, floor + ny + MARGIN];
    let scale = if spec.grid_scale.is_finite() { spec.grid_scale.max(1.0) } else { 1.0 };
    let cells = tight.map(|c| (c as f64 * scale).ceil() as usize);
    let size = cells.map(|c| c as f64 * CELL);
    let x0 = MARGIN as f64 * CELL;
    let (x1, y0, y1) = (x0 + nx as f64 * CELL, floor as f64 * CELL, (floor + ny) as f64 * CELL);
    let method = spec.method.name();
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# mmpm bench case '{}': {} x {} cells of block, grid {} x {} cells",
        spec.case.name(),
        nx,
        ny,
        cells[0],
        cells[1]
    );
    // The contact case adds a rigid floor (spanning the tight box only, so the
    // grid sweep keeps the particles), tilted gravity and a Coulomb pair.
    let (cfl, gravity, bc, floor_material, floor_body, contact) = match spec.case {
        Case::Single => (
            "0.5",
            "[0.0, -9.80665]",
            "bc = { bottom = \"fixed\" }\n",
            String::new(),
            String::new(),
            String::new(),
        ),
        Case::Contact => (
            "0.25",
            "[4.903325, -8.492806]",
            "",
            "\n[[material]]\nname = \"floor\"\nkind = \"rigid\"\n".to_string(),
            format!(
                "[[body]]\nmaterial = \"floor\"\nshape = {{ rect = {{ min = [0.0, 0.0], max = [{:e}, {y0:e}] }} }}\nparticles_per_cell = {PPC}\n\n",
                tight[0] as f64 * CELL
            ),
            "[multimaterial]\n\n[[contact]]\nmaterials = [\"block\", \"floor\"]\nlaw = \"coulomb\"\nfriction = 0.3\nnormal = [0.0, -1.0]\n\n".to_string(),
        ),
    };
    let _ = write!(
        t,
        r#"[run]
end_time = {end_time:e}
output_interval = {end_time:e}
cfl = {cfl}
method = "{method}"
shape = "uGIMP"
gravity = {gravity}

[grid]
origin = [0.0, 0.0]
size = [{sx:e}, {sy:e}]
cells = [{cx}, {cy}]
{bc}
[[material]]
name = "block"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0
{floor_material}
{floor_body}[[body]]
material = "block"
shape = {{ rect = {{ min = [{x0:e}, {y0:e}], max = [{x1:e}, {y1:e}] }} }}
particles_per_cell = {PPC}

{contact}[output]
snapshots = false
"#,
        sx = size[0],
        sy = size[1],
        cx = cells[0],
        cy = cells[1],
    );
    t
}

fn old_case_model(spec: &CaseSpec, steps: u64) -> Model {
    let file = format!("bench-{}-{}.toml", spec.case.name(), spec.particles);
    let probe = Scene::parse(&case_toml(spec, 1.0), &file).unwrap();
    let end = probe.dt() * steps.max(1) as f64;
    Model::build(&Scene::parse(&case_toml(spec, end), &file).unwrap()).unwrap()
}

fn same(a: &Model, b: &Model) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

#[test]
fn study_models_equal_the_text_edits() {
    let mut runs: Vec<(Problem, Variant, f64)> = Vec::new();
    for quick in [false, true] {
        for s in cpu_series(quick).into_iter().chain(gpu_series(quick, false)) {
            runs.extend(s.levels.iter().map(|&h| (s.problem, s.variant, h)));
        }
        runs.extend(map_rows(quick).into_iter().map(|r| (r.problem, r.variant, r.h)));
    }
    // Every variant on every problem too, failures included (they must fail alike).
    let b = Variant::BUNDLED;
    let all = [
        b,
        b.linear(),
        b.grid_lattice(),
        Variant::normals("avggrad", 2.0),
        Variant::normals("maxvol", 1.0).linear(),
        b.detection(Detection::Approach),
        b.detection(Detection::Displacement),
        Variant::normals("owngrad", 1.0).detection(Detection::Position),
    ];
    let problems = [
        Problem::V1Flat,
        Problem::V1Ramp,
        Problem::V2Roll,
        Problem::V2Slip,
        Problem::V3Contact,
        Problem::V3Single,
        Problem::V4Tension,
        Problem::V5Shear,
    ];
    for p in problems {
        for v in all {
            runs.extend(p.levels().iter().map(|&h| (p, v, h)));
        }
    }
    let mut report = String::new();
    let (mut equal, mut failed_alike) = (0, 0);
    for (p, v, h) in &runs {
        match (old_study_model(*p, v, *h), build_model(*p, v, *h)) {
            (Ok(a), Ok(b)) => {
                if same(&a, &b) {
                    equal += 1;
                } else {
                    let _ = writeln!(report, "differs: {} | {} | h = {h}", p.id(), v.label(*p));
                }
            }
            (Err(_), Err(_)) => failed_alike += 1,
            (a, b) => {
                let _ = writeln!(
                    report,
                    "one failed: {} | {} | h = {h}: old {:?} new {:?}",
                    p.id(),
                    v.label(*p),
                    a.err(),
                    b.err().map(|e| e.to_string())
                );
            }
        }
    }
    eprintln!("study: {} runs, {equal} models equal, {failed_alike} refused by both", runs.len());
    assert!(report.is_empty(), "{report}");
}

#[test]
fn bench_models_equal_the_text_edits() {
    let mut n = 0;
    for case in [Case::Single, Case::Contact] {
        for particles in [1, 256, 1000, 4096, 65_536, 262_144, 1_048_576] {
            for grid_scale in [1.0, 1.5, 2.0, 8.0] {
                for method in Method::ALL {
                    let spec = CaseSpec {
                        grid_scale,
                        method,
                        ..CaseSpec::new(case, particles)
                    };
                    if particles > 65_536 && (grid_scale > 2.0 || method != Method::UslMinus) {
                        continue; // large models: a few suffice
                    }
                    for steps in [10, 1_000_000] {
                        let old = old_case_model(&spec, steps);
                        let new = case_model(&spec, steps).unwrap();
                        assert!(same(&old, &new), "{spec:?} {steps}");
                        n += 1;
                    }
                }
            }
        }
    }
    eprintln!("bench: {n} models equal");
}

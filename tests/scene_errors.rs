//! Bad input gets a clear error naming the file, the key and the fix.

mod common;

use common::GOOD;
use mmpm::scene::SceneError;
use mmpm::{Model, Scene};

fn err(text: &str) -> SceneError {
    match Scene::parse(text, "bad.toml").and_then(|s| Model::build(&s)) {
        Ok(_) => panic!("accepted a bad scene:\n{text}"),
        Err(e) => e,
    }
}

/// The message names the file, the key (when given) and has a fix line.
fn check(text: &str, key: Option<&str>, words: &[&str]) {
    let e = err(text);
    let msg = e.to_string();
    eprintln!("{msg}\n");
    assert!(msg.starts_with("bad.toml"), "no file name in: {msg}");
    assert!(msg.contains("fix:"), "no fix in: {msg}");
    if let Some(k) = key {
        assert_eq!(e.key(), Some(k), "wrong key in: {msg}");
        assert!(msg.contains(k), "key not shown in: {msg}");
    }
    for w in words {
        assert!(msg.contains(w), "'{w}' missing from: {msg}");
    }
}

#[test]
fn good_scene_is_accepted() {
    let m = Model::build(&Scene::parse(GOOD, "good.toml").unwrap()).unwrap();
    assert_eq!(m.particles.len(), 6 * 4 * 4);
}

#[test]
fn toml_syntax_error_names_the_line() {
    let text = GOOD.replace("nu = 0.3", "nu = = 0.3");
    let e = err(&text);
    let msg = e.to_string();
    let line = text.lines().position(|l| l.contains("nu = = 0.3")).unwrap() + 1;
    assert!(matches!(e, SceneError::Syntax { line: l, .. } if l == line), "{msg}");
    assert!(msg.starts_with(&format!("bad.toml:{line}:")), "{msg}");
}

#[test]
fn unknown_key_is_rejected_with_its_name() {
    let text = GOOD.replace("nu = 0.3", "nu = 0.3\nyoung = 5.0");
    let e = err(&text);
    let msg = e.to_string();
    assert!(msg.contains("unknown field `young`"), "{msg}");
    assert!(msg.contains("fix: remove the key or correct its spelling"), "{msg}");
    let line = text.lines().position(|l| l.starts_with("young")).unwrap() + 1;
    assert!(msg.starts_with(&format!("bad.toml:{line}:")), "{msg}");
}

#[test]
fn missing_required_keys() {
    check(&GOOD.replace("end_time = 0.01\n", ""), Some("run.end_time"), &["required key is missing"]);
    check(&GOOD.replace("rho = 1000.0\n", ""), Some("material[0].rho"), &["required key is missing"]);
    check(&GOOD.replace("cell = 0.05\n", ""), Some("grid.cell"), &["required key is missing"]);
    check(
        &GOOD.replace("material = \"steel\"\n", ""),
        Some("body[0].material"),
        &["required key is missing"],
    );
}

#[test]
fn non_positive_modulus() {
    check(&GOOD.replace("E = 1.0e6", "E = -5.0"), Some("material[0].E"), &["must be positive", "-5"]);
    check(&GOOD.replace("E = 1.0e6", "E = 0.0"), Some("material[0].E"), &["must be positive"]);
}

#[test]
fn poisson_ratio_out_of_range() {
    check(&GOOD.replace("nu = 0.3", "nu = 0.5"), Some("material[0].nu"), &["-1 < nu < 0.5", "0.5"]);
    check(&GOOD.replace("nu = 0.3", "nu = 0.7"), Some("material[0].nu"), &["-1 < nu < 0.5"]);
    check(&GOOD.replace("nu = 0.3", "nu = -1.0"), Some("material[0].nu"), &["-1 < nu < 0.5"]);
}

#[test]
fn non_positive_density() {
    check(
        &GOOD.replace("rho = 1000.0", "rho = 0.0"),
        Some("material[0].rho"),
        &["density must be positive"],
    );
}

#[test]
fn body_outside_the_grid() {
    check(
        &GOOD.replace("max = [0.4, 0.3]", "max = [1.4, 0.3]"),
        Some("body[0].shape"),
        &["outside the grid", "enlarge grid.size"],
    );
    let disk = GOOD.replace(
        "{ rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }",
        "{ disk = { center = [0.5, 0.45], radius = 0.1 } }",
    );
    check(&disk, Some("body[0].shape"), &["outside the grid"]);
}

#[test]
fn overlapping_bodies_are_rejected() {
    let text = format!("{GOOD}\n[[body]]\nmaterial = \"steel\"\nshape = {{ disk = {{ center = [0.4, 0.3], radius = 0.05 }} }}\n");
    check(&text, Some("body[1].shape"), &["overlaps body[0]"]);
}

#[test]
fn time_step_above_the_stable_limit() {
    // c = sqrt(E(1-nu)/(rho(1+nu)(1-2nu))) = 46.4 m/s, h = 0.05: limit 1.08e-3 s.
    check(
        &GOOD.replace("output_interval = 0.001", "output_interval = 0.005\ndt = 0.002"),
        Some("run.dt"),
        &["above the stable limit", "use dt ≤"],
    );
    check(
        &GOOD.replace("output_interval = 0.001", "output_interval = 0.001\ncfl = 1.5"),
        Some("run.cfl"),
        &["must be in (0, 1]"],
    );
}

#[test]
fn unknown_material_in_a_body() {
    check(
        &GOOD.replace("material = \"steel\"", "material = \"stell\""),
        Some("body[0].material"),
        &["unknown material 'stell'", "use one of: steel"],
    );
}

#[test]
fn other_checks() {
    check(&GOOD.replace("cell = 0.05", "cell = 0.03"), Some("grid.cell"), &["not a whole number of cells"]);
    check(
        &GOOD.replace("kind = \"elastic\"", "kind = \"viscous\""),
        Some("material[0].kind"),
        &["unknown material kind 'viscous'", "plastic"],
    );
    check(&format!("{GOOD}\n[run2]\n"), None, &["unknown field `run2`"]);
    check(
        &GOOD.replace("output_interval = 0.001", "output_interval = 0.001\nmethod = \"MUSL\""),
        Some("run.method"),
        &["unknown method 'MUSL'", "USAVG+"],
    );
    // The interface law needs its three stiffnesses, each -1 (perfect) or >= 0.
    check(
        &format!("{GOOD}\n[multimaterial]\n[[contact]]\nlaw = \"interface\"\n"),
        Some("contact[0].dt"),
        &["required key is missing"],
    );
    check(
        &format!("{GOOD}\n[multimaterial]\n[[contact]]\nlaw = \"interface\"\ndt = -2.0\ndn_tension = 0.0\ndn_compression = -1.0\n"),
        Some("contact[0].dt"),
        &["must be -1 (perfect) or ≥ 0"],
    );
    check(
        &format!("{GOOD}\n[multimaterial]\ndcheck = true\ncontact_position = 0.8\n[[contact]]\nlaw = \"interface\"\ndt = 0.0\ndn_tension = 0.0\ndn_compression = -1.0\n"),
        Some("contact[0].law"),
        &["displacements"],
    );
    // rigid_bias weighs particle normals: with the default exact geometry it would be ignored.
    check(
        &format!("{GOOD}\n[multimaterial]\nrigid_bias = 2.0\n[[contact]]\nlaw = \"stick\"\n"),
        Some("multimaterial.rigid_bias"),
        &["rigid_normals", "geometry", "set rigid_normals = \"particles\""],
    );
    check(
        &format!("{GOOD}\n[multimaterial]\nrigid_normals = \"exact\"\n[[contact]]\nlaw = \"stick\"\n"),
        Some("multimaterial.rigid_normals"),
        &["unknown rigid normal source 'exact'", "\"geometry\""],
    );
    check(
        &format!("{GOOD}\n[multimaterial]\n[[contact]]\nlaw = \"stick\"\ndt = 1.0\n"),
        Some("contact[0].dt"),
        &["takes no dt"],
    );
    check(
        &format!("{GOOD}\n[multimaterial]\n[[contact]]\nlaw = \"coulomb\"\n"),
        Some("contact[0].friction"),
        &["required key is missing"],
    );
    check(
        &format!("{GOOD}\n[multimaterial]\n[[contact]]\nlaw = \"coulomb\"\nfriction = 0.5\nstatic_friction = 0.2\n"),
        Some("contact[0].static_friction"),
        &["must be ≥ friction"],
    );
    check(
        &format!("{GOOD}\n[multimaterial]\n[[contact]]\nlaw = \"stick\"\nfriction = 0.5\n"),
        Some("contact[0].friction"),
        &["takes no friction"],
    );
    check(&format!("{GOOD}\n[multimaterial]\nnormals = \"specified\"\n[[contact]]\nlaw = \"stick\"\n[[material]]\nname = \"m2\"\nkind = \"rigid\"\n[[body]]\nmaterial = \"m2\"\nshape = {{ rect = {{ min = [0.5, 0.0], max = [0.6, 0.1] }} }}\n"), Some("multimaterial.normals"), &["have no normal"]);
    check(
        &format!("{GOOD}\n[[body]]\nmaterial = \"steel\"\nshape = {{ rect = {{ min = [0.5, 0.1], max = [0.6, 0.2] }} }}\nlattice = \"polar\"\n"),
        Some("body[1].lattice"),
        &["disks only"],
    );
    check(
        &format!("{GOOD}\n[[contact]]\nlaw = \"stick\"\n"),
        Some("contact"),
        &["need a [multimaterial] table"],
    );
}

/// `normals = "logistic"` (or NairnMPM's number 6) turns the gap check on
/// unless the scene turns it off; unknown numbers name the ones there are.
#[test]
fn logistic_normals_and_their_gap_check() {
    let mm = |body: &str| {
        Scene::parse(&format!("{GOOD}\n[multimaterial]\n{body}\n[[contact]]\nlaw = \"stick\"\n"), "s.toml")
            .unwrap()
            .multimaterial
            .unwrap()
    };
    let l = mm("normals = \"logistic\"");
    assert_eq!((l.normals, l.dcheck), (mmpm::scene::Normals::Logistic, true));
    let n = mm("normals = 6\ndcheck = false");
    assert_eq!((n.normals, n.dcheck), (mmpm::scene::Normals::Logistic, false));
    assert!(!mm("normals = \"avggrad\"").dcheck);
    check(
        &format!("{GOOD}\n[multimaterial]\nnormals = 5\n[[contact]]\nlaw = \"stick\"\n"),
        Some("multimaterial.normals"),
        &["unknown normal method 5", "6 (logistic)"],
    );
}

#[test]
fn plastic_material_errors() {
    let plastic = |extra: &str| GOOD.replace("kind = \"elastic\"", &format!("kind = \"plastic\"\n{extra}"));
    // A plastic material that passes, for contrast.
    Model::build(&Scene::parse(&plastic("yield_stress = 1.0e4\nhardening = 1.0e4"), "ok.toml").unwrap()).unwrap();
    Model::build(&Scene::parse(&plastic("yield_stress = 1.0e4\nhardening = { K = 10.0, n = 0.3 }"), "ok.toml").unwrap()).unwrap();
    check(&plastic(""), Some("material[0].yield_stress"), &["required key is missing"]);
    check(&plastic("yield_stress = -1.0"), Some("material[0].yield_stress"), &["must be positive"]);
    check(&plastic("yield_stress = 2.0e6"), Some("material[0].yield_stress"), &["below E"]);
    check(
        &plastic("yield_stress = 1.0e4\nhardening = -3.0"),
        Some("material[0].hardening"),
        &["at least 0"],
    );
    check(
        &plastic("yield_stress = 1.0e4\nhardening = { K = 1.0, n = 1.5 }"),
        Some("material[0].hardening.n"),
        &["(0, 1]"],
    );
    check(
        &plastic("yield_stress = 1.0e4\nhardening = { K = -1.0, n = 0.5 }"),
        Some("material[0].hardening.K"),
        &["at least 0"],
    );
    check(
        &GOOD.replace("rho = 1000.0", "rho = 1000.0\nyield_stress = 1.0e4"),
        Some("material[0].yield_stress"),
        &["only plastic materials yield"],
    );
    check(
        &plastic("yield_stress = 1.0e4").replace("output_interval = 0.001", "output_interval = 0.001\nmethod = \"USL-\""),
        Some("run.method"),
        &["USL- with a plastic material is not implemented", "USAVG+"],
    );
    check(
        &format!("{GOOD}\n[output]\ncolor = \"plastic_strain\"\n"),
        Some("output.color"),
        &["no material is plastic"],
    );
}

/// `[multimaterial] fields = "body"` and the `field` key on bodies.
#[test]
fn body_field_errors() {
    let base = r#"
[run]
end_time = 0.01
output_interval = 0.001

[grid]
origin = [0.0, 0.0]
size = [1.0, 1.0]
cell = 0.05

[[material]]
name = "grain"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "floor"
kind = "rigid"

[[body]]
material = "grain"
shape = { disk = { center = [0.3, 0.5], radius = 0.1 } }

[[body]]
material = "grain"
shape = { disk = { center = [0.6, 0.5], radius = 0.1 } }

[[body]]
material = "floor"
shape = { rect = { min = [0.0, 0.0], max = [1.0, 0.1] } }

[multimaterial]
fields = "body"

[[contact]]
law = "frictionless"
"#;
    let m = Model::build(&Scene::parse(base, "good.toml").unwrap()).unwrap();
    let names: Vec<&str> = m.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["grain#1", "grain#2", "floor"]);
    assert!(m.fields[2].rigid && !m.fields[0].rigid);
    let mode = base.replace("fields = \"body\"", "fields = \"grain\"");
    check(&mode, Some("multimaterial.fields"), &["unknown field mode 'grain'", "\"body\""]);
    // A row for a material against itself needs a field per body.
    let row = "[[contact]]\nmaterials = [\"grain\", \"grain\"]\nlaw = \"stick\"\n";
    Model::build(&Scene::parse(&format!("{base}\n{row}"), "good.toml").unwrap()).unwrap();
    check(
        &format!("{}\n{row}", base.replace("fields = \"body\"", "")),
        Some("contact[1].materials"),
        &["share one velocity field", "fields = \"body\""],
    );
    check(
        &format!("{base}\n{row}normal = [1.0, 0.0]\n"),
        Some("contact[1].normal"),
        &["two different materials"],
    );
    let on_body = |text: &str, k: usize, field: &str| {
        let mut parts: Vec<String> = text.split("[[body]]").map(str::to_string).collect();
        parts[k + 1] = format!("\nfield = \"{field}\"{}", parts[k + 1]);
        parts.join("[[body]]")
    };
    check(
        &on_body(&base.replace("fields = \"body\"", ""), 0, "x"),
        Some("body[0].field"),
        &["only with [multimaterial] fields = \"body\""],
    );
    check(&on_body(base, 2, "x"), Some("body[2].field"), &["rigid body moves in its material's field"]);
    check(
        &on_body(base, 1, "grain#1"),
        Some("body[1].field"),
        &["'grain#1' is the field name mmpm gives body[0]"],
    );
    check(&on_body(base, 1, ""), Some("body[1].field"), &["is empty"]);
    check(
        &on_body(base, 1, "floor"),
        Some("body[1].field"),
        &["holds a rigid body (body[2]) and a deformable one"],
    );
    check(
        &base.replace("kind = \"elastic\"", "kind = \"elastic\"\nfield = \"g\""),
        Some("material[0].field"),
        &["set per body, not per material"],
    );
    // Two bodies that name one field move as one: two fields in all.
    let shared = on_body(&on_body(base, 0, "pair"), 1, "pair");
    let m = Model::build(&Scene::parse(&shared, "good.toml").unwrap()).unwrap();
    assert_eq!(m.fields.len(), 2);
    // More bodies than fields: the message says how to group them.
    let mut many = base.to_string();
    for k in 0..15 {
        many.push_str(&format!(
            "\n[[body]]\nmaterial = \"grain\"\nshape = {{ disk = {{ center = [{:.3}, 0.8], radius = 0.02 }} }}\n",
            0.05 + 0.06 * k as f64
        ));
    }
    // Which the sparse layout (the default with fields = "body") holds.
    let m = Model::build(&Scene::parse(&many, "good.toml").unwrap()).unwrap();
    assert_eq!((m.fields.len(), m.groups.len(), m.params.n_slots), (18, 2, 4));
    assert!(m.config.sparse);
    check(
        &many.replace("fields = \"body\"", "fields = \"body\"\nslots = \"all\""),
        Some("multimaterial.slots"),
        &["18 velocity fields, more than the 16 the dense node layout holds", "field = \"...\""],
    );
}

/// `[multimaterial] slots`: a count of 2–16 or "all", and what the sparse
/// layout does not do yet.
#[test]
fn slot_errors() {
    let base = std::fs::read_to_string(common::scene_path("grains.toml")).unwrap();
    let with = |line: &str| base.replace("[multimaterial]\nfields = \"body\"", &format!("[multimaterial]\nfields = \"body\"\n{line}"));
    for bad in ["slots = 1", "slots = 17", "slots = \"some\"", "slots = -3"] {
        check(&with(bad), Some("multimaterial.slots"), &["is not a slot count", "\"all\""]);
    }
    let m = Model::build(&Scene::parse(&with("slots = 3"), "good.toml").unwrap()).unwrap();
    assert!(m.config.sparse && m.params.n_slots == 3);
    // As many slots as fields: the dense layout, which is then no larger.
    let m = Model::build(&Scene::parse(&with("slots = 13"), "good.toml").unwrap()).unwrap();
    assert!(!m.config.sparse && m.params.n_slots == 13);
    // A field of bodies of two materials has no one group.
    let two = with("slots = 2")
        .replace(
            "[[material]]\nname = \"platen\"",
            "[[material]]\nname = \"sand\"\nkind = \"elastic\"\nE = 1.0e5\nnu = 0.3\nrho = 1000.0\n\n[[material]]\nname = \"platen\"",
        )
        .replace(
            "[[body]]\nmaterial = \"platen\"",
            "[[body]]\nmaterial = \"sand\"\nfield = \"mix\"\nshape = { disk = { center = [0.01, 0.055], radius = 0.002 } }\n\n[[body]]\nmaterial = \"grain\"\nfield = \"mix\"\nshape = { disk = { center = [0.03, 0.055], radius = 0.002 } }\n\n[[body]]\nmaterial = \"platen\"",
        );
    check(&two, Some("body[1].field"), &["field 'mix' holds bodies of materials", "slots = \"all\""]);
    // Plastic grains and interfaces keep sums per pair of fields or per
    // (cell, field), which the sparse layout does not.
    let plastic = with("slots = 4").replace("kind = \"elastic\"\nE = 1.0e5", "kind = \"plastic\"\nyield_stress = 1.0e4\nE = 1.0e5");
    check(&plastic, Some("multimaterial.slots"), &["is plastic", "not implemented yet", "slots = \"all\""]);
    // Rows per field need fields to tell apart.
    check(
        &format!("{GOOD}\n[output]\nbody_history = true\n"),
        Some("output.body_history"),
        &["multimaterial mode", "fields = \"body\""],
    );
    let interface = with("slots = 4").replace(
        "law = \"coulomb\"\nfriction = 0.3",
        "law = \"interface\"\ndt = 1.0e6\ndn_tension = 1.0e6\ndn_compression = 1.0e6",
    );
    check(&interface, Some("contact"), &["imperfect interface", "not implemented yet", "slots = \"all\""]);
}

/// `[[pack]]`: disks placed at random in a region.
#[test]
fn pack_errors() {
    let base = std::fs::read_to_string(common::scene_path("grains.toml")).unwrap();
    let m = Model::build(&Scene::parse(&base, "good.toml").unwrap()).unwrap();
    assert_eq!(m.fields.len(), 13);
    let edit = |from: &str, to: &str| {
        assert!(base.contains(from), "{from}");
        base.replace(from, to)
    };
    check(
        &edit("material = \"grain\"\nregion", "material = \"sand\"\nregion"),
        Some("pack[0].material"),
        &["unknown material 'sand'"],
    );
    check(
        &edit("material = \"grain\"\nregion", "material = \"platen\"\nregion"),
        Some("pack[0].material"),
        &["rigid"],
    );
    check(
        &edit("radius = [0.004, 0.006]", "radius = [0.006, 0.004]"),
        Some("pack[0].radius"),
        &["min ≤ max"],
    );
    check(&edit("radius = [0.004, 0.006]", "radius = [0.004]"), Some("pack[0].radius"), &["1 values"]);
    check(
        &edit("radius = [0.004, 0.006]", "radius = 0.0005"),
        Some("pack[0].radius"),
        &["less than a cell"],
    );
    check(&edit("count = 12", "count = 12\nfraction = 0.3"), Some("pack[0].fraction"), &["both given"]);
    check(&edit("count = 12\n", ""), Some("pack[0].count"), &["no count or fraction"]);
    check(&edit("count = 12", "fraction = 1.5"), Some("pack[0].fraction"), &["between 0 and 1"]);
    check(
        &edit("count = 12", "count = 400"),
        Some("pack[0].count"),
        &["asks for 400 disks", "found no room", "jams near 55%"],
    );
    check(
        &edit("max = [0.05, 0.045]", "max = [0.06, 0.045]"),
        Some("pack[0].region"),
        &["outside the grid"],
    );
    check(&edit("seed = 2", "seed = -1"), Some("pack[0].seed"), &["≥ 0"]);
    // Grains clear of the bodies: a wall across the region.
    let wall = edit(
        "[multimaterial]",
        "[[body]]\nmaterial = \"platen\"\nshape = { rect = { min = [0.024, 0.0], max = [0.026, 0.045] } }\n\n[multimaterial]",
    );
    let m = Model::build(&Scene::parse(&wall, "good.toml").unwrap()).unwrap();
    for b in m.scene.bodies.iter().filter(|b| b.material == 0) {
        let mmpm::scene::Shape::Disk { center, radius } = b.shape else { panic!() };
        assert!(center[0] + radius <= 0.024 || center[0] - radius >= 0.026, "{center:?} {radius}");
    }
}

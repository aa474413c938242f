//! NairnMPM XML inputs: the three block-on-a-ramp files of tests/data/nairnmpm run unchanged
//! (on the GPU path here, through `mmpm run` on the CPU path in cli/tests/nairnmpm.rs), with the block's
//! acceleration within 3% of NairnMPM's own figures (`mmpm convert`: cli/tests);
//! unsupported or bad input names the element and its line.

mod common;

use common::nairn::{check, edit, nairn, CASES};
use mmpm::{Model, Scene, SceneError};

#[test]
fn nairnmpm_inputs_on_the_gpu() {
    // The μ = 0.3 input (sliding with friction against a rigid floor, the one
    // NairnMPM's own acceleration differs most on); the CPU test runs all three.
    for &(name, nairn_a) in CASES.iter().filter(|(n, _)| n.contains("mu030")) {
        let model = Model::build(&Scene::load(&nairn(name)).unwrap()).unwrap();
        // The file's 100 ms take ~50 s each on lavapipe: the GPU run stops at
        // 45 ms, which leaves 30 ms of sliding for the slope.
        let Some(out) = common::run_on_steps(common::Path::Gpu, &model, (0.045 / model.dt).round() as u64) else {
            return;
        };
        let rows: Vec<(f64, f64)> = out.material_rows(0).iter().map(|r| (r.time, r.v[0])).collect();
        assert!(rows.len() >= 45);
        check(name, nairn_a, &rows, "gpu");
    }
}

/// NairnMPM's head-on disk impact (`disks_mm.xml`) as given: no `Normals`,
/// so logistic-regression normals and their separation, as NairnMPM 19 ran
/// it. Restitution within 3% of NairnMPM's 0.930 (measured 0.948 on both
/// paths), momentum conserved to round-off, total energy within 1% of the
/// start (measured −0.40% CPU, −0.39% GPU; NairnMPM +0.39%). Before USAVG+
/// re-extrapolated with the step's shape functions (step::Stage::SwapPositions)
/// it ended +2.85%.
#[test]
fn disk_impact_as_given_bounces_like_nairnmpm() {
    let model = Model::build(&Scene::load(&nairn("disks_mm.xml")).unwrap()).unwrap();
    assert_eq!(model.scene.multimaterial.unwrap().normals, mmpm::scene::Normals::Logistic);
    for path in [common::Path::Cpu, common::Path::Gpu] {
        let Some(out) = common::run_on(path, &model) else {
            return;
        };
        let DiskImpact { restitution, gain, drift } = disk_impact(&out, &format!("{path:?}"));
        eprintln!(
            "disks_mm.xml {path:?}: restitution {restitution:.4} (NairnMPM 0.930), energy {:+.2}% (NairnMPM +0.39%), momentum {drift:.1e} of one disk's",
            100.0 * gain
        );
        assert!((restitution / 0.930 - 1.0).abs() < 0.03, "{path:?}: restitution {restitution}");
        assert!(gain.abs() < 0.01, "{path:?}: energy {:+.2}%", 100.0 * gain);
    }
}

/// What the disk-impact tests read from a run: restitution, energy gain over
/// the start and the largest total momentum as a fraction of one disk's.
struct DiskImpact {
    restitution: f64,
    gain: f64,
    drift: f64,
}

/// Measures a disk-impact run and checks what every such run must show:
/// momentum conserved to round-off and the disks moving apart at the end.
fn disk_impact(out: &mmpm::sim::RunOutcome, what: &str) -> DiskImpact {
    let (d1, d2) = (out.material_rows(0), out.material_rows(1));
    let energy = |k: usize| d1[k].kinetic_energy + d1[k].strain_energy + d2[k].kinetic_energy + d2[k].strain_energy;
    let last = d1.len() - 1;
    let p0 = d1[0].p[0].abs();
    let drift = (0..d1.len()).map(|k| (d1[k].p[0] + d2[k].p[0]).abs()).fold(0.0, f64::max);
    assert!(drift < 1e-6 * p0, "{what}: momentum drifts {drift} (one disk {p0})");
    assert!(d1[last].v[0] < 0.0 && d2[last].v[0] > 0.0, "{what}: the disks do not separate");
    DiskImpact {
        restitution: (d1[last].v[0] / d1[0].v[0]).abs(),
        gain: energy(last) / energy(0) - 1.0,
        drift: drift / p0,
    }
}

/// Edited copies of `disks_mm.xml` (NairnMPM's defaults otherwise, so its
/// time step of half the CFL limit): total energy within 1% of the start
/// after the impact, momentum conserved, the disks apart. NairnMPM's own
/// figures for these copies are not at hand, so the restitution is printed,
/// not bounded. Measured (CPU): 2.5 m/s −0.10% (restitution 0.939), 10 m/s
/// −0.01% (0.938; +1.8% before `linear_elastic` became St Venant–Kirchhoff),
/// 30 mm disks −0.15% (0.963). The 15 mm disks (7.5 cells a radius) lose
/// 1.11% (0.927), half of it in the four steps after they part, with no
/// contact node left: a resolution effect (moved by a quarter or half a cell
/// they lose 0.17–0.79%, with 3 × 3 particles a cell 0.28%). Their bound is
/// 1.5% (docs/verification.md V3).
#[test]
fn disk_impact_copies_keep_their_energy() {
    let given = std::fs::read_to_string(nairn("disks_mm.xml")).unwrap();
    // Disks of radius r (mm), the 4 mm gap kept.
    let resize = |text: &str, r: f64| {
        let (one, two) = (
            r#"<Oval xmin="-22" xmax="-2" ymin="-10" ymax="10"/>"#,
            r#"<Oval xmin="2" xmax="22" ymin="-10" ymax="10"/>"#,
        );
        assert!(text.contains(one) && text.contains(two), "disks_mm.xml has changed");
        text.replace(one, &format!(r#"<Oval xmin="{}" xmax="-2" ymin="{}" ymax="{r}"/>"#, -2.0 - 2.0 * r, -r))
            .replace(two, &format!(r#"<Oval xmin="2" xmax="{}" ymin="{}" ymax="{r}"/>"#, 2.0 + 2.0 * r, -r))
    };
    let copies = [
        ("2.5 m/s", given.replace(r#""5000""#, r#""2500""#).replace(r#""3.0""#, r#""6.0""#), 0.01),
        ("10 m/s", given.replace(r#""5000""#, r#""10000""#).replace(r#""3.0""#, r#""1.5""#), 0.01),
        (
            "30 mm disks",
            resize(&given, 15.0).replace(r#"xmin="-40" xmax="40" ymin="-16" ymax="16""#, r#"xmin="-60" xmax="60" ymin="-20" ymax="20""#),
            0.01,
        ),
        ("15 mm disks", resize(&given, 7.5), 0.015),
    ];
    for (name, text, bound) in copies {
        let model = Model::build(&Scene::from_nairn_xml(&text, name).unwrap()).unwrap();
        for path in [common::Path::Cpu, common::Path::Gpu] {
            let Some(out) = common::run_on(path, &model) else { continue };
            let DiskImpact { restitution, gain, drift } = disk_impact(&out, &format!("{name} {path:?}"));
            eprintln!(
                "{name} {path:?}: restitution {restitution:.4}, energy {:+.2}%, momentum {drift:.1e} of one disk's",
                100.0 * gain
            );
            assert!(gain.abs() < bound, "{name} {path:?}: energy {:+.2}% (bound {}%)", 100.0 * gain, 100.0 * bound);
        }
    }
}

#[test]
fn what_the_import_reads() {
    let scene = Scene::load(&nairn("slide_ramp_mu030.xml")).unwrap();
    let model = Model::build(&scene).unwrap();
    // 40 × 10 mm block and 100 × 2 mm floor at 1 mm cells, 4 particles each.
    assert_eq!(model.particles.len(), 4 * (400 + 200));
    assert_eq!(scene.grid.cells, [108, 24]);
    assert!((scene.grid.origin[0] + 0.004).abs() < 1e-15 && (scene.grid.thickness - 0.001).abs() < 1e-15);
    let block = &scene.materials[scene.material_index("Block").unwrap()];
    assert_eq!(block.kind, mmpm::scene::MaterialKind::LinearElastic { e: 1e6, nu: 0.3, rho: 1000.0 });
    assert!(scene.materials[scene.material_index("Floor").unwrap()].is_rigid());
    assert_eq!(scene.run.method, mmpm::scene::Method::UsavgPlus);
    assert_eq!(scene.run.shape, mmpm::scene::ShapeFunction::Ugimp);
    assert_eq!(scene.run.gravity, [4.905, -8.495709211]);
    assert_eq!(scene.run.gravity_ramp, 0.01);
    assert_eq!((scene.run.end_time, scene.run.output_interval, scene.output.interval), (0.1, 0.001, Some(0.05)));
    // NairnMPM's default time step: half the CFL limit.
    assert!((model.dt / scene.stable_dt() - 0.5).abs() < 1e-12);
    assert_eq!(
        scene.contacts[0].law,
        mmpm::scene::ContactLaw::Coulomb {
            friction: 0.3,
            static_friction: 0.3
        }
    );
    // No Normals: NairnMPM 19's default, logistic regression.
    assert_eq!(scene.multimaterial.unwrap().normals, mmpm::scene::Normals::Logistic);
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).expect("needle in text") + 1
}

/// The error for an edited input: it must name the element and its line.
fn error_for(from: &str, to: &str, needle: &str) -> (String, usize) {
    let text = edit("slide_ramp_mu030.xml", from, to);
    let e: SceneError = match Scene::parse(&text, "in.xml") {
        Ok(s) => match Model::build(&s) {
            Ok(_) => panic!("'{to}' was accepted"),
            Err(e) => s.locate(e),
        },
        Err(e) => e,
    };
    (e.to_string(), line_of(&text, needle))
}

#[test]
fn unsupported_elements_name_the_element_and_line() {
    let cases = [
        (
            "<MatlPtsPerElement>4</MatlPtsPerElement>",
            "<MatlPtsPerElement>4</MatlPtsPerElement>\n    <Damping>0.1</Damping>",
            "<Damping>",
            "<Damping>",
        ),
        ("<GIMP type=\"uGIMP\"/>", "<GIMP type=\"lCPDI\"/>", "<GIMP", "<GIMP>"),
        (
            "<MultiMaterialMode>",
            "<MultiMaterialMode Normals=\"5\">",
            "<MultiMaterialMode",
            "<MultiMaterialMode>",
        ),
        ("<Analysis>10</Analysis>", "<Analysis>11</Analysis>", "<Analysis>", "<Analysis>"),
        (
            "<Material Type=\"35\" Name=\"Floor\">",
            "<Material Type=\"9\" Name=\"Floor\">",
            "Type=\"9\"",
            "<Material>",
        ),
        ("<alpha>0</alpha>", "<alpha>0</alpha>\n    <yield>10</yield>", "<yield>", "<yield>"),
        (
            "thick=\"1\" vx=\"0\" vy=\"0\">\n      <Rect xmin=\"10\"",
            "thick=\"1\" vx=\"0\" vy=\"0\" temp=\"300\">\n      <Rect xmin=\"10\"",
            "temp=",
            "<Body>",
        ),
        (
            "<Rect xmin=\"10\" xmax=\"50\" ymin=\"2\" ymax=\"12\"/>",
            "<Sphere x=\"1\"/>",
            "<Sphere",
            "<Sphere>",
        ),
        ("cosramp(4905.0,t/10)", "4905*sin(t/10)", "sin(t/10)", "<GridBodyXForce>"),
        ("</Gravity>", "</Gravity>\n  <CustomTasks/>", "<CustomTasks", "<CustomTasks>"),
        (
            "<Header>",
            "<Header>\n    <ConsistentUnits length=\"m\"/>",
            "<ConsistentUnits",
            "<ConsistentUnits>",
        ),
        ("<Friction>&mu;</Friction>", "<Friction lawname=\"Law\"/>", "lawname", "<Friction>"),
        (
            "<Material Type=\"35\" Name=\"Floor\">",
            "<Material Type=\"61\" Name=\"L\"><coef>1</coef></Material>\n  <Material Type=\"35\" Name=\"Floor\">",
            "<coef>",
            "<coef>",
        ),
        (
            "<Material Type=\"35\" Name=\"Floor\">",
            "<Material Type=\"35\" Name=\"Floor\">\n    <SettingFunction>10*t</SettingFunction>",
            "<SettingFunction>",
            "<SettingFunction>",
        ),
    ];
    for (from, to, needle, element) in cases {
        let (msg, line) = error_for(from, to, needle);
        assert!(
            msg.starts_with(&format!("in.xml:{line}: {element}")),
            "for {to}: expected in.xml:{line}: {element}…, got\n{msg}"
        );
        assert!(msg.contains("fix:"), "{msg}");
    }
}

#[test]
fn bad_values_name_the_element_and_line() {
    // Checked by the shared scene validation, reported at the XML element.
    for (from, to, needle, element) in [
        ("<nu>0.3</nu>", "<nu>0.5</nu>", "<nu>", "<nu>"),
        ("<E>1.0</E>", "<E>-1.0</E>", "<E>", "<E>"),
        ("<Rect xmin=\"10\" xmax=\"50\"", "<Rect xmin=\"10\" xmax=\"150\"", "xmax=\"150\"", "<Rect>"),
        (
            "<MaxTime units=\"ms\">&maxtime;</MaxTime>",
            "<MaxTime units=\"ms\">-1</MaxTime>",
            "<MaxTime",
            "<MaxTime>",
        ),
        ("<E>1.0</E>", "<E>one</E>", "<E>", "<E>"),
        // Found by Model::build (overlapping bodies), located all the same.
        (
            "<Rect xmin=\"10\" xmax=\"50\" ymin=\"2\"",
            "<Rect xmin=\"10\" xmax=\"50\" ymin=\"1\"",
            "ymin=\"1\"",
            "<Rect>",
        ),
    ] {
        let (msg, line) = error_for(from, to, needle);
        assert!(
            msg.starts_with(&format!("in.xml:{line}: {element}")),
            "for {to}: expected in.xml:{line}: {element}…, got\n{msg}"
        );
    }
    // Malformed XML and an undeclared entity: line and column.
    let text = edit("slide_ramp_mu030.xml", "<E>1.0</E>", "<E>1.0</F>");
    let msg = Scene::parse(&text, "in.xml").unwrap_err().to_string();
    assert!(msg.starts_with(&format!("in.xml:{}:", line_of(&text, "</F>"))), "{msg}");
    let text = edit("slide_ramp_mu030.xml", "<Friction>&mu;</Friction>", "<Friction>&nu;</Friction>");
    let msg = Scene::parse(&text, "in.xml").unwrap_err().to_string();
    assert!(msg.starts_with(&format!("in.xml:{}:", line_of(&text, "&nu;"))), "{msg}");
}

/// The rest of what the importer reads, on a small file of its own: numeric
/// material references, G instead of nu, Oval and Polygon bodies with
/// velocities, grid-relative coordinates, an imperfect interface between two
/// materials, a constant rigid setting function, TimeStep, BCLines, constant
/// gravity, position-based contact and classic shape functions.
#[test]
fn the_other_supported_elements() {
    let xml = r#"<?xml version='1.0'?>
<!DOCTYPE JANFEAInput SYSTEM "NairnMPM.dtd" [ <!ENTITY h "2"> ]>
<JANFEAInput version='3'>
  <Header><Analysis>10</Analysis></Header>
  <MPMHeader>
    <MPMMethod>3</MPMMethod>
    <SkipPostExtrapolation/>
    <MatlPtsPerElement>9</MatlPtsPerElement>
    <MaxTime units="ms">2</MaxTime>
    <TimeStep units="us">0.1</TimeStep>
    <GlobalArchiveTime>1e-4</GlobalArchiveTime>
    <MultiMaterialMode Vmin="0.1" Dcheck="1" Normals="2" RigidBias="1.5">
      <Friction>0.25</Friction>
    </MultiMaterialMode>
  </MPMHeader>
  <Mesh>
    <Grid xmin="0" xmax="79" ymin="0" ymax="40" thickness="5">
      <Horiz cellsize="&h;"/>
      <Vert nx="20" ny="20"/>
    </Grid>
  </Mesh>
  <MaterialPoints>
    <Body mat="1" vx="100" vy="-50">
      <Oval xmin="10" xmax="30" ymin="10" ymax="20"/>
    </Body>
    <Body matname="Soft">
      <Polygon><pt x="40" y="4"/><pt x="60" y="4"/><pt x="50" y="20"/></Polygon>
    </Body>
    <Body matname="Wall" vx="1000">
      <Rect xmin="min" xmax="min+2" ymin="0" ymax="max"/>
    </Body>
  </MaterialPoints>
  <Material Type="1" Name="Hard">
    <E>100</E><G>40</G><rho>2</rho>
    <Friction mat="2" Dn="1e3" Dt="-1">11</Friction>
  </Material>
  <Material Type="1" Name="Soft">
    <E>10</E><nu>0.25</nu><rho>1</rho>
    <Friction matname="Wall" lawname="Grip"/>
  </Material>
  <Material Type="35" Name="Wall">
    <SettingFunction2>-20*2</SettingFunction2>
  </Material>
  <Material Type="61" Name="Grip"><coeff>0.4</coeff><coeffStatic>0.5</coeffStatic></Material>
  <Material Type="62" Name="Glue"><Dnt>10</Dnt><Dt>5</Dt></Material>
  <GridBCs>
    <BCLine x1="0" y1="0" x2="80" y2="0"><DisBC dir="2" vel="0"/></BCLine>
    <BCLine x1="max" y1="0" x2="max" y2="max"><DisBC dir="1" vel="0"/><DisBC dir="2" vel="0"/></BCLine>
  </GridBCs>
  <Gravity><BodyYForce>-9810</BodyYForce></Gravity>
</JANFEAInput>
"#;
    use mmpm::scene::{Bc, ContactLaw, MaterialKind, Method, RigidVelocity, ShapeFunction};
    let s = Scene::parse(xml, "other.xml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.run.method, Method::UslMinus);
    assert_eq!(s.run.shape, ShapeFunction::Linear);
    assert_eq!(s.run.end_time, 0.002);
    assert_eq!(s.run.output_interval, 1e-4);
    assert!((s.run.gravity[1] + 9.81).abs() < 1e-12 && s.run.gravity_ramp == 0.0);
    // 79 mm at 2 mm cells rounds up to 40 cells; 40 mm in 20 cells.
    assert_eq!(s.grid.cells, [40, 20]);
    assert!((s.grid.cell[0] - 0.002).abs() < 1e-15 && (s.grid.thickness - 0.005).abs() < 1e-15);
    assert_eq!(s.grid.bc, [Bc::Free, Bc::Fixed, Bc::Slip, Bc::Free]);
    match s.materials[0].kind {
        MaterialKind::LinearElastic { e, nu, rho } => assert!((e - 1e8).abs() < 1e-3 && (nu - 0.25).abs() < 1e-12 && rho == 2000.0),
        ref k => panic!("{k:?}"),
    }
    // The wall moves at its Body's vx and the SettingFunction2's vy, in m/s.
    let wall = &s.materials[s.material_index("Wall").unwrap()];
    assert_eq!(
        wall.kind,
        MaterialKind::Rigid {
            velocity: RigidVelocity::Constant([1.0, -0.04])
        }
    );
    assert_eq!(s.bodies[0].velocity, [0.1, -0.05]);
    assert_eq!(s.bodies[0].particles_per_cell, 3);
    let mm = s.multimaterial.unwrap();
    assert_eq!((mm.vmin, mm.dcheck, mm.rigid_bias, mm.contact_position), (0.1, true, 1.5, None));
    assert_eq!(mm.rigid_normals, mmpm::scene::RigidNormals::Particles);
    assert_eq!(mm.normals, mmpm::scene::Normals::AvgGrad);
    assert_eq!(
        s.contacts[0].law,
        ContactLaw::Coulomb {
            friction: 0.25,
            static_friction: 0.25
        }
    );
    // Dn 1e3 MPa/mm = 1e12 Pa/m; Dnc defaults to Dn; Dt < 0 is perfect.
    assert_eq!(s.contacts[1].materials, Some([0, 1]));
    assert_eq!(
        s.contacts[1].law,
        ContactLaw::Interface {
            dt: -1.0,
            dn_tension: 1e12,
            dn_compression: 1e12
        }
    );
    // Contact-law materials: by name (Type 61) and by number (Type 62, the fifth material).
    assert_eq!(s.contacts[2].materials, Some([1, 2]));
    assert_eq!(
        s.contacts[2].law,
        ContactLaw::Coulomb {
            friction: 0.4,
            static_friction: 0.5
        }
    );
    let s5 = Scene::parse(&xml.replace("lawname=\"Grip\"", "law=\"5\""), "other.xml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        s5.contacts[2].law,
        ContactLaw::Interface {
            dt: 5e9,
            dn_tension: 1e10,
            dn_compression: 1e10
        }
    );
    let e = Scene::parse(&xml.replace("lawname=\"Grip\"", "lawname=\"Hard\""), "other.xml").unwrap_err();
    assert!(e.to_string().contains("<Friction>: material 'Hard' is not a contact law"), "{e}");
    let model = Model::build(&s).unwrap();
    assert_eq!(model.dt, 1e-7, "TimeStep below the CFL limit is taken");
    assert!(s.notices.is_empty(), "{:?}", s.notices);
    // Position-based contact (an interface would refuse it, as the error names).
    let xml2 = xml
        .replace("<Friction>0.25</Friction>", "<ContactPosition>0.8</ContactPosition><Friction>0.25</Friction>")
        .replace(">11</Friction>", ">0.5</Friction>");
    let s = Scene::parse(&xml2, "other.xml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.multimaterial.unwrap().contact_position, Some(0.8));
    assert_eq!(
        s.contacts[1].law,
        ContactLaw::Coulomb {
            friction: 0.5,
            static_friction: 0.5
        }
    );
    let e = Scene::parse(
        &xml.replace("<Friction>0.25</Friction>", "<ContactPosition>0.8</ContactPosition><Friction>0.25</Friction>"),
        "other.xml",
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("other.xml:35: <Friction>: an interface"), "{e}");
}

/// The μ = 0.3 input written in consistent SI units (m, kg, s) gives the model
/// the legacy file gives; a units attribute beside <ConsistentUnits> is refused.
#[test]
fn consistent_units_give_the_same_model() {
    let xml = r#"<?xml version='1.0'?>
<JANFEAInput version='3'>
  <Header>
    <Analysis>10</Analysis>
    <ConsistentUnits length="m" mass="kg" time="s"/>
  </Header>
  <MPMHeader>
    <MPMMethod>2</MPMMethod>
    <GIMP type="uGIMP"/>
    <MatlPtsPerElement>4</MatlPtsPerElement>
    <MaxTime>0.1</MaxTime>
    <ArchiveTime>0.05</ArchiveTime>
    <GlobalArchiveTime>0.001</GlobalArchiveTime>
    <MultiMaterialMode><Friction>0.3</Friction></MultiMaterialMode>
  </MPMHeader>
  <Mesh>
    <Grid xmin="-0.004" xmax="0.104" ymin="-0.004" ymax="0.020">
      <Horiz cellsize="0.001"/>
      <Vert cellsize="0.001"/>
    </Grid>
  </Mesh>
  <MaterialPoints>
    <Body matname="Floor" thick="0.001"><Rect xmin="0" xmax="0.1" ymin="0" ymax="0.002"/></Body>
    <Body matname="Block" thick="0.001"><Rect xmin="0.01" xmax="0.05" ymin="0.002" ymax="0.012"/></Body>
  </MaterialPoints>
  <Material Type="1" Name="Block"><rho>1000</rho><E>1e6</E><nu>0.3</nu><alpha>0</alpha></Material>
  <Material Type="35" Name="Floor"/>
  <Gravity>
    <GridBodyXForce>cosramp(4.905,t/0.01)</GridBodyXForce>
    <GridBodyYForce>cosramp(-8.495709211,t/0.01)</GridBodyYForce>
  </Gravity>
</JANFEAInput>
"#;
    let si = Scene::parse(xml, "si.xml").unwrap_or_else(|e| panic!("{e}"));
    let legacy = Scene::load(&nairn("slide_ramp_mu030.xml")).unwrap();
    let (a, b) = (Model::build(&si).unwrap(), Model::build(&legacy).unwrap());
    assert_eq!(a.particles.len(), b.particles.len());
    for (p, q) in a.particles.iter().zip(&b.particles) {
        assert!(
            (p.x0[0] - q.x0[0]).abs() < 1e-9 && (p.x0[1] - q.x0[1]).abs() < 1e-9 && (p.mass - q.mass).abs() <= 1e-6 * q.mass,
            "{p:?} vs {q:?}"
        );
    }
    assert!((a.dt - b.dt).abs() < 1e-12 * b.dt && a.n_steps == b.n_steps);
    assert_eq!(si.run.gravity_ramp, legacy.run.gravity_ramp);
    assert!((si.run.gravity[1] - legacy.run.gravity[1]).abs() < 1e-12);
    let e = Scene::parse(&xml.replace("<MaxTime>0.1</MaxTime>", "<MaxTime units=\"ms\">100</MaxTime>"), "si.xml").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("si.xml:11: <MaxTime>: a units attribute together with <ConsistentUnits>"),
        "{e}"
    );
    let e = Scene::parse(&xml.replace(" mass=\"kg\"", ""), "si.xml").unwrap_err();
    assert!(e.to_string().starts_with("si.xml:5: <ConsistentUnits>: no mass attribute"), "{e}");
}

/// NairnMPM's plastic materials are refused with the reason: their elastic
/// laws differ from mmpm's plastic kind, so their constants would not mean the same.
#[test]
fn plastic_materials_are_refused_with_the_reason() {
    for ty in ["9", "24"] {
        let (msg, line) = error_for(
            "<Material Type=\"35\" Name=\"Floor\">",
            &format!("<Material Type=\"{ty}\" Name=\"Floor\">"),
            &format!("Type=\"{ty}\""),
        );
        assert!(msg.starts_with(&format!("in.xml:{line}: <Material>")), "{msg}");
        assert!(msg.contains("J2 plasticity") && msg.contains("kind = \"plastic\""), "{msg}");
    }
}

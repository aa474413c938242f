//! Every WGSL module the GPU path builds (generated prelude + common +
//! node-buffer access variant + stage file) parses and validates with naga, for every kernel and
//! pipeline-constant combination the step lists use; each file's compute entry
//! points are exactly its kernels; the WGSL structs match the Rust layouts; and
//! the GL backend's modules translate to GLSL ES 3.10. No
//! adapter needed.
//!
//! The constants shared with Rust are not checked against a mirror: they are
//! generated from the Rust ones (mmpm::gpu::prelude) and cannot differ. What is
//! checked is that no shader file declares one of them itself, and that naga
//! reads each generated declaration back as the Rust value.

use mmpm::gpu::buffers::{GeometryGpu, TablesGpu};
use mmpm::gpu::kernels::{
    compaction_kernels, full_grid, module_source, module_source_with, over_region, region_kernels, slot_cap, stage_kernel, KernelSpec, NodeAccess, ShaderFile,
};
use mmpm::gpu::prelude::{wgsl_constants, wgsl_prelude, WgslValue};
use mmpm::gpu::AtomicsMode;
use mmpm::model::{MaterialGpu, PairLaw, Params, Particle, RigidSurface, StepConfig, StepParams, MAX_FIELDS, MAX_MATERIALS};
use mmpm::scene::{FieldMode, Method, MultimaterialSpec, Normals, RigidNormals, ShapeFunction};
use mmpm::step::{stages, Stage};
use naga::valid::{Capabilities, ValidationFlags, Validator};
use std::mem::{offset_of, size_of};

const MODES: [AtomicsMode; 2] = [AtomicsMode::Native, AtomicsMode::Cas];

fn caps(nodes: NodeAccess) -> Capabilities {
    match nodes {
        NodeAccess::Native => Capabilities::SHADER_FLOAT32_ATOMIC,
        _ => Capabilities::empty(),
    }
}

fn name(file: ShaderFile, nodes: NodeAccess) -> String {
    format!("{} ({})", file.file_name(), nodes.name())
}

fn parse(file: ShaderFile, nodes: NodeAccess) -> naga::Module {
    let src = module_source(file, nodes);
    naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}: {}", name(file, nodes), e.emit_to_string(&src)))
}

fn validate(file: ShaderFile, nodes: NodeAccess, module: &naga::Module, caps: Capabilities) -> Result<naga::valid::ModuleInfo, String> {
    let src = module_source(file, nodes);
    Validator::new(ValidationFlags::all(), caps)
        .validate(module)
        .map_err(|e| e.emit_to_string(&src))
}

/// The modules the host builds of `file`, one per atomics mode (the same
/// plain module for both where the file never adds concurrently).
fn variants(file: ShaderFile) -> Vec<NodeAccess> {
    let mut v: Vec<NodeAccess> = MODES.iter().map(|m| NodeAccess::of(file, *m)).collect();
    v.dedup();
    v
}

fn compute_entry_points(module: &naga::Module) -> Vec<&str> {
    module
        .entry_points
        .iter()
        .filter(|ep| ep.stage == naga::ShaderStage::Compute)
        .map(|ep| ep.name.as_str())
        .collect()
}

#[test]
fn every_module_parses_and_validates() {
    for file in ShaderFile::ALL {
        for nodes in variants(file) {
            let module = parse(file, nodes);
            validate(file, nodes, &module, caps(nodes)).unwrap_or_else(|e| panic!("{}: {e}", name(file, nodes)));
        }
    }
}

/// `ShaderFile::scatters` tells the truth: the plain node buffer (no
/// `add_node`, no f32 tallies) validates exactly for the files that never add.
#[test]
fn plain_nodes_exactly_for_the_files_that_do_not_scatter() {
    for file in ShaderFile::ALL {
        let src = module_source(file, NodeAccess::Plain);
        let ok = naga::front::wgsl::parse_str(&src)
            .ok()
            .is_some_and(|m| validate(file, NodeAccess::Plain, &m, Capabilities::empty()).is_ok());
        assert_eq!(ok, !file.scatters(), "{}: plain node buffer validates: {ok}", file.file_name());
        assert_eq!(variants(file) == [NodeAccess::Plain], !file.scatters(), "{}", file.file_name());
    }
}

/// Each stage's kernel, named `Stage::name`, is a compute entry point of the
/// file it is dispatched from; and each file defines no compute entry point
/// that no kernel uses (`ShaderFile::entry_points`: the stages' kernels and the
/// contact list builders).
#[test]
fn entry_points_are_exactly_the_kernels() {
    for stage in Stage::EACH {
        let file = ShaderFile::of_stage(stage);
        let module = parse(file, NodeAccess::of(file, AtomicsMode::Cas));
        assert!(
            compute_entry_points(&module).contains(&stage.name()),
            "{} lacks compute entry point {} of stage {stage:?}",
            file.file_name(),
            stage.name()
        );
    }
    for file in ShaderFile::ALL {
        for nodes in variants(file) {
            let mut defined = compute_entry_points(&parse(file, nodes)).into_iter().map(String::from).collect::<Vec<_>>();
            let mut kernels = file.entry_points().into_iter().map(String::from).collect::<Vec<_>>();
            defined.sort();
            kernels.sort();
            assert_eq!(defined, kernels, "{}: compute entry points vs kernels", name(file, nodes));
        }
    }
}

/// Why the fallback is a module of its own: a module declaring atomic<f32>
/// does not validate without the float-atomics capability.
#[test]
fn native_atomics_need_the_capability_and_cas_does_not() {
    let module = parse(ShaderFile::P2g, NodeAccess::Native);
    assert!(
        validate(ShaderFile::P2g, NodeAccess::Native, &module, Capabilities::empty()).is_err(),
        "native atomics validated without SHADER_FLOAT32_ATOMIC"
    );
    for file in ShaderFile::ALL {
        assert!(!module_source(file, NodeAccess::of(file, AtomicsMode::Cas)).contains("atomic<f32>"));
    }
}

fn configs() -> Vec<StepConfig> {
    let mut out = Vec::new();
    for method in Method::ALL {
        for shape in [ShapeFunction::Linear, ShapeFunction::Ugimp] {
            let single = StepConfig {
                method,
                shape,
                n_slots: 1,
                n_groups: 1,
                sparse: false,
                contact: None,
                has_rigid: false,
                rigid_geometry: false,
                regression: false,
                rigid_particle_gap: false,
                scatter: Default::default(),
                plastic: false,
            };
            out.push(single);
            if method != Method::UslMinus {
                out.push(StepConfig { plastic: true, ..single });
            }
            for normals in [
                Normals::MaxGrad,
                Normals::MaxVol,
                Normals::AvgGrad,
                Normals::OwnGrad,
                Normals::Specified,
                Normals::Logistic,
            ] {
                for (dcheck, position) in [(false, None), (true, None), (true, Some(0.8))] {
                    for (n_fields, has_rigid, rigid_geometry) in [(2, false, false), (3, true, false), (MAX_FIELDS as u32, true, true)] {
                        let contact = Some(MultimaterialSpec {
                            vmin: 0.0,
                            dcheck,
                            normals,
                            rigid_normals: if rigid_geometry { RigidNormals::Geometry } else { RigidNormals::Particles },
                            rigid_bias: 1.0,
                            contact_position: position,
                            fields: FieldMode::Material,
                            slots: None,
                        });
                        let dense = StepConfig {
                            method,
                            shape,
                            n_slots: n_fields,
                            n_groups: n_fields,
                            sparse: false,
                            contact,
                            has_rigid,
                            rigid_geometry,
                            regression: normals == Normals::Logistic,
                            rigid_particle_gap: rigid_geometry,
                            scatter: mmpm::model::ContactScatter::ALL,
                            plastic: method == Method::UsavgPlus && n_fields == 3,
                        };
                        out.push(dense);
                        // The sparse layout: 4 tagged slots a node, fields of 3 groups.
                        if n_fields == 3 {
                            out.push(StepConfig {
                                n_slots: 4,
                                sparse: true,
                                contact: contact.map(|c| MultimaterialSpec {
                                    fields: FieldMode::Body,
                                    slots: Some(4),
                                    ..c
                                }),
                                ..dense
                            });
                        }
                    }
                }
            }
        }
    }
    out
}

/// Each (kernel, constants) pipeline the host would build, with the constants
/// applied as wgpu applies them (naga's process_overrides validates the result).
#[test]
fn every_pipeline_constant_combination_validates() {
    let modules: Vec<_> = ShaderFile::ALL
        .iter()
        .flat_map(|f| variants(*f).into_iter().map(move |n| (*f, n)))
        .map(|(f, n)| {
            let module = parse(f, n);
            let info = validate(f, n, &module, caps(n)).unwrap();
            ((f, n), (module, info))
        })
        .collect();
    let mut seen = std::collections::HashSet::new();
    for config in configs() {
        for stage in stages(&config) {
            let Some(spec) = stage_kernel(stage, &config) else {
                assert!(config.contact.is_none(), "{stage:?} has no kernel with contact on");
                continue;
            };
            // A compacted contact pass also runs the list builders; the
            // full-grid variant is the fallback without indirect dispatch. Node
            // kernels also run over the swept box (REGION), sized by region_args.
            let mut specs: Vec<KernelSpec> = vec![spec.clone(), full_grid(spec)];
            if matches!(stage, mmpm::step::Stage::ContactCorrect(_)) {
                specs.extend(compaction_kernels(&config, 65535).expect("contact mode has compaction kernels"));
            }
            specs.extend(specs.clone().into_iter().map(over_region).collect::<Vec<_>>());
            specs.extend(region_kernels(&config, 65535));
            for spec in specs {
                for mode in MODES {
                    let nodes = NodeAccess::of(spec.file, mode);
                    if !seen.insert(spec.key(nodes)) {
                        continue;
                    }
                    let (module, info) = &modules.iter().find(|((f, n), _)| *f == spec.file && *n == nodes).unwrap().1;
                    let mut constants = naga::back::PipelineConstants::default();
                    for (k, v) in &spec.constants {
                        assert!(
                            module.overrides.iter().any(|(_, o)| o.name.as_deref() == Some(*k)),
                            "{}: no override named {k}",
                            spec.file.file_name()
                        );
                        constants.insert(k.to_string(), *v);
                    }
                    naga::back::pipeline_constants::process_overrides(module, info, Some((naga::ShaderStage::Compute, spec.entry)), &constants)
                        .unwrap_or_else(|e| panic!("{}: {e:?}", spec.key(nodes)));
                }
            }
        }
    }
    // Both atomics modes (one plain module where a file never adds) of: 3 grid kernels (whole grid and swept box), region_args, p2g (shape × contact × forces ×
    // position), grid_forces, contact (normals × dcheck × pass × fields ×
    // compacted or not), contact_nodes, contact_args, stress, g2p; each in
    // the dense layout and (3 fields) the sparse one, with claim_slots.
    assert!(seen.len() > 100, "only {} kernel variants checked", seen.len());
    // The sparse layout's kernels, slot claims included.
    assert!(
        seen.iter().any(|k| k.starts_with("p2g.wgsl:claim_slots:") && k.contains(":SPARSE=1")),
        "no claim_slots kernel checked"
    );
    assert!(
        seen.iter().filter(|k| k.contains(":SPARSE=1")).count() > 50,
        "too few sparse kernel variants checked"
    );
}

/// The modules of the CAS mode (CAS or plain node buffer) are what the GL
/// backend runs: they must translate to GLSL ES 3.10.
#[test]
fn gl_modules_translate_to_glsl_es() {
    for file in ShaderFile::ALL {
        let nodes = NodeAccess::of(file, AtomicsMode::Cas);
        let module = parse(file, nodes);
        let info = validate(file, nodes, &module, Capabilities::empty()).unwrap();
        // The defaults (dense), and the sparse layout's slot lookups.
        let sparse: naga::back::PipelineConstants = [("SPARSE", 1.0), ("N_SLOTS", 4.0), ("N_GROUPS", 3.0)].map(|(k, v)| (k.to_string(), v)).into();
        for (entry, constants) in file.entry_points().into_iter().flat_map(|e| [(e, Default::default()), (e, sparse.clone())]) {
            let (module, info) =
                naga::back::pipeline_constants::process_overrides(&module, &info, Some((naga::ShaderStage::Compute, entry)), &constants).unwrap();
            let options = naga::back::glsl::Options {
                version: naga::back::glsl::Version::new_gles(310),
                ..Default::default()
            };
            let pipeline = naga::back::glsl::PipelineOptions {
                shader_stage: naga::ShaderStage::Compute,
                entry_point: entry.to_string(),
                multiview: None,
            };
            let mut out = String::new();
            let mut w = naga::back::glsl::Writer::new(&mut out, &module, &info, &options, &pipeline, naga::proc::BoundsCheckPolicies::default())
                .unwrap_or_else(|e| panic!("{} {entry}: {e}", file.file_name()));
            w.write().unwrap_or_else(|e| panic!("{} {entry}: {e}", file.file_name()));
            assert!(out.contains("void main()"), "{} {entry}: no GLSL main", file.file_name());
        }
    }
}

/// Size and member offsets of a WGSL struct, as naga lays it out.
fn wgsl_layout(module: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no WGSL struct {name}"));
    match &ty.inner {
        naga::TypeInner::Struct { members, span } => (*span, members.iter().map(|m| (m.name.clone().unwrap(), m.offset)).collect()),
        other => panic!("{name} is {other:?}"),
    }
}

fn check_layout(module: &naga::Module, wgsl: &str, rust_size: usize, rust: &[(&str, usize)]) {
    let (size, members) = wgsl_layout(module, wgsl);
    assert_eq!(size as usize, rust_size, "size of WGSL {wgsl} vs its Rust struct");
    let names: Vec<&str> = members.iter().map(|(n, _)| n.as_str()).collect();
    let rust_names: Vec<&str> = rust.iter().map(|(n, _)| *n).collect();
    assert_eq!(names, rust_names, "members of WGSL {wgsl}");
    for ((n, o), (_, ro)) in members.iter().zip(rust) {
        assert_eq!(*o as usize, *ro, "offset of {wgsl}.{n}");
    }
}

/// A WGSL struct that ends in a runtime-sized array: its fixed members mirror
/// `rust`, and the array starts at `last.1`.
fn check_layout_prefix(module: &naga::Module, wgsl: &str, rust: &[(&str, usize)], last: (&str, usize)) {
    let (_, members) = wgsl_layout(module, wgsl);
    let mut expect: Vec<(&str, usize)> = rust.to_vec();
    expect.push(last);
    let got: Vec<(&str, usize)> = members.iter().map(|(n, o)| (n.as_str(), *o as usize)).collect();
    assert_eq!(got, expect, "members and offsets of WGSL {wgsl}");
}

macro_rules! fields {
    ($t:ty: $($f:ident),*) => { &[$((stringify!($f), offset_of!($t, $f))),*] };
}

#[test]
fn wgsl_structs_mirror_the_rust_layouts() {
    let module = parse(ShaderFile::Grid, NodeAccess::Plain);
    check_layout(
        &module,
        "Particle",
        size_of::<Particle>(),
        fields!(Particle: u, v, x0, half, disp_grad, stress, mass, vol0, material, field),
    );
    check_layout(
        &module,
        "Material",
        size_of::<MaterialGpu>(),
        fields!(MaterialGpu: lambda, mu, kind, field, yield_stress, hard_k, hard_n, _pad),
    );
    check_layout(
        &module,
        "Params",
        size_of::<Params>(),
        fields!(Params: origin_x, origin_y, cell_x, cell_y, nodes_x, nodes_y, cells_x, cells_y, n_particles, n_nodes, n_slots, node_stride,
            bc_left, bc_right, bc_bottom, bc_top, thickness, flip, mass_floor, vmin_volume, rigid_bias, contact_position, volume_floor, dcheck,
            n_groups, sparse, _pad0, _pad1),
    );
    check_layout(
        &module,
        "StepParams",
        size_of::<StepParams>(),
        fields!(StepParams: time, dt, gravity_x, gravity_y, field_velocity, field_shift),
    );
    // The rigid surfaces exist in the contact module only (geometry.wgsl).
    let contact = parse(ShaderFile::Contact, NodeAccess::Cas);
    check_layout(
        &contact,
        "RigidSurface",
        size_of::<RigidSurface>(),
        fields!(RigidSurface: kind, field, first, count, center, radii, rot, _pad),
    );
    // Geometry's runtime vertex array follows GeometryGpu (its size is that of the fixed part).
    let geometry = fields!(GeometryGpu: surfaces, n_surfaces, _pad).to_vec();
    let vertices = size_of::<GeometryGpu>();
    check_layout_prefix(&contact, "Geometry", &geometry, ("vertices", vertices));
    // Rust's `_pad: [f32; 3]` is three scalars in WGSL (an array<f32, 3> would
    // need a 16-byte stride in a uniform).
    let pad = offset_of!(PairLaw, _pad);
    let mut pair_law = fields!(PairLaw: law, friction, static_friction, specified, normal, dt, dn_tension, dn_compression).to_vec();
    pair_law.extend([("_pad0", pad), ("_pad1", pad + 4), ("_pad2", pad + 8)]);
    assert_eq!(pad + 12, size_of::<PairLaw>());
    check_layout(&module, "PairLaw", size_of::<PairLaw>(), &pair_law);
    check_layout(&module, "Tables", size_of::<TablesGpu>(), fields!(TablesGpu: materials, laws));
    // The law table is a uniform array: its stride must be a multiple of 16.
    assert_eq!(size_of::<PairLaw>() % 16, 0);
    assert_eq!(
        size_of::<TablesGpu>(),
        MAX_MATERIALS * size_of::<MaterialGpu>() + MAX_FIELDS * MAX_FIELDS * size_of::<PairLaw>()
    );
    assert_eq!(size_of::<PairLaw>(), 48);
}

/// The prelude is the only declaration of its constants: no file under
/// shaders/ declares one of them (at module scope naga would reject the second
/// declaration; inside a function it would silently shadow the generated one).
#[test]
fn no_shader_redeclares_a_generated_constant() {
    let generated: Vec<&str> = wgsl_constants().iter().map(|(n, _)| *n).collect();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "wgsl") {
            continue;
        }
        files += 1;
        let src = std::fs::read_to_string(&path).unwrap();
        for (i, line) in src.lines().enumerate() {
            let code = line.split("//").next().unwrap();
            let words: Vec<&str> = code
                .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .filter(|w| !w.is_empty())
                .collect();
            for pair in words.windows(2) {
                if matches!(pair[0], "const" | "override" | "let" | "var") {
                    assert!(
                        !generated.contains(&pair[1]),
                        "{}:{}: declares {}, which the generated prelude defines (src/gpu/prelude.rs)",
                        path.display(),
                        i + 1,
                        pair[1]
                    );
                }
            }
        }
    }
    assert!(files >= 7, "only {files} .wgsl files in {}", dir.display());
}

/// What naga reads from a `const` declaration of the prelude.
fn literal(module: &naga::Module, name: &str) -> naga::Literal {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no WGSL const {name}"));
    match module.global_expressions[c.init] {
        naga::Expression::Literal(l) => l,
        ref other => panic!("{name} = {other:?}"),
    }
}

/// The generator writes each constant so that naga reads back the Rust value
/// bit for bit, f32 included (none is f32 today: the probes check the format).
#[test]
fn the_prelude_reads_back_as_the_rust_values() {
    let probes = [
        ("PROBE_TENTH", WgslValue::F32(0.1)),
        ("PROBE_TINY", WgslValue::F32(1e-5)),
        ("PROBE_SUBNORMAL", WgslValue::F32(f32::from_bits(1))),
        ("PROBE_MAX", WgslValue::F32(f32::MAX)),
        ("PROBE_NEG", WgslValue::F32(-1.0 / 3.0)),
        ("PROBE_WIDE", WgslValue::U32(u32::MAX)),
    ];
    let mut src = wgsl_prelude();
    for (name, v) in probes {
        src += &v.declare(name);
        src.push('\n');
    }
    let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)));
    Validator::new(ValidationFlags::all(), Capabilities::empty()).validate(&module).unwrap();
    let consts = wgsl_constants();
    assert_eq!(module.constants.len(), consts.len() + probes.len(), "declarations in the prelude");
    for (name, v) in consts.into_iter().chain(probes) {
        let got = match (v, literal(&module, name)) {
            (WgslValue::U32(_), naga::Literal::U32(x)) => WgslValue::U32(x),
            (WgslValue::F32(_), naga::Literal::F32(x)) => WgslValue::F32(x),
            (_, other) => panic!("{name} = {other:?}, of the wrong type"),
        };
        match (v, got) {
            (WgslValue::F32(a), WgslValue::F32(b)) => assert_eq!(a.to_bits(), b.to_bits(), "{name}"),
            _ => assert_eq!(v, got, "{name}"),
        }
    }
}

// The last tally words the kernels write lie inside the buffers the host makes.
const _: () = {
    use mmpm::gpu::buffers as b;
    assert!(b::TALLY_SLOT_OVERFLOW < b::TALLY_WORDS && b::FTALLY_INTERFACE_ENERGY < b::FTALLY_WORDS);
};

/// contact.wgsl's per-slot arrays are sized by `slot_cap`: every node layout
/// gets room for its slots, and each size the host builds parses and validates.
#[test]
fn contact_module_validates_for_every_slot_cap() {
    for n in 1..=mmpm::model::MAX_FIELDS as u32 {
        let cap = slot_cap(n);
        assert!(
            cap >= n && cap >= 2 && cap.is_power_of_two() && cap <= mmpm::model::MAX_FIELDS as u32,
            "{n} slots: cap {cap}"
        );
    }
    for cap in [2, 4, 8, 16] {
        for nodes in variants(ShaderFile::Contact) {
            let src = module_source_with(ShaderFile::Contact, nodes, cap);
            assert!(src.contains(&format!("const SLOT_CAP: u32 = {cap}u;")));
            let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("SLOT_CAP {cap}: {}", e.emit_to_string(&src)));
            Validator::new(ValidationFlags::all(), caps(nodes))
                .validate(&module)
                .unwrap_or_else(|e| panic!("SLOT_CAP {cap} ({}): {}", nodes.name(), e.emit_to_string(&src)));
        }
    }
}

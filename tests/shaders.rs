//! Every WGSL module the GPU path builds (common + atomics variant + stage
//! file) parses and validates with naga, for every kernel and pipeline-constant
//! combination the step lists use; the WGSL structs match the Rust layouts; and
//! the CAS variant translates to GLSL ES 3.10 (the GL backend's path). No
//! adapter needed.

use mmpm::gpu::buffers::TablesGpu;
use mmpm::gpu::kernels::{compaction_kernels, full_grid, module_source, stage_kernel, KernelSpec, ShaderFile};
use mmpm::gpu::AtomicsMode;
use mmpm::model::{MaterialGpu, PairLaw, Params, Particle, StepConfig, StepParams};
use mmpm::scene::{Method, MultimaterialSpec, Normals, ShapeFunction};
use mmpm::step::stages;
use naga::valid::{Capabilities, ValidationFlags, Validator};
use std::mem::{offset_of, size_of};

const MODES: [AtomicsMode; 2] = [AtomicsMode::Native, AtomicsMode::Cas];

fn caps(mode: AtomicsMode) -> Capabilities {
    match mode {
        AtomicsMode::Native => Capabilities::SHADER_FLOAT32_ATOMIC,
        _ => Capabilities::empty(),
    }
}

fn parse(file: ShaderFile, mode: AtomicsMode) -> naga::Module {
    let src = module_source(file, mode);
    naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{} ({}): {}", file.file_name(), mode.name(), e.emit_to_string(&src)))
}

fn validate(file: ShaderFile, mode: AtomicsMode, module: &naga::Module, caps: Capabilities) -> Result<naga::valid::ModuleInfo, String> {
    let src = module_source(file, mode);
    Validator::new(ValidationFlags::all(), caps)
        .validate(module)
        .map_err(|e| e.emit_to_string(&src))
}

#[test]
fn every_module_parses_and_validates() {
    for file in ShaderFile::ALL {
        for mode in MODES {
            let module = parse(file, mode);
            validate(file, mode, &module, caps(mode)).unwrap_or_else(|e| panic!("{} ({}): {e}", file.file_name(), mode.name()));
            for entry in file.entry_points() {
                assert!(
                    module.entry_points.iter().any(|ep| ep.name == *entry && ep.stage == naga::ShaderStage::Compute),
                    "{} lacks compute entry point {entry}",
                    file.file_name()
                );
            }
        }
    }
}

/// Why the fallback is a module of its own: a module declaring atomic<f32>
/// does not validate without the float-atomics capability.
#[test]
fn native_atomics_need_the_capability_and_cas_does_not() {
    let module = parse(ShaderFile::P2g, AtomicsMode::Native);
    assert!(
        validate(ShaderFile::P2g, AtomicsMode::Native, &module, Capabilities::empty()).is_err(),
        "native atomics validated without SHADER_FLOAT32_ATOMIC"
    );
    assert!(!module_source(ShaderFile::P2g, AtomicsMode::Cas).contains("atomic<f32>"));
}

fn configs() -> Vec<StepConfig> {
    let mut out = Vec::new();
    for method in Method::ALL {
        for shape in [ShapeFunction::Linear, ShapeFunction::Ugimp] {
            out.push(StepConfig {
                method,
                shape,
                n_fields: 1,
                contact: None,
                has_rigid: false,
                scatter: Default::default(),
            });
            for normals in [Normals::MaxGrad, Normals::MaxVol, Normals::AvgGrad, Normals::OwnGrad, Normals::Specified] {
                for (dcheck, position) in [(false, None), (true, None), (true, Some(0.8))] {
                    for (n_fields, has_rigid) in [(2, false), (3, true)] {
                        let contact = Some(MultimaterialSpec {
                            vmin: 0.0,
                            dcheck,
                            normals,
                            rigid_bias: 1.0,
                            contact_position: position,
                        });
                        out.push(StepConfig {
                            method,
                            shape,
                            n_fields,
                            contact,
                            has_rigid,
                            scatter: mmpm::model::ContactScatter::ALL,
                        });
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
        .flat_map(|f| MODES.iter().map(move |m| (*f, *m)))
        .map(|(f, m)| {
            let module = parse(f, m);
            let info = validate(f, m, &module, caps(m)).unwrap();
            ((f, m), (module, info))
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
            // full-grid variant is the fallback without indirect dispatch.
            let mut specs: Vec<KernelSpec> = vec![spec.clone(), full_grid(spec)];
            if matches!(stage, mmpm::step::Stage::ContactCorrect(_)) {
                specs.extend(compaction_kernels(&config, 65535).expect("contact mode has compaction kernels"));
            }
            for spec in specs {
                for mode in MODES {
                    if !seen.insert(spec.key(mode)) {
                        continue;
                    }
                    let (module, info) = &modules.iter().find(|((f, m), _)| *f == spec.file && *m == mode).unwrap().1;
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
                        .unwrap_or_else(|e| panic!("{}: {e:?}", spec.key(mode)));
                }
            }
        }
    }
    // Both atomics modes of: 3 grid kernels, p2g (shape × contact × forces ×
    // position), grid_forces, contact (normals × dcheck × pass × fields ×
    // compacted or not), contact_nodes, contact_args, stress, g2p.
    assert!(seen.len() > 100, "only {} kernel variants checked", seen.len());
}

/// The CAS modules are what the GL backend runs: they must translate to GLSL ES 3.10.
#[test]
fn cas_modules_translate_to_glsl_es() {
    for file in ShaderFile::ALL {
        let module = parse(file, AtomicsMode::Cas);
        let info = validate(file, AtomicsMode::Cas, &module, Capabilities::empty()).unwrap();
        let constants = naga::back::PipelineConstants::default();
        for entry in file.entry_points() {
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

macro_rules! fields {
    ($t:ty: $($f:ident),*) => { &[$((stringify!($f), offset_of!($t, $f))),*] };
}

#[test]
fn wgsl_structs_mirror_the_rust_layouts() {
    let module = parse(ShaderFile::Grid, AtomicsMode::Cas);
    check_layout(
        &module,
        "Particle",
        size_of::<Particle>(),
        fields!(Particle: u, v, x0, half, disp_grad, stress, mass, vol0, material, field),
    );
    check_layout(&module, "Material", size_of::<MaterialGpu>(), fields!(MaterialGpu: lambda, mu, kind, field));
    check_layout(
        &module,
        "Params",
        size_of::<Params>(),
        fields!(Params: origin_x, origin_y, cell_x, cell_y, nodes_x, nodes_y, cells_x, cells_y, n_particles, n_nodes, n_fields, node_stride,
            bc_left, bc_right, bc_bottom, bc_top, thickness, flip, mass_floor, vmin_volume, rigid_bias, contact_position, volume_floor, dcheck),
    );
    check_layout(
        &module,
        "StepParams",
        size_of::<StepParams>(),
        fields!(StepParams: time, dt, gravity_x, gravity_y, field_velocity),
    );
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
    assert_eq!(size_of::<TablesGpu>(), 16 * size_of::<MaterialGpu>() + 64 * size_of::<PairLaw>());
    assert_eq!(size_of::<PairLaw>(), 48);
}

/// The WGSL constants that index shared buffers or name laws have the Rust values.
#[test]
fn wgsl_constants_mirror_the_rust_ones() {
    use mmpm::gpu::buffers as b;
    use mmpm::model as m;
    let src = module_source(ShaderFile::Contact, AtomicsMode::Cas);
    let consts: [(&str, usize); 14] = [
        ("LAW_SINGLE", m::LAW_SINGLE as usize),
        ("LAW_STICK", m::LAW_STICK as usize),
        ("LAW_FRICTIONLESS", m::LAW_FRICTIONLESS as usize),
        ("LAW_COULOMB", m::LAW_COULOMB as usize),
        ("LAW_INTERFACE", m::LAW_INTERFACE as usize),
        ("TALLY_CONTACT", b::TALLY_CONTACT),
        ("TALLY_NO_NORMAL", b::TALLY_NO_NORMAL),
        ("TALLY_LOW_MASS", b::TALLY_LOW_MASS),
        ("TALLY_MAX_PENETRATION", b::TALLY_MAX_PENETRATION),
        ("TALLY_REACTION", b::TALLY_REACTION),
        ("TALLY_INTERFACE_FALLBACK", b::TALLY_INTERFACE_FALLBACK),
        ("FTALLY_FRICTION_WORK", b::FTALLY_FRICTION_WORK),
        ("FTALLY_INTERFACE_ENERGY", b::FTALLY_INTERFACE_ENERGY),
        ("MAX_FIELDS", m::MAX_FIELDS),
    ];
    for (name, v) in consts {
        let decl = format!("const {name}: u32 = {v}u;");
        assert!(src.contains(&decl), "WGSL lacks `{decl}`");
    }
    assert!(b::TALLY_INTERFACE_FALLBACK < b::TALLY_WORDS && b::FTALLY_INTERFACE_ENERGY < b::FTALLY_WORDS);
}

//! The WGSL prelude: every constant the kernels share with Rust, written out
//! from the Rust definitions. Each module the device compiles is this prelude
//! followed by its sources (gpu::kernels::module_source), so no shader file
//! spells such a value itself and the two sides cannot differ.

use super::buffers as buf;
use super::kernels::{shape_code, RESET_WORDS, WORKGROUP_SIZE};
use crate::model::{self, node};
use crate::scene::{Normals, ShapeFunction};
use crate::step::ContactPass;

/// A constant's value with its WGSL type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WgslValue {
    U32(u32),
    F32(f32),
}

impl WgslValue {
    /// The WGSL declaration `const NAME: type = literal;`.
    pub fn declare(self, name: &str) -> String {
        match self {
            WgslValue::U32(v) => format!("const {name}: u32 = {v}u;"),
            // Rust's shortest round-trip digits with the `f` suffix, which naga
            // parses straight to f32 (no detour through an abstract float that
            // could round twice): the WGSL value is the Rust one bit for bit.
            WgslValue::F32(v) => {
                assert!(v.is_finite(), "WGSL has no literal for {v} ({name})");
                format!("const {name}: f32 = {v:?}f;")
            }
        }
    }
}

/// An index or count as a WGSL u32.
fn index(i: usize) -> WgslValue {
    WgslValue::U32(u32::try_from(i).expect("a WGSL constant fits in u32"))
}

/// Every generated constant: its WGSL name and the Rust value it comes from.
pub fn wgsl_constants() -> Vec<(&'static str, WgslValue)> {
    use WgslValue::U32;
    vec![
        ("WORKGROUP_SIZE", U32(WORKGROUP_SIZE)),
        ("RESET_WORDS", U32(RESET_WORDS)),
        ("MAX_MATERIALS", index(model::MAX_MATERIALS)),
        ("MAX_FIELDS", index(model::MAX_FIELDS)),
        // Sparse slot tags (model::slot_tag).
        ("TAG_GROUP_BITS", U32(model::TAG_GROUP_BITS)),
        ("TAG_FIELD_END", U32(model::TAG_FIELD_END)),
        ("MAX_RIGID_SURFACES", index(model::MAX_RIGID_SURFACES)),
        ("SURFACE_POLYGON", U32(model::SURFACE_POLYGON)),
        ("SURFACE_DISK", U32(model::SURFACE_DISK)),
        ("SURFACE_ELLIPSE", U32(model::SURFACE_ELLIPSE)),
        // Node quantities of one (node, field) (model::node).
        ("Q_MASS", index(node::MASS)),
        ("Q_PX", index(node::PX)),
        ("Q_PY", index(node::PY)),
        ("Q_FX", index(node::FX)),
        ("Q_FY", index(node::FY)),
        ("Q_VOL", index(node::VOL)),
        ("Q_GX", index(node::GX)),
        ("Q_GY", index(node::GY)),
        ("Q_CX", index(node::CX)),
        ("Q_CY", index(node::CY)),
        ("CELL_DIL_VOL", index(model::cell::DIL_VOL)),
        ("CELL_DIL", index(model::cell::DIL)),
        ("CELL_STRESS_VOL", index(model::cell::STRESS_VOL)),
        ("CELL_STRESS", index(model::cell::STRESS)),
        ("CELL_STRIDE", index(model::cell::STRIDE)),
        ("NODE_STRIDE_SINGLE", index(node::STRIDE_SINGLE)),
        ("NODE_STRIDE_CONTACT", index(node::STRIDE_CONTACT)),
        ("KIND_NEO_HOOKEAN", U32(model::KIND_NEO_HOOKEAN)),
        ("KIND_LINEAR", U32(model::KIND_LINEAR)),
        ("KIND_RIGID", U32(model::KIND_RIGID)),
        ("KIND_PLASTIC", U32(model::KIND_PLASTIC)),
        ("SQRT_2_3", WgslValue::F32(crate::physics::materials::SQRT_2_3)),
        ("RETURN_ITERATIONS", U32(crate::physics::materials::RETURN_ITERATIONS)),
        ("LAW_SINGLE", U32(model::LAW_SINGLE)),
        ("LAW_STICK", U32(model::LAW_STICK)),
        ("LAW_FRICTIONLESS", U32(model::LAW_FRICTIONLESS)),
        ("LAW_COULOMB", U32(model::LAW_COULOMB)),
        ("LAW_INTERFACE", U32(model::LAW_INTERFACE)),
        ("BC_FREE", U32(model::BC_FREE)),
        ("BC_SLIP", U32(model::BC_SLIP)),
        ("BC_FIXED", U32(model::BC_FIXED)),
        // Values of the pipeline constants SHAPE and NORMALS, and of the `contact_pass` uniform.
        ("SHAPE_LINEAR", U32(shape_code(ShapeFunction::Linear))),
        ("SHAPE_UGIMP", U32(shape_code(ShapeFunction::Ugimp))),
        ("NORMALS_MAXGRAD", U32(Normals::MaxGrad.index())),
        ("NORMALS_MAXVOL", U32(Normals::MaxVol.index())),
        ("NORMALS_AVGGRAD", U32(Normals::AvgGrad.index())),
        ("NORMALS_OWNGRAD", U32(Normals::OwnGrad.index())),
        ("NORMALS_SPECIFIED", U32(Normals::Specified.index())),
        ("NORMALS_LOGISTIC", U32(Normals::Logistic.index())),
        ("PASS_POST_EXTRAPOLATION", U32(ContactPass::PostExtrapolation as u32)),
        ("PASS_POST_UPDATE", U32(ContactPass::PostUpdate as u32)),
        ("PASS_REEXTRAPOLATION", U32(ContactPass::Reextrapolation as u32)),
        ("F32_MAX", WgslValue::F32(f32::MAX)),
        ("LOW_MASS_FRACTION", WgslValue::F32(crate::physics::contact::LOW_MASS_FRACTION)),
        ("INTERFACE_AREA_CAP", WgslValue::F32(crate::physics::contact::INTERFACE_AREA_CAP)),
        ("INTERFACE_THIN_SCALE", WgslValue::F32(crate::physics::contact::INTERFACE_THIN_SCALE)),
        ("RIGID_BOND_REACH", WgslValue::F32(crate::physics::contact::RIGID_BOND_REACH)),
        ("REGRESSION_ITERATIONS", U32(crate::physics::regression::REGRESSION_ITERATIONS)),
        ("REGRESSION_TOLERANCE", WgslValue::F32(crate::physics::regression::REGRESSION_TOLERANCE)),
        ("REGRESSION_RIDGE", WgslValue::F32(crate::physics::regression::REGRESSION_RIDGE)),
        ("REGRESSION_START", WgslValue::F32(crate::physics::regression::REGRESSION_START)),
        ("REGRESSION_EXP_LIMIT", WgslValue::F32(crate::physics::regression::REGRESSION_EXP_LIMIT)),
        // Words of the status, tally, node-list and dispatch-args buffers (gpu::buffers).
        ("NO_FAULT", U32(buf::NO_FAULT)),
        ("TALLY_CONTACT", index(buf::TALLY_CONTACT)),
        ("TALLY_NO_NORMAL", index(buf::TALLY_NO_NORMAL)),
        ("TALLY_LOW_MASS", index(buf::TALLY_LOW_MASS)),
        ("TALLY_MAX_PENETRATION", index(buf::TALLY_MAX_PENETRATION)),
        ("TALLY_REACTION", index(buf::TALLY_REACTION)),
        ("TALLY_INTERFACE_FALLBACK", index(buf::TALLY_INTERFACE_FALLBACK)),
        ("TALLY_INTERFACE_THIN", index(buf::TALLY_INTERFACE_THIN)),
        ("TALLY_INTERFACE_MAX_SCALE", index(buf::TALLY_INTERFACE_MAX_SCALE)),
        ("TALLY_SLOT_OVERFLOW", index(buf::TALLY_SLOT_OVERFLOW)),
        ("FTALLY_FRICTION_WORK", index(buf::FTALLY_FRICTION_WORK)),
        ("FTALLY_INTERFACE_ENERGY", index(buf::FTALLY_INTERFACE_ENERGY)),
        ("FTALLY_AREA_NOW", index(buf::FTALLY_AREA_NOW)),
        ("FTALLY_AREA_BOND", index(buf::FTALLY_AREA_BOND)),
        ("LIST_COUNTER", index(buf::LIST_COUNTER)),
        ("LIST_LEN", index(buf::LIST_LEN)),
        ("LIST_NODES", index(buf::LIST_NODES)),
        ("REGION_TOUCHED", index(buf::REGION_TOUCHED)),
        ("REGION_SWEPT", index(buf::REGION_SWEPT)),
        ("BOX_EMPTY_LO", U32(buf::EMPTY_BOX[0])),
        ("BOX_EMPTY_HI", U32(buf::EMPTY_BOX[1])),
        ("DISPATCH_CONTACT", index(buf::DISPATCH_CONTACT)),
        ("DISPATCH_WORDS", index(buf::DISPATCH_WORDS)),
        ("DISPATCH_SLOTS", index(buf::DISPATCH_SLOTS)),
        ("DISPATCH_NODES", index(buf::DISPATCH_NODES)),
    ]
}

/// The constants as WGSL declarations, one a line, for the top of every module.
pub fn wgsl_prelude() -> String {
    let mut s = String::from("// Generated from the Rust constants (src/gpu/prelude.rs); not a file under shaders/.\n");
    for (name, value) in wgsl_constants() {
        s += &value.declare(name);
        s.push('\n');
    }
    s
}

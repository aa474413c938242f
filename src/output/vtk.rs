//! ParaView output: one VTK XML PolyData file (`.vtp`, raw binary appended data)
//! per output time for the particles, one for the contact nodes in multimaterial
//! scenes, and a `.pvd` collection for each so ParaView opens the run as a time
//! series. Points are vertices (one `Verts` cell each) so they draw without a
//! glyph filter; 2D vectors and tensors are written with z components (plane
//! strain: zero shear out of plane) because ParaView expects 3 and 6 components.

use crate::model::{node, Model, NodeSlots, Particle, PlasticState, KIND_PLASTIC, MAX_FIELDS};
use crate::physics::regression::{Linking, ParticleBins};
use crate::physics::{node_contact, shape, NodeContact};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Names of the files of one series, relative to the output folder.
pub const PARTICLES_PVD: &str = "particles.pvd";
pub const NODES_PVD: &str = "contact_nodes.pvd";
pub const VTK_DIR: &str = "vtk";

enum Kind {
    Int32,
    Float32,
    Float64,
}

impl Kind {
    fn name(&self) -> &'static str {
        match self {
            Kind::Int32 => "Int32",
            Kind::Float32 => "Float32",
            Kind::Float64 => "Float64",
        }
    }
}

/// A PolyData piece of vertices, its arrays written into one appended block with
/// a UInt64 byte count before each array (header_type="UInt64").
struct PolyData {
    n: usize,
    points: Vec<f64>,
    arrays: Vec<(String, Kind, usize, Vec<u8>)>,
}

impl PolyData {
    fn new(points: Vec<[f64; 2]>) -> PolyData {
        PolyData {
            n: points.len(),
            points: points.iter().flat_map(|p| [p[0], p[1], 0.0]).collect(),
            arrays: Vec::new(),
        }
    }
    fn int(&mut self, name: &str, v: impl IntoIterator<Item = i32>) {
        self.int_n(name, 1, v)
    }
    fn int_n(&mut self, name: &str, comps: usize, v: impl IntoIterator<Item = i32>) {
        let bytes: Vec<u8> = v.into_iter().flat_map(i32::to_le_bytes).collect();
        debug_assert_eq!(bytes.len(), self.n * comps * 4);
        self.arrays.push((name.into(), Kind::Int32, comps, bytes));
    }
    fn float(&mut self, name: &str, comps: usize, v: impl IntoIterator<Item = f32>) {
        let bytes: Vec<u8> = v.into_iter().flat_map(f32::to_le_bytes).collect();
        debug_assert_eq!(bytes.len(), self.n * comps * 4);
        self.arrays.push((name.into(), Kind::Float32, comps, bytes));
    }

    fn to_bytes(&self, time: f64) -> Vec<u8> {
        let mut xml = String::new();
        let mut data: Vec<u8> = Vec::new();
        let mut block = |bytes: &[u8]| -> usize {
            let offset = data.len();
            data.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
            data.extend_from_slice(bytes);
            offset
        };
        let decl = |name: &str, kind: &Kind, comps: usize, offset: usize| {
            format!(
                "        <DataArray type=\"{}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"appended\" offset=\"{offset}\"/>\n",
                kind.name()
            )
        };
        xml.push_str("<?xml version=\"1.0\"?>\n");
        xml.push_str("<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n");
        // The time also travels inside each file, so one file opened alone says when it is.
        let _ = writeln!(
            xml,
            "    <FieldData>\n      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{time:e}</DataArray>\n    </FieldData>"
        );
        let _ = writeln!(
            xml,
            "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">",
            n = self.n
        );
        xml.push_str("      <PointData>\n");
        for (name, kind, comps, bytes) in &self.arrays {
            let off = block(bytes);
            xml.push_str(&decl(name, kind, *comps, off));
        }
        xml.push_str("      </PointData>\n      <Points>\n");
        let pts: Vec<u8> = self.points.iter().flat_map(|v| v.to_le_bytes()).collect();
        let off = block(&pts);
        xml.push_str(&decl("Points", &Kind::Float64, 3, off));
        xml.push_str("      </Points>\n      <Verts>\n");
        let conn: Vec<u8> = (0..self.n as i64).flat_map(i64::to_le_bytes).collect();
        let offs: Vec<u8> = (1..=self.n as i64).flat_map(i64::to_le_bytes).collect();
        let off = block(&conn);
        let _ = writeln!(
            xml,
            "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\"{off}\"/>"
        );
        let off = block(&offs);
        let _ = writeln!(xml, "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\"{off}\"/>");
        xml.push_str("      </Verts>\n    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _");
        let mut out = xml.into_bytes();
        out.extend_from_slice(&data);
        out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
        out
    }
}

/// Symmetric tensor in VTK's 6-component order: xx, yy, zz, xy, yz, xz.
fn sym6(xx: f32, yy: f32, zz: f32, xy: f32) -> [f32; 6] {
    [xx, yy, zz, xy, 0.0, 0.0]
}

/// Green–Lagrange strain E = ½(FᵀF − I) from H = F − I (plane strain: E_zz = 0).
pub fn green_strain(h: [f32; 4]) -> [f32; 6] {
    let [hxx, hxy, hyx, hyy] = h;
    let exx = hxx + 0.5 * (hxx * hxx + hyx * hyx);
    let eyy = hyy + 0.5 * (hxy * hxy + hyy * hyy);
    let exy = 0.5 * (hxy + hyx) + 0.5 * (hxx * hxy + hyx * hyy);
    sym6(exx, eyy, 0.0, exy)
}

/// The contact diagnostics of every node that `contact_correct` looks at
/// (node index, diagnostics), for both files of one output time. Regression
/// normals are fitted to `particles` as they are now, one step after the
/// grid's state (the particles have moved since).
/// `tags`: the sparse layout's slot tags (empty in the dense layout).
pub fn contact_nodes(model: &Model, time: f64, nodes: &[f32], tags: &[u32], particles: &[Particle]) -> Vec<(usize, NodeContact)> {
    let len = model.params.n_slots as usize * model.params.node_stride as usize;
    let step = model.step_params(time);
    let mut bins = ParticleBins::default();
    if model.config.bins() {
        bins.build(&model.params, particles);
    }
    let slots = NodeSlots::new(&model.params, tags);
    let linking = Linking::of(&model.config, particles, &bins, &model.materials, slots);
    nodes
        .chunks_exact(len)
        .enumerate()
        .filter_map(|(i, q)| node_contact(model, &step, linking.as_ref(), &slots, i, q).map(|c| (i, c)))
        .collect()
}

/// The particles' file: per particle material, field, mass, current volume,
/// velocity, displacement, Cauchy stress, Green–Lagrange strain; in
/// multimaterial scenes (given [`contact_nodes`] of the last step's grid) also
/// the number of the particle's nodes at which its field meets another
/// (`contact_nodes`) and the shape-weighted surface normal out of its field
/// there (`contact_normal`); in scenes with a plastic material (given the
/// `plastic` states) the equivalent plastic strain (`plastic_strain`, 0 for
/// materials that do not yield).
pub fn particles_vtp(model: &Model, particles: &[Particle], plastic: &[PlasticState], contacts: Option<&[(usize, NodeContact)]>, time: f64) -> Vec<u8> {
    let mut pd = PolyData::new(
        particles
            .iter()
            .map(|p| [p.x0[0] as f64 + p.u[0] as f64, p.x0[1] as f64 + p.u[1] as f64])
            .collect(),
    );
    pd.int("material", particles.iter().map(|p| p.material as i32));
    pd.int("field", particles.iter().map(|p| p.field as i32));
    pd.float("mass", 1, particles.iter().map(|p| p.mass));
    pd.float("volume", 1, particles.iter().map(|p| p.vol0 * crate::physics::materials::jacobian(p.disp_grad)));
    pd.float("velocity", 3, particles.iter().flat_map(|p| [p.v[0], p.v[1], 0.0]));
    pd.float("displacement", 3, particles.iter().flat_map(|p| [p.u[0], p.u[1], 0.0]));
    pd.float(
        "stress",
        6,
        particles.iter().flat_map(|p| sym6(p.stress[0], p.stress[1], p.stress[3], p.stress[2])),
    );
    pd.float("strain", 6, particles.iter().flat_map(|p| green_strain(p.disp_grad)));
    if plastic.len() == particles.len() && model.has_plastic() {
        pd.float(
            "plastic_strain",
            1,
            particles.iter().zip(plastic).map(|(p, s)| {
                if model.materials[p.material as usize].kind == KIND_PLASTIC {
                    s[3]
                } else {
                    0.0
                }
            }),
        );
    }
    if let Some(contacts) = contacts.filter(|_| model.config.contact.is_some()) {
        let mut at = vec![None; model.n_nodes()];
        for &(i, c) in contacts {
            at[i] = Some(c);
        }
        let frame = shape::GridFrame::new(&model.params);
        let (count, normal) = shape::with_stencil_size!(model.config.shape, N => contact_view::<N>(&frame, &model.params, particles, &at));
        pd.int("contact_nodes", count);
        pd.float("contact_normal", 3, normal);
    }
    pd.to_bytes(time)
}

/// Per particle, the contact nodes of its field in its stencil and the
/// stencil-weighted unit normal there (zero where none).
fn contact_view<const N: usize>(
    frame: &shape::GridFrame,
    params: &crate::model::Params,
    particles: &[Particle],
    at: &[Option<NodeContact>],
) -> (Vec<i32>, Vec<f32>) {
    let mut count = Vec::with_capacity(particles.len());
    let mut normal = Vec::with_capacity(particles.len() * 3);
    for p in particles {
        let (mut k, mut n) = (0i32, [0.0f32; 2]);
        if let Some(st) = frame.stencil::<N>(p) {
            st.for_each(params, |i, s, _, _| {
                if let Some(c) = at[i] {
                    if let Some(slot) = (0..MAX_FIELDS).find(|&k| c.field[k] == Some(p.field)).filter(|&k| c.present[k]) {
                        k += 1;
                        if let Some(m) = c.normal[slot] {
                            n = [n[0] + s * m[0], n[1] + s * m[1]];
                        }
                    }
                }
            });
        }
        let l = (n[0] * n[0] + n[1] * n[1]).sqrt();
        if l > 0.0 {
            n = [n[0] / l, n[1] / l];
        }
        count.push(k);
        normal.extend([n[0], n[1], 0.0]);
    }
    (count, normal)
}

/// The contact nodes' file: the nodes where two or more fields meet, with the
/// number of fields, each slot's field (`slot_field`, −1 empty: the dense
/// layout's slots are the fields) and nodal mass (rigid fields: 0, they carry
/// no mass), and for the first deformable field its id (`normal_field`), its
/// normal and, when the scene checks gaps, its gap to the partner (negative:
/// overlap).
pub fn contact_nodes_vtp(model: &Model, nodes: &[f32], list: &[(usize, NodeContact)], time: f64) -> Vec<u8> {
    let p = &model.params;
    let nx = p.nodes_x as usize;
    let (nf, stride) = (p.n_slots as usize, p.node_stride as usize);
    let rigid = |c: &NodeContact, s: usize| c.field[s].is_some_and(|f| model.fields[f as usize].rigid);
    let mut pd = PolyData::new(
        list.iter()
            .map(|(i, _)| {
                let (ii, jj) = ((i % nx) as f64 - 1.0, (i / nx) as f64 - 1.0);
                [p.origin_x as f64 + ii * p.cell_x as f64, p.origin_y as f64 + jj * p.cell_y as f64]
            })
            .collect(),
    );
    pd.int("fields", list.iter().map(|(_, c)| c.present.iter().filter(|&&b| b).count() as i32));
    pd.int_n(
        "slot_field",
        nf,
        list.iter().flat_map(|(_, c)| (0..nf).map(move |s| c.field[s].map_or(-1, |f| f as i32))),
    );
    pd.float(
        "field_mass",
        nf,
        list.iter().flat_map(|&(i, c)| {
            (0..nf).map(move |f| {
                if c.present[f] && !rigid(&c, f) {
                    nodes[(i * nf + f) * stride + node::MASS]
                } else {
                    0.0
                }
            })
        }),
    );
    let first = |c: &NodeContact| (0..nf).find(|&f| c.present[f] && !rigid(c, f));
    pd.int(
        "normal_field",
        list.iter().map(|(_, c)| first(c).and_then(|s| c.field[s]).map_or(-1, |f| f as i32)),
    );
    pd.float(
        "normal",
        3,
        list.iter().flat_map(|(_, c)| {
            let n = first(c).and_then(|f| c.normal[f]).unwrap_or([0.0; 2]);
            [n[0], n[1], 0.0]
        }),
    );
    if p.dcheck != 0 {
        pd.float("gap", 1, list.iter().map(|(_, c)| first(c).and_then(|f| c.gap[f]).unwrap_or(f32::NAN)));
    }
    pd.to_bytes(time)
}

/// A `.pvd` collection that is a complete file after every output, so a run
/// that stops early still leaves a series ParaView opens. Each entry is written
/// over the closing tags, which are then written again: O(1) per output, not a
/// rewrite of the whole list (a long run has thousands of outputs).
pub struct Collection {
    path: PathBuf,
    /// What the `material` and `field` indices name, as an XML comment.
    legend: String,
    /// The open file and the offset of its closing tags.
    file: Option<(std::fs::File, u64)>,
}

const PVD_CLOSE: &str = "  </Collection>\n</VTKFile>\n";

impl Collection {
    pub fn new(path: PathBuf, model: &Model) -> Collection {
        let list = |names: Vec<String>| names.iter().enumerate().map(|(i, n)| format!("{i} = {n}")).collect::<Vec<_>>().join(", ");
        let materials = list(model.scene.materials.iter().map(|m| m.name.clone()).collect());
        let fields = list(
            model
                .fields
                .iter()
                .map(|f| if f.rigid { format!("{} (rigid)", f.name) } else { f.name.clone() })
                .collect(),
        );
        // "--" may not appear inside an XML comment.
        let legend = format!("material: {materials}; field: {fields}").replace("--", "- -");
        Collection { path, legend, file: None }
    }
    pub fn path(&self) -> &Path {
        &self.path
    }
    pub fn push(&mut self, time: f64, file: &str) -> std::io::Result<()> {
        use std::io::{Seek, SeekFrom, Write};
        if self.file.is_none() {
            let mut head = String::from("<?xml version=\"1.0\"?>\n");
            let _ = writeln!(head, "<!-- mmpm: {} -->", self.legend);
            head.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
            let mut f = std::fs::File::create(&self.path)?;
            f.write_all(head.as_bytes())?;
            self.file = Some((f, head.len() as u64));
        }
        let (f, end) = self.file.as_mut().expect("opened above");
        let entry = format!("    <DataSet timestep=\"{time:e}\" group=\"\" part=\"0\" file=\"{file}\"/>\n");
        f.seek(SeekFrom::Start(*end))?;
        f.write_all(entry.as_bytes())?;
        f.write_all(PVD_CLOSE.as_bytes())?;
        f.flush()?;
        *end += entry.len() as u64;
        Ok(())
    }
}

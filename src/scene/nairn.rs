//! NairnMPM XML input → the raw scene a TOML file would give, so both formats
//! share one validation. What mmpm models is imported with NairnMPM's legacy
//! units (mm, g, MPa, g/cm³, mm/s, mm/s², MPa/mm; header times in s unless a
//! `units` attribute says otherwise; `t` in functions in ms) converted to SI.
//! Everything else in a file is an error naming the element and its line; the
//! few elements that only steer NairnMPM's own archive files become notices.

use super::raw::*;
use super::SceneError;
use roxmltree::{Document, Node, ParsingOptions};

/// An imported file: the raw scene, notices for the user, and where each scene
/// key came from (so validation errors can name the XML element and line).
pub struct Imported {
    pub raw: RawScene,
    pub notices: Vec<String>,
    pub origins: Vec<(String, usize, String)>,
    pub description: Option<String>,
}

impl Imported {
    /// Re-attribute a validation error of the raw scene to the XML element it came from.
    pub fn locate(&self, e: SceneError) -> SceneError {
        locate(&self.origins, e)
    }
}

/// An `Invalid` error whose key came from an XML element, as an error at that
/// element and line (the longest key prefix that has an origin wins).
pub fn locate(origins: &[(String, usize, String)], e: SceneError) -> SceneError {
    let SceneError::Invalid { file, key, problem, fix } = e else {
        return e;
    };
    let best = origins
        .iter()
        .filter(|(k, _, _)| key == *k || (key.starts_with(k.as_str()) && matches!(key.as_bytes()[k.len()], b'.' | b'[')))
        .max_by_key(|(k, _, _)| k.len());
    match best {
        Some((_, line, element)) => SceneError::Xml {
            file,
            line: *line,
            element: element.clone(),
            problem: format!("{problem} (scene key `{key}`)"),
            fix,
        },
        None => SceneError::Invalid { file, key, problem, fix },
    }
}

/// Factors from the file's units to SI. Legacy units (no `<ConsistentUnits>`)
/// are mm, g, s with NairnMPM's exceptions: density g/cm³, moduli MPa,
/// interface stiffness MPa/mm, and `t` in functions in ms. Consistent units
/// take every quantity in the declared length, mass and time.
#[derive(Clone, Copy, Debug)]
struct Units {
    length: f64,
    mass: f64,
    time: f64,
    legacy: bool,
}

impl Units {
    const LEGACY: Units = Units {
        length: 1e-3,
        mass: 1e-3,
        time: 1.0,
        legacy: true,
    };
    fn velocity(&self) -> f64 {
        self.length / self.time
    }
    fn acceleration(&self) -> f64 {
        self.length / (self.time * self.time)
    }
    fn density(&self) -> f64 {
        if self.legacy {
            1e3
        } else {
            self.mass / self.length.powi(3)
        }
    }
    fn stress(&self) -> f64 {
        if self.legacy {
            1e6
        } else {
            self.mass / (self.length * self.time * self.time)
        }
    }
    /// Interface stiffness, stress per length.
    fn stiffness(&self) -> f64 {
        if self.legacy {
            1e9
        } else {
            self.stress() / self.length
        }
    }
    /// The variable `t` of functions.
    fn function_time(&self) -> f64 {
        if self.legacy {
            1e-3
        } else {
            self.time
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Ty {
    Isotropic,
    RigidContact,
    /// Contact-law materials (Types 60, 61, 62): referenced by `<Friction law|lawname>`.
    Law,
}

/// A `<Friction>`: an old-style value, or a reference to a contact-law material.
enum Fric {
    Row(RawContact),
    Law(String),
}

struct Mat<'a, 'i> {
    node: Node<'a, 'i>,
    name: String,
    ty: Ty,
    row: RawMaterial,
    /// Setting functions of a rigid material (vx, vy), when given.
    setting: [Option<f64>; 2],
    /// Pair rows from `<Friction mat|matname=…>` children: (other material, law).
    pairs: Vec<(Node<'a, 'i>, String, Fric)>,
    /// The law of a contact-law material.
    law: Option<RawContact>,
}

/// Most text the internal entities of one file may expand to, in bytes. A
/// NairnMPM input uses entities for short parameters (a friction coefficient,
/// an archive root), so its expansions total a few hundred bytes; 16 MiB is far
/// above any real input and far below what would exhaust memory. roxmltree
/// refuses nested bombs (depth and fan-out), but not one large entity used many
/// times, which this budget catches before anything is expanded.
pub const ENTITY_BUDGET: u64 = 16 << 20;

/// An internal general entity: name, replacement text, offset of its declaration.
type Entity<'t> = (&'t str, &'t str, usize);

/// The internal subset's general entities, and the offset where the document
/// after the DOCTYPE starts; `None` without a DOCTYPE.
fn internal_entities(text: &str) -> Option<(Vec<Entity<'_>>, usize)> {
    let start = text.find("<!DOCTYPE")?;
    let b = text.as_bytes();
    let mut i = start + "<!DOCTYPE".len();
    // Up to the internal subset's '[' (or the end of a DOCTYPE without one).
    let mut quote = None;
    while i < b.len() {
        match (quote, b[i]) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, c @ (b'"' | b'\'')) => quote = Some(c),
            (None, b'[') => break,
            (None, b'>') => return Some((Vec::new(), i + 1)),
            _ => {}
        }
        i += 1;
    }
    let mut out = Vec::new();
    i += 1;
    while i < b.len() {
        let rest = &text[i..];
        if rest.starts_with("<!--") {
            i += rest.find("-->").map_or(rest.len(), |k| k + 3);
        } else if rest.starts_with("<?") {
            i += rest.find("?>").map_or(rest.len(), |k| k + 2);
        } else if let Some(decl) = rest.strip_prefix("<!ENTITY") {
            let decl_at = i;
            let d = decl.trim_start();
            let mut end = rest.len();
            if !d.starts_with('%') {
                let name_len = d.find(|c: char| c.is_whitespace()).unwrap_or(d.len());
                let (name, after) = d.split_at(name_len);
                let after = after.trim_start();
                if let Some(q) = after.chars().next().filter(|c| *c == '"' || *c == '\'') {
                    if let Some(k) = after[1..].find(q) {
                        out.push((name, &after[1..1 + k], decl_at));
                    }
                }
            }
            // Past the declaration's '>' (outside quotes).
            let mut quote = None;
            for (k, c) in rest.char_indices().skip("<!ENTITY".len()) {
                match (quote, c) {
                    (Some(q), c) if c == q => quote = None,
                    (Some(_), _) => {}
                    (None, '"' | '\'') => quote = Some(c),
                    (None, '>') => {
                        end = k + 1;
                        break;
                    }
                    _ => {}
                }
            }
            i += end;
        } else if rest.starts_with(']') {
            return Some((out, i + rest.find('>').map_or(rest.len(), |k| k + 1)));
        } else if rest.starts_with('"') || rest.starts_with('\'') {
            let q = &rest[..1];
            i += 1 + rest[1..].find(q).map_or(rest.len() - 1, |k| k + 1);
        } else {
            i += rest.chars().next().map_or(1, |c| c.len_utf8());
        }
    }
    Some((out, b.len()))
}

/// Every `&name;` reference in `s` (not `&#…;` character references), skipping
/// comments and CDATA sections, where nothing is expanded.
fn entity_refs(s: &str) -> impl Iterator<Item = &str> + '_ {
    let mut i = 0;
    std::iter::from_fn(move || loop {
        let rest = &s[i..];
        let k = rest.find(['&', '<'])?;
        let rest = &rest[k..];
        if rest.starts_with("<!--") {
            i += k + rest.find("-->").map_or(rest.len(), |e| e + 3);
        } else if rest.starts_with("<![CDATA[") {
            i += k + rest.find("]]>").map_or(rest.len(), |e| e + 3);
        } else if rest.starts_with('&') {
            i += k + 1;
            if let Some(e) = rest.find(';') {
                let name = &rest[1..e];
                if !name.is_empty() && !name.starts_with('#') && !name.contains(|c: char| c.is_whitespace() || c == '&' || c == '<') {
                    i += e;
                    return Some(name);
                }
            }
        } else {
            i += k + 1;
        }
    })
}

/// Refuse a file whose entity references would expand to more than [`ENTITY_BUDGET`].
fn check_entity_budget(text: &str, file: &str) -> Result<(), SceneError> {
    let Some((entities, body)) = internal_entities(text) else {
        return Ok(());
    };
    if entities.is_empty() {
        return Ok(());
    }
    // Expanded length of each entity (references inside it expanded too); a
    // cycle counts as empty here and is refused by the parser.
    type Index<'t> = std::collections::HashMap<&'t str, usize>;
    fn expanded(k: usize, ents: &[Entity], index: &Index, memo: &mut [Option<u64>], busy: &mut [bool]) -> u64 {
        if let Some(v) = memo[k] {
            return v;
        }
        if busy[k] {
            return 0;
        }
        busy[k] = true;
        let value = ents[k].1;
        let mut n = value.len() as u64;
        for r in entity_refs(value) {
            if let Some(&j) = index.get(r) {
                n = n.saturating_add(expanded(j, ents, index, memo, busy));
            }
        }
        busy[k] = false;
        memo[k] = Some(n);
        n
    }
    // A later declaration of a name does not override the first (XML 1.0 §4.2).
    let mut index = Index::new();
    for (k, e) in entities.iter().enumerate() {
        index.entry(e.0).or_insert(k);
    }
    let mut memo = vec![None; entities.len()];
    let mut busy = vec![false; entities.len()];
    let mut uses = vec![0u64; entities.len()];
    for r in entity_refs(&text[body..]) {
        if let Some(&j) = index.get(r) {
            uses[j] += 1;
        }
    }
    let cost: Vec<u64> = (0..entities.len())
        .map(|k| {
            if uses[k] == 0 {
                0
            } else {
                uses[k].saturating_mul(expanded(k, &entities, &index, &mut memo, &mut busy))
            }
        })
        .collect();
    let total = cost.iter().fold(0u64, |a, c| a.saturating_add(*c));
    if total <= ENTITY_BUDGET {
        return Ok(());
    }
    let worst = (0..entities.len()).max_by_key(|&k| cost[k]).expect("at least one entity");
    let (name, _, at) = entities[worst];
    let before = &text[..at];
    let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
    Err(SceneError::Syntax {
        file: file.to_string(),
        line: before.matches('\n').count() + 1,
        column: before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1,
        message: format!(
            "entity &{name}; expands to {} bytes and is used {} times: the file's entities would expand to {:.1} MiB of text, more than the {} MiB limit on expanded entities",
            memo[worst].unwrap_or(0),
            uses[worst],
            mib(total),
            ENTITY_BUDGET >> 20
        ),
        fix: "declare short entities (parameters such as a friction coefficient) and write long text into the file itself".into(),
    })
}

pub fn import(text: &str, file: &str) -> Result<Imported, SceneError> {
    check_entity_budget(text, file)?;
    let opts = ParsingOptions {
        allow_dtd: true,
        ..ParsingOptions::default()
    };
    let doc = Document::parse_with_options(text, opts).map_err(|e| {
        let pos = e.pos();
        SceneError::Syntax {
            file: file.to_string(),
            line: pos.row as usize,
            column: pos.col as usize,
            message: e.to_string(),
            fix: "correct the XML at that line (entities must be declared in the DOCTYPE's internal subset)".into(),
        }
    })?;
    let mut r = Reader {
        file,
        doc: &doc,
        units: Units::LEGACY,
        notices: Vec::new(),
        origins: Vec::new(),
    };
    let raw = r.document()?;
    let description = doc
        .descendants()
        .find(|n| n.has_tag_name("Description"))
        .map(|n| whole_text(n).trim().to_string());
    Ok(Imported {
        raw,
        notices: r.notices,
        origins: r.origins,
        description,
    })
}

/// All of an element's text: a comment or processing instruction splits the
/// text into several nodes (`<nu>0.<!-- c -->3</nu>` is 0.3, not 0.).
fn whole_text(n: Node) -> String {
    n.children().filter(|c| c.is_text()).filter_map(|c| c.text()).collect()
}

struct Reader<'d, 'i> {
    file: &'d str,
    doc: &'d Document<'i>,
    units: Units,
    notices: Vec<String>,
    origins: Vec<(String, usize, String)>,
}

type R<T> = Result<T, SceneError>;

impl<'d, 'i: 'd> Reader<'d, 'i> {
    fn line(&self, n: Node) -> usize {
        self.doc.text_pos_at(n.range().start).row as usize
    }
    fn err(&self, n: Node, problem: impl Into<String>, fix: impl Into<String>) -> SceneError {
        SceneError::Xml {
            file: self.file.to_string(),
            line: self.line(n),
            element: n.tag_name().name().to_string(),
            problem: problem.into(),
            fix: fix.into(),
        }
    }
    fn note(&mut self, n: Node, msg: impl Into<String>) {
        let s = format!("{}:{}: <{}>: {}", self.file, self.line(n), n.tag_name().name(), msg.into());
        self.notices.push(s);
    }
    fn origin(&mut self, key: impl Into<String>, n: Node) {
        let (line, name) = (self.line(n), n.tag_name().name().to_string());
        self.origins.push((key.into(), line, name));
    }
    fn unsupported(&self, n: Node, parent: &str, known: &str) -> SceneError {
        self.err(
            n,
            format!(
                "mmpm does not import <{}> inside <{parent}> (not modelled, or not a place NairnMPM reads it)",
                n.tag_name().name()
            ),
            format!("remove it, or write the scene in mmpm's TOML format (scenes/README.md); mmpm imports in <{parent}>: {known}"),
        )
    }
    /// Unknown attributes are errors, like unknown elements.
    fn attrs(&self, n: Node, allowed: &[&str]) -> R<()> {
        for a in n.attributes() {
            if !allowed.contains(&a.name()) {
                return Err(self.err(
                    n,
                    format!("attribute {}=\"{}\" is not supported by mmpm", a.name(), a.value()),
                    if allowed.is_empty() {
                        "remove the attribute".to_string()
                    } else {
                        format!("remove it; mmpm reads {} here", allowed.join(", "))
                    },
                ));
            }
        }
        Ok(())
    }
    /// Element children; stray text in a container is an error.
    fn kids(&self, n: Node<'d, 'i>) -> R<Vec<Node<'d, 'i>>> {
        let mut out = Vec::new();
        for c in n.children() {
            if c.is_element() {
                out.push(c);
            } else if c.is_text() && !c.text().unwrap_or("").trim().is_empty() {
                return Err(self.err(n, format!("unexpected text '{}'", c.text().unwrap_or("").trim()), "remove the text"));
            }
        }
        Ok(out)
    }
    fn leaf(&self, n: Node) -> R<String> {
        if let Some(c) = n.children().find(|c| c.is_element()) {
            return Err(self.err(c, format!("<{}> takes a value, not elements", n.tag_name().name()), "remove the child element"));
        }
        Ok(whole_text(n).trim().to_string())
    }
    fn parse_num(&self, n: Node, what: &str, s: &str) -> R<f64> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.err(n, format!("{what} '{s}' is not a number"), "give a number"))
    }
    fn num(&self, n: Node) -> R<f64> {
        let t = self.leaf(n)?;
        self.parse_num(n, "value", &t)
    }
    fn attr_num(&self, n: Node, name: &str) -> R<Option<f64>> {
        n.attribute(name).map(|v| self.parse_num(n, &format!("attribute {name}"), v)).transpose()
    }
    fn int(&self, n: Node) -> R<i64> {
        let v = self.num(n)?;
        if v.fract() != 0.0 {
            return Err(self.err(n, format!("value {v} is not an integer"), "give an integer"));
        }
        Ok(v as i64)
    }
    /// Header times: seconds unless `units` says ms or µs (NairnMPM's rule);
    /// with consistent units, in their time unit.
    fn time(&self, n: Node) -> R<f64> {
        self.attrs(n, &["units"])?;
        let v = self.num(n)?;
        Ok(v * self.time_units(n)?)
    }
    /// `units` attributes scale as in legacy mode even under consistent units in
    /// NairnMPM, which is only right for mm-g-s; mmpm refuses the mix.
    fn no_units_attr(&self, n: Node) -> R<()> {
        if !self.units.legacy && n.attribute("units").is_some() {
            return Err(self.err(
                n,
                "a units attribute together with <ConsistentUnits> is ambiguous",
                "remove the attribute and give the value in the consistent units",
            ));
        }
        Ok(())
    }
    fn time_units(&self, n: Node) -> R<f64> {
        self.no_units_attr(n)?;
        if !self.units.legacy {
            return Ok(self.units.time);
        }
        Ok(match n.attribute("units") {
            None | Some("s") | Some("sec") => 1.0,
            Some("ms") | Some("msec") => 1e-3,
            Some("us") | Some("microsec") => 1e-6,
            Some(u) => return Err(self.err(n, format!("time unit '{u}' is not known"), "use s, ms or us")),
        })
    }
    /// Length unit factor to metres (legacy default mm).
    fn length_units(&self, n: Node) -> R<f64> {
        self.no_units_attr(n)?;
        if !self.units.legacy {
            return Ok(self.units.length);
        }
        Ok(match n.attribute("units") {
            None | Some("mm") => 1e-3,
            Some("m") => 1.0,
            Some("cm") => 1e-2,
            Some("microns") | Some("um") => 1e-6,
            Some("in") => 0.0254,
            Some("ft") => 0.3048,
            Some(u) => return Err(self.err(n, format!("length unit '{u}' is not known"), "use mm, m, cm, microns, in or ft")),
        })
    }

    fn document(&mut self) -> R<RawScene> {
        let root = self.doc.root_element();
        if root.tag_name().name() != "JANFEAInput" {
            return Err(self.err(
                root,
                "the root element of a NairnMPM input is <JANFEAInput>",
                "check that this is a NairnMPM input file",
            ));
        }
        self.attrs(root, &["version"])?;
        let mut raw = RawScene::default();
        // The header first: its <ConsistentUnits> scales everything else.
        let header = self
            .kids(root)?
            .into_iter()
            .find(|c| c.tag_name().name() == "Header")
            .ok_or_else(|| self.err(root, "no <Header>", "add <Header> with <Analysis>10</Analysis>"))?;
        self.header(header)?;
        let mut mats: Vec<Mat> = Vec::new();
        let mut mpm = None;
        let mut mesh = None;
        let mut points = None;
        let mut gravity = None;
        let mut bcs = None;
        for c in self.kids(root)? {
            match c.tag_name().name() {
                "Header" => {}
                "MPMHeader" => mpm = Some(c),
                "Mesh" => mesh = Some(c),
                "MaterialPoints" => points = Some(c),
                "Material" => mats.push(self.material(c)?),
                "Gravity" => gravity = Some(c),
                "GridBCs" => bcs = Some(c),
                _ => return Err(self.unsupported(c, "JANFEAInput", "Header, MPMHeader, Mesh, MaterialPoints, Material, GridBCs, Gravity")),
            }
        }
        let mpm = mpm.ok_or_else(|| self.err(root, "no <MPMHeader>", "add <MPMHeader> with <MaxTime>"))?;
        let mesh = mesh.ok_or_else(|| self.err(root, "no <Mesh>", "add <Mesh><Grid …></Mesh>"))?;
        let points = points.ok_or_else(|| self.err(root, "no <MaterialPoints>", "add <MaterialPoints> with <Body> elements"))?;
        let head = self.mpm_header(mpm, &mut raw)?;
        let mut grid = self.mesh(mesh)?;
        raw.grid = std::mem::take(&mut grid.raw);
        if let Some(b) = bcs {
            raw.grid.bc = Some(self.grid_bcs(b, &grid)?);
        }
        // Materials referenced by bodies, in file order.
        let ppc = head.ppc;
        let mut rigid_velocity: Vec<Option<([f64; 2], Node)>> = vec![None; mats.len()];
        let mut thickness: Option<(f64, Node)> = None;
        for body in self.kids(points)? {
            if body.tag_name().name() != "Body" {
                return Err(self.unsupported(body, "MaterialPoints", "Body"));
            }
            self.attrs(body, &["mat", "matname", "thick", "vx", "vy", "angle"])?;
            let mi = self.body_material(body, &mats)?;
            if !matches!(mats[mi].ty, Ty::Isotropic | Ty::RigidContact) {
                return Err(self.err(
                    body,
                    format!("material '{}' is a contact law, not a material for particles", mats[mi].name),
                    "give the body an isotropic or rigid material",
                ));
            }
            if let Some(a) = self.attr_num(body, "angle")? {
                if a != 0.0 {
                    // Isotropic and rigid materials have no material axes.
                    self.note(
                        body,
                        format!("angle = {a}° rotates material axes; the isotropic and rigid materials mmpm imports have none, so it changes nothing"),
                    );
                }
            }
            let thick = match self.attr_num(body, "thick")? {
                Some(t) if !(t > 0.0) => {
                    return Err(self.err(
                        body,
                        format!("thick=\"{}\" must be positive", body.attribute("thick").unwrap_or("")),
                        "give the plane-strain thickness (legacy units: mm), e.g. thick=\"1\"",
                    ))
                }
                Some(t) => t * self.units.length,
                None => grid.thickness,
            };
            match thickness {
                None => thickness = Some((thick, body)),
                Some((t, _)) if (t - thick).abs() > 1e-12 * t.abs() => {
                    return Err(self.err(
                        body,
                        format!("thick = {thick} m differs from an earlier body's {t} m"),
                        "mmpm has one plane-strain thickness: give every body the same thick",
                    ))
                }
                _ => {}
            }
            let v = [
                self.attr_num(body, "vx")?.unwrap_or(0.0) * self.units.velocity(),
                self.attr_num(body, "vy")?.unwrap_or(0.0) * self.units.velocity(),
            ];
            let rigid = mats[mi].ty == Ty::RigidContact;
            if rigid {
                match rigid_velocity[mi] {
                    None => rigid_velocity[mi] = Some((v, body)),
                    Some((w, _)) if w != v => {
                        return Err(self.err(
                            body,
                            "bodies of one rigid material have different velocities",
                            "give them the same vx, vy, or one rigid material each",
                        ))
                    }
                    _ => {}
                }
            }
            let shapes = self.kids(body)?;
            if shapes.is_empty() {
                return Err(self.err(body, "the body has no shape", "add <Rect>, <Oval> or <Polygon>"));
            }
            for s in shapes {
                let shape = self.shape(s, &grid)?;
                let k = raw.body.len();
                self.origin(format!("body[{k}]"), body);
                self.origin(format!("body[{k}].shape"), s);
                raw.body.push(RawBody {
                    material: Some(mats[mi].name.clone()),
                    shape: Some(shape),
                    velocity: (!rigid).then_some(v),
                    particles_per_cell: Some(ppc),
                    lattice: Some("grid".into()),
                    ..Default::default()
                });
            }
        }
        if let Some((t, b)) = thickness {
            raw.grid.thickness = Some(t);
            self.origin("grid.thickness", b);
        }
        // Materials: only those particles use become [[material]] rows; laws become contact rows.
        let used: Vec<bool> = mats.iter().map(|m| raw.body.iter().any(|b| b.material.as_deref() == Some(&m.name))).collect();
        for (mi, m) in mats.iter().enumerate() {
            if !used[mi] {
                if matches!(m.ty, Ty::Isotropic | Ty::RigidContact) {
                    self.note(m.node, format!("material '{}' is used by no body and is left out", m.name));
                }
                continue;
            }
            let k = raw.material.len();
            self.origin(format!("material[{k}]"), m.node);
            for c in self.kids(m.node)? {
                self.origin(format!("material[{k}].{}", c.tag_name().name()), c);
            }
            let mut row = m.row.clone();
            if m.ty == Ty::RigidContact {
                let v = rigid_velocity[mi].map(|(v, _)| v).unwrap_or([0.0; 2]);
                let v = [m.setting[0].unwrap_or(v[0]), m.setting[1].unwrap_or(v[1])];
                row.velocity = Some(RawVelocity::Constant(v.to_vec()));
            }
            raw.material.push(row);
        }
        // Contact: a multimaterial scene has a default row and the materials' pair rows.
        if let Some((mm, default_law)) = head.multimaterial {
            raw.multimaterial = Some(mm);
            let mut rows = Vec::new();
            if let Some((node, f)) = default_law {
                rows.push((node, self.resolve(node, &f, &mats)?));
            } else {
                rows.push((
                    head.mm_node.expect("set with multimaterial"),
                    RawContact {
                        law: Some("frictionless".into()),
                        ..Default::default()
                    },
                ));
            }
            for (mi, m) in mats.iter().enumerate() {
                for (node, other, f) in &m.pairs {
                    // A number is the 1-based definition order, as in NairnMPM's mat="#".
                    let by_number = other.trim().parse::<usize>().ok().filter(|&k| k >= 1 && k <= mats.len()).map(|k| k - 1);
                    let Some(oi) = mats.iter().position(|o| &o.name == other).or(by_number) else {
                        return Err(self.err(*node, format!("no material named or numbered '{other}'"), "name a material defined in the file"));
                    };
                    if !used[mi] || !used[oi] {
                        continue;
                    }
                    let mut law = self.resolve(*node, f, &mats)?;
                    law.materials = Some([m.name.clone(), mats[oi].name.clone()]);
                    rows.push((*node, law));
                }
            }
            for (k, (node, law)) in rows.into_iter().enumerate() {
                self.origin(format!("contact[{k}]"), node);
                raw.contact.push(law);
            }
        } else if mats.iter().any(|m| !m.pairs.is_empty()) {
            let n = mats.iter().find(|m| !m.pairs.is_empty()).map(|m| m.pairs[0].0).expect("found");
            return Err(self.err(
                n,
                "a material's <Friction> only acts in multimaterial mode",
                "add <MultiMaterialMode> to <MPMHeader>",
            ));
        }
        if let Some(g) = gravity {
            self.gravity(g, &mut raw.run)?;
        }
        // NairnMPM's step: CFL 0.5 (TimeFactor) unless TimeStep is smaller.
        let cfl = head.cfl.unwrap_or(0.5);
        match head.time_step {
            None => raw.run.cfl = Some(cfl),
            Some((dt, node)) => {
                let h = raw.grid.cell.as_ref().map(|c| match c {
                    ScalarOrPair::Scalar(s) => *s,
                    ScalarOrPair::Pair(p) => p[0].min(p[1]),
                });
                let c = raw
                    .material
                    .iter()
                    .filter_map(|m| Some((m.e?, m.nu?, m.rho?)))
                    .map(|(e, nu, rho)| (e * (1.0 - nu) / (rho * (1.0 + nu) * (1.0 - 2.0 * nu))).sqrt())
                    .fold(0.0, f64::max);
                match h {
                    Some(h) if c > 0.0 && cfl * h / c < dt => {
                        self.note(
                            node,
                            format!("TimeStep {dt:e} s is above {cfl} × the CFL limit; NairnMPM takes the smaller, so the run uses cfl = {cfl}"),
                        );
                        raw.run.cfl = Some(cfl);
                    }
                    _ => {
                        raw.run.dt = Some(dt);
                        self.origin("run.dt", node);
                    }
                }
            }
        }
        Ok(raw)
    }

    fn header(&mut self, h: Node<'d, 'i>) -> R<()> {
        self.attrs(h, &[])?;
        let mut analysis = None;
        for c in self.kids(h)? {
            match c.tag_name().name() {
                "Description" => {}
                "Analysis" => analysis = Some((self.int(c)?, c)),
                "ConsistentUnits" => self.consistent_units(c)?,
                _ => return Err(self.unsupported(c, "Header", "Description, Analysis")),
            }
        }
        match analysis {
            Some((10, _)) => Ok(()),
            Some((k, c)) => Err(self.err(
                c,
                format!("analysis type {k} is not modelled: mmpm solves plane strain MPM (10) only"),
                "use <Analysis>10</Analysis>",
            )),
            None => Err(self.err(h, "<Header> has no <Analysis>", "add <Analysis>10</Analysis> (plane strain MPM)")),
        }
    }

    fn consistent_units(&mut self, c: Node) -> R<()> {
        self.attrs(c, &["length", "mass", "time"])?;
        let pick = |key: &str, table: &[(&[&str], f64)]| -> R<f64> {
            let v = c.attribute(key).ok_or_else(|| {
                self.err(
                    c,
                    format!("no {key} attribute: NairnMPM's user units (L, M, T) have no scale mmpm could convert"),
                    "give length, mass and time, e.g. length=\"mm\" mass=\"g\" time=\"s\"",
                )
            })?;
            table.iter().find(|(names, _)| names.contains(&v)).map(|(_, f)| *f).ok_or_else(|| {
                self.err(
                    c,
                    format!("{key}=\"{v}\" is not a unit NairnMPM knows"),
                    format!(
                        "use one of {}",
                        table.iter().flat_map(|(n, _)| n.iter()).copied().collect::<Vec<_>>().join(", ")
                    ),
                )
            })
        };
        let length = pick(
            "length",
            &[
                (&["km"], 1e3),
                (&["m"], 1.0),
                (&["dm"], 0.1),
                (&["cm"], 1e-2),
                (&["mm"], 1e-3),
                (&["um", "microns"], 1e-6),
                (&["nm"], 1e-9),
            ],
        )?;
        let mass = pick("mass", &[(&["kg"], 1.0), (&["g"], 1e-3), (&["mg"], 1e-6), (&["ug"], 1e-9)])?;
        let time = pick("time", &[(&["s", "sec"], 1.0), (&["ms", "msec"], 1e-3), (&["us"], 1e-6)])?;
        self.units = Units {
            length,
            mass,
            time,
            legacy: false,
        };
        Ok(())
    }

    fn mpm_header(&mut self, h: Node<'d, 'i>, raw: &mut RawScene) -> R<Head<'d, 'i>> {
        self.attrs(h, &[])?;
        let mut head = Head {
            ppc: 2,
            cfl: None,
            time_step: None,
            multimaterial: None,
            mm_node: None,
        };
        let (mut method, mut skip_post, mut shape) = (None, false, "linear");
        let (mut archive, mut global) = (None, None);
        for c in self.kids(h)? {
            let name = c.tag_name().name();
            match name {
                "MPMMethod" => method = Some((self.int(c)?, c)),
                "SkipPostExtrapolation" => {
                    self.attrs(c, &[])?;
                    skip_post = true;
                }
                "GIMP" => {
                    self.attrs(c, &["type"])?;
                    shape = match c.attribute("type").unwrap_or("uGIMP") {
                        "uGIMP" | "GIMP" | "1" | "" => "uGIMP",
                        "Dirac" | "Classic" | "0" => "linear",
                        other => {
                            return Err(self.err(
                                c,
                                format!("GIMP type '{other}' is not implemented: mmpm has classic (linear) and uGIMP shape functions"),
                                "use type=\"uGIMP\" or type=\"Classic\"",
                            ))
                        }
                    };
                    self.origin("run.shape", c);
                }
                "MatlPtsPerElement" => {
                    let n = self.int(c)?;
                    let k = (n as f64).sqrt().round() as i64;
                    if n < 1 || k * k != n {
                        return Err(self.err(c, format!("{n} particles per cell is not a square number"), "use 1, 4, 9, 16 or 25"));
                    }
                    head.ppc = k;
                    self.origin("body", c);
                }
                "MaxTime" => {
                    raw.run.end_time = Some(self.time(c)?);
                    self.origin("run.end_time", c);
                }
                "TimeStep" => head.time_step = Some((self.time(c)?, c)),
                "TimeFactor" => {
                    head.cfl = Some(self.num(c)?);
                    self.origin("run.cfl", c);
                }
                "ArchiveTime" => archive = Some((self.time(c)?, c)),
                "GlobalArchiveTime" => global = Some((self.time(c)?, c)),
                "ArchiveRoot" => self.note(c, "NairnMPM's archive files are not written: mmpm writes history.csv, summary.json, snapshots and (--vtk) ParaView files into the output folder (--out)"),
                "MPMArchiveOrder" => self.note(c, "selects the fields of NairnMPM's archive files; mmpm's VTK output always has every particle field"),
                "GlobalArchive" => {
                    self.attrs(c, &["type", "mat", "material", "matname", "pt"])?;
                    let ty = c.attribute("type").unwrap_or("");
                    let col = match ty {
                        "velx" | "vely" => "history.csv's vx, vy (per material, centre of mass)",
                        "dispx" | "dispy" => "history.csv's x, y (per material, centre of mass; displacement = x − x at t = 0)",
                        "Kinetic Energy" => "history.csv's kinetic_energy",
                        "Strain Energy" => "history.csv's strain_energy",
                        "Step number" => "history.csv's step",
                        "Elapsed time" | "CPU time" => "summary.json's wall_seconds",
                        "contactx" | "contacty" => "history.csv's fx, fy of the rigid material (reaction)",
                        "Interface Energy" => "history.csv's interface_energy",
                        _ => "",
                    };
                    if col.is_empty() {
                        self.note(c, format!("global quantity '{ty}' has no column in mmpm's history.csv and is not written"));
                    } else {
                        self.note(c, format!("'{ty}' is written as {col}"));
                    }
                }
                "MultiMaterialMode" => {
                    head.mm_node = Some(c);
                    head.multimaterial = Some(self.multimaterial(c)?);
                }
                _ => {
                    return Err(self.unsupported(
                        c,
                        "MPMHeader",
                        "MPMMethod, SkipPostExtrapolation, GIMP, MatlPtsPerElement, MaxTime, TimeStep, TimeFactor, ArchiveTime, GlobalArchiveTime, ArchiveRoot, MPMArchiveOrder, GlobalArchive, MultiMaterialMode",
                    ))
                }
            }
        }
        raw.run.method = Some(
            match method {
                None => "USAVG",
                Some((0, _)) => "USF",
                Some((2, _)) => "USAVG",
                Some((3, _)) => "USL",
                Some((k, c)) => return Err(self.err(c, format!("MPMMethod {k} is not a NairnMPM method"), "use 0 (USF), 2 (USAVG) or 3 (USL)")),
            }
            .to_string(),
        );
        if let Some((_, c)) = method {
            self.origin("run.method", c);
        }
        let m = raw.run.method.as_deref().expect("set above");
        raw.run.method = Some(match (m, skip_post) {
            ("USF", true) => {
                let n = h.children().find(|c| c.has_tag_name("SkipPostExtrapolation")).expect("seen");
                return Err(self.err(
                    n,
                    "USF has no post-extrapolation to skip",
                    "remove <SkipPostExtrapolation/> or use MPMMethod 2 or 3",
                ));
            }
            ("USF", false) => "USF".into(),
            ("USAVG", false) => "USAVG+".into(),
            ("USL", false) => "USL+".into(),
            ("USL", true) => "USL-".into(),
            ("USAVG", true) => {
                let n = h.children().find(|c| c.has_tag_name("SkipPostExtrapolation")).expect("seen");
                return Err(self.err(
                    n,
                    "USAVG without the second extrapolation (USAVG−) is not implemented",
                    "remove <SkipPostExtrapolation/> (USAVG+) or use MPMMethod 3 (USL−)",
                ));
            }
            _ => unreachable!("methods above"),
        });
        raw.run.shape = Some(shape.into());
        // NairnMPM updates particle velocities from the grid acceleration (FLIP).
        raw.run.flip = Some(1.0);
        if raw.run.end_time.is_none() {
            return Err(self.err(h, "no <MaxTime>", "add <MaxTime units=\"ms\">…</MaxTime>"));
        }
        // History every GlobalArchiveTime, snapshots every ArchiveTime.
        match (global, archive) {
            (Some((g, gn)), a) => {
                raw.run.output_interval = Some(g);
                self.origin("run.output_interval", gn);
                if let Some((a, an)) = a {
                    if a >= g {
                        raw.output = Some(RawOutput {
                            interval: Some(a),
                            ..Default::default()
                        });
                        self.origin("output.interval", an);
                    } else {
                        self.note(an, "ArchiveTime is shorter than GlobalArchiveTime: snapshots are taken at every history output");
                    }
                }
            }
            (None, Some((a, an))) => {
                raw.run.output_interval = Some(a);
                self.origin("run.output_interval", an);
            }
            (None, None) => {
                return Err(self.err(
                    h,
                    "neither <ArchiveTime> nor <GlobalArchiveTime>",
                    "add <GlobalArchiveTime units=\"ms\">…</GlobalArchiveTime>",
                ))
            }
        }
        Ok(head)
    }

    fn multimaterial(&mut self, c: Node<'d, 'i>) -> R<(RawMultimaterial, Option<(Node<'d, 'i>, Fric)>)> {
        self.attrs(c, &["Vmin", "Dcheck", "Normals", "RigidBias"])?;
        self.origin("multimaterial", c);
        let mut mm = RawMultimaterial {
            vmin: self.attr_num(c, "Vmin")?,
            ..Default::default()
        };
        mm.dcheck = Some(match self.attr_num(c, "Dcheck")? {
            None => true,
            Some(0.0) => false,
            Some(1.0) => true,
            Some(v) => return Err(self.err(c, format!("Dcheck = {v}"), "use Dcheck=\"0\" or \"1\"")),
        });
        match self.attr_num(c, "Normals")? {
            // NairnMPM 19's default is its logistic regression.
            None | Some(6.0) => mm.normals = Some(NormalsValue::Name("logistic".into())),
            Some(v) if [0.0, 1.0, 2.0, 3.0].contains(&v) => mm.normals = Some(NormalsValue::Number(v as i64)),
            Some(v) => {
                return Err(self.err(
                    c,
                    format!("Normals = {v} (specified or linear regression) is not implemented"),
                    "use Normals=\"0\" (maxgrad), \"1\" (maxvol), \"2\" (avggrad), \"3\" (owngrad) or \"6\" (logistic regression, the default); for a fixed normal write the scene in TOML with a [[contact]] normal",
                ))
            }
        }
        mm.rigid_bias = self.attr_num(c, "RigidBias")?;
        // A rigid partner's normal: NairnMPM weighs its particles' gradient
        // with RigidBias; mmpm takes it from the body's exact shape unless the
        // file asks for that weighing (then it does as NairnMPM does).
        if mm.rigid_bias.is_some() {
            mm.rigid_normals = Some("particles".into());
        }
        let mut law = None;
        for k in self.kids(c)? {
            match k.tag_name().name() {
                "ContactPosition" => {
                    self.attrs(k, &[])?;
                    mm.contact_position = Some(self.num(k)?);
                    mm.dcheck = Some(true);
                    self.origin("multimaterial.contact_position", k);
                }
                "Friction" => law = Some((k, self.friction(k, &[])?)),
                _ => return Err(self.unsupported(k, "MultiMaterialMode", "ContactPosition, Friction")),
            }
        }
        Ok((mm, law))
    }

    /// An old-style `<Friction>` value (with Dn, Dnc, Dt for interfaces).
    fn friction(&mut self, k: Node, extra: &[&str]) -> R<Fric> {
        if let Some(r) = k.attribute("lawname").or(k.attribute("law")) {
            let mut allowed = vec!["law", "lawname"];
            allowed.extend_from_slice(extra);
            self.attrs(k, &allowed)?;
            if !self.leaf(k)?.is_empty() {
                self.note(k, "the value is not used when a contact law is named (as in NairnMPM)");
            }
            return Ok(Fric::Law(r.to_string()));
        }
        let mut allowed = vec!["Dn", "Dnt", "Dnc", "Dt"];
        allowed.extend_from_slice(extra);
        self.attrs(k, &allowed)?;
        let v = self.num(k)?;
        let mut row = RawContact::default();
        if v < -10.0 {
            row.law = Some("single".into());
        } else if v < 0.0 {
            row.law = Some("stick".into());
        } else if v == 0.0 {
            row.law = Some("frictionless".into());
        } else if v < 10.0 {
            row.law = Some("coulomb".into());
            row.friction = Some(v);
        } else {
            let given: Vec<&str> = ["Dn", "Dnt", "Dnc", "Dt"].into_iter().filter(|a| k.attribute(*a).is_some()).collect();
            if given.is_empty() {
                return Err(self.err(
                    k,
                    format!(
                        "{v} (≥ 10) is an imperfect interface, but no stiffness Dn, Dnc or Dt is given, so it would silently be a bonded (perfect) interface"
                    ),
                    "give Dn and Dt (MPa/mm; a negative value is perfect), or use a value < 10: negative for stick, 0 for frictionless, 0 < μ < 10 for Coulomb",
                ));
            }
            let has = |a: &str| given.contains(&a);
            let missing: Vec<&str> = [("Dn", has("Dn") || has("Dnt")), ("Dt", has("Dt"))]
                .into_iter()
                .filter(|(_, h)| !h)
                .map(|(a, _)| a)
                .collect();
            if !missing.is_empty() {
                self.note(k, format!("no {}: that direction is taken as perfect (bonded)", missing.join(" or ")));
            }
            row.law = Some("interface".into());
            let stiff = self.units.stiffness();
            let d = |x: Option<f64>| x.map(|d| if d < 0.0 { -1.0 } else { d * stiff }).unwrap_or(-1.0);
            let dn = self.attr_num(k, "Dn")?.or(self.attr_num(k, "Dnt")?);
            row.dt = Some(d(self.attr_num(k, "Dt")?));
            row.dn_tension = Some(d(dn));
            row.dn_compression = Some(d(self.attr_num(k, "Dnc")?.or(dn)));
        }
        if v < 10.0 && allowed.iter().take(4).any(|a| k.attribute(*a).is_some()) {
            self.note(k, "Dn, Dnc and Dt only act with an interface value (≥ 10), as in NairnMPM");
        }
        Ok(Fric::Row(row))
    }

    /// The contact row a `<Friction>` stands for; a law is found by name, or by
    /// number (1-based definition order).
    fn resolve(&self, node: Node, f: &Fric, mats: &[Mat]) -> R<RawContact> {
        let r = match f {
            Fric::Row(row) => return Ok(row.clone()),
            Fric::Law(r) => r,
        };
        let by_number = r.trim().parse::<usize>().ok().filter(|&k| k >= 1 && k <= mats.len()).map(|k| k - 1);
        let m = mats.iter().position(|m| &m.name == r).or(by_number).map(|i| &mats[i]).ok_or_else(|| {
            self.err(
                node,
                format!("no contact law named or numbered '{r}'"),
                "define it as a <Material Type=\"61\"> (Coulomb) or Type=\"62\" (linear interface)",
            )
        })?;
        m.law
            .as_ref()
            .cloned()
            .ok_or_else(|| self.err(node, format!("material '{}' is not a contact law", m.name), "name a Type 60, 61 or 62 material"))
    }

    fn material(&mut self, n: Node<'d, 'i>) -> R<Mat<'d, 'i>> {
        self.attrs(n, &["Type", "Name"])?;
        let name = n
            .attribute("Name")
            .ok_or_else(|| self.err(n, "a <Material> needs a Name", "add Name=\"…\""))?
            .to_string();
        let ty = match n.attribute("Type") {
            Some("1") => Ty::Isotropic,
            Some("35") => Ty::RigidContact,
            Some("60") | Some("61") | Some("62") => Ty::Law,
            Some(t @ ("9" | "24")) => {
                return Err(self.err(
                    n,
                    format!("material Type {t} (NairnMPM's {} J2 plasticity) is not imported", if t == "9" { "small-strain, hypoelastic" } else { "hyperelastic, volume-split" }),
                    "its elastic law is not mmpm's: mmpm's kind = \"plastic\" is J2 on the compressible neo-Hookean law (τ = μ(b^e − I) + λ ln J I), so the constants would not mean the same; write the material in TOML with kind = \"plastic\", yield_stress and hardening",
                ))
            }
            Some(t) => {
                return Err(self.err(
                    n,
                    format!("material Type {t} is not imported"),
                    "mmpm imports Type 1 (isotropic elastic), 35 (rigid contact) and the contact laws 60, 61, 62; write other materials in TOML",
                ))
            }
            None => return Err(self.err(n, "a <Material> needs a Type", "add Type=\"1\" or Type=\"35\"")),
        };
        if ty == Ty::Law {
            return self.contact_law(n, name);
        }
        let mut m = Mat {
            node: n,
            name: name.clone(),
            ty,
            row: RawMaterial {
                name: Some(name),
                kind: Some(if ty == Ty::Isotropic { "linear_elastic" } else { "rigid" }.into()),
                ..Default::default()
            },
            setting: [None, None],
            pairs: Vec::new(),
            law: None,
        };
        let mut g = None;
        for c in self.kids(n)? {
            let p = c.tag_name().name();
            match (ty, p) {
                (Ty::Isotropic, "E") => m.row.e = Some(self.num(c)? * self.units.stress()),
                (Ty::Isotropic, "nu") => m.row.nu = Some(self.num(c)?),
                (Ty::Isotropic, "G") => g = Some((self.num(c)? * self.units.stress(), c)),
                (Ty::Isotropic, "rho") => m.row.rho = Some(self.num(c)? * self.units.density()),
                (Ty::Isotropic, "alpha") => {
                    self.num(c)?;
                }
                (Ty::Isotropic, "largeRotation") => {
                    if self.int(c)? != 0 {
                        return Err(self.err(
                            c,
                            "the large-rotation isotropic update is not imported",
                            "use <largeRotation>0</largeRotation>, or kind = \"elastic\" (neo-Hookean) in TOML",
                        ));
                    }
                }
                (Ty::RigidContact, "SettingFunction") | (Ty::RigidContact, "SettingFunction2") => {
                    let k = usize::from(p == "SettingFunction2");
                    let text = self.leaf(c)?;
                    let e = Expr::parse(&text)
                        .map_err(|why| self.err(c, format!("cannot read the function '{text}': {why}"), "write a constant velocity in mm/s"))?;
                    let Some(v) = e.affine().filter(|a| a.1 == 0.0).map(|a| a.0) else {
                        return Err(self.err(
                            c,
                            format!("the velocity function '{text}' varies in time; mmpm imports constant rigid velocities"),
                            "give a constant in mm/s, or a velocity table in TOML",
                        ));
                    };
                    m.setting[k] = Some(v * self.units.velocity());
                }
                (_, "Friction") => {
                    let other = c
                        .attribute("matname")
                        .or(c.attribute("mat"))
                        .ok_or_else(|| self.err(c, "a material's <Friction> names its partner", "add matname=\"…\""))?
                        .to_string();
                    let law = self.friction(c, &["mat", "matname"])?;
                    m.pairs.push((c, other, law));
                }
                _ => {
                    let known = if ty == Ty::Isotropic {
                        "E, nu, G, rho, alpha, largeRotation, Friction"
                    } else {
                        "SettingFunction, SettingFunction2, Friction"
                    };
                    return Err(self.unsupported(c, &format!("Material Type=\"{}\"", n.attribute("Type").unwrap_or("")), known));
                }
            }
        }
        if ty == Ty::Isotropic {
            // Said here, where the fix can name the XML element.
            let has = |t: &str| self.kids(n).map(|k| k.iter().any(|c| c.tag_name().name() == t)).unwrap_or(false);
            let given = ["E", "nu", "G"].iter().filter(|t| has(t)).count();
            if given < 2 {
                return Err(self.err(
                    n,
                    format!("isotropic material '{}' needs two of <E>, <nu> and <G>", m.name),
                    "add <E> and <nu> (legacy units: MPa)",
                ));
            }
            if !has("rho") {
                return Err(self.err(n, format!("isotropic material '{}' has no <rho>", m.name), "add <rho> (legacy units: g/cm³)"));
            }
        }
        if let Some((g, c)) = g {
            match (m.row.e, m.row.nu) {
                (Some(_), Some(_)) => return Err(self.err(c, "E, nu and G are all given", "give two of the three")),
                (Some(e), None) => m.row.nu = Some(e / (2.0 * g) - 1.0),
                (None, Some(nu)) => m.row.e = Some(2.0 * g * (1.0 + nu)),
                (None, None) => return Err(self.err(c, "G alone does not define the material", "give E or nu as well")),
            }
        }
        // Numeric partner references (mat="2") are 1-based definition order; resolved by the caller.
        Ok(m)
    }

    /// Type 60 (one field), 61 (Coulomb: coeff < 0 stick, 0 frictionless,
    /// positive μ, optional coeffStatic) and 62 (linear interface: Dn or Dnt,
    /// Dnc, Dt in MPa/mm, negative = perfect, the default).
    fn contact_law(&mut self, n: Node<'d, 'i>, name: String) -> R<Mat<'d, 'i>> {
        let ty = n.attribute("Type").unwrap_or("");
        let mut law = RawContact::default();
        let (mut coeff, mut coeff_static, mut d) = (None, None, [None::<f64>; 4]);
        for c in self.kids(n)? {
            self.attrs(c, &[])?;
            match (ty, c.tag_name().name()) {
                ("61", "coeff") => coeff = Some(self.num(c)?),
                ("61", "coeffStatic") => coeff_static = Some(self.num(c)?),
                ("62", "Dn") | ("62", "Dnt") => d[0] = Some(self.num(c)?),
                ("62", "Dnc") => d[1] = Some(self.num(c)?),
                ("62", "Dt") => d[2] = Some(self.num(c)?),
                _ => {
                    let known = match ty {
                        "61" => "coeff, coeffStatic",
                        "62" => "Dn (or Dnt), Dnc, Dt",
                        _ => "nothing",
                    };
                    return Err(self.unsupported(c, &format!("Material Type=\"{ty}\""), known));
                }
            }
        }
        match ty {
            "60" => law.law = Some("single".into()),
            "61" => {
                let mu = coeff.ok_or_else(|| self.err(n, "a Coulomb law needs <coeff>", "add <coeff>μ</coeff> (negative: stick, 0: frictionless)"))?;
                if mu < 0.0 {
                    law.law = Some("stick".into());
                } else if mu == 0.0 && coeff_static.is_none() {
                    law.law = Some("frictionless".into());
                } else {
                    law.law = Some("coulomb".into());
                    law.friction = Some(mu);
                    law.static_friction = coeff_static;
                }
            }
            _ => {
                let k = self.units.stiffness();
                let conv = |x: Option<f64>| x.map(|v| if v < 0.0 { -1.0 } else { v * k }).unwrap_or(-1.0);
                law.law = Some("interface".into());
                law.dn_tension = Some(conv(d[0]));
                law.dn_compression = Some(conv(d[1].or(d[0])));
                law.dt = Some(conv(d[2]));
            }
        }
        Ok(Mat {
            node: n,
            name,
            ty: Ty::Law,
            row: RawMaterial::default(),
            setting: [None, None],
            pairs: Vec::new(),
            law: Some(law),
        })
    }

    fn body_material(&self, body: Node, mats: &[Mat]) -> R<usize> {
        if let Some(name) = body.attribute("matname") {
            return mats
                .iter()
                .position(|m| m.name == name)
                .ok_or_else(|| self.err(body, format!("no <Material> named '{name}'"), "name a material defined in the file"));
        }
        match body.attribute("mat") {
            Some(k) => {
                let i = k.trim().parse::<usize>().ok().filter(|&i| i >= 1 && i <= mats.len());
                i.map(|i| i - 1).ok_or_else(|| {
                    self.err(
                        body,
                        format!("mat=\"{k}\" is not a material number 1–{}", mats.len()),
                        "give the 1-based number of a <Material>, or matname",
                    )
                })
            }
            None => Err(self.err(body, "the body has no material", "add matname=\"…\"")),
        }
    }

    fn mesh(&mut self, mesh: Node<'d, 'i>) -> R<GridInfo> {
        self.attrs(mesh, &["output"])?;
        if mesh.attribute("output").is_some() {
            self.note(
                mesh,
                "output=\"file\" writes NairnMPM's mesh file; mmpm writes no mesh file (`mmpm check` prints the grid)",
            );
        }
        let kids = self.kids(mesh)?;
        let grid = match kids.as_slice() {
            [g] if g.tag_name().name() == "Grid" => *g,
            [] => {
                return Err(self.err(
                    mesh,
                    "<Mesh> has no <Grid>",
                    "add <Grid xmin=… xmax=… ymin=… ymax=…> with <Horiz cellsize=…/> and <Vert cellsize=…/>",
                ))
            }
            [c, ..] if c.tag_name().name() != "Grid" => return Err(self.unsupported(*c, "Mesh", "Grid (a structured grid)")),
            _ => return Err(self.err(mesh, "more than one <Grid>", "keep one")),
        };
        self.attrs(grid, &["xmin", "xmax", "ymin", "ymax", "thickness", "units"])?;
        self.origin("grid", grid);
        let u = self.length_units(grid)?;
        let get = |k: &str| -> R<f64> {
            self.attr_num(grid, k)?
                .ok_or_else(|| self.err(grid, format!("<Grid> has no {k}"), format!("add {k}=\"…\" (mm)")))
        };
        let (x0, x1, y0, y1) = (get("xmin")? * u, get("xmax")? * u, get("ymin")? * u, get("ymax")? * u);
        for (lo, hi, a, b) in [(x0, x1, "xmin", "xmax"), (y0, y1, "ymin", "ymax")] {
            if !(hi > lo) {
                return Err(self.err(
                    grid,
                    format!(
                        "{b}=\"{}\" is not above {a}=\"{}\": the grid would be inverted or empty",
                        grid.attribute(b).unwrap_or(""),
                        grid.attribute(a).unwrap_or("")
                    ),
                    format!("give {a} < {b} (mmpm does not swap them)"),
                ));
            }
        }
        let mut cells = [None, None];
        for c in self.kids(grid)? {
            let k = match c.tag_name().name() {
                "Horiz" => 0,
                "Vert" => 1,
                _ => return Err(self.unsupported(c, "Grid", "Horiz, Vert")),
            };
            self.attrs(c, &["cellsize", "nx", "ny"])?;
            let len = if k == 0 { x1 - x0 } else { y1 - y0 };
            let count = self.attr_num(c, if k == 0 { "nx" } else { "ny" })?;
            cells[k] = Some(match (self.attr_num(c, "cellsize")?, count) {
                // NairnMPM rounds the far edge up to whole cells.
                (Some(h), _) if h > 0.0 => {
                    let h = h * u;
                    let n = ((len / h) - 1e-9).ceil().max(1.0);
                    (h, n)
                }
                (None, Some(n)) if n >= 1.0 && n.fract() == 0.0 => (len / n, n),
                _ => return Err(self.err(c, "needs cellsize > 0 (or a whole number of cells nx/ny ≥ 1)", "add cellsize=\"…\" (mm)")),
            });
        }
        let [Some((hx, nx)), Some((hy, ny))] = cells else {
            return Err(self.err(grid, "<Grid> needs <Horiz> and <Vert>", "add <Horiz cellsize=…/> and <Vert cellsize=…/>"));
        };
        // NairnMPM's default thickness is 1 length unit.
        let thickness = self.attr_num(grid, "thickness")?.unwrap_or(1.0) * u;
        Ok(GridInfo {
            raw: RawGrid {
                origin: Some([x0, y0]),
                size: Some([nx * hx, ny * hy]),
                cell: Some(if hx == hy { ScalarOrPair::Scalar(hx) } else { ScalarOrPair::Pair([hx, hy]) }),
                thickness: Some(thickness),
                ..Default::default()
            },
            min: [x0, y0],
            max: [x0 + nx * hx, y0 + ny * hy],
            cell: hx.min(hy),
            thickness,
        })
    }

    /// A coordinate: a number, or `min`, `max`, `min+f`, `max-f` (f in cells), NairnMPM's grid-relative forms.
    fn coord(&self, n: Node, key: &str, axis: usize, grid: &GridInfo, u: f64) -> R<f64> {
        let v = n
            .attribute(key)
            .ok_or_else(|| self.err(n, format!("no {key}"), format!("add {key}=\"…\"")))?
            .trim();
        let rel = |base: f64, rest: &str| -> R<f64> {
            if rest.is_empty() {
                return Ok(base);
            }
            let f = self.parse_num(n, key, rest)?;
            Ok(base + f * grid.cell)
        };
        if let Some(rest) = v.strip_prefix("min") {
            rel(grid.min[axis], rest)
        } else if let Some(rest) = v.strip_prefix("max") {
            rel(grid.max[axis], rest)
        } else {
            Ok(self.parse_num(n, key, v)? * u)
        }
    }

    fn shape(&mut self, s: Node, grid: &GridInfo) -> R<RawShape> {
        let u = self.length_units(s)?;
        let name = s.tag_name().name();
        // Each bound as (value, the attribute it came from).
        let bounds = |this: &Self| -> R<[(f64, &'static str); 4]> {
            let pick = |a: &'static str, b: &'static str, axis| -> R<(f64, &'static str)> {
                match (s.attribute(a), s.attribute(b)) {
                    (Some(_), _) => Ok((this.coord(s, a, axis, grid, u)?, a)),
                    (None, Some(_)) => Ok((this.coord(s, b, axis, grid, u)?, b)),
                    (None, None) => Err(this.err(s, format!("no {a} (or {b})"), format!("add {a}=\"…\""))),
                }
            };
            Ok([pick("xmin", "x1", 0)?, pick("xmax", "x2", 0)?, pick("ymin", "y1", 1)?, pick("ymax", "y2", 1)?])
        };
        match name {
            "Rect" | "Oval" => {
                self.attrs(s, &["xmin", "xmax", "ymin", "ymax", "x1", "x2", "y1", "y2", "units"])?;
                if let Some(c) = self.kids(s)?.first() {
                    return Err(self.err(*c, "nested shapes (cut-outs) are not imported", "remove the nested shape or use a <Polygon>"));
                }
                let [a, b, c, d] = bounds(self)?;
                for (lo, hi) in [(a, b), (c, d)] {
                    if hi.0 < lo.0 {
                        return Err(self.err(
                            s,
                            format!(
                                "{}=\"{}\" is below {}=\"{}\": the {name} is inverted",
                                hi.1,
                                s.attribute(hi.1).unwrap_or(""),
                                lo.1,
                                s.attribute(lo.1).unwrap_or("")
                            ),
                            format!("give {} ≤ {} (mmpm does not swap them)", lo.1, hi.1),
                        ));
                    }
                }
                let (xmin, xmax, ymin, ymax) = (a.0, b.0, c.0, d.0);
                Ok(if name == "Rect" {
                    RawShape::Rect {
                        min: [xmin, ymin],
                        max: [xmax, ymax],
                        angle: None,
                    }
                } else {
                    RawShape::Ellipse {
                        center: [0.5 * (xmin + xmax), 0.5 * (ymin + ymax)],
                        radii: [0.5 * (xmax - xmin), 0.5 * (ymax - ymin)],
                        angle: None,
                    }
                })
            }
            "Polygon" => {
                self.attrs(s, &["units"])?;
                let mut pts = Vec::new();
                for p in self.kids(s)? {
                    if p.tag_name().name() != "pt" {
                        return Err(self.unsupported(p, "Polygon", "pt"));
                    }
                    self.attrs(p, &["x", "y", "units"])?;
                    let pu = if p.attribute("units").is_some() { self.length_units(p)? } else { u };
                    pts.push([self.coord(p, "x", 0, grid, pu)?, self.coord(p, "y", 1, grid, pu)?]);
                }
                Ok(RawShape::Polygon(pts))
            }
            _ => Err(self.unsupported(s, "Body", "Rect, Oval, Polygon")),
        }
    }

    /// `<BCLine>`s with zero velocity along whole grid edges → the edge's condition.
    fn grid_bcs(&mut self, b: Node, grid: &GridInfo) -> R<RawBc> {
        self.attrs(b, &[])?;
        let mut dirs = [[false; 2]; 4];
        let mut at: [Option<Node>; 4] = [None; 4];
        for line in self.kids(b)? {
            if line.tag_name().name() != "BCLine" {
                return Err(self.unsupported(line, "GridBCs", "BCLine along a grid edge"));
            }
            self.attrs(line, &["x1", "y1", "x2", "y2", "tolerance", "units"])?;
            let u = self.length_units(line)?;
            let p = [
                self.coord(line, "x1", 0, grid, u)?,
                self.coord(line, "y1", 1, grid, u)?,
                self.coord(line, "x2", 0, grid, u)?,
                self.coord(line, "y2", 1, grid, u)?,
            ];
            let tol = 1e-6 * grid.cell.max(1e-300) + 0.1 * grid.cell;
            let near = |a: f64, b: f64| (a - b).abs() <= tol;
            let spans = |a: f64, b: f64, lo: f64, hi: f64| a.min(b) <= lo + tol && a.max(b) >= hi - tol;
            let side = if near(p[0], grid.min[0]) && near(p[2], grid.min[0]) && spans(p[1], p[3], grid.min[1], grid.max[1]) {
                0
            } else if near(p[0], grid.max[0]) && near(p[2], grid.max[0]) && spans(p[1], p[3], grid.min[1], grid.max[1]) {
                1
            } else if near(p[1], grid.min[1]) && near(p[3], grid.min[1]) && spans(p[0], p[2], grid.min[0], grid.max[0]) {
                2
            } else if near(p[1], grid.max[1]) && near(p[3], grid.max[1]) && spans(p[0], p[2], grid.min[0], grid.max[0]) {
                3
            } else {
                return Err(self.err(
                    line,
                    "the line does not cover a whole edge of the grid",
                    "mmpm sets conditions per grid edge: draw the line from corner to corner of one edge",
                ));
            };
            for d in self.kids(line)? {
                if d.tag_name().name() != "DisBC" {
                    return Err(self.unsupported(d, "BCLine", "DisBC"));
                }
                self.attrs(d, &["dir", "disp", "vel", "style", "time", "ftime"])?;
                let val = self.attr_num(d, "vel")?.or(self.attr_num(d, "disp")?).unwrap_or(0.0);
                let style = self.attr_num(d, "style")?.unwrap_or(1.0);
                let t = self.attr_num(d, "time")?.or(self.attr_num(d, "ftime")?).unwrap_or(0.0);
                if val != 0.0 || style != 1.0 || t != 0.0 {
                    return Err(self.err(
                        d,
                        "only a constant zero velocity from t = 0 is imported",
                        "use style=\"1\" with value 0, or a rigid body for a moving wall",
                    ));
                }
                match self.attr_num(d, "dir")? {
                    Some(1.0) => dirs[side][0] = true,
                    Some(2.0) => dirs[side][1] = true,
                    _ => return Err(self.err(d, "dir must be 1 (x) or 2 (y)", "use dir=\"1\" or dir=\"2\"")),
                }
            }
            at[side] = Some(line);
        }
        let mut bc = RawBc::default();
        let names = ["left", "right", "bottom", "top"];
        for side in 0..4 {
            let Some(line) = at[side] else { continue };
            let normal = if side < 2 { 0 } else { 1 };
            let v = match (dirs[side][normal], dirs[side][1 - normal]) {
                (true, true) => "fixed",
                (true, false) => "slip",
                (false, true) => {
                    return Err(self.err(
                        line,
                        "a tangential-only condition on an edge is not modelled",
                        "fix the normal direction too (fixed) or only it (slip)",
                    ))
                }
                (false, false) => continue,
            };
            self.origin(format!("grid.bc.{}", names[side]), line);
            let slot = match side {
                0 => &mut bc.left,
                1 => &mut bc.right,
                2 => &mut bc.bottom,
                _ => &mut bc.top,
            };
            *slot = Some(v.into());
        }
        Ok(bc)
    }

    /// Constant body forces and grid body-force functions of `t` (ms): mmpm
    /// models gravity as g or g·cosramp(t/T) with one T for both components.
    fn gravity(&mut self, g: Node, run: &mut RawRun) -> R<()> {
        self.attrs(g, &[])?;
        let mut total = [0.0f64; 2];
        let mut ramp: Option<(f64, Node)> = None;
        for c in self.kids(g)? {
            let (axis, grid_fn) = match c.tag_name().name() {
                "BodyXForce" => (0, false),
                "BodyYForce" => (1, false),
                "GridBodyXForce" => (0, true),
                "GridBodyYForce" => (1, true),
                _ => return Err(self.unsupported(c, "Gravity", "BodyXForce, BodyYForce, GridBodyXForce, GridBodyYForce")),
            };
            self.attrs(c, &[])?;
            self.origin("run.gravity", c);
            let text = self.leaf(c)?;
            if !grid_fn {
                total[axis] += self.parse_num(c, "body force", &text)? * self.units.acceleration();
                continue;
            }
            let e = Expr::parse(&text).map_err(|why| {
                self.err(
                    c,
                    format!("cannot read the function '{text}': {why}"),
                    "write a constant or cosramp(value, t/T) in mm/s² and ms",
                )
            })?;
            let (value, t_ramp) = match e.gravity_form() {
                Some(v) => v,
                None => {
                    return Err(self.err(
                        c,
                        format!("the function '{text}' is not a constant or value·cosramp(t/T)"),
                        "mmpm models gravity as constant or smoothly ramped with cosramp(value, t/T); write it in that form",
                    ))
                }
            };
            total[axis] += value * self.units.acceleration();
            if let Some(t_fn) = t_ramp {
                let t = t_fn * self.units.function_time();
                match ramp {
                    Some((r, _)) if (r - t).abs() > 1e-12 * r => {
                        return Err(self.err(c, "the two components ramp over different times", "use one ramp time T for both"))
                    }
                    _ => ramp = Some((t, c)),
                }
            }
        }
        if let Some((t, c)) = ramp {
            // A constant part beside a ramped one would be ramped too.
            let constant_parts = self
                .kids(g)?
                .iter()
                .filter(|k| k.tag_name().name().starts_with("Body"))
                .any(|k| self.leaf(*k).ok().and_then(|s| s.parse::<f64>().ok()).is_some_and(|v| v != 0.0));
            if constant_parts {
                return Err(self.err(
                    c,
                    "a ramped grid body force beside a constant body force",
                    "give the whole gravity as cosramp functions, or constants only",
                ));
            }
            run.gravity_ramp = Some(t);
            self.origin("run.gravity_ramp", c);
        }
        run.gravity = Some(total);
        Ok(())
    }
}

struct Head<'a, 'i> {
    ppc: i64,
    cfl: Option<f64>,
    time_step: Option<(f64, Node<'a, 'i>)>,
    multimaterial: Option<(RawMultimaterial, Option<(Node<'a, 'i>, Fric)>)>,
    mm_node: Option<Node<'a, 'i>>,
}

struct GridInfo {
    raw: RawGrid,
    min: [f64; 2],
    max: [f64; 2],
    cell: f64,
    thickness: f64,
}

/// NairnMPM function expressions in `t`: numbers, pi, + − * / ^, parentheses
/// and functions. Only what decides a gravity or velocity form is evaluated.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    Num(f64),
    T,
    Neg(Box<Expr>),
    Bin(char, Box<Expr>, Box<Expr>),
    Call(String, Vec<Expr>),
}

impl Expr {
    pub fn parse(s: &str) -> Result<Expr, String> {
        let chars: Vec<char> = s.chars().filter(|c| !c.is_whitespace()).collect();
        let mut p = Parser { c: &chars, i: 0 };
        let e = p.sum()?;
        if p.i != chars.len() {
            return Err(format!("unexpected '{}'", chars[p.i..].iter().collect::<String>()));
        }
        Ok(e)
    }

    /// (a, b) when the expression is a + b·t, else `None`.
    pub fn affine(&self) -> Option<(f64, f64)> {
        Some(match self {
            Expr::Num(v) => (*v, 0.0),
            Expr::T => (0.0, 1.0),
            Expr::Neg(e) => {
                let (a, b) = e.affine()?;
                (-a, -b)
            }
            Expr::Bin(op, l, r) => {
                let ((a, b), (c, d)) = (l.affine()?, r.affine()?);
                match op {
                    '+' => (a + c, b + d),
                    '-' => (a - c, b - d),
                    '*' if b == 0.0 => (a * c, a * d),
                    '*' if d == 0.0 => (a * c, b * c),
                    '/' if d == 0.0 && c != 0.0 => (a / c, b / c),
                    '^' if b == 0.0 && d == 0.0 => (a.powf(c), 0.0),
                    _ => return None,
                }
            }
            Expr::Call(..) => return None,
        })
    }

    /// `value` (constant) or value·cosramp(t/T): (value, Some(T in ms)).
    pub fn gravity_form(&self) -> Option<(f64, Option<f64>)> {
        if let Some((a, 0.0)) = self.affine() {
            return Some((a, None));
        }
        match self {
            Expr::Call(f, args) if f == "cosramp" && args.len() == 2 => {
                let (v, 0.0) = args[0].affine()? else { return None };
                let (0.0, k) = args[1].affine()? else { return None };
                (k > 0.0).then_some((v, Some(1.0 / k)))
            }
            Expr::Bin('*', l, r) => {
                let (c, inner) = match (l.affine(), r.affine()) {
                    (Some((c, 0.0)), _) => (c, r),
                    (_, Some((c, 0.0))) => (c, l),
                    _ => return None,
                };
                let (v, t) = inner.gravity_form()?;
                Some((c * v, t))
            }
            Expr::Neg(e) => e.gravity_form().map(|(v, t)| (-v, t)),
            _ => None,
        }
    }
}

struct Parser<'c> {
    c: &'c [char],
    i: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<char> {
        self.c.get(self.i).copied()
    }
    fn sum(&mut self) -> Result<Expr, String> {
        let mut e = self.product()?;
        while let Some(op @ ('+' | '-')) = self.peek() {
            self.i += 1;
            e = Expr::Bin(op, Box::new(e), Box::new(self.product()?));
        }
        Ok(e)
    }
    fn product(&mut self) -> Result<Expr, String> {
        let mut e = self.unary()?;
        while let Some(op @ ('*' | '/')) = self.peek() {
            self.i += 1;
            e = Expr::Bin(op, Box::new(e), Box::new(self.unary()?));
        }
        Ok(e)
    }
    // NairnMPM binds ^ tighter than a leading sign: -x^2 = -(x^2).
    fn unary(&mut self) -> Result<Expr, String> {
        match self.peek() {
            Some('-') => {
                self.i += 1;
                Ok(Expr::Neg(Box::new(self.unary()?)))
            }
            Some('+') => {
                self.i += 1;
                self.unary()
            }
            _ => self.power(),
        }
    }
    fn power(&mut self) -> Result<Expr, String> {
        let mut e = self.atom()?;
        while self.peek() == Some('^') {
            self.i += 1;
            e = Expr::Bin('^', Box::new(e), Box::new(self.atom()?));
        }
        Ok(e)
    }
    fn atom(&mut self) -> Result<Expr, String> {
        match self.peek() {
            Some('(') => {
                self.i += 1;
                let e = self.sum()?;
                if self.peek() != Some(')') {
                    return Err("missing ')'".into());
                }
                self.i += 1;
                Ok(e)
            }
            Some(c) if c.is_ascii_digit() || c == '.' => {
                let start = self.i;
                while let Some(c) = self.peek() {
                    let exp_sign = (c == '-' || c == '+') && matches!(self.c.get(self.i.wrapping_sub(1)), Some('e' | 'E'));
                    if c.is_ascii_digit() || c == '.' || c == 'e' || c == 'E' || exp_sign {
                        self.i += 1;
                    } else {
                        break;
                    }
                }
                let s: String = self.c[start..self.i].iter().collect();
                s.parse::<f64>().map(Expr::Num).map_err(|_| format!("'{s}' is not a number"))
            }
            Some(c) if c.is_ascii_alphabetic() => {
                let start = self.i;
                while self.peek().is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
                    self.i += 1;
                }
                let name: String = self.c[start..self.i].iter().collect();
                if self.peek() == Some('(') {
                    self.i += 1;
                    let mut args = vec![self.sum()?];
                    while self.peek() == Some(',') {
                        self.i += 1;
                        args.push(self.sum()?);
                    }
                    if self.peek() != Some(')') {
                        return Err(format!("missing ')' after the arguments of {name}"));
                    }
                    self.i += 1;
                    return Ok(Expr::Call(name, args));
                }
                match name.as_str() {
                    "t" => Ok(Expr::T),
                    "pi" | "Pi" | "PI" => Ok(Expr::Num(std::f64::consts::PI)),
                    _ => Err(format!("variable '{name}' is not imported (only t, in ms)")),
                }
            }
            Some(c) => Err(format!("unexpected '{c}'")),
            None => Err("unexpected end".into()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Expr;

    #[test]
    fn gravity_forms() {
        let f = |s: &str| Expr::parse(s).unwrap().gravity_form();
        assert_eq!(f("cosramp(4905.0,t/10)"), Some((4905.0, Some(10.0))));
        assert_eq!(f("-8495.7"), Some((-8495.7, None)));
        assert_eq!(f("2*cosramp(-3, t*0.5)"), Some((-6.0, Some(2.0))));
        assert_eq!(f("-cosramp(3,t/4)"), Some((-3.0, Some(4.0))));
        assert_eq!(f("ramp(3,t/4)"), None);
        assert_eq!(f("cosramp(3,t/4)+1"), None);
        assert_eq!(f("sin(t)"), None);
        assert_eq!(Expr::parse("-2^2").unwrap().affine(), Some((-4.0, 0.0)));
        assert_eq!(Expr::parse("1e-3*t+2").unwrap().affine(), Some((2.0, 1e-3)));
        assert!(Expr::parse("cosramp(1,x)").is_err());
        assert!(Expr::parse("(1").is_err());
    }
}

//! `history.csv`: one row per material per output time, from the particles;
//! and on request (`[output] body_history`) `body_history.csv`, one row per
//! velocity field (each body with `fields = "body"`).

use crate::model::{Model, Particle, PlasticState, KIND_PLASTIC};
use crate::physics::materials::{plastic_strain_energy_density, plastic_work_density, strain_energy_density};
use std::fmt::Write;

/// Per-material measures at one output time (f64 sums over particles).
#[derive(Debug, Clone, PartialEq)]
pub struct HistoryRow {
    pub step: u64,
    pub time: f64,
    pub material: usize,
    pub mass: f64,
    /// Centre of mass (centre of volume for rigid materials).
    pub x: [f64; 2],
    pub v: [f64; 2],
    /// Angular velocity about the centre of mass.
    pub omega: f64,
    pub kinetic_energy: f64,
    /// Elastic strain energy (for a plastic material, of its elastic part).
    pub strain_energy: f64,
    /// Work dissipated by plastic flow since the start, J: the plastic term of
    /// the energy balance (0 for other materials).
    pub plastic_work: f64,
    /// Gravitational potential energy −Σ m g·x at the current (ramped) gravity.
    pub gravity_energy: f64,
    pub p: [f64; 2],
    /// Reaction force on a rigid material, averaged since the last output.
    pub f: [f64; 2],
    pub contact: ContactColumns,
}

/// Contact diagnostics at an output time (the same for every material's row).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactColumns {
    /// Nodes in contact, without a usable normal, and screened for low mass:
    /// per step, averaged since the last output.
    pub contact_nodes: f64,
    pub no_normal_nodes: f64,
    pub low_mass_nodes: f64,
    /// Kinetic energy removed by friction (the tangential part of the
    /// corrections) since the start, J: the friction term of the energy balance.
    pub friction_work: f64,
    /// Largest interpenetration since the last output, m (with `dcheck` only).
    pub penetration: f64,
    /// Elastic energy stored in imperfect interfaces, J (mean since the last
    /// output): the interface term of the energy balance.
    pub interface_energy: f64,
    /// Nodes per step whose interface was too stiff for the time step and was
    /// taken as perfect (the stability fallback).
    pub interface_fallback_nodes: f64,
    /// Nodes per step that held more fields than their slots (sparse
    /// layout): the fields past the last slot were left out there.
    pub slot_overflow_nodes: f64,
}

pub const HEADER: &str = "step,time,material,mass,x,y,vx,vy,omega,kinetic_energy,strain_energy,gravity_energy,px,py,fx,fy,contact_nodes,no_normal_nodes,low_mass_nodes,friction_work,penetration,interface_energy,interface_fallback_nodes,plastic_work,slot_overflow_nodes";

/// The sums over a set of particles that history.csv and body_history.csv
/// share: weight (mass, or volume for rigid particles, which have no mass),
/// mass, weighted position and velocity, kinetic energy; then, about the
/// centre they give, angular momentum and moment of inertia.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    w: f64,
    mass: f64,
    wx: [f64; 2],
    wv: [f64; 2],
    kinetic_energy: f64,
    l: f64,
    i: f64,
}

impl Moments {
    fn add(&mut self, wp: f64, p: &Particle) {
        let (m, x) = (p.mass as f64, p.position());
        self.w += wp;
        self.mass += m;
        for (k, (wx, wv)) in self.wx.iter_mut().zip(&mut self.wv).enumerate() {
            *wx += wp * x[k] as f64;
            *wv += wp * p.v[k] as f64;
        }
        self.kinetic_energy += 0.5 * m * (p.v[0] as f64).powi(2) + 0.5 * m * (p.v[1] as f64).powi(2);
    }
    fn centre(&self) -> [f64; 2] {
        [self.wx[0] / self.w, self.wx[1] / self.w]
    }
    fn velocity(&self) -> [f64; 2] {
        [self.wv[0] / self.w, self.wv[1] / self.w]
    }
    /// The second pass, once every particle is added.
    fn add_spin(&mut self, wp: f64, p: &Particle) {
        let (x, v, px) = (self.centre(), self.velocity(), p.position());
        let r = [px[0] as f64 - x[0], px[1] as f64 - x[1]];
        let dv = [p.v[0] as f64 - v[0], p.v[1] as f64 - v[1]];
        self.l += wp * (r[0] * dv[1] - r[1] * dv[0]);
        self.i += wp * (r[0] * r[0] + r[1] * r[1]);
    }
    fn omega(&self) -> f64 {
        if self.i > 0.0 {
            self.l / self.i
        } else {
            0.0
        }
    }
    fn momentum(&self) -> [f64; 2] {
        let v = self.velocity();
        [self.mass * v[0], self.mass * v[1]]
    }
}

/// Measure every material. `reaction` is the force on each field group; `plastic`
/// the plastic states (one per particle, or none without plastic materials).
pub fn measure(
    model: &Model,
    particles: &[Particle],
    plastic: &[PlasticState],
    step: u64,
    time: f64,
    reaction: &[[f64; 2]],
    contact: ContactColumns,
) -> Vec<HistoryRow> {
    let g = model.gravity_at(time);
    (0..model.materials.len())
        .map(|mi| {
            let mat = &model.materials[mi];
            let ps = particles.iter().enumerate().filter(|(_, p)| p.material as usize == mi);
            let rigid = model.scene.materials[mi].is_rigid();
            // Rigid particles have no mass: weight them by volume for position and velocity.
            let weight = |p: &Particle| if rigid { p.vol0 as f64 } else { p.mass as f64 };
            let (mut mo, mut se, mut ge, mut wp_sum) = (Moments::default(), 0.0, 0.0, 0.0);
            for (pi, p) in ps.clone() {
                let px = p.position();
                let m = p.mass as f64;
                mo.add(weight(p), p);
                match plastic.get(pi) {
                    Some(s) if mat.kind == KIND_PLASTIC => {
                        se += plastic_strain_energy_density(mat, *s, p.disp_grad) * p.vol0 as f64;
                        wp_sum += plastic_work_density(mat, s[3]) * p.vol0 as f64;
                    }
                    _ => se += strain_energy_density(mat, p.disp_grad) * p.vol0 as f64,
                }
                ge -= m * (g[0] * px[0] as f64 + g[1] * px[1] as f64);
            }
            for (_, p) in ps {
                mo.add_spin(weight(p), p);
            }
            // The reaction is by group; a rigid material's bodies are one group.
            let group = model
                .particles
                .iter()
                .find(|p| p.material as usize == mi)
                .map_or(0, |p| model.particle_group(p));
            let f = if rigid { reaction.get(group).copied().unwrap_or([0.0; 2]) } else { [0.0; 2] };
            HistoryRow {
                step,
                time,
                material: mi,
                mass: mo.mass,
                x: mo.centre(),
                v: mo.velocity(),
                omega: mo.omega(),
                kinetic_energy: mo.kinetic_energy,
                strain_energy: se,
                plastic_work: wp_sum,
                gravity_energy: ge,
                p: mo.momentum(),
                f,
                contact,
            }
        })
        .collect()
}

/// A CSV field as RFC 4180 writes it: quoted, with quotes doubled, when it
/// holds a comma, a quote or a line break; as it is otherwise.
pub fn csv_field(s: &str) -> std::borrow::Cow<'_, str> {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"")).into()
    } else {
        s.into()
    }
}

pub fn to_csv(model: &Model, rows: &[HistoryRow]) -> String {
    format!("{HEADER}\n{}", rows_csv(model, rows))
}

/// body_history.csv's columns: the field's name and material, and its
/// particles' measures as in history.csv.
pub const BODY_HEADER: &str = "step,time,field,material,mass,x,y,vx,vy,omega,kinetic_energy,px,py";

/// One velocity field's measures at one output time.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyRow {
    pub step: u64,
    pub time: f64,
    pub field: usize,
    /// The material of the field's first particle.
    pub material: usize,
    pub mass: f64,
    /// Centre of mass (of volume, for a rigid field).
    pub x: [f64; 2],
    pub v: [f64; 2],
    pub omega: f64,
    pub kinetic_energy: f64,
    pub p: [f64; 2],
}

/// Measure every velocity field in two passes over the particles (sums,
/// then the angular momentum about each centre): O(particles + fields),
/// whatever the number of bodies.
pub fn measure_bodies(model: &Model, particles: &[Particle], step: u64, time: f64) -> Vec<BodyRow> {
    let nf = model.fields.len();
    let mut mo = vec![Moments::default(); nf];
    let mut material = vec![usize::MAX; nf];
    // Rigid particles have no mass: weighted by volume, as in history.csv.
    let weight = |p: &Particle| if model.fields[p.field as usize].rigid { p.vol0 as f64 } else { p.mass as f64 };
    for p in particles {
        let f = p.field as usize;
        if material[f] == usize::MAX {
            material[f] = p.material as usize;
        }
        mo[f].add(weight(p), p);
    }
    for p in particles {
        mo[p.field as usize].add_spin(weight(p), p);
    }
    (0..nf)
        .filter(|&f| mo[f].w > 0.0)
        .map(|f| BodyRow {
            step,
            time,
            field: f,
            material: material[f],
            mass: mo[f].mass,
            x: mo[f].centre(),
            v: mo[f].velocity(),
            omega: mo[f].omega(),
            kinetic_energy: mo[f].kinetic_energy,
            p: mo[f].momentum(),
        })
        .collect()
}

/// body_history.csv's rows without the header.
pub fn body_rows_csv(model: &Model, rows: &[BodyRow]) -> String {
    let mut s = String::with_capacity(rows.len() * 160);
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:.9e},{},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
            r.step,
            r.time,
            csv_field(&model.fields[r.field].name),
            csv_field(&model.scene.materials[r.material].name),
            r.mass,
            r.x[0],
            r.x[1],
            r.v[0],
            r.v[1],
            r.omega,
            r.kinetic_energy,
            r.p[0],
            r.p[1]
        );
    }
    s
}

/// The rows of history.csv without the header, one line each (what a run
/// appends at each output time).
pub fn rows_csv(model: &Model, rows: &[HistoryRow]) -> String {
    let mut s = String::with_capacity(rows.len() * 200);
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.3},{:.3},{:.3},{:.9e},{:.6e},{:.9e},{:.3},{:.9e},{:.3}",
            r.step,
            r.time,
            csv_field(&model.scene.materials[r.material].name),
            r.mass,
            r.x[0],
            r.x[1],
            r.v[0],
            r.v[1],
            r.omega,
            r.kinetic_energy,
            r.strain_energy,
            r.gravity_energy,
            r.p[0],
            r.p[1],
            r.f[0],
            r.f[1],
            r.contact.contact_nodes,
            r.contact.no_normal_nodes,
            r.contact.low_mass_nodes,
            r.contact.friction_work,
            r.contact.penetration,
            r.contact.interface_energy,
            r.contact.interface_fallback_nodes,
            r.plastic_work,
            r.contact.slot_overflow_nodes
        );
    }
    s
}

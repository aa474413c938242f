//! The ordered stages of one time step for each update method (docs/physics.md §1).
//! Both paths run exactly this list; each stage has one CPU function and one WGSL
//! kernel of the same name.

use crate::model::StepConfig;
use crate::scene::Method;

/// Which of the three contact corrections a `ContactCorrect` stage is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactPass {
    /// After extrapolation: momenta only.
    PostExtrapolation = 1,
    /// After the momentum update: momenta and forces, gap predicted over the step.
    PostUpdate = 2,
    /// After re-extrapolation (USL+, USAVG+): momenta only.
    Reextrapolation = 3,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stage {
    /// Zero every node quantity.
    ResetGrid,
    /// Sparse node layout: tag each node's slots with the fields whose
    /// particles reach it (model::NodeSlots), so every later stage finds a
    /// field's slot; a node with more fields than slots is marked and counted.
    ClaimSlots,
    /// Scatter mass, momentum (and volume, volume gradient, contact vector when in
    /// contact mode; and internal force when `forces`).
    P2g { forces: bool },
    /// List each particle under its nearest node, for the regression normals
    /// and rigid particle gaps (physics::regression) of the contact passes
    /// until the next P2G.
    BinParticles,
    /// Contact detection, normals and momentum correction at multi-field nodes.
    ContactCorrect(ContactPass),
    /// Sum each cell's plastic particles' volumes and dilatation rates tr L
    /// (the mean dilatation the next `UpdateStress` gives them).
    CellDilatation,
    /// Strain and stress from the grid velocity gradient over `fraction`·Δt.
    UpdateStress { fraction: f32 },
    /// Sum each cell's plastic particles' volumes and in-plane mean stresses
    /// (the mean stress the next internal-force scatter spreads for them).
    CellStress,
    /// Scatter internal forces from the current stress.
    GridForces,
    /// p ← p + (f + m g) Δt.
    UpdateMomenta,
    /// Velocity boundary conditions on the updated momenta, forces made consistent.
    GridBc,
    /// Particle velocities (FLIP/PIC blend) and positions from the grid.
    G2p,
    /// USL+, USAVG+: keep each particle's displacement before G2P moves it.
    KeepPositions,
    /// USL+, USAVG+: swap each particle's displacement with the kept one. After
    /// G2P it puts the particles back where the step began, so that the
    /// re-extrapolation and the second strain update use the step's shape
    /// functions (as NairnMPM's UpdateStrainsLast does); at the end of the
    /// step it puts the moved positions back.
    SwapPositions,
    /// `UpdateStress` over the whole step and then `G2p`, from one gather of
    /// the same nodes (USL−: the stress update reads the grid at the positions
    /// G2P starts from), so one particle pass instead of two.
    StressG2p,
}

impl Stage {
    /// One stage of each kind (the parameters are arbitrary), for what is per
    /// kind: the kernels (gpu::kernels::ShaderFile::entry_points).
    pub const EACH: [Stage; 15] = [
        Stage::ResetGrid,
        Stage::ClaimSlots,
        Stage::P2g { forces: false },
        Stage::BinParticles,
        Stage::ContactCorrect(ContactPass::PostExtrapolation),
        Stage::CellDilatation,
        Stage::UpdateStress { fraction: 1.0 },
        Stage::CellStress,
        Stage::GridForces,
        Stage::UpdateMomenta,
        Stage::GridBc,
        Stage::G2p,
        Stage::StressG2p,
        Stage::KeepPositions,
        Stage::SwapPositions,
    ];

    /// The stage's CPU function and its WGSL kernel's entry point: the only
    /// place a kernel's name is written.
    pub fn name(&self) -> &'static str {
        match self {
            Stage::ResetGrid => "reset_grid",
            Stage::ClaimSlots => "claim_slots",
            Stage::P2g { .. } => "p2g",
            Stage::BinParticles => "bin_particles",
            Stage::ContactCorrect(_) => "contact_correct",
            Stage::CellDilatation => "cell_dilatation",
            Stage::UpdateStress { .. } => "update_stress",
            Stage::CellStress => "cell_stress",
            Stage::GridForces => "grid_forces",
            Stage::UpdateMomenta => "update_momenta",
            Stage::GridBc => "grid_bc",
            Stage::G2p => "g2p",
            Stage::StressG2p => "stress_g2p",
            Stage::KeepPositions => "keep_positions",
            Stage::SwapPositions => "swap_positions",
        }
    }
}

/// The stages of one step, in order. With a plastic material, each stress
/// update is preceded by `CellDilatation` and each internal-force scatter by
/// `CellStress` (mean dilatation, physics::materials::mean_dilatation).
pub fn stages(config: &StepConfig) -> Vec<Stage> {
    use Stage::*;
    let contact = config.contact.is_some();
    let plastic = config.plastic;
    let mut s = vec![ResetGrid];
    if config.sparse {
        s.push(ClaimSlots);
    }
    if plastic && config.forces_in_p2g() {
        s.push(CellStress);
    }
    s.push(P2g {
        forces: config.forces_in_p2g(),
    });
    if config.bins() {
        s.push(BinParticles);
    }
    if contact {
        s.push(ContactCorrect(ContactPass::PostExtrapolation));
    }
    let update = |s: &mut Vec<Stage>, fraction: f32| {
        if plastic {
            s.push(CellDilatation);
        }
        s.push(UpdateStress { fraction });
    };
    match config.method {
        Method::Usf | Method::UsavgPlus => {
            update(&mut s, if config.method == Method::Usf { 1.0 } else { 0.5 });
            if plastic {
                s.push(CellStress);
            }
            s.push(GridForces);
        }
        Method::UslMinus | Method::UslPlus => {}
    }
    s.push(UpdateMomenta);
    if contact {
        s.push(ContactCorrect(ContactPass::PostUpdate));
    }
    s.push(GridBc);
    match config.method {
        // USL−: the stress from the updated grid velocities at the particles'
        // positions before they move, in the same pass as G2P.
        Method::UslMinus => s.push(StressG2p),
        Method::Usf => s.push(G2p),
        Method::UslPlus | Method::UsavgPlus => {
            s.extend([KeepPositions, G2p, SwapPositions, ResetGrid]);
            if config.sparse {
                s.push(ClaimSlots);
            }
            s.push(P2g { forces: false });
            if config.bins() {
                s.push(BinParticles);
            }
            if contact {
                s.push(ContactCorrect(ContactPass::Reextrapolation));
            }
            update(&mut s, if config.method == Method::UslPlus { 1.0 } else { 0.5 });
            s.push(SwapPositions);
        }
    }
    s
}

//! P2G scatters only the contact quantities a scene reads (model::ContactScatter):
//! which ones each kind of scene needs, and that leaving the others out changes
//! nothing in a run (bit for bit on the CPU path).

mod common;

use mmpm::cpu::CpuSolver;
use mmpm::model::ContactScatter;
use mmpm::{Model, Solver};

fn scatter(name: &str, edits: &[(&str, &str)]) -> ContactScatter {
    common::variant(name, edits).config.scatter
}

#[test]
fn each_scene_scatters_what_it_reads() {
    let none = ContactScatter::default();
    // A fixed normal, no gap check: nothing beyond mass and momentum.
    assert_eq!(scatter("slide_flat.toml", &[]), none);
    // Computed normals: gradients; avggrad also volumes; the position check the vector.
    assert_eq!(scatter("disks_contact.toml", &[]), ContactScatter::ALL);
    let maxgrad = scatter("disks_contact.toml", &[("normals = \"avggrad\"", "normals = \"maxgrad\"")]);
    assert_eq!(
        maxgrad,
        ContactScatter {
            volume: false,
            gradient: true,
            vector: true
        }
    );
    let maxgrad_vmin = scatter("disks_contact.toml", &[("normals = \"avggrad\"", "normals = \"maxgrad\"\nvmin = 0.1")]);
    assert!(maxgrad_vmin.volume);
    // An interface reads volumes (its area) and the vector (its opening).
    let i = scatter("interface_tension.toml", &[]);
    assert!(i.volume && i.vector);
}

fn run(model: &Model, steps: usize) -> Vec<mmpm::model::Particle> {
    let mut s = CpuSolver::new(model);
    for _ in 0..steps {
        s.step().unwrap();
    }
    s.particles().unwrap()
}

#[test]
fn leaving_unread_quantities_out_changes_nothing() {
    for (name, edits) in [
        ("slide_flat.toml", vec![]),
        ("disks_contact.toml", vec![("normals = \"avggrad\"", "normals = \"maxgrad\"")]),
        ("punch.toml", vec![]),
    ] {
        let lean = common::variant(name, &edits);
        assert_ne!(lean.config.scatter, ContactScatter::ALL, "{name} should skip something");
        let mut full = lean.clone();
        full.config.scatter = ContactScatter::ALL;
        assert_eq!(run(&lean, 60), run(&full, 60), "{name}: skipping unread contact quantities changed the run");
    }
}

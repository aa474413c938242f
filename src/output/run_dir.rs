//! A run's output folder: the files a run writes there (and so removes when an
//! earlier run left them), and history.csv written as the run goes.
//!
//! The policy: a run owns only the files it writes — `history.csv`,
//! `summary.json`, `snap_NNNNN.png`, `animation.gif`, `particles.pvd`,
//! `contact_nodes.pvd` and `vtk/particles_NNNNN.vtp`, `vtk/contact_nodes_NNNNN.vtp`
//! (and the `.partial` files of an interrupted write of any of them). At its
//! start it removes those an earlier run left, so two runs never mix in one
//! folder; every other file is left alone.

use super::history::{self, HistoryRow};
use super::vtk;
use crate::model::Model;
use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

pub const HISTORY: &str = "history.csv";
/// Per velocity field, on request (`[output] body_history`).
pub const BODY_HISTORY: &str = "body_history.csv";
pub const SUMMARY: &str = "summary.json";
/// What `mmpm run --gif` (and `mmpm animate DIR` by default) writes.
pub const ANIMATION: &str = "animation.gif";

/// `prefix` + one or more ASCII digits + `suffix`.
fn numbered(name: &str, prefix: &str, suffix: &str) -> bool {
    name.strip_prefix(prefix)
        .and_then(|s| s.strip_suffix(suffix))
        .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
}

/// A name without the `.partial` of [`super::write_atomic`]'s temporary file.
fn whole(name: &str) -> &str {
    name.strip_suffix(".partial").unwrap_or(name)
}

/// Whether a file directly in the output folder is one a run writes.
pub fn is_run_output(name: &str) -> bool {
    let name = whole(name);
    [HISTORY, BODY_HISTORY, SUMMARY, ANIMATION, vtk::PARTICLES_PVD, vtk::NODES_PVD].contains(&name) || numbered(name, "snap_", ".png")
}

/// Whether a file in the output folder's `vtk/` is one a run writes.
pub fn is_vtk_output(name: &str) -> bool {
    let name = whole(name);
    numbered(name, "particles_", ".vtp") || numbered(name, "contact_nodes_", ".vtp")
}

/// Remove the outputs of an earlier run from `dir` (see the module's policy),
/// and `vtk/` when that leaves it empty. Returns how many files were removed.
pub fn clear_run_outputs(dir: &Path) -> io::Result<usize> {
    let mut removed = 0;
    let mut remove_matching = |folder: &Path, keep: &dyn Fn(&str) -> bool| -> io::Result<()> {
        let entries = match std::fs::read_dir(folder) {
            Ok(e) => e,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(e),
        };
        for entry in entries {
            let entry = entry?;
            let name = entry.file_name();
            let Some(name) = name.to_str() else { continue };
            if keep(name) && entry.file_type()?.is_file() {
                std::fs::remove_file(entry.path())?;
                removed += 1;
            }
        }
        Ok(())
    };
    remove_matching(dir, &is_run_output)?;
    let sub = dir.join(vtk::VTK_DIR);
    if sub.is_dir() {
        remove_matching(&sub, &is_vtk_output)?;
        // Only when empty: a folder holding anything else stays.
        let _ = std::fs::remove_dir(&sub);
    }
    Ok(removed)
}

/// history.csv as the run goes: the header when it is created, then each output
/// time's rows appended and flushed as they are measured, so an interrupted or
/// failed run leaves every output time so far, each line whole.
#[derive(Debug)]
pub struct HistoryFile {
    path: PathBuf,
    file: File,
}

impl HistoryFile {
    /// Create (or empty) `dir/history.csv` and write its header.
    pub fn create(dir: &Path) -> io::Result<HistoryFile> {
        Self::create_named(dir, HISTORY, history::HEADER)
    }

    /// Create (or empty) `dir/name` and write `header`: body_history.csv
    /// goes the same way.
    pub fn create_named(dir: &Path, name: &str, header: &str) -> io::Result<HistoryFile> {
        let path = dir.join(name);
        let mut file = File::create(&path)?;
        file.write_all(format!("{header}\n").as_bytes())?;
        Ok(HistoryFile { path, file })
    }

    /// Append one output time's rows in one write, then flush.
    pub fn append(&mut self, model: &Model, rows: &[HistoryRow]) -> io::Result<()> {
        self.append_text(&history::rows_csv(model, rows))
    }

    /// Append lines already formatted (body_history.csv's rows), then flush.
    pub fn append_text(&mut self, text: &str) -> io::Result<()> {
        self.file.write_all(text.as_bytes())?;
        self.file.flush()
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn owned_names() {
        for n in [
            "history.csv",
            "body_history.csv",
            "summary.json",
            "summary.json.partial",
            "snap_00000.png",
            "snap_123456.png",
            "snap_00001.png.partial",
            "animation.gif",
            "particles.pvd",
            "contact_nodes.pvd",
        ] {
            assert!(is_run_output(n), "{n}");
        }
        for n in [
            "notes.txt",
            "snap_.png",
            "snap_01a.png",
            "snap_00001.jpg",
            "history.csv.bak",
            "my_animation.gif",
            "scene.toml",
        ] {
            assert!(!is_run_output(n), "{n}");
        }
        assert!(is_vtk_output("particles_00003.vtp") && is_vtk_output("contact_nodes_00003.vtp.partial"));
        assert!(!is_vtk_output("mesh.vtp") && !is_vtk_output("particles_x.vtp"));
    }
}

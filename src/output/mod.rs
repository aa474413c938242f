//! Outputs of a run: time history (CSV), summary (JSON), snapshots (PNG); line
//! charts (PNG) for benchmarks and studies, and the bitmap font both draw with.

pub mod animate;
pub mod chart;
pub mod font;
pub mod history;
pub mod run_dir;
pub mod snapshot;
pub mod vtk;

use std::path::Path;

/// Write a file whole or not at all: a temporary file in the same folder, then a
/// rename; on failure the temporary file is removed, so nothing partial is left.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension(format!("{}.partial", path.extension().and_then(|e| e.to_str()).unwrap_or("tmp")));
    let result = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

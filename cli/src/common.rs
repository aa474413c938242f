//! What the benchmarks and the study share: which paths they run on, the
//! label their figures carry (CPU, date, command), CSV quoting and file writing.

use std::path::Path;

/// Which paths a harness run measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backends {
    Cpu,
    /// GPU adapters only.
    Gpu,
    /// The CPU path and GPU adapters.
    Both,
}

impl Backends {
    pub fn cpu(self) -> bool {
        self != Backends::Gpu
    }
    pub fn gpu(self) -> bool {
        self != Backends::Cpu
    }
}

/// A file that could not be written (a CSV, a chart, the output folder).
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot write: {message}\n  fix: check that the folder exists and is writable, or pass another --out")]
pub struct OutputError {
    pub path: String,
    pub message: String,
}

impl OutputError {
    pub fn new(path: &Path, e: impl std::fmt::Display) -> OutputError {
        OutputError {
            path: path.display().to_string(),
            message: e.to_string(),
        }
    }
}

/// Write a file whole or not at all ([`mmpm::output::write_atomic`]).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    mmpm::output::write_atomic(path, bytes).map_err(|e| OutputError::new(path, e))
}

/// Create a folder and its parents.
pub fn create_dir(path: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(path).map_err(|e| OutputError::new(path, e))
}

/// Quote a CSV field that holds a comma or quote.
pub fn csv_text(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// This machine's CPU model (from /proc/cpuinfo where there is one, else the
/// architecture), for figure labels.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

/// Today's date (UTC) as YYYY-MM-DD, from the system clock.
pub fn today_utc() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    let (y, m, d) = civil_from_days(secs.div_euclid(86_400));
    format!("{y:04}-{m:02}-{d:02}")
}

/// Days since 1970-01-01 → (year, month, day), proleptic Gregorian (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(59), (1970, 3, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(-1), (1969, 12, 31));
    }

    #[test]
    fn csv_quoting() {
        assert_eq!(csv_text("plain"), "plain");
        assert_eq!(csv_text("a, b"), "\"a, b\"");
        assert_eq!(csv_text("say \"x\""), "\"say \"\"x\"\"\"");
    }
}

//! Skips that show. A test that cannot run here (no GPU adapter, no GL driver,
//! no VTK reader) calls [`skip`]: under `CI` (or with `MMPM_NO_SKIP` set) that
//! is a failure; elsewhere the reason goes straight to the terminal (past the
//! test runner's capture, which swallows a passing test's `eprintln!`), and the
//! test binary closes with a count of what it skipped and why.

use std::io::Write;
use std::sync::Mutex;

/// (test, reason) of every skip in this test binary.
static SKIPS: Mutex<Vec<(String, String)>> = Mutex::new(Vec::new());

/// Straight to file descriptor 2: `std::io::stderr()` is not captured by the
/// test harness (only the print macros are).
fn to_terminal(text: &str) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes());
    let _ = err.flush();
}

extern "C" fn closing_line() {
    let skips = SKIPS.lock().unwrap_or_else(|e| e.into_inner());
    if skips.is_empty() {
        return;
    }
    let binary = std::env::args().next().map(|a| {
        let name = std::path::Path::new(&a).file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or(a);
        // cargo names test binaries NAME-HASH.
        name.rsplit_once('-').map_or(name.clone(), |(n, _)| n.to_string())
    });
    let mut reasons: Vec<(&str, usize)> = Vec::new();
    for (_, r) in skips.iter() {
        match reasons.iter_mut().find(|(x, _)| *x == r.as_str()) {
            Some((_, n)) => *n += 1,
            None => reasons.push((r.as_str(), 1)),
        }
    }
    let mut text = format!("\nmmpm skips: {} test(s) of {} skipped\n", skips.len(), binary.unwrap_or_default());
    for (r, n) in reasons {
        text += &format!("  {n} × {r}\n");
    }
    text += "  (set CI=1 or MMPM_NO_SKIP=1 to make these failures)\n";
    to_terminal(&text);
}

/// Whether skips are refused here: in CI, and when asked for with MMPM_NO_SKIP.
pub fn skips_refused() -> bool {
    std::env::var_os("CI").is_some() || std::env::var_os("MMPM_NO_SKIP").is_some()
}

/// Skip the calling test for `reason` (what is missing, and how to get it), or
/// fail it where skips are refused.
pub fn skip(reason: &str) {
    let test = std::thread::current().name().unwrap_or("?").to_string();
    if skips_refused() {
        panic!("{test} cannot run: {reason}\n(CI or MMPM_NO_SKIP is set, so this is a failure, not a skip)");
    }
    to_terminal(&format!("\n*** SKIPPED {test}: {reason}\n"));
    let mut skips = SKIPS.lock().unwrap_or_else(|e| e.into_inner());
    if skips.is_empty() {
        // SAFETY: registers a plain function with no captured state; it runs once at exit.
        unsafe {
            libc::atexit(closing_line);
        }
    }
    skips.push((test, reason.to_string()));
}

/// A GPU context for `opts`, or `None` after [`skip`] where there is no adapter.
pub fn gpu_or_skip(opts: &mmpm::gpu::GpuOptions) -> Option<std::sync::Arc<mmpm::gpu::GpuContext>> {
    match mmpm::gpu::GpuContext::new(opts) {
        Ok(c) => Some(std::sync::Arc::new(c)),
        Err(e) => {
            skip(&format!(
                "GPU adapter unavailable: {e}; install one, e.g. lavapipe: apt-get install mesa-vulkan-drivers libvulkan1"
            ));
            None
        }
    }
}

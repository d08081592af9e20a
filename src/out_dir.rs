//! The output folder of `lagrangen paper`, `audit`, `simulate` and `lqr`:
//! lagrangen writes only into a folder that is new, empty, or its own.

use std::path::Path;

/// The file that marks a folder as lagrangen's output: re-running replaces
/// lagrangen's own files, but a non-empty folder without it is never
/// written into.
pub const MARKER: &str = ".lagrangen-output";

/// Creates the output folder `out`, or checks that an existing, non-empty
/// one is lagrangen's (has [`MARKER`]); then marks it. Errors name the
/// folder; on error nothing has been written.
pub fn claim(out: &Path) -> Result<(), crate::Error> {
    if out.exists() {
        let mut entries = std::fs::read_dir(out).map_err(|e| format!("{}: cannot read the output folder: {e}", out.display()))?;
        if entries.next().is_some() && !out.join(MARKER).exists() {
            return Err(format!(
                "{}: the folder exists and was not written by lagrangen; choose another --out or remove it (nothing was written)",
                out.display()
            ).into());
        }
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: cannot create the output folder: {e}", out.display()))?;
    if !out.join(MARKER).exists() {
        std::fs::write(out.join(MARKER), "This folder is written by lagrangen; re-running replaces its files.\n")
            .map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
    }
    Ok(())
}

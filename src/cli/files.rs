//! The files one command reads and writes, checked together before any work is done, so that a command
//! that is refused writes nothing: every output's directory exists and can be written, an output that exists
//! is a regular file (the atomic rename would otherwise put a file where a device or a pipe was), and no
//! output is one of the inputs or another output.

use super::Failure;
use anyhow::anyhow;
use std::path::{Path, PathBuf};

/// The inputs and outputs of one command, by the option that names them.
#[derive(Debug, Default)]
pub struct Files {
    inputs: Vec<(&'static str, PathBuf)>,
    outputs: Vec<(&'static str, PathBuf)>,
}

impl Files {
    pub fn new() -> Self {
        Self::default()
    }

    /// A file the command reads (`None`: the option was not given).
    pub fn input(mut self, option: &'static str, path: Option<&Path>) -> Self {
        self.inputs.extend(path.map(|p| (option, p.to_path_buf())));
        self
    }

    /// A file the command writes (`None`: the option was not given).
    pub fn output(mut self, option: &'static str, path: Option<&Path>) -> Self {
        self.outputs.extend(path.map(|p| (option, p.to_path_buf())));
        self
    }

    /// Checks every output, then that no output is an input or another output.
    pub fn check(&self) -> Result<(), Failure> {
        for (option, path) in &self.outputs {
            check_output(option, path)?;
        }
        let inputs = self.inputs.iter().map(|(o, p)| (*o, p, identity(p)));
        let mut seen: Vec<(&str, &PathBuf, PathBuf)> = inputs.collect();
        for (option, path) in &self.outputs {
            let id = identity(path);
            if let Some((other, other_path, _)) = seen.iter().find(|(_, _, s)| *s == id) {
                return Err(Failure::input(anyhow!(
                    "{option} {}: the same file as {other} {}: writing it would replace that file; give \
                     another file name",
                    path.display(),
                    other_path.display()
                )));
            }
            seen.push((option, path, id));
        }
        Ok(())
    }
}

/// The directory a file will be written to (`.` for a bare name).
pub fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// What a path refers to: the canonical path of the file (through symbolic links) where it exists, else
/// of its directory joined with its name.
fn identity(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let dir = parent(path).canonicalize().unwrap_or_else(|_| parent(path).to_path_buf());
    path.file_name().map_or(dir.clone(), |n| dir.join(n))
}

/// Refuses an output path whose directory does not exist or cannot be written, that names no file, or that
/// exists and is not a regular file.
fn check_output(option: &str, path: &Path) -> Result<(), Failure> {
    let dir = parent(path);
    let shown = path.display();
    if !dir.is_dir() {
        return Err(Failure::input(anyhow!(
            "{option} {shown}: the directory {} does not exist; create it or write elsewhere",
            dir.display()
        )));
    }
    if path.file_name().is_none() || path.is_dir() {
        return Err(Failure::input(anyhow!("{option} {shown}: names no file; add a file name")));
    }
    rbrps::fsutil::refuse_non_regular(path).map_err(|e| {
        Failure::input(anyhow!(
            "{option} {shown}: {e}; give the path of a regular file (it is replaced as a whole)"
        ))
    })?;
    // A file created and removed again: the only test that sees read-only mounts, quotas and permissions
    // the way the write will (root ignores the permission bits).
    let probe = dir.join(format!(".rbrps-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        // Left by an earlier run of this process id: the directory can be written.
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()),
        Err(e) => Err(Failure::input(anyhow!(
            "{option} {shown}: cannot write in the directory {} ({e}); choose a directory you can write to",
            dir.display()
        ))),
    }
}

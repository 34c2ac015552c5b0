//! Which iceoryx2 "universe" a process joins: the rig name (part of every service name), the prefix of
//! every shared-memory and lock file, and the root directory of iceoryx2's other files. Processes only see
//! each other when all three agree; tests give each case its own prefix and root so they run in parallel.

use super::IpcError;
use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path, SemanticString};
use std::path::PathBuf;

/// The default rig name.
pub const DEFAULT_RIG: &str = "sim";

/// Rig name and optional isolation of one link.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IpcSettings {
    /// Part of every service name: `rbrps/<rig>/command`. ASCII letters, digits, `_` and `-`.
    pub rig: String,
    /// iceoryx2 `global.prefix` (default `iox2_`).
    pub prefix: Option<String>,
    /// iceoryx2 root path (default `/tmp/iceoryx2/`).
    pub root: Option<PathBuf>,
}

impl Default for IpcSettings {
    fn default() -> Self {
        Self { rig: DEFAULT_RIG.to_string(), prefix: None, root: None }
    }
}

impl IpcSettings {
    /// Checks the rig name and builds the iceoryx2 configuration.
    pub fn config(&self) -> Result<Config, IpcError> {
        let rig_ok = !self.rig.is_empty()
            && self.rig.len() <= 64
            && self.rig.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !rig_ok {
            return Err(IpcError::Setting {
                what: "rig name",
                value: self.rig.clone(),
                message: "use 1 to 64 ASCII letters, digits, '_' or '-'".into(),
            });
        }
        let mut config = Config::default();
        if let Some(prefix) = &self.prefix {
            config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|_| IpcError::Setting {
                what: "prefix",
                value: prefix.clone(),
                message: "it starts every iceoryx2 file name, so it must be one: 1 to 255 bytes, not '.' or \
                          '..', without '/', '\\', '<', '>', '\"', '|', '?', '*' or control characters \
                          (e.g. rbrps_test_)"
                    .into(),
            })?;
        }
        if let Some(root) = &self.root {
            let text = root.to_string_lossy();
            let mut text = text.to_string();
            if !text.ends_with('/') {
                text.push('/');
            }
            std::fs::create_dir_all(&text).map_err(|e| IpcError::Setting {
                what: "root path",
                value: text.clone(),
                message: e.to_string(),
            })?;
            let path = Path::new(text.as_bytes()).map_err(|_| IpcError::Setting {
                what: "root path",
                value: text.clone(),
                message: "give a directory path in UTF-8 without '\\', '<', '>', '\"', '|', '?', '*' or \
                          control characters"
                    .into(),
            })?;
            config.global.set_root_path(&path);
        }
        Ok(config)
    }

    /// Command-line arguments that select the same link in a child process.
    pub fn to_args(&self) -> Vec<String> {
        let mut args = vec!["--rig-name".to_string(), self.rig.clone()];
        if let Some(p) = &self.prefix {
            args.extend(["--ipc-prefix".to_string(), p.clone()]);
        }
        if let Some(r) = &self.root {
            args.extend(["--ipc-root".to_string(), r.display().to_string()]);
        }
        args
    }
}

/// Settings private to one test: prefix `rb<tag>_<pid>_`, root `root`, rig `tag`.
pub fn isolated_settings(tag: &str, root: &std::path::Path) -> IpcSettings {
    IpcSettings {
        rig: tag.to_string(),
        prefix: Some(format!("rb{}_{}_", tag, std::process::id())),
        root: Some(root.to_path_buf()),
    }
}

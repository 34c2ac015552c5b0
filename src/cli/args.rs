//! Parsing of the comma-separated numbers of SPEC §3 into one-line errors that name the option, checks of
//! output paths before any work is done, and clap's own errors as one line.

use super::Failure;
use anyhow::anyhow;
use std::path::Path;

/// `n` comma-separated finite numbers for `option`.
pub fn parse_values<const N: usize>(option: &str, text: &str, meaning: &str) -> anyhow::Result<[f64; N]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        anyhow::bail!(
            "{option}: expected {N} comma-separated numbers ({meaning}), got {} in '{text}'",
            parts.len()
        );
    }
    let mut out = [0.0; N];
    for (k, (slot, part)) in out.iter_mut().zip(&parts).enumerate() {
        let v: f64 = part.parse().map_err(|_| {
            anyhow!("{option}: value {} ('{part}') is not a number; give {N} numbers: {meaning}", k + 1)
        })?;
        if !v.is_finite() {
            anyhow::bail!(
                "{option}: value {} ('{part}') is not a finite number; give {N} numbers: {meaning}",
                k + 1
            );
        }
        *slot = v;
    }
    Ok(out)
}

/// A pose `x,y,z,roll,pitch,yaw` (metres, radians).
pub fn parse_pose(option: &str, text: &str) -> anyhow::Result<[f64; 6]> {
    parse_values::<6>(option, text, "x,y,z,roll,pitch,yaw in metres and radians")
}

/// A command-line error of clap's (several lines: the problem, a tip, the usage) as the one line of SPEC §3:
/// the problem, the usage, and where to read more. A missing subcommand lists the subcommands.
pub fn clap_one_line(e: &clap::Error, mut cli: clap::Command) -> String {
    let rendered = e.render().to_string();
    let lines: Vec<&str> = rendered.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    let usage = lines.iter().find_map(|l| l.strip_prefix("Usage:")).map(str::trim);
    // The command path: the subcommands named on the command line (other words are options and values).
    let mut command = vec![cli.get_name().to_string()];
    for arg in std::env::args().skip(1) {
        if let Some(sub) = cli.find_subcommand(&arg).cloned() {
            command.push(arg);
            cli = sub;
        }
    }
    let command = command.join(" ");
    if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        let subcommands: Vec<&str> = lines
            .iter()
            .skip_while(|l| **l != "Commands:")
            .skip(1)
            .take_while(|l| !l.ends_with(':'))
            .filter_map(|l| l.split_whitespace().next())
            .filter(|w| *w != "help")
            .collect();
        return format!(
            "'{command}' needs a command: {}; run '{command} --help' for what each does",
            subcommands.join(", ")
        );
    }
    let problem: Vec<&str> = lines
        .iter()
        .take_while(|l| !l.starts_with("Usage:"))
        .map(|l| l.strip_prefix("error:").map_or(*l, str::trim))
        .filter(|l| !l.starts_with("For more information"))
        .collect();
    // A line that ends in ':' introduces the next (`not provided:` / `--locked <I,J>`); others are separate.
    let mut text = String::new();
    for l in problem {
        if !text.is_empty() {
            text.push_str(if text.ends_with(':') { " " } else { "; " });
        }
        text.push_str(l);
    }
    let usage = usage.map_or(String::new(), |u| format!("usage: {u}; "));
    format!("{text} ({usage}run '{command} --help' for more)")
}

/// The directory a file will be written to (`.` for a bare name).
pub fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Refuses an output path whose directory does not exist or that names no file, before any work is done.
pub fn check_output(option: &str, path: &Path) -> Result<(), Failure> {
    let dir = parent(path);
    if !dir.is_dir() {
        return Err(Failure::input(anyhow!(
            "{option} {}: the directory {} does not exist; create it or write elsewhere",
            path.display(),
            dir.display()
        )));
    }
    if path.file_name().is_none() || path.is_dir() {
        return Err(Failure::input(anyhow!("{option} {}: names no file; add a file name", path.display())));
    }
    Ok(())
}

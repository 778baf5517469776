//! Loading typed configurations from TOML files, with errors naming the field.

use std::path::Path;

use anyhow::{Context, Result};
use serde::de::DeserializeOwned;

/// The context of a validation error: names the config file the values
/// came from (with the flags applied over it), so the user knows where to
/// look.
pub fn invalid_configuration(config: Option<&Path>) -> String {
    match config {
        Some(path) => format!(
            "invalid configuration (config file {} with the command-line flags)",
            path.display()
        ),
        None => "invalid configuration (defaults with the command-line flags)".to_string(),
    }
}

/// Refuse an output directory that is (or lies inside) the dataset the
/// command reads: writing there would mix run files into the dataset.
pub fn refuse_out_inside_data(out: &Path, data: Option<&Path>) -> Result<()> {
    let Some(data) = data else { return Ok(()) };
    let (Ok(data_abs), Some(out_abs)) = (data.canonicalize(), absolute_from_ancestor(out)) else {
        return Ok(());
    };
    if out_abs.starts_with(&data_abs) {
        anyhow::bail!(
            "--out {} is inside the dataset directory --data {}: choose another output directory",
            out.display(),
            data.display()
        );
    }
    Ok(())
}

/// `path` made absolute through its nearest existing ancestor (the path
/// itself need not exist yet).
fn absolute_from_ancestor(path: &Path) -> Option<std::path::PathBuf> {
    let mut rest = Vec::new();
    let mut cursor = if path.as_os_str().is_empty() {
        Path::new(".")
    } else {
        path
    };
    loop {
        if let Ok(abs) = cursor.canonicalize() {
            return Some(rest.iter().rev().fold(abs, |p, c| p.join(c)));
        }
        rest.push(cursor.file_name()?.to_owned());
        cursor = match cursor.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
    }
}

/// Read `path` as TOML into `T` (unknown fields are refused).
pub fn load_toml<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read config file {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("invalid config file {}", path.display()))
}

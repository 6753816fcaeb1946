//! The scene: a case file read, overridden (`--set`), and checked, in SI units, before any
//! particle exists. Errors name the file, the key and the reason.

pub mod lattice;
pub mod schema;
mod validate;

pub use schema::*;

use std::fmt;
use std::path::{Path, PathBuf};

/// A refused case file: which file, which key, and why.
#[derive(Debug, Clone)]
pub struct CaseError {
    pub file: PathBuf,
    pub key: String,
    pub reason: String,
}

impl fmt::Display for CaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.file.display(), self.reason)
        } else {
            write!(
                f,
                "{}: `{}`: {}",
                self.file.display(),
                self.key,
                self.reason
            )
        }
    }
}

impl std::error::Error for CaseError {}

/// A validated case.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The case file's path and stem (used to name outputs).
    pub path: PathBuf,
    pub name: String,
    pub case: CaseFile,
}

impl Scene {
    /// Reads `path`, applies `overrides` ("key.path=value", TOML values; a bare word is a
    /// string), deserialises and validates.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Scene, CaseError> {
        let err = |key: &str, reason: String| CaseError {
            file: path.to_path_buf(),
            key: key.to_string(),
            reason,
        };
        let text =
            std::fs::read_to_string(path).map_err(|e| err("", format!("cannot read: {e}")))?;
        let parsed: Result<CaseFile, String> = if overrides.is_empty() {
            // straight from the text: the error carries line and column
            toml::from_str(&text).map_err(|e| e.to_string())
        } else {
            let mut value: toml::Table = toml::from_str(&text)
                .map_err(|e| err("", format!("not valid TOML: {}", e.to_string().trim_end())))?;
            for o in overrides {
                apply_override(&mut value, o).map_err(|(k, r)| err(&k, r))?;
            }
            toml::Value::Table(value)
                .try_into()
                .map_err(|e: toml::de::Error| e.to_string())
        };
        let case = parsed.map_err(|msg| {
            let key = unknown_or_missing_key(&msg);
            err(&key, msg.trim_end().replace('\n', " "))
        })?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "case".into());
        let scene = Scene {
            path: path.to_path_buf(),
            name,
            case,
        };
        validate::check(&scene).map_err(|(k, r)| err(&k, r))?;
        Ok(scene)
    }

    /// Particle spacing dx.
    pub fn spacing(&self) -> f64 {
        self.case.numerics.spacing
    }

    /// Smoothing length h.
    pub fn smoothing_length(&self) -> f64 {
        let n = &self.case.numerics;
        n.spacing * n.h_over_dx.unwrap_or(n.kernel.default_h_over_dx())
    }

    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.case.material.iter().position(|m| m.name() == name)
    }
}

/// Pulls the key name out of serde's "unknown field `x`" / "missing field `x`" messages.
fn unknown_or_missing_key(msg: &str) -> String {
    for pat in ["unknown field `", "missing field `", "unknown variant `"] {
        if let Some(p) = msg.find(pat) {
            let rest = &msg[p + pat.len()..];
            if let Some(e) = rest.find('`') {
                return rest[..e].to_string();
            }
        }
    }
    String::new()
}

/// Sets `a.b.c = value` in the TOML tree; numeric path segments index arrays of tables
/// (`material.0.cohesion`).
fn apply_override(root: &mut toml::Table, assignment: &str) -> Result<(), (String, String)> {
    let (key, raw) = assignment.split_once('=').ok_or_else(|| {
        (
            assignment.to_string(),
            "an override must read key=value".to_string(),
        )
    })?;
    let key = key.trim();
    let raw = raw.trim();
    let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    let parts: Vec<&str> = key.split('.').collect();
    let bad = |r: &str| (key.to_string(), r.to_string());
    let mut node: &mut toml::Value = root
        .entry(parts[0].to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    for part in &parts[1..] {
        node = match node {
            toml::Value::Table(t) => t
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new())),
            toml::Value::Array(a) => {
                let i: usize = part
                    .parse()
                    .map_err(|_| bad("array elements are addressed by index"))?;
                a.get_mut(i)
                    .ok_or_else(|| bad("index beyond the end of the array"))?
            }
            _ => return Err(bad("the path runs through a value that is not a table")),
        };
    }
    *node = value;
    Ok(())
}

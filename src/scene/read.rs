//! Reading a case file: TOML text to a table (syntax errors at line:column), `--set` overrides,
//! and deserialisation with the full dotted key of whatever the schema refuses.

use super::CaseFile;
use serde_path_to_error::Segment;
use std::fmt;
use std::path::{Path, PathBuf};

/// A refused case file: which file, where in it, and why.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", file.display())]
    Read {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The text is not TOML; `line` and `column` count from 1.
    #[error("{}:{line}:{column}: not valid TOML: {reason}", file.display())]
    Syntax {
        file: PathBuf,
        line: usize,
        column: usize,
        reason: String,
    },
    /// A `--set key=value` that cannot be applied.
    #[error("{}: --set `{key}`: {reason}", file.display())]
    Override {
        file: PathBuf,
        key: String,
        reason: String,
    },
    /// The schema refuses a key: unknown, missing, of the wrong type, or an unknown variant.
    #[error("{}: {}{reason}", file.display(), Key(key))]
    Schema {
        file: PathBuf,
        key: String,
        reason: String,
    },
    /// A value out of range or at odds with the rest of the case.
    #[error("{}: {}{reason}", file.display(), Key(key))]
    Invalid {
        file: PathBuf,
        key: String,
        reason: String,
    },
}

impl CaseError {
    /// The dotted key at fault (`material.0.cohesion`), or "" for the file as a whole.
    pub fn key(&self) -> &str {
        match self {
            CaseError::Override { key, .. }
            | CaseError::Schema { key, .. }
            | CaseError::Invalid { key, .. } => key,
            CaseError::Read { .. } | CaseError::Syntax { .. } => "",
        }
    }
}

/// A key as shown in a message: "`a.b`: ", or nothing for the top level.
struct Key<'a>(&'a str);

impl fmt::Display for Key<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            Ok(())
        } else {
            write!(f, "`{}`: ", self.0)
        }
    }
}

/// Reads and parses `path` to a table, applies `overrides`, and deserialises the case.
pub(super) fn read_case(path: &Path, overrides: &[String]) -> Result<CaseFile, CaseError> {
    let file = path.to_path_buf();
    let text = std::fs::read_to_string(path).map_err(|source| CaseError::Read {
        file: file.clone(),
        source,
    })?;
    let mut table: toml::Table = toml::from_str(&text).map_err(|e| {
        let (line, column) = line_column(&text, e.span().map_or(0, |s| s.start));
        CaseError::Syntax {
            file: file.clone(),
            line,
            column,
            reason: e.message().trim_end().to_string(),
        }
    })?;
    for o in overrides {
        apply_override(&mut table, o).map_err(|(key, reason)| CaseError::Override {
            file: file.clone(),
            key,
            reason,
        })?;
    }
    deserialise(&table).map_err(|(key, reason)| CaseError::Schema { file, key, reason })
}

/// The 1-based line and column (in characters) of byte `offset` of `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (
        before.matches('\n').count() + 1,
        before[line_start..].chars().count() + 1,
    )
}

/// The case from the table, or the dotted key at fault and serde's reason.
fn deserialise(table: &toml::Table) -> Result<CaseFile, (String, String)> {
    let (path, reason) = match attempt(table) {
        Ok(case) => return Ok(case),
        Err(e) => e,
    };
    // a missing key is named by serde; otherwise serde buffers an internally tagged table
    // (`shape`, `model`, `kind`), so the path stops at it, and the key at fault there is the
    // one whose removal changes the error
    let inner = missing_field(&reason).or_else(|| culprit(table, &path, &reason));
    let key = path
        .iter()
        .cloned()
        .chain(inner)
        .collect::<Vec<_>>()
        .join(".");
    Err((key, reason))
}

/// The field a missing-field error names: the quoted name in `reason`, when `reason` is
/// exactly serde's own missing-field message for that name (`serde::de::Error::missing_field`).
fn missing_field(reason: &str) -> Option<String> {
    let name = reason.split('`').nth(1)?;
    let serdes = <serde::de::value::Error as serde::de::Error>::missing_field("FIELD");
    (serdes.to_string().replacen("FIELD", name, 1) == reason).then(|| name.to_string())
}

/// One deserialisation: the case, or the path segments and serde's message.
fn attempt(table: &toml::Table) -> Result<CaseFile, (Vec<String>, String)> {
    serde_path_to_error::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
        let segments = e
            .path()
            .iter()
            .filter_map(|s| match s {
                Segment::Seq { index } => Some(index.to_string()),
                Segment::Map { key } => Some(key.clone()),
                Segment::Enum { variant } => Some(variant.clone()),
                Segment::Unknown => None,
            })
            .collect();
        (segments, e.into_inner().message().trim_end().to_string())
    })
}

/// The tag keys of the schema's internally tagged tables (`#[serde(tag = ...)]`).
const TAGS: [&str; 3] = ["shape", "model", "kind"];

/// The key of the table at `path` whose removal changes the error `reason` at `path`, keys
/// removed one after another (so that of two keys at fault with the same message the second is
/// named, not the tag). The tag is removed last: removing it always changes the error, so it is
/// at fault only if nothing else is. A fault nested deeper inside the table is named by the
/// table's key that holds it.
fn culprit(root: &toml::Table, path: &[String], reason: &str) -> Option<String> {
    let mut probe = root.clone();
    let mut keys: Vec<String> = node(&mut probe, path)?
        .as_table()?
        .keys()
        .cloned()
        .collect();
    keys.sort_by_key(|k| TAGS.contains(&k.as_str()));
    let mut trial = root.clone();
    keys.into_iter().find(|k| {
        let removed = node(&mut trial, path)
            .and_then(|n| n.as_table_mut())
            .and_then(|t| t.remove(k));
        removed.is_some() && attempt(&trial).err() != Some((path.to_vec(), reason.to_string()))
    })
}

/// The value at `path` (numbers index arrays).
fn node<'a>(root: &'a mut toml::Table, path: &[String]) -> Option<&'a mut toml::Value> {
    let (first, rest) = path.split_first()?;
    rest.iter()
        .try_fold(root.get_mut(first)?, |v, seg| match v {
            toml::Value::Table(t) => t.get_mut(seg),
            toml::Value::Array(a) => a.get_mut(seg.parse::<usize>().ok()?),
            _ => None,
        })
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

#[cfg(test)]
mod tests {
    use super::line_column;

    #[test]
    fn line_and_column_count_from_one_in_characters() {
        let text = "a = 1\nbé = x";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, text.find('x').unwrap()), (2, 6));
    }
}

//! Sourced reference files: CSV tables under `validation/data/` whose `#` header lines name
//! their source on a `# source:` line. Every value a check or a benchmark compares with is read
//! through [`Table`], so the report can quote the value and the source it came from.

use super::ValidationError;
use std::path::{Path, PathBuf};

/// A CSV table read from a file: `#` lines, then a header row naming the columns, then rows.
#[derive(Clone, Debug)]
pub struct Table {
    pub path: PathBuf,
    /// The text after `# source:` (`None` for a generated file read with [`Table::read_any`]).
    pub source: Option<String>,
    columns: Vec<String>,
    rows: Vec<Vec<String>>,
}

/// Splits a CSV line at commas outside double quotes, the quotes removed.
fn split_csv(line: &str) -> Vec<String> {
    let (mut cells, mut cell, mut quoted) = (Vec::new(), String::new(), false);
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => cells.push(std::mem::take(&mut cell).trim().to_string()),
            _ => cell.push(c),
        }
    }
    cells.push(cell.trim().to_string());
    cells
}

/// The text of the `# source:` line, which must be a file's first line.
fn source_line(text: &str) -> Option<&str> {
    Some(text.lines().next()?.strip_prefix("# source:")?.trim())
}

impl Table {
    /// Reads a reference file; refuses one whose first line is not a `# source:` line.
    pub fn read(path: &Path) -> Result<Table, ValidationError> {
        let table = Table::read_any(path)?;
        match &table.source {
            Some(s) if !s.is_empty() => Ok(table),
            _ => Err(table.error("its first line is not a `# source:` line")),
        }
    }

    /// Reads a CSV table with or without a `# source:` line (for files another program writes,
    /// whose source is stated beside them).
    pub fn read_any(path: &Path) -> Result<Table, ValidationError> {
        let text = std::fs::read_to_string(path).map_err(|e| ValidationError::Data {
            path: path.into(),
            reason: format!("cannot read: {e}"),
        })?;
        Ok(Table::parse(path, &text))
    }

    /// Parses the text of a table read from `path`.
    pub fn parse(path: &Path, text: &str) -> Table {
        let source = source_line(text).map(str::to_string);
        let mut lines = text
            .lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
            .map(split_csv);
        Table {
            path: path.into(),
            source,
            columns: lines.next().unwrap_or_default(),
            rows: lines.collect(),
        }
    }

    fn error(&self, reason: impl Into<String>) -> ValidationError {
        ValidationError::Data {
            path: self.path.clone(),
            reason: reason.into(),
        }
    }

    fn file_name(&self) -> String {
        self.path.file_name().map_or_else(
            || self.path.display().to_string(),
            |f| f.to_string_lossy().into_owned(),
        )
    }

    /// The file's source and name, for a check's `reference` text.
    pub fn cite(&self) -> String {
        let source = self.source.as_deref().unwrap_or("no source");
        format!("{source} (`{}`)", self.file_name())
    }

    /// The index of the column named `name`.
    pub fn column(&self, name: &str) -> Result<usize, ValidationError> {
        self.columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| self.error(format!("no column `{name}`")))
    }

    /// The rows, as cells.
    pub fn rows(&self) -> &[Vec<String>] {
        &self.rows
    }

    /// The cell of column `column` in the row whose first cell is `key` (empty when the row is
    /// shorter).
    pub fn text(&self, key: &str, column: &str) -> Result<&str, ValidationError> {
        let c = self.column(column)?;
        let row = self
            .rows
            .iter()
            .find(|r| r.first().is_some_and(|k| k == key))
            .ok_or_else(|| self.error(format!("no row `{key}`")))?;
        Ok(row.get(c).map_or("", String::as_str))
    }

    /// The number in column `column` of row `key`, `None` where the cell is empty.
    pub fn optional_value(&self, key: &str, column: &str) -> Result<Option<f64>, ValidationError> {
        let cell = self.text(key, column)?;
        if cell.is_empty() {
            return Ok(None);
        }
        cell.parse()
            .map(Some)
            .map_err(|_| self.error(format!("`{key}` {column}: `{cell}` is not a number")))
    }

    /// The number in column `column` of row `key`.
    pub fn value(&self, key: &str, column: &str) -> Result<f64, ValidationError> {
        self.optional_value(key, column)?
            .ok_or_else(|| self.error(format!("`{key}` has no {column}")))
    }

    /// Whether a row's first cell is `key`.
    pub fn has_row(&self, key: &str) -> bool {
        self.rows
            .iter()
            .any(|r| r.first().is_some_and(|k| k == key))
    }

    /// Column `column` of row `key` quoted with `what` it is and its source (the row's `source`
    /// cell where the table has one, the file's otherwise); `None` where the cell is empty.
    pub fn optional_quote(
        &self,
        key: &str,
        column: &str,
        what: &str,
    ) -> Result<Option<Quoted>, ValidationError> {
        let Some(value) = self.optional_value(key, column)? else {
            return Ok(None);
        };
        let source = match self.text(key, "source").ok().filter(|s| !s.is_empty()) {
            Some(s) => format!("{s} (`{}`)", self.file_name()),
            None => self.cite(),
        };
        let written = self.text(key, column)?.to_string();
        let text = format!("{written}, {what}: {source}");
        Ok(Some(Quoted {
            value,
            written,
            text,
        }))
    }

    /// As [`Table::optional_quote`], for a value that must be there.
    pub fn quote(&self, key: &str, column: &str, what: &str) -> Result<Quoted, ValidationError> {
        self.optional_quote(key, column, what)?
            .ok_or_else(|| self.error(format!("`{key}` has no {column}")))
    }

    /// The first two columns as numbers (a series such as (t*, p*)).
    pub fn xy(&self) -> Result<Vec<(f64, f64)>, ValidationError> {
        self.rows
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let num = |i: usize| r.get(i).and_then(|v| v.parse::<f64>().ok());
                num(0)
                    .zip(num(1))
                    .ok_or_else(|| self.error(format!("data row {}: not two numbers", k + 1)))
            })
            .collect()
    }
}

/// A value read from a reference file, with the text that quotes it and its source.
#[derive(Clone, Debug)]
pub struct Quoted {
    pub value: f64,
    /// The value as the file writes it (`1.00`).
    pub written: String,
    /// The value as the file writes it, what it is, and its source and file.
    pub text: String,
}

/// The targets (throughput, wall time) with the issue that set each.
pub const TARGETS: &str = "targets.csv";

/// A target of [`TARGETS`].
pub struct Target {
    pub value: f64,
    pub unit: String,
    /// The issue (and item) that set it.
    pub where_from: String,
}

impl Target {
    /// Reads target `name`.
    pub fn read(targets: &Table, name: &str) -> Result<Target, ValidationError> {
        Ok(Target {
            value: targets.value(name, "value")?,
            unit: targets.text(name, "unit")?.to_string(),
            where_from: targets.text(name, "where_from")?.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SOURCED: &str = "# source: Somebody (2000) J. Things 1:2\n# a comment\n\
                           case,quantity,note\nslope,1.5,\"a, b\"\nempty,,x\n";

    fn table(text: &str) -> Table {
        Table::parse(Path::new("mem.csv"), text)
    }

    #[test]
    fn reads_named_values_and_the_source() {
        let t = table(SOURCED);
        assert_eq!(t.source.as_deref(), Some("Somebody (2000) J. Things 1:2"));
        assert_eq!(t.value("slope", "quantity").unwrap(), 1.5);
        assert_eq!(t.text("slope", "note").unwrap(), "a, b");
        assert_eq!(t.optional_value("empty", "quantity").unwrap(), None);
        assert!(t.cite().contains("Somebody (2000)") && t.cite().contains("mem.csv"));
    }

    #[test]
    fn refuses_a_missing_quantity() {
        let t = table(SOURCED);
        let missing = [
            ("slope", "height", "no column `height`"),
            ("wall", "quantity", "no row `wall`"),
            ("empty", "quantity", "`empty` has no quantity"),
        ];
        for (key, column, reason) in missing {
            let e = t.value(key, column).unwrap_err().to_string();
            assert!(e.starts_with("mem.csv: ") && e.contains(reason), "{e}");
        }
    }

    #[test]
    fn refuses_a_file_without_a_source_line() {
        let path =
            std::env::temp_dir().join(format!("geosph_unsourced_{}.csv", std::process::id()));
        std::fs::write(&path, "# Sources named only in prose\nx,y\n1,2\n").unwrap();
        let e = Table::read(&path).unwrap_err();
        // a source line further down, or in another case, does not count
        let late =
            "# Data of a figure\n# Source: Somebody (2000)\n# source: Somebody (2000)\nx,y\n";
        assert_eq!(Table::parse(&path, late).source, None);
        assert_eq!(Table::parse(&path, &late[19..]).source, None);
        assert!(Table::parse(&path, &late[45..]).source.is_some());
        std::fs::remove_file(&path).unwrap();
        assert!(matches!(&e, ValidationError::Data { reason, .. } if reason.contains("# source:")));
        assert!(Table::read(&path).is_err(), "a missing file is refused too");
    }

    #[test]
    fn every_data_file_names_its_source() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/data");
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "csv") {
                Table::read(&path).unwrap_or_else(|e| panic!("{e}"));
            }
        }
    }

    /// The number literals of a line of code (those that start a token).
    fn literals(line: &str) -> Vec<f64> {
        let chars: Vec<char> = line.chars().collect();
        let mut out = Vec::new();
        let mut k = 0;
        while k < chars.len() {
            let starts = chars[k].is_ascii_digit()
                && (k == 0 || !(chars[k - 1].is_alphanumeric() || "_.".contains(chars[k - 1])));
            if !starts {
                k += 1;
                continue;
            }
            let mut end = k;
            while end < chars.len()
                && (chars[end].is_ascii_digit()
                    || "._eE".contains(chars[end])
                    || ("+-".contains(chars[end]) && "eE".contains(chars[end - 1])))
            {
                end += 1;
            }
            let token: String = chars[k..end].iter().filter(|c| **c != '_').collect();
            out.extend(token.trim_end_matches('.').parse::<f64>().ok());
            k = end;
        }
        out
    }

    #[test]
    fn literals_are_found() {
        let line = "let x = 1.38; y2 = 3e6 * a.0 + f(2.93, 10_000.0) // {:.1}";
        assert_eq!(literals(line), [1.38, 3e6, 2.93, 1e4]);
    }

    /// Published values that once were typed into the checks and the benchmarks: they must be
    /// read from `validation/data/` now (comments and test modules aside).
    #[test]
    fn no_reference_value_is_typed_into_the_code() {
        let typed = [
            1.38, 1.4, 0.44, 2.93, 2.88, 2.89, 2.49, 0.548, 0.88, 5.83, 2.5e6, 3e6,
        ];
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        for dir in ["src/validation", "src/bench"] {
            for entry in std::fs::read_dir(root.join(dir)).unwrap() {
                let path = entry.unwrap().path();
                let text = std::fs::read_to_string(&path).unwrap();
                let code = text.split("#[cfg(test)]").next().unwrap();
                for (n, line) in code.lines().enumerate() {
                    let line = line.split("//").next().unwrap();
                    let found = literals(line).into_iter().find(|v| typed.contains(v));
                    assert!(found.is_none(), "{}:{}: {line}", path.display(), n + 1);
                }
            }
        }
    }
}

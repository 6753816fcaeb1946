//! The checkpoint file: a run's full state in a plain binary layout that restores it bit for
//! bit (every f64 as its 8 little-endian bytes).
//!
//! Layout: the magic `GEOSPHCK`, the format version, then named entries (a name, a kind byte,
//! a length and the values) in the order the writer put them, and an FNV-1a 64-bit checksum of
//! everything before it. The reader asks for the same names in the same order, so a file from
//! another layout, or a damaged one, is refused with the entry that did not match.

use nalgebra::{Matrix3, SVector};
use std::path::Path;

const MAGIC: &[u8; 8] = b"GEOSPHCK";
/// Bumped whenever the entries change: a checkpoint of another layout is refused.
const FORMAT: u32 = 2;

/// Why a checkpoint could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("cannot read the checkpoint {path}: {source}")]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("{0}")]
    Invalid(String),
}

fn invalid(what: impl Into<String>) -> CheckpointError {
    CheckpointError::Invalid(what.into())
}

impl CheckpointError {
    /// The checkpoint's `what` does not fit the case it is resumed with.
    pub fn mismatch(what: &str) -> Self {
        invalid(format!("the checkpoint's {what} does not fit the case"))
    }
}

/// FNV-1a, 64 bits.
fn checksum(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Builds a checkpoint's bytes.
pub struct Writer {
    bytes: Vec<u8>,
}

impl Default for Writer {
    fn default() -> Self {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&FORMAT.to_le_bytes());
        Writer { bytes }
    }
}

impl Writer {
    fn entry(&mut self, name: &str, kind: u8, len: usize) {
        self.bytes
            .extend_from_slice(&(name.len() as u32).to_le_bytes());
        self.bytes.extend_from_slice(name.as_bytes());
        self.bytes.push(kind);
        self.bytes.extend_from_slice(&(len as u64).to_le_bytes());
    }

    pub fn f64s(&mut self, name: &str, values: &[f64]) {
        self.entry(name, b'f', values.len());
        for v in values {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
    }

    pub fn u64s(&mut self, name: &str, values: &[u64]) {
        self.entry(name, b'u', values.len());
        for v in values {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
    }

    pub fn f64(&mut self, name: &str, value: f64) {
        self.f64s(name, &[value]);
    }

    pub fn u64(&mut self, name: &str, value: u64) {
        self.u64s(name, &[value]);
    }

    pub fn text(&mut self, name: &str, value: &str) {
        self.entry(name, b's', value.len());
        self.bytes.extend_from_slice(value.as_bytes());
    }

    /// Every vector's components in turn.
    pub fn vectors<const D: usize>(&mut self, name: &str, values: &[SVector<f64, D>]) {
        let flat: Vec<f64> = values.iter().flat_map(|v| v.iter().copied()).collect();
        self.f64s(name, &flat);
    }

    /// Every matrix's nine components in turn (column-major).
    pub fn matrices(&mut self, name: &str, values: &[Matrix3<f64>]) {
        let flat: Vec<f64> = values.iter().flat_map(|m| m.iter().copied()).collect();
        self.f64s(name, &flat);
    }

    /// The file's bytes, ending with their checksum.
    pub fn into_bytes(mut self) -> Vec<u8> {
        let sum = checksum(&self.bytes);
        self.bytes.extend_from_slice(&sum.to_le_bytes());
        self.bytes
    }
}

/// A 64-bit fingerprint of `bytes` (the checksum's FNV-1a).
pub fn fingerprint(bytes: &[u8]) -> u64 {
    checksum(bytes)
}

/// Reads a checkpoint's entries back in the order they were written.
pub struct Reader {
    bytes: Vec<u8>,
    at: usize,
}

impl Reader {
    /// Reads `path` and checks its magic, format and checksum.
    pub fn open(path: &Path) -> Result<Self, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let head = MAGIC.len() + 4;
        if bytes.len() < head + 8 || &bytes[..MAGIC.len()] != MAGIC {
            return Err(invalid(format!(
                "{} is not a geosph checkpoint",
                path.display()
            )));
        }
        let format = u32::from_le_bytes(bytes[MAGIC.len()..head].try_into().expect("4 bytes"));
        if format != FORMAT {
            return Err(invalid(format!(
                "{} has checkpoint format {format}; this geosph reads format {FORMAT}",
                path.display()
            )));
        }
        let mut bytes = bytes;
        let body = bytes.len() - 8;
        let sum = u64::from_le_bytes(bytes[body..].try_into().expect("8 bytes"));
        bytes.truncate(body);
        if checksum(&bytes) != sum {
            return Err(invalid(format!(
                "{} is damaged (its checksum does not match)",
                path.display()
            )));
        }
        Ok(Reader { bytes, at: head })
    }

    fn take(&mut self, n: usize) -> Result<&[u8], CheckpointError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| invalid("the checkpoint ends early"))?;
        let slice = &self.bytes[self.at..end];
        self.at = end;
        Ok(slice)
    }

    fn entry(&mut self, name: &str, kind: u8) -> Result<usize, CheckpointError> {
        let len = u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")) as usize;
        let found = String::from_utf8_lossy(self.take(len)?).into_owned();
        let found_kind = self.take(1)?[0];
        if found != name || found_kind != kind {
            return Err(invalid(format!(
                "the checkpoint has `{found}` where this geosph expects `{name}`"
            )));
        }
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")) as usize)
    }

    pub fn f64s(&mut self, name: &str) -> Result<Vec<f64>, CheckpointError> {
        let n = self.entry(name, b'f')?;
        let raw = self.take(n.checked_mul(8).ok_or_else(|| invalid("bad length"))?)?;
        Ok(raw
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8")))
            .collect())
    }

    pub fn u64s(&mut self, name: &str) -> Result<Vec<u64>, CheckpointError> {
        let n = self.entry(name, b'u')?;
        let raw = self.take(n.checked_mul(8).ok_or_else(|| invalid("bad length"))?)?;
        Ok(raw
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().expect("8")))
            .collect())
    }

    fn one<T: Copy>(name: &str, values: Vec<T>) -> Result<T, CheckpointError> {
        match values[..] {
            [v] => Ok(v),
            _ => Err(invalid(format!(
                "`{name}` holds {} values, not one",
                values.len()
            ))),
        }
    }

    pub fn f64(&mut self, name: &str) -> Result<f64, CheckpointError> {
        let values = self.f64s(name)?;
        Self::one(name, values)
    }

    pub fn u64(&mut self, name: &str) -> Result<u64, CheckpointError> {
        let values = self.u64s(name)?;
        Self::one(name, values)
    }

    pub fn text(&mut self, name: &str) -> Result<String, CheckpointError> {
        let n = self.entry(name, b's')?;
        String::from_utf8(self.take(n)?.to_vec())
            .map_err(|_| invalid(format!("`{name}` is not text")))
    }

    pub fn vectors<const D: usize>(
        &mut self,
        name: &str,
    ) -> Result<Vec<SVector<f64, D>>, CheckpointError> {
        let flat = self.f64s(name)?;
        if flat.len() % D != 0 {
            return Err(invalid(format!("`{name}` is not a list of vectors")));
        }
        Ok(flat
            .chunks_exact(D)
            .map(SVector::<f64, D>::from_column_slice)
            .collect())
    }

    pub fn matrices(&mut self, name: &str) -> Result<Vec<Matrix3<f64>>, CheckpointError> {
        let flat = self.f64s(name)?;
        if flat.len() % 9 != 0 {
            return Err(invalid(format!("`{name}` is not a list of matrices")));
        }
        Ok(flat
            .chunks_exact(9)
            .map(Matrix3::from_column_slice)
            .collect())
    }

    /// Every entry was read.
    pub fn finish(self) -> Result<(), CheckpointError> {
        if self.at == self.bytes.len() {
            Ok(())
        } else {
            Err(invalid(
                "the checkpoint holds entries this geosph does not read",
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_come_back_bit_for_bit_and_damage_is_refused() {
        let dir = std::env::temp_dir().join(format!("geosph-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("state.bin");
        let mut w = Writer::default();
        let values = [0.1 + 0.2, f64::INFINITY, -0.0, f64::MIN_POSITIVE];
        w.f64s("values", &values);
        w.u64("count", 7);
        w.text("name", "slope");
        w.vectors("x", &[SVector::<f64, 2>::new(1.5, -2.5)]);
        std::fs::write(&path, w.into_bytes()).unwrap();
        let mut r = Reader::open(&path).unwrap();
        let back = r.f64s("values").unwrap();
        assert!(back
            .iter()
            .zip(&values)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_eq!(r.u64("count").unwrap(), 7);
        assert!(r.text("wrong").is_err(), "a name out of order is refused");
        // damage one byte: the checksum refuses it
        let mut bytes = std::fs::read(&path).unwrap();
        bytes[20] ^= 1;
        std::fs::write(&path, &bytes).unwrap();
        let err = Reader::open(&path).err().expect("damaged").to_string();
        assert!(err.contains("damaged"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}

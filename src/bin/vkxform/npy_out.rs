//! An N-dimensional float32 `.npy` file written in pieces through an [`OutputFile`], which
//! replaces the output only when every piece has been written.

use crate::CliResult;
use std::io::Write;
use std::path::Path;
use vkxform::io::OutputFile;

/// A `.npy` being written.
pub struct NpyOut {
    file: OutputFile,
    /// Floats still to come.
    left: u64,
}

/// The NPY 1.0 header of a little-endian float32 C-order array of `shape`, padded to 64 bytes.
pub fn header(shape: &[u64]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(u64::to_string).collect();
    let shape = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}");
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// The size of the `.npy` of a float32 array of `shape` (`None` past 2^64 bytes).
pub fn file_bytes(shape: &[u64]) -> Option<u64> {
    let floats = shape.iter().try_fold(1u64, |a, d| a.checked_mul(*d))?;
    floats.checked_mul(4)?.checked_add(header(shape).len() as u64)
}

impl NpyOut {
    /// Starts an array of `shape` in `file`.
    pub fn new(mut file: OutputFile, shape: &[u64]) -> CliResult<NpyOut> {
        let left = shape
            .iter()
            .try_fold(1u64, |a, d| a.checked_mul(*d))
            .ok_or("the array would hold more than 2^64 floats")?;
        file.write_all(&header(shape)).map_err(|e| error(&file, e))?;
        Ok(NpyOut { file, left })
    }

    /// Appends floats (little-endian).
    pub fn write(&mut self, values: &[f32]) -> CliResult {
        self.left = self
            .left
            .checked_sub(values.len() as u64)
            .ok_or("internal error: more values than the array holds")?;
        let res = if cfg!(target_endian = "little") {
            self.file.write_all(bytemuck::cast_slice(values))
        } else {
            values
                .iter()
                .try_for_each(|v| self.file.write_all(&v.to_le_bytes()))
        };
        res.map_err(|e| error(&self.file, e))
    }

    /// Closes the file (flushed and synced), to be committed later.
    pub fn close(mut self) -> CliResult<OutputFile> {
        if self.left != 0 {
            return Err("internal error: fewer values than the array holds".into());
        }
        self.file.close()?;
        Ok(self.file)
    }
}

fn error(file: &OutputFile, e: std::io::Error) -> Box<dyn std::error::Error + Send + Sync> {
    format!(
        "{}: writing the temporary file {}: {e}",
        file.path().display(),
        file.temp_path().display()
    )
    .into()
}

/// Whether `path` names a `.npy` (case-insensitive).
pub fn is_npy(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"))
}

#[cfg(test)]
mod tests {
    #[test]
    fn header_is_aligned_and_parsable() {
        let h = super::header(&[3, 1000, 3]);
        assert_eq!(h.len() % 64, 0);
        assert!(String::from_utf8_lossy(&h).contains("'shape': (3, 1000, 3)"));
        assert_eq!(h[h.len() - 1], b'\n');
        assert_eq!(super::file_bytes(&[3, 1000, 3]), Some(h.len() as u64 + 36_000));
        assert_eq!(super::file_bytes(&[1 << 62, 4]), None);
    }
}

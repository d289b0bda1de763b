//! An N-dimensional float32 `.npy` file written in pieces: into a temporary file beside the
//! output, renamed over it only when every piece has been written, so that a failed or
//! interrupted run leaves no half-written output.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A `.npy` being written.
pub struct NpyOut {
    file: Option<BufWriter<File>>,
    tmp: PathBuf,
    path: PathBuf,
    /// Floats still to come.
    left: u64,
}

/// The NPY 1.0 header of a little-endian float32 C-order array of `shape`, padded to 64 bytes.
fn header(shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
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

impl NpyOut {
    /// Starts `path` for an array of `shape`.
    pub fn create(path: &Path, shape: &[usize]) -> std::io::Result<NpyOut> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        let mut file = BufWriter::with_capacity(1 << 20, File::create(&tmp)?);
        file.write_all(&header(shape))?;
        Ok(NpyOut {
            file: Some(file),
            tmp,
            path: path.to_path_buf(),
            left: shape.iter().map(|d| *d as u64).product(),
        })
    }

    /// Appends floats (little-endian).
    pub fn write(&mut self, values: &[f32]) -> std::io::Result<()> {
        self.left = self.left.checked_sub(values.len() as u64).ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "more values than the array holds",
            )
        })?;
        let file = self.file.as_mut().expect("open until finished");
        if cfg!(target_endian = "little") {
            file.write_all(bytemuck::cast_slice(values))
        } else {
            values.iter().try_for_each(|v| file.write_all(&v.to_le_bytes()))
        }
    }

    /// Flushes, syncs and renames the file over the output.
    pub fn finish(mut self) -> std::io::Result<()> {
        if self.left != 0 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "fewer values than the array holds",
            ));
        }
        let file = self.file.take().expect("open until finished");
        file.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&self.tmp, &self.path)
    }
}

impl Drop for NpyOut {
    fn drop(&mut self) {
        // Not finished: remove the temporary file.
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn header_is_aligned_and_parsable() {
        let h = super::header(&[3, 1000, 3]);
        assert_eq!(h.len() % 64, 0);
        assert!(String::from_utf8_lossy(&h).contains("'shape': (3, 1000, 3)"));
        assert_eq!(h[h.len() - 1], b'\n');
    }
}

//! Reading glTF accessors with every byte range checked: element type and component type as
//! the use requires, strided buffer views, accessors without a view (zeros), and sparse
//! accessors. Normalised integers convert to floats as the glTF specification says.

use gltf::accessor::{DataType, Dimensions};

/// Why an accessor cannot be read, for the caller to place (which accessor, which use).
pub(crate) type Reason = String;

/// The bytes of a model's buffers, and how far accessors without a buffer view may expand.
pub(crate) struct Data {
    /// Every buffer, each its `byteLength` long.
    pub buffers: Vec<Vec<u8>>,
    /// Most components (of 4 bytes each once read) an accessor without a buffer view may have.
    pub zeros_limit: usize,
}

impl Data {
    /// `buffers` of a model whose file and buffers are `input` bytes in all: an accessor
    /// without a buffer view (zeros, then its sparse values) may expand to 1 MiB plus 64
    /// bytes per input byte, so that a small file cannot claim gigabytes.
    pub(crate) fn new(buffers: Vec<Vec<u8>>, input: usize) -> Data {
        let bytes = (1usize << 20).saturating_add(input.saturating_mul(64));
        Data {
            buffers,
            zeros_limit: bytes / 4,
        }
    }
}

fn components(d: Dimensions) -> usize {
    match d {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 | Dimensions::Mat2 => 4,
        Dimensions::Mat3 => 9,
        Dimensions::Mat4 => 16,
    }
}

fn size_of(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

/// The bytes of `view` inside its buffer.
fn view_bytes<'b>(view: &gltf::buffer::View<'_>, buffers: &'b [Vec<u8>]) -> Result<&'b [u8], Reason> {
    let buffer = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("buffer view {} names a missing buffer", view.index()))?;
    let end = view.offset().checked_add(view.length());
    end.and_then(|end| buffer.get(view.offset()..end))
        .ok_or_else(|| format!("buffer view {} runs past its buffer", view.index()))
}

/// `count` elements of `n` components of type `t` starting `offset` bytes into `bytes`,
/// `stride` bytes apart, each component read by `read`.
fn elements<T>(
    bytes: &[u8],
    offset: usize,
    stride: usize,
    count: usize,
    n: usize,
    t: DataType,
    read: &dyn Fn(&[u8], DataType) -> T,
) -> Result<Vec<T>, Reason> {
    let elem = n * size_of(t);
    if count == 0 {
        return Ok(Vec::new());
    }
    if stride < elem {
        return Err(format!(
            "elements of {elem} bytes cannot be {stride} bytes apart (byteStride smaller than the element)"
        ));
    }
    let last = stride
        .checked_mul(count - 1)
        .and_then(|x| x.checked_add(offset))
        .and_then(|x| x.checked_add(elem));
    if last.is_none_or(|end| end > bytes.len()) {
        return Err(format!(
            "{count} elements of {elem} bytes, {stride} apart from byte {offset}, run past the {} bytes of the buffer view",
            bytes.len()
        ));
    }
    let mut out = Vec::with_capacity(count * n);
    for e in 0..count {
        let at = offset + e * stride;
        for c in 0..n {
            let s = size_of(t);
            out.push(read(&bytes[at + c * s..at + (c + 1) * s], t));
        }
    }
    Ok(out)
}

fn float(b: &[u8], t: DataType, normalized: bool) -> f32 {
    let raw = match t {
        DataType::F32 => return f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        DataType::I8 => f32::from(b[0] as i8),
        DataType::U8 => f32::from(b[0]),
        DataType::I16 => f32::from(i16::from_le_bytes([b[0], b[1]])),
        DataType::U16 => f32::from(u16::from_le_bytes([b[0], b[1]])),
        DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
    };
    if !normalized {
        return raw;
    }
    // glTF 2.0, 3.11: c / 127, c / 255, c / 32767, c / 65535, signed ones at least -1.
    match t {
        DataType::I8 => (raw / 127.0).max(-1.0),
        DataType::U8 => raw / 255.0,
        DataType::I16 => (raw / 32767.0).max(-1.0),
        DataType::U16 => raw / 65535.0,
        _ => raw,
    }
}

fn uint(b: &[u8], t: DataType) -> u32 {
    match t {
        DataType::U8 => u32::from(b[0]),
        DataType::U16 => u32::from(u16::from_le_bytes([b[0], b[1]])),
        _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
    }
}

/// Reads `a` as `count * n` components with `read`, after checking its type against `dims`
/// and `types` (the component types the use allows).
fn read<T: Copy + Default>(
    a: &gltf::Accessor<'_>,
    data: &Data,
    dims: Dimensions,
    types: &[DataType],
    read: &dyn Fn(&[u8], DataType) -> T,
) -> Result<Vec<T>, Reason> {
    let t = a.data_type();
    if a.dimensions() != dims {
        return Err(format!("is {:?}, expected {dims:?}", a.dimensions()));
    }
    if !types.contains(&t) {
        return Err(format!("has components of type {t:?}, expected one of {types:?}"));
    }
    let n = components(dims);
    let count = a.count();
    let buffers = &data.buffers[..];
    let mut out = match a.view() {
        Some(view) => {
            let bytes = view_bytes(&view, buffers)?;
            let stride = view.stride().unwrap_or(n * size_of(t));
            elements(bytes, a.offset(), stride, count, n, t, read)?
        }
        None => {
            let total = count.checked_mul(n).filter(|c| *c <= data.zeros_limit);
            let Some(total) = total else {
                return Err(format!(
                    "has no buffer view: its {count} elements of zeros would take more than the {} bytes \
                     the model's size allows (1 MiB + 64 per byte of the file and its buffers)",
                    4 * data.zeros_limit
                ));
            };
            vec![T::default(); total]
        }
    };
    if let Some(sparse) = a.sparse() {
        let k = sparse.count();
        let iv = sparse.indices();
        let it = match iv.index_type() {
            gltf::accessor::sparse::IndexType::U8 => DataType::U8,
            gltf::accessor::sparse::IndexType::U16 => DataType::U16,
            gltf::accessor::sparse::IndexType::U32 => DataType::U32,
        };
        let ibytes = view_bytes(&iv.view(), buffers)?;
        let indices = elements(ibytes, iv.offset(), size_of(it), k, 1, it, &|b, t| uint(b, t))?;
        let vv = sparse.values();
        let vbytes = view_bytes(&vv.view(), buffers)?;
        let values = elements(vbytes, vv.offset(), n * size_of(t), k, n, t, read)?;
        for (s, &i) in indices.iter().enumerate() {
            let i = i as usize;
            if i >= count || (s > 0 && indices[s - 1] as usize >= i) {
                return Err(format!(
                    "sparse index {i} (entry {s}) is out of range or not increasing"
                ));
            }
            out[i * n..(i + 1) * n].copy_from_slice(&values[s * n..(s + 1) * n]);
        }
    }
    Ok(out)
}

/// Floats: `F32`, or normalised integers of the `normalized` types the use allows.
pub(crate) fn floats(
    a: &gltf::Accessor<'_>,
    data: &Data,
    dims: Dimensions,
    normalized_types: &[DataType],
) -> Result<Vec<f32>, Reason> {
    let t = a.data_type();
    if t != DataType::F32 && !(a.normalized() && normalized_types.contains(&t)) {
        return Err(if normalized_types.contains(&t) {
            format!("has {t:?} components that are not normalized")
        } else {
            format!("has components of type {t:?}, expected F32")
        });
    }
    let norm = a.normalized();
    let values = read(a, data, dims, &[t], &|b, t| float(b, t, norm))?;
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(format!(
            "component {} of element {} is {}",
            i % components(dims),
            i / components(dims),
            values[i]
        ));
    }
    Ok(values)
}

/// Unsigned integers of the given types (not normalised).
pub(crate) fn uints(
    a: &gltf::Accessor<'_>,
    data: &Data,
    dims: Dimensions,
    types: &[DataType],
) -> Result<Vec<u32>, Reason> {
    if a.normalized() {
        return Err("is normalized, expected integers".into());
    }
    read(a, data, dims, types, &|b, t| uint(b, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalised_integers_follow_the_specification() {
        assert_eq!(float(&[255], DataType::U8, true), 1.0);
        assert_eq!(float(&[0x80], DataType::I8, true), -1.0);
        assert_eq!(float(&[0xFF, 0x7F], DataType::I16, true), 1.0);
        assert_eq!(float(&[0xFF, 0xFF], DataType::U16, true), 1.0);
        assert_eq!(float(&[0, 0, 0x80, 0x3F], DataType::F32, false), 1.0);
    }

    #[test]
    fn strided_elements_and_bounds() {
        let bytes: Vec<u8> = (0..20).collect();
        let got = elements(&bytes, 2, 6, 3, 2, DataType::U8, &|b, t| uint(b, t)).unwrap();
        assert_eq!(got, [2, 3, 8, 9, 14, 15]);
        assert!(elements(&bytes, 2, 6, 4, 2, DataType::U8, &|b, t| uint(b, t)).is_err());
        assert!(elements(&bytes, usize::MAX, 6, 2, 2, DataType::U8, &|b, t| uint(b, t)).is_err());
        assert!(elements(&bytes, 0, 6, 0, 2, DataType::U8, &|b, t| uint(b, t))
            .unwrap()
            .is_empty());
    }
}

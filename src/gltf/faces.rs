//! The triangles of the merged mesh: every primitive's indices (or its vertices in order when
//! it has none), triangle strips and fans unrolled, offset by where the primitive's vertices
//! start in the merged mesh. Points and lines have no faces.

use crate::gltf::accessor::{uints, Data};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};

/// Why the faces of a primitive cannot be read, with the primitive's description.
pub(crate) type Failure = (String, String);

/// Triangles of the meshes in merge order (instance by instance, primitive by primitive),
/// indexing the merged vertices. `what` describes a primitive for errors.
pub(crate) fn merged<'a>(
    meshes: impl Iterator<Item = gltf::Mesh<'a>>,
    buffers: &Data,
    what: impl Fn(&gltf::Mesh<'_>, &gltf::Primitive<'_>) -> String,
) -> Result<Vec<[u32; 3]>, Failure> {
    let mut out = Vec::new();
    let mut base = 0usize;
    for mesh in meshes {
        for p in mesh.primitives() {
            let n = p.get(&Semantic::Positions).map_or(0, |a| a.count());
            let fail = |r: String| (what(&mesh, &p), r);
            let indices: Vec<u32> = match p.indices() {
                Some(a) => uints(
                    &a,
                    buffers,
                    Dimensions::Scalar,
                    &[DataType::U8, DataType::U16, DataType::U32],
                )
                .map_err(|r| fail(format!("accessor {} (indices) {r}", a.index())))?,
                None => {
                    (0..u32::try_from(n).map_err(|_| fail("has more than 2^32 vertices".into()))?).collect()
                }
            };
            if let Some((k, i)) = indices.iter().enumerate().find(|(_, &i)| i as usize >= n) {
                return Err(fail(format!("index {k} is {i}, past its {n} vertices")));
            }
            let offset = |t: [u32; 3]| -> Result<[u32; 3], Failure> {
                let mut o = [0u32; 3];
                for (d, s) in o.iter_mut().zip(t) {
                    *d = u32::try_from(base + s as usize)
                        .map_err(|_| fail("the merged mesh has more than 2^32 vertices".into()))?;
                }
                Ok(o)
            };
            for t in triangles(p.mode(), &indices) {
                out.push(offset(t)?);
            }
            base += n;
        }
    }
    Ok(out)
}

/// The triangles of one primitive's index list in `mode`, with glTF's winding (strips
/// alternate, so that every triangle keeps the first one's orientation). Degenerate
/// triangles of strips and fans (two equal corners, used to join strips) are left out.
fn triangles(mode: Mode, ix: &[u32]) -> Vec<[u32; 3]> {
    let distinct = |t: &[u32; 3]| t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
    match mode {
        Mode::Triangles => ix.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (2..ix.len())
            .map(|i| {
                if i % 2 == 0 {
                    [ix[i - 2], ix[i - 1], ix[i]]
                } else {
                    [ix[i - 1], ix[i - 2], ix[i]]
                }
            })
            .filter(distinct)
            .collect(),
        Mode::TriangleFan => (2..ix.len())
            .map(|i| [ix[0], ix[i - 1], ix[i]])
            .filter(distinct)
            .collect(),
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_unroll_with_one_winding() {
        assert_eq!(
            triangles(Mode::Triangles, &[0, 1, 2, 2, 1, 3, 9]),
            [[0, 1, 2], [2, 1, 3]]
        );
        assert_eq!(
            triangles(Mode::TriangleStrip, &[0, 1, 2, 3, 3, 4]),
            [[0, 1, 2], [2, 1, 3]]
        );
        assert_eq!(
            triangles(Mode::TriangleFan, &[0, 1, 2, 3]),
            [[0, 1, 2], [0, 2, 3]]
        );
        assert!(triangles(Mode::Lines, &[0, 1, 2, 3]).is_empty());
        assert!(triangles(Mode::TriangleStrip, &[0, 1]).is_empty());
    }
}

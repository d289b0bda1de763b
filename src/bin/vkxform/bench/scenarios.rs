//! The table of benchmark scenarios: each one's name in `--op` (stable), the registered
//! operation it measures (accepted in `--op` too, and the key by which an operation's entry
//! in the registry names its scenario), the function that measures it, and the sizes it can
//! run: the host memory it needs per item, its largest binding per item, the groups its items
//! come in, and its limits.

use super::measure::Row;
use super::{character, device, layouts, sampling, spherical, transforms};
use crate::CliResult;
use vkxform::Gpu;

/// Measures a scenario: `(gpu, n, runs, rows)`, appending one row per path.
pub(crate) type Run = fn(&Gpu, usize, usize, &mut Vec<Row>) -> CliResult;

/// A benchmark scenario.
pub(crate) struct Scenario {
    /// Its name in `--op`.
    pub(crate) name: &'static str,
    /// The registered operation it measures (`""` where it measures none).
    pub(crate) operation: &'static str,
    pub(crate) run: Run,
    /// Host memory one item needs at the peak of a run: inputs, the device result, the CPU
    /// outputs, the memcpy ceiling's buffers and the device buffers (host memory too on a CPU
    /// device such as lavapipe).
    pub(crate) bytes_per_item: u64,
    /// Host memory it needs whatever n is.
    pub(crate) fixed_bytes: u64,
    /// Bytes per item of its largest device binding (0: nothing moves).
    pub(crate) binding_bytes: u64,
    /// Its items come in whole groups of this many (times for every track, joints of a pose).
    pub(crate) granule: usize,
    /// Fewest items it runs, and why.
    pub(crate) min_n: Option<(usize, &'static str)>,
    /// Most items it runs whatever the memory, and why.
    pub(crate) max_n: Option<(usize, &'static str)>,
}

impl Scenario {
    /// The defaults of a scenario of single items (96 bytes of host memory per item at the
    /// peak, a 12-byte binding).
    const fn items(name: &'static str, operation: &'static str, run: Run) -> Scenario {
        Scenario {
            name,
            operation,
            run,
            bytes_per_item: 96,
            fixed_bytes: 0,
            binding_bytes: 12,
            granule: 1,
            min_n: None,
            max_n: None,
        }
    }

    const fn memory(self, bytes_per_item: u64, binding_bytes: u64) -> Scenario {
        Scenario {
            bytes_per_item,
            binding_bytes,
            ..self
        }
    }

    const fn groups(self, granule: usize) -> Scenario {
        Scenario { granule, ..self }
    }
}

/// Matrices of 64 bytes one storage binding holds on every Vulkan device (the guaranteed
/// `maxStorageBufferRange` of 2^27 bytes), in whole characters of 64 joints.
const SEQUENCE_MAX_N: usize = (1 << 27) / 64 / 64 * 64;

/// Every scenario, in the order `--op all` runs them. `copy` measures no operation but the
/// device's own copy, the bandwidth ceiling; `submit` the floor of every call.
pub(crate) static SCENARIOS: &[Scenario] = &[
    Scenario::items("affine", "transform_points", transforms::affine),
    Scenario::items("rotate", "rotate_vectors", transforms::rotate),
    Scenario::items("affine_vec4", "transform_points_a", layouts::affine_vec4).memory(144, 16),
    Scenario::items("affine_soa", "transform_points_soa", layouts::affine_soa).memory(96, 4),
    Scenario::items("rotate_vec4", "rotate_vectors_a", layouts::rotate_vec4).memory(144, 16),
    Scenario::items("rotate_soa", "rotate_vectors_soa", layouts::rotate_soa).memory(96, 4),
    Scenario::items("rigid", "transform_points_rigid_each", transforms::rigid).memory(180, 16),
    Scenario::items("slerp", "slerp_each", transforms::slerp).memory(188, 16),
    Scenario {
        fixed_bytes: SAMPLE_TRACKS_BYTES,
        min_n: Some((
            sampling::TRACKS,
            "one sample time for every one of its 1,000 tracks",
        )),
        ..Scenario::items("sample", "sample_tracks", sampling::even)
            .memory(112, 16)
            .groups(sampling::TRACKS)
    },
    Scenario {
        fixed_bytes: SAMPLE_TRACKS_BYTES,
        min_n: Some((
            sampling::TRACKS,
            "one sample time for every one of its 1,000 tracks",
        )),
        ..Scenario::items("sample_uneven", "sample_tracks", sampling::uneven)
            .memory(112, 16)
            .groups(sampling::TRACKS)
    },
    Scenario::items("spherical", "cartesian_to_spherical", spherical::spherical),
    Scenario::items("copy", "", device::copy),
    Scenario::items("submit", "", device::submit).memory(0, 0),
    Scenario::items("skin", "skin_uploaded_points", character::skin).memory(160, 16),
    Scenario::items("hierarchy", "local_to_model", character::hierarchy)
        .memory(400, 64)
        .groups(100),
    Scenario::items("clip", "evaluate_clip", character::clip)
        .memory(120, 12)
        .groups(100),
    Scenario::items("clip_joints", "evaluate_clip_joints", character::clip_joints)
        .memory(800, 64)
        .groups(100),
    Scenario {
        max_n: Some((
            SEQUENCE_MAX_N,
            "a recorded sequence binds each result whole, and one binding holds 2^27 bytes on \
             every device",
        )),
        ..Scenario::items("sequence", "", character::sequence)
            .memory(400, 64)
            .groups(64)
    },
];

/// Memory the sampling scenarios' tracks need whatever `n` is (1,000 x 1,000 keys).
const SAMPLE_TRACKS_BYTES: u64 = 64_000_000;

/// The scenario called `name`, by its own name or by the registered operation it measures.
pub(crate) fn scenario(name: &str) -> Option<&'static Scenario> {
    SCENARIOS
        .iter()
        .find(|s| s.name == name || (!s.operation.is_empty() && s.operation == name))
}

/// The scenarios `--op` names (scenario or operation names, comma-separated, or `all`), and
/// whether they were named one by one.
pub(crate) fn chosen(op: &str) -> CliResult<(Vec<&'static Scenario>, bool)> {
    if op == "all" {
        return Ok((SCENARIOS.iter().collect(), false));
    }
    let mut out: Vec<&'static Scenario> = Vec::new();
    for name in op.split(',').map(str::trim) {
        let s = scenario(name).ok_or_else(|| {
            let known: Vec<&str> = SCENARIOS.iter().map(|s| s.name).collect();
            format!(
                "--op: unknown operation `{name}` (known: {}, all)",
                known.join(", ")
            )
        })?;
        if !out.iter().any(|o| o.name == s.name) {
            out.push(s);
        }
    }
    Ok((out, true))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every scenario measures a registered operation (by its registry name), every name is
    /// unique, and each one is found by its name.
    #[test]
    fn scenarios_measure_registered_operations() {
        for s in SCENARIOS {
            assert!(
                s.operation.is_empty() || vkxform::OPERATIONS.iter().any(|o| o.name == s.operation),
                "scenario `{}` names `{}`, which is not registered",
                s.name,
                s.operation
            );
            assert_eq!(SCENARIOS.iter().filter(|t| t.name == s.name).count(), 1);
            assert_eq!(scenario(s.name).map(|f| f.name), Some(s.name));
        }
        assert_eq!(SEQUENCE_MAX_N, 2_097_152);
    }
}

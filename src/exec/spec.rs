//! What the executor needs to know of a kernel, declared once per kernel by its operation file:
//! the shader, the binding table (binding = position + 1; 0 is the status buffer), the
//! checks it reports through the status buffer, and how many items one invocation handles.
//!
//! The table is the single owner of binding numbers: operations name bindings, never number
//! them, and a test reflects every shader's SPIR-V to check that its declarations match.
//!
//! Uniform bindings ([`Role::Uniform`]) come last in a table and are numbered from
//! [`UNIFORM_BASE`], after every storage binding the shared layout can hold.

/// What a binding holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Role {
    /// Streamed per item, read.
    Input,
    /// Streamed per item, written.
    Output,
    /// Bound whole for every item (e.g. keyframe tracks).
    Constant,
    /// Bound whole for every item through a uniform buffer, at most `maxUniformBufferRange`
    /// bytes: where each invocation reads its own index (a gather), CPU devices load from a
    /// uniform buffer without the per-lane bounds-checked loop of a storage buffer (skinning
    /// palettes on lavapipe: about 3x cheaper).
    Uniform,
}

/// Binding number of a kernel's first uniform binding.
pub(crate) const UNIFORM_BASE: u32 = 16;

/// Most uniform bindings a kernel may declare.
pub(crate) const MAX_UNIFORMS: u32 = 2;

/// One storage binding of a kernel.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BindingSpec {
    /// The name of the binding's array in the shader.
    pub(crate) name: &'static str,
    /// What it holds.
    pub(crate) role: Role,
    /// Bytes of one item of a streamed binding; 0 where a mode chooses it (or a constant).
    pub(crate) stride: usize,
}

/// One per-item check a kernel reports through the status buffer: slot `k` of the buffer
/// holds the lowest item index for which check `k` failed.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CheckSpec {
    /// The binding whose item is at fault; the error names the argument bound there.
    pub(crate) binding: &'static str,
    /// Why the item is rejected.
    pub(crate) reason: &'static str,
    /// Formats the offending item for the message, where its value helps.
    pub(crate) show: Option<fn(&[u8]) -> String>,
}

/// Most checks one kernel may report (slots in the status buffer).
pub(crate) const MAX_CHECKS: usize = 4;

/// A compute kernel.
#[derive(Debug)]
pub(crate) struct KernelSpec {
    /// The shader's file stem in `shaders/ops/`.
    pub(crate) name: &'static str,
    /// SPIR-V of the wide and the lane variant with descriptors, then the same two with
    /// buffer device addresses.
    pub(crate) spirv: [&'static [u8]; 4],
    /// Bindings 1.. in order.
    pub(crate) bindings: &'static [BindingSpec],
    /// Checks by status slot.
    pub(crate) checks: &'static [CheckSpec],
    /// Items one invocation of the wide variant handles (the lane variant handles one).
    pub(crate) wide_items: u32,
    /// Bytes of the kernel's push parameters (after the header, and with buffer device
    /// addresses after the addresses).
    pub(crate) params: usize,
}

/// The SPIR-V of every variant of `shaders/ops/NAME.comp`, compiled by `build.rs`.
macro_rules! spirv {
    ($name:literal) => {
        [
            include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".wide.spv")).as_slice(),
            include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".lane.spv")).as_slice(),
            include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".wide.bda.spv")).as_slice(),
            include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".lane.bda.spv")).as_slice(),
        ]
    };
}
pub(crate) use spirv;

/// A streamed input binding of `stride` bytes per item.
pub(crate) const fn input(name: &'static str, stride: usize) -> BindingSpec {
    BindingSpec {
        name,
        role: Role::Input,
        stride,
    }
}

/// A streamed output binding of `stride` bytes per item.
pub(crate) const fn output(name: &'static str, stride: usize) -> BindingSpec {
    BindingSpec {
        name,
        role: Role::Output,
        stride,
    }
}

/// A constant binding, bound whole.
pub(crate) const fn constant(name: &'static str) -> BindingSpec {
    BindingSpec {
        name,
        role: Role::Constant,
        stride: 0,
    }
}

/// A uniform binding, bound whole (last in a table).
pub(crate) const fn uniform(name: &'static str) -> BindingSpec {
    BindingSpec {
        name,
        role: Role::Uniform,
        stride: 0,
    }
}

/// A check on the item of binding `binding`.
pub(crate) const fn check(binding: &'static str, reason: &'static str) -> CheckSpec {
    CheckSpec {
        binding,
        reason,
        show: None,
    }
}

const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

impl KernelSpec {
    /// The binding number of `name`. In a `const` context a name the kernel lacks fails the
    /// build.
    pub(crate) const fn binding(&self, name: &str) -> u32 {
        let mut i = 0;
        let mut uniforms = 0;
        while i < self.bindings.len() {
            let uniform = matches!(self.bindings[i].role, Role::Uniform);
            if same(self.bindings[i].name, name) {
                return if uniform {
                    UNIFORM_BASE + uniforms
                } else {
                    i as u32 + 1
                };
            }
            if uniform {
                uniforms += 1;
            }
            i += 1;
        }
        panic!("the kernel has no binding of that name");
    }

    /// Address slots in the push constants with buffer device addresses: one per binding and
    /// the status buffer, rounded up to even so that the parameters stay 16-byte aligned (as
    /// `build.rs` sizes `VKX_ADDRESSES`).
    pub(crate) fn address_slots(&self) -> usize {
        (self.storage_bindings() + 2) / 2 * 2
    }

    /// Byte offset of the parameters in the push constants, with addresses or without.
    pub(crate) fn params_offset(&self, device_address: bool) -> usize {
        16 + if device_address {
            8 * self.address_slots()
        } else {
            0
        }
    }

    /// Whether the kernel can run with buffer device addresses: it reads no uniform buffer
    /// (those stay descriptors, which CPU devices gather from faster), and its addresses and
    /// parameters fit the 128 push-constant bytes together.
    pub(crate) fn fits_device_address(&self) -> bool {
        !self.bindings.iter().any(|b| b.role == Role::Uniform)
            && self.params_offset(true) + self.params <= 128
    }

    /// The spec of binding `b` (1.., or a uniform binding from [`UNIFORM_BASE`]).
    pub(crate) fn binding_spec(&self, b: u32) -> Option<&BindingSpec> {
        if b >= UNIFORM_BASE {
            return self
                .bindings
                .iter()
                .filter(|s| s.role == Role::Uniform)
                .nth((b - UNIFORM_BASE) as usize);
        }
        self.bindings
            .get((b as usize).checked_sub(1)?)
            .filter(|s| s.role != Role::Uniform)
    }

    /// Storage bindings of the table (status buffer not counted).
    pub(crate) fn storage_bindings(&self) -> usize {
        self.bindings.iter().filter(|b| b.role != Role::Uniform).count()
    }

    /// The binding number each check is about.
    pub(crate) fn check_binding(&self, check: usize) -> Option<u32> {
        let c = self.checks.get(check)?;
        self.bindings
            .iter()
            .find(|b| b.name == c.binding)
            .map(|b| self.binding(b.name))
    }
}

/// The typed modes of a kernel, as the values of its mode specialization constants
/// (`constant_id` 1 to 4; id 0 is the local size). All zero is every kernel's default mode.
pub(crate) trait Modes {
    /// The four constant values.
    fn values(&self) -> [u32; 4];
}

impl Modes for () {
    fn values(&self) -> [u32; 4] {
        [0; 4]
    }
}

#[cfg(test)]
pub(crate) mod reflect {
    //! A small SPIR-V reader: the storage-buffer bindings a shader declares, by the name of the
    //! array in each block, with their access.

    const OP_NAME: u32 = 5;
    const OP_MEMBER_NAME: u32 = 6;
    const OP_TYPE_POINTER: u32 = 32;
    const OP_VARIABLE: u32 = 59;
    const OP_DECORATE: u32 = 71;
    const OP_MEMBER_DECORATE: u32 = 72;
    const DECORATION_BINDING: u32 = 33;
    const DECORATION_NON_WRITABLE: u32 = 24;
    const DECORATION_NON_READABLE: u32 = 25;
    const STORAGE_CLASS_STORAGE_BUFFER: u32 = 12;
    const STORAGE_CLASS_UNIFORM: u32 = 2;

    /// One declared binding.
    #[derive(Debug, Clone, PartialEq, Eq)]
    pub(crate) struct Declared {
        pub(crate) binding: u32,
        /// Name of the block's first member (the array).
        pub(crate) member: String,
        pub(crate) readonly: bool,
        pub(crate) writeonly: bool,
    }

    fn string(words: &[u32]) -> String {
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        let end = bytes.iter().position(|b| *b == 0).unwrap_or(bytes.len());
        String::from_utf8_lossy(&bytes[..end]).into_owned()
    }

    /// Every storage buffer of set 0 the module declares.
    pub(crate) fn storage_buffers(bytes: &[u8]) -> Vec<Declared> {
        let words: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        assert_eq!(words[0], 0x0723_0203, "not SPIR-V");
        use std::collections::HashMap;
        let mut member_names: HashMap<u32, String> = HashMap::new();
        let mut member_flags: HashMap<u32, (bool, bool)> = HashMap::new();
        let mut bindings: HashMap<u32, u32> = HashMap::new();
        let mut pointers: HashMap<u32, u32> = HashMap::new();
        let mut vars: Vec<(u32, u32)> = Vec::new();
        let mut i = 5;
        while i < words.len() {
            let (count, op) = ((words[i] >> 16) as usize, words[i] & 0xffff);
            let ins = &words[i..i + count.max(1)];
            match op {
                OP_MEMBER_NAME if ins[2] == 0 => {
                    member_names.insert(ins[1], string(&ins[3..]));
                }
                OP_DECORATE if ins[2] == DECORATION_BINDING => {
                    bindings.insert(ins[1], ins[3]);
                }
                OP_MEMBER_DECORATE if ins[2] == 0 => {
                    let e = member_flags.entry(ins[1]).or_default();
                    e.0 |= ins[3] == DECORATION_NON_WRITABLE;
                    e.1 |= ins[3] == DECORATION_NON_READABLE;
                }
                OP_TYPE_POINTER
                    if ins[2] == STORAGE_CLASS_STORAGE_BUFFER || ins[2] == STORAGE_CLASS_UNIFORM =>
                {
                    pointers.insert(ins[1], ins[3]);
                }
                OP_VARIABLE => vars.push((ins[2], ins[1])),
                OP_NAME => {}
                _ => {}
            }
            i += count.max(1);
        }
        let mut out: Vec<Declared> = vars
            .into_iter()
            .filter_map(|(var, ptr)| {
                let block = *pointers.get(&ptr)?;
                let binding = *bindings.get(&var)?;
                let (readonly, writeonly) = member_flags.get(&block).copied().unwrap_or_default();
                Some(Declared {
                    binding,
                    member: member_names.get(&block).cloned().unwrap_or_default(),
                    readonly,
                    writeonly,
                })
            })
            .collect();
        out.sort_by_key(|d| d.binding);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::reflect::storage_buffers;
    use super::Role;

    /// Every kernel's shader declares exactly the bindings of its table, by name, at the
    /// numbers the table gives, readonly where the table reads, in both variants.
    #[test]
    fn shader_bindings_match_the_kernel_tables() {
        let kernels = crate::ops::kernels();
        assert!(kernels.len() >= 9, "{} kernels registered", kernels.len());
        for k in kernels {
            // Kernels that run with device addresses bind no descriptor in those variants.
            for spirv in k.spirv[2..].iter().filter(|_| k.fits_device_address()) {
                let declared = storage_buffers(spirv);
                assert!(
                    declared.is_empty(),
                    "{}: the device-address variant binds {declared:?}",
                    k.name
                );
            }
            let mut highest = 0;
            for (variant, spirv) in ["wide", "lane"].iter().zip(k.spirv) {
                let declared = storage_buffers(spirv);
                highest = declared
                    .iter()
                    .map(|d| d.binding)
                    .filter(|b| *b < super::UNIFORM_BASE)
                    .max()
                    .unwrap_or(0)
                    .max(highest);
                let status = declared.iter().find(|d| d.binding == 0);
                assert!(
                    status.is_some(),
                    "{} ({variant}): no status buffer at binding 0",
                    k.name
                );
                for d in declared.iter().filter(|d| d.binding > 0) {
                    let spec = k.binding_spec(d.binding).unwrap_or_else(|| {
                        panic!(
                            "{} ({variant}): binding {} ({}) is not in the table",
                            k.name, d.binding, d.member
                        )
                    });
                    assert_eq!(
                        spec.name, d.member,
                        "{} ({variant}): binding {} is `{}` in the shader",
                        k.name, d.binding, d.member
                    );
                    match spec.role {
                        // Uniform blocks are read-only by nature, not by decoration.
                        Role::Uniform => {}
                        Role::Input | Role::Constant => {
                            assert!(
                                d.readonly,
                                "{} ({variant}): `{}` must be readonly",
                                k.name, d.member
                            )
                        }
                        Role::Output => {
                            assert!(!d.readonly, "{} ({variant}): `{}` is written", k.name, d.member)
                        }
                    }
                }
                for (i, spec) in k.bindings.iter().enumerate() {
                    let b = k.binding(spec.name);
                    if spec.role == Role::Uniform {
                        assert!(
                            k.bindings[i..].iter().all(|s| s.role == Role::Uniform),
                            "{}: uniform bindings come last",
                            k.name
                        );
                    } else {
                        assert_eq!(b, i as u32 + 1);
                    }
                    // A variant may leave a binding out (e.g. the lane variant reads packed
                    // floats where the wide one reads vec4), but never declares it elsewhere.
                    if let Some(d) = declared.iter().find(|d| d.member == spec.name) {
                        assert_eq!(d.binding, b, "{} ({variant}): `{}`", k.name, spec.name);
                    }
                }
                assert!(
                    k.bindings.iter().filter(|s| s.role == Role::Uniform).count() as u32
                        <= super::MAX_UNIFORMS
                );
                for c in k.checks {
                    assert!(
                        k.bindings.iter().any(|b| b.name == c.binding),
                        "{}: check on unknown binding `{}`",
                        k.name,
                        c.binding
                    );
                }
                assert!(k.checks.len() <= super::MAX_CHECKS);
            }
            // The address slots the host fills are the ones the shaders declare.
            assert_eq!(
                highest as usize,
                k.storage_bindings(),
                "{}: highest binding",
                k.name
            );
        }
    }

    /// The reader sees a binding that a test shader declares, so the check above can fail.
    #[test]
    fn reflection_reads_names_bindings_and_access() {
        let affine = crate::ops::affine::AFFINE;
        let d = storage_buffers(affine.spirv[0]);
        let names: Vec<(u32, &str, bool)> = d
            .iter()
            .map(|d| (d.binding, d.member.as_str(), d.readonly))
            .collect();
        assert_eq!(
            names,
            [(0, "first_bad", false), (1, "src", true), (2, "dst", false)]
        );
    }
}

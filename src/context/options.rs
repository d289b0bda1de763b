//! How a [`crate::Gpu`] is created: device choice, validation, memory budget, timeouts, variants.

use std::time::Duration;

/// Default working-set budget: device memory one `Gpu` may hold for streaming, in bytes.
pub const DEFAULT_MEMORY_BUDGET: u64 = 256 << 20;
/// Default limit on any single host wait for the device.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(60);
/// Default workgroup size (`local_size_x`, a specialization constant).
pub const DEFAULT_LOCAL_SIZE: u32 = 256;

/// Which physical device to use, given explicitly or through `VKXFORM_DEVICE`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DeviceSelector {
    /// Position in the order `vkEnumeratePhysicalDevices` returns (as `vkxform info` lists them).
    Index(usize),
    /// Case-insensitive substring of the device name.
    Name(String),
    /// The device UUID (`VkPhysicalDeviceIDProperties::deviceUUID`): 32 lowercase hex digits.
    /// On NVIDIA it is the UUID that `nvidia-smi -L` and CUDA report (`GPU-...`).
    Uuid(String),
    /// The PCI address (`VK_EXT_pci_bus_info`), as `nvidia-smi` and `lspci -D` print it.
    Pci(PciAddress),
}

impl std::fmt::Display for DeviceSelector {
    /// As `VKXFORM_DEVICE` spells it: `1`, `"llvm"`, `uuid:...`, `pci:0000:3b:00.0`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeviceSelector::Index(i) => write!(f, "index {i}"),
            DeviceSelector::Name(n) => write!(f, "name {n:?}"),
            DeviceSelector::Uuid(u) => write!(f, "uuid:{u}"),
            DeviceSelector::Pci(p) => write!(f, "pci:{p}"),
        }
    }
}

/// A PCI address: domain, bus, device and function (`0000:3b:00.0`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PciAddress {
    /// PCI domain (segment).
    pub domain: u32,
    /// Bus number.
    pub bus: u32,
    /// Device number.
    pub device: u32,
    /// Function number.
    pub function: u32,
}

impl std::fmt::Display for PciAddress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:04x}:{:02x}:{:02x}.{:x}",
            self.domain, self.bus, self.device, self.function
        )
    }
}

impl PciAddress {
    /// Parses `DOMAIN:BUS:DEVICE.FUNCTION` or `BUS:DEVICE.FUNCTION` (hex; domain 0 when left
    /// out), e.g. `0000:3b:00.0`, or `00000000:3B:00.0` as `nvidia-smi` prints it.
    pub fn parse(s: &str) -> Option<Self> {
        let s = s.trim();
        let (rest, function) = s.rsplit_once('.')?;
        let parts: Vec<&str> = rest.split(':').collect();
        let (domain, bus, device) = match parts.as_slice() {
            [d, b, v] => (*d, *b, *v),
            [b, v] => ("0", *b, *v),
            _ => return None,
        };
        let hex = |x: &str, max: u32| {
            u32::from_str_radix(x, 16)
                .ok()
                .filter(|v| !x.is_empty() && *v <= max)
        };
        Some(PciAddress {
            domain: hex(domain, u32::MAX)?,
            bus: hex(bus, 0xff)?,
            device: hex(device, 0x1f)?,
            function: hex(function, 0x7)?,
        })
    }
}

/// `uuid` as 32 lowercase hex digits: dashes, a `GPU-` prefix and case are ignored.
pub(crate) fn normalize_uuid(uuid: &str) -> Option<String> {
    let t = uuid.trim();
    let t = t
        .strip_prefix("GPU-")
        .or_else(|| t.strip_prefix("gpu-"))
        .unwrap_or(t);
    let hex: String = t.chars().filter(|c| *c != '-').collect();
    (hex.len() == 32 && hex.chars().all(|c| c.is_ascii_hexdigit())).then(|| hex.to_ascii_lowercase())
}

impl DeviceSelector {
    /// Parses `"1"` as an index, `"uuid:..."` as a device UUID, `"pci:0000:3b:00.0"` as a PCI
    /// address, and anything else as a name substring. A malformed `uuid:` or `pci:` value is
    /// [`crate::Error::InvalidInput`] naming `device`.
    pub fn try_parse(s: &str) -> crate::Result<Self> {
        let t = s.trim();
        let lower = t.to_ascii_lowercase();
        if let Some(u) = lower.strip_prefix("uuid:") {
            return normalize_uuid(u).map(DeviceSelector::Uuid).ok_or_else(|| {
                crate::Error::invalid(
                    "device",
                    None,
                    format!(
                        "`{t}`: a device UUID is 32 hex digits, dashes allowed (as `vkxform info` prints it)"
                    ),
                )
            });
        }
        if let Some(p) = lower.strip_prefix("pci:") {
            return PciAddress::parse(p).map(DeviceSelector::Pci).ok_or_else(|| {
                crate::Error::invalid(
                    "device",
                    None,
                    format!(
                        "`{t}`: a PCI address is DOMAIN:BUS:DEVICE.FUNCTION in hex, e.g. pci:0000:3b:00.0"
                    ),
                )
            });
        }
        Ok(match t.parse::<usize>() {
            Ok(i) => DeviceSelector::Index(i),
            Err(_) => DeviceSelector::Name(t.to_string()),
        })
    }

    /// As [`DeviceSelector::try_parse`], but a malformed `uuid:` or `pci:` value becomes a name
    /// substring (which then matches no device, and says so).
    pub fn parse(s: &str) -> Self {
        Self::try_parse(s).unwrap_or_else(|_| DeviceSelector::Name(s.trim().to_string()))
    }
}

/// Shape of the shader code, chosen per device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShaderVariant {
    /// [`ShaderVariant::Wide`] on CPU devices (lavapipe), [`ShaderVariant::Lane`] elsewhere.
    #[default]
    Auto,
    /// Several items per invocation through few vec4 accesses, no branch around them: what CPU
    /// implementations compile best.
    Wide,
    /// One item per invocation on consecutive lanes: coalesced access, what GPUs want.
    Lane,
}

/// How kernels reach their buffers, chosen per device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AccessPath {
    /// The measured rule of [`crate::access_rule`]: buffer device addresses on lavapipe from
    /// Mesa 25 on (1.0-1.5x the descriptor kernels there; 3-5x slower on Mesa 22.3), descriptors
    /// elsewhere.
    #[default]
    Auto,
    /// Storage buffers bound through descriptor sets (any Vulkan 1.1 device).
    Descriptors,
    /// Buffer device addresses pushed with the constants (Vulkan 1.2 `bufferDeviceAddress`).
    DeviceAddress,
}

impl AccessPath {
    /// Parses `auto`, `descriptors` (or `descriptor`) and `bda` (or `device_address`).
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Some(AccessPath::Auto),
            "descriptors" | "descriptor" => Some(AccessPath::Descriptors),
            "bda" | "device_address" | "device-address" => Some(AccessPath::DeviceAddress),
            _ => None,
        }
    }
}

/// When a call runs on the CPU reference instead of the device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CpuBelow {
    /// Always on the device.
    #[default]
    Off,
    /// Calls with fewer items than this run on the CPU reference.
    Items(usize),
    /// Per operation, calls with fewer items than the CPU reference processes in one device
    /// round trip ([`crate::Gpu::round_trip`]), measured once per `Gpu`: on the first call of
    /// 256 to 100,000 items, whose CPU result is used. Smaller calls before that run on the CPU.
    Auto,
}

impl CpuBelow {
    /// Parses `off`, `auto` or an item count (with a K/M suffix: decimal).
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "off" | "0" => Some(CpuBelow::Off),
            "auto" => Some(CpuBelow::Auto),
            t => {
                let (num, mul) = match t.chars().last()? {
                    'k' => (&t[..t.len() - 1], 1_000),
                    'm' => (&t[..t.len() - 1], 1_000_000),
                    _ => (t, 1),
                };
                num.parse::<usize>().ok()?.checked_mul(mul).map(CpuBelow::Items)
            }
        }
    }
}

/// How streamed data reaches the device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MemoryStrategy {
    /// Map device memory directly when it is host-visible and host-cached (CPU devices,
    /// integrated GPUs); otherwise stage through host-visible buffers and copy.
    #[default]
    Auto,
    /// Always use device-local buffers plus host staging buffers and copy commands, as on a
    /// discrete GPU (useful to test that path on any device).
    Staging,
}

/// Options for [`crate::Gpu::with_options`]. `Default` reads nothing from the environment;
/// [`GpuOptions::from_env`] does.
#[derive(Debug, Clone)]
pub struct GpuOptions {
    /// Explicit device; `None` picks by type (discrete > integrated > virtual > CPU).
    pub device: Option<DeviceSelector>,
    /// Enables `VK_LAYER_KHRONOS_validation` with synchronization validation and collects its
    /// messages (see [`crate::Gpu::take_validation_messages`]).
    pub validation: bool,
    /// Device memory the streaming working set may hold at once, in bytes (all threads together),
    /// the device copies of tracks kept by plain sampling calls included.
    pub memory_budget: u64,
    /// Limit on every host wait for the device; exceeded waits return [`crate::Error::Timeout`].
    pub timeout: Duration,
    /// Workgroup size of every kernel.
    pub local_size: u32,
    /// Shader shape.
    pub variant: ShaderVariant,
    /// How kernels reach their buffers.
    pub access: AccessPath,
    /// How data is moved to and from the device.
    pub memory: MemoryStrategy,
    /// Flush and invalidate mapped memory even where it is coherent (tests the non-coherent path).
    pub force_flush: bool,
    /// Caps `maxComputeWorkGroupCount[0]` below the device's limit (tests dispatch splitting).
    pub max_workgroups_per_dispatch: Option<u32>,
    /// Reads and writes large caller slices in place through `VK_EXT_external_memory_host`
    /// where the device offers it, instead of copying them (see the crate docs on zero-copy).
    pub zero_copy: bool,
    /// Smallest slice, in bytes, worth importing instead of copying.
    pub zero_copy_min_bytes: usize,
    /// Small calls on the CPU reference instead of the device (off by default): the same
    /// results within the references' bounds and the same errors. `_buf` forms always run on
    /// the device.
    pub cpu_below: CpuBelow,
}

/// Default for [`GpuOptions::zero_copy_min_bytes`].
pub const DEFAULT_ZERO_COPY_MIN_BYTES: usize = 1 << 20;

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            device: None,
            validation: false,
            memory_budget: DEFAULT_MEMORY_BUDGET,
            timeout: DEFAULT_TIMEOUT,
            local_size: DEFAULT_LOCAL_SIZE,
            variant: ShaderVariant::Auto,
            access: AccessPath::Auto,
            memory: MemoryStrategy::Auto,
            force_flush: false,
            max_workgroups_per_dispatch: None,
            zero_copy: true,
            zero_copy_min_bytes: DEFAULT_ZERO_COPY_MIN_BYTES,
            cpu_below: CpuBelow::Off,
        }
    }
}

impl GpuOptions {
    /// Defaults, then the environment: `VKXFORM_DEVICE` (selector: index, name, `uuid:` or `pci:`), `VKXFORM_VALIDATION`
    /// (`1`/`0`), `VKXFORM_MEMORY_BUDGET` (bytes, or with a K/M/G suffix), `VKXFORM_TIMEOUT_MS`,
    /// `VKXFORM_ZERO_COPY` (`0` always copies), `VKXFORM_ACCESS` (`auto`, `descriptors`,
    /// `bda`) and `VKXFORM_CPU_BELOW` (`off`, `auto` or an item count). A variable that is set but malformed is
    /// [`crate::Error::InvalidInput`] naming the variable and its value, never ignored.
    pub fn from_env() -> crate::Result<Self> {
        let mut o = GpuOptions::default();
        if let Some(s) = env("VKXFORM_DEVICE") {
            o.device = Some(DeviceSelector::try_parse(&s).map_err(|_| {
                bad_env(
                    "VKXFORM_DEVICE",
                    &s,
                    "expected an index, a name substring, uuid:HEX or pci:DOMAIN:BUS:DEVICE.FUNCTION",
                )
            })?);
        }
        if let Some(s) = env("VKXFORM_VALIDATION") {
            o.validation = parse_switch("VKXFORM_VALIDATION", &s)?;
        }
        if let Some(s) = env("VKXFORM_MEMORY_BUDGET") {
            o.memory_budget = parse_size(&s).filter(|b| *b > 0).ok_or_else(|| {
                bad_env(
                    "VKXFORM_MEMORY_BUDGET",
                    &s,
                    "expected a positive byte count, optionally with a K, M or G suffix (e.g. 256M)",
                )
            })?;
        }
        if let Some(s) = env("VKXFORM_ACCESS") {
            o.access = AccessPath::parse(&s)
                .ok_or_else(|| bad_env("VKXFORM_ACCESS", &s, "expected auto, descriptors or bda"))?;
        }
        if let Some(s) = env("VKXFORM_CPU_BELOW") {
            o.cpu_below = CpuBelow::parse(&s)
                .ok_or_else(|| bad_env("VKXFORM_CPU_BELOW", &s, "expected off, auto or an item count"))?;
        }
        if let Some(s) = env("VKXFORM_ZERO_COPY") {
            o.zero_copy = parse_switch("VKXFORM_ZERO_COPY", &s)?;
        }
        if let Some(s) = env("VKXFORM_TIMEOUT_MS") {
            let ms: u64 = s.parse().ok().filter(|ms| *ms > 0).ok_or_else(|| {
                bad_env(
                    "VKXFORM_TIMEOUT_MS",
                    &s,
                    "expected a positive whole number of milliseconds",
                )
            })?;
            o.timeout = Duration::from_millis(ms);
        }
        Ok(o)
    }
}

/// The trimmed value of `name`, or `None` where it is unset or empty.
fn env(name: &str) -> Option<String> {
    let v = std::env::var_os(name)?;
    let s = v.to_string_lossy().trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn bad_env(name: &str, value: &str, expected: &str) -> crate::Error {
    crate::Error::invalid(name, None, format!("`{value}` is not valid: {expected}"))
}

/// `1`, `true`, `yes`, `on` or `0`, `false`, `no`, `off` (any case).
fn parse_switch(name: &str, value: &str) -> crate::Result<bool> {
    match value.to_ascii_lowercase().as_str() {
        "1" | "true" | "yes" | "on" => Ok(true),
        "0" | "false" | "no" | "off" => Ok(false),
        _ => Err(bad_env(
            name,
            value,
            "expected 1 or 0 (or true/false, yes/no, on/off)",
        )),
    }
}

/// Parses `"1048576"`, `"64K"`, `"256M"`, `"2G"` (binary multiples) into bytes.
pub fn parse_size(s: &str) -> Option<u64> {
    let s = s.trim();
    let (num, mul) = match s.char_indices().last()? {
        (i, 'k' | 'K') => (&s[..i], 1u64 << 10),
        (i, 'm' | 'M') => (&s[..i], 1 << 20),
        (i, 'g' | 'G') => (&s[..i], 1 << 30),
        _ => (s, 1),
    };
    num.trim().parse::<u64>().ok()?.checked_mul(mul)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selectors_parse() {
        assert_eq!(DeviceSelector::parse("2"), DeviceSelector::Index(2));
        assert_eq!(
            DeviceSelector::parse(" llvm "),
            DeviceSelector::Name("llvm".into())
        );
        let u = "uuid:GPU-6f1c2d3e-4a5b-6c7d-8e9f-0a1b2c3d4e5f";
        assert_eq!(
            DeviceSelector::try_parse(u).unwrap(),
            DeviceSelector::Uuid("6f1c2d3e4a5b6c7d8e9f0a1b2c3d4e5f".into())
        );
        assert_eq!(
            DeviceSelector::try_parse("UUID:6F1C2D3E4A5B6C7D8E9F0A1B2C3D4E5F").unwrap(),
            DeviceSelector::Uuid("6f1c2d3e4a5b6c7d8e9f0a1b2c3d4e5f".into())
        );
        let pci = |d, b, v, f| {
            DeviceSelector::Pci(PciAddress {
                domain: d,
                bus: b,
                device: v,
                function: f,
            })
        };
        assert_eq!(
            DeviceSelector::try_parse("pci:0000:3b:00.0").unwrap(),
            pci(0, 0x3b, 0, 0)
        );
        assert_eq!(
            DeviceSelector::try_parse("pci:00000000:3B:1f.7").unwrap(),
            pci(0, 0x3b, 0x1f, 7)
        );
        assert_eq!(DeviceSelector::try_parse("PCI:1:02.1").unwrap(), pci(0, 1, 2, 1));
        for bad in [
            "uuid:1234",
            "uuid:zz1c2d3e4a5b6c7d8e9f0a1b2c3d4e5f",
            "pci:3b:00",
            "pci:0:100:00.0",
            "pci:0:3b:20.0",
            "pci:0:3b:00.8",
            "pci:",
        ] {
            let e = DeviceSelector::try_parse(bad).unwrap_err().to_string();
            assert!(e.contains("`device`"), "{bad}: {e}");
        }
        assert_eq!(
            PciAddress::parse("0000:3b:00.0").unwrap().to_string(),
            "0000:3b:00.0"
        );
    }
}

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
}

impl DeviceSelector {
    /// Parses `"1"` as an index and anything else as a name substring.
    pub fn parse(s: &str) -> Self {
        match s.trim().parse::<usize>() {
            Ok(i) => DeviceSelector::Index(i),
            Err(_) => DeviceSelector::Name(s.trim().to_string()),
        }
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
    /// Device memory the streaming working set may hold at once, in bytes (all threads together).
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
    /// Defaults, then the environment: `VKXFORM_DEVICE` (selector), `VKXFORM_VALIDATION`
    /// (`1`/`0`), `VKXFORM_MEMORY_BUDGET` (bytes, or with a K/M/G suffix), `VKXFORM_TIMEOUT_MS`,
    /// `VKXFORM_ZERO_COPY` (`0` always copies), `VKXFORM_ACCESS` (`auto`, `descriptors`,
    /// `bda`) and `VKXFORM_CPU_BELOW` (`off`, `auto` or an item count). A variable that is set but malformed is
    /// [`crate::Error::InvalidInput`] naming the variable and its value, never ignored.
    pub fn from_env() -> crate::Result<Self> {
        let mut o = GpuOptions::default();
        if let Some(s) = env("VKXFORM_DEVICE") {
            o.device = Some(DeviceSelector::parse(&s));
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

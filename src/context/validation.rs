//! Optional Khronos validation: the layer, synchronization validation, and a debug-utils
//! messenger that collects every message so tests can fail on them.

use ash::{ext, vk};
use std::ffi::{c_void, CStr};
use std::sync::Mutex;

/// Name of the Khronos validation layer.
pub const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Severity of a collected validation message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// Informational or verbose.
    Info,
    /// A warning: legal but suspicious or slow.
    Warning,
    /// A violation of the Vulkan specification.
    Error,
}

/// One message from the validation layer.
#[derive(Debug, Clone)]
pub struct ValidationMessage {
    /// How bad it is.
    pub severity: Severity,
    /// The layer's text, with its message id.
    pub text: String,
    /// Name of the thread whose Vulkan call the layer reported on (the layer reports during
    /// the call), where the thread has a name: tests use it to attribute a message to the test
    /// that caused it when several tests share one `Gpu`.
    pub thread: Option<String>,
}

/// Messages collected by the messenger callback; shared with the callback through a raw pointer
/// that stays valid for the messenger's lifetime (the log is boxed and dropped after it).
#[derive(Debug, Default)]
pub(crate) struct ValidationLog {
    messages: Mutex<Vec<ValidationMessage>>,
}

impl ValidationLog {
    pub(crate) fn push(&self, m: ValidationMessage) {
        if let Ok(mut v) = self.messages.lock() {
            v.push(m);
        }
    }

    pub(crate) fn take(&self) -> Vec<ValidationMessage> {
        self.messages
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default()
    }

    pub(crate) fn errors(&self) -> Vec<ValidationMessage> {
        self.messages
            .lock()
            .map(|v| {
                v.iter()
                    .filter(|m| m.severity == Severity::Error)
                    .cloned()
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// A live messenger plus the log it writes into.
pub(crate) struct Messenger {
    pub(crate) loader: ext::debug_utils::Instance,
    pub(crate) handle: vk::DebugUtilsMessengerEXT,
    pub(crate) log: Box<ValidationLog>,
}

impl Messenger {
    /// Create-info used both for the instance (so instance creation itself is covered) and for
    /// the persistent messenger.
    pub(crate) fn create_info(log: &ValidationLog) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
        vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::ERROR | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(callback))
            .user_data(log as *const ValidationLog as *mut c_void)
    }

    /// Destroys the messenger; the log stays readable.
    ///
    /// # Safety
    /// Once only, before the instance is destroyed; the layer must not be reporting through
    /// the messenger concurrently.
    pub(crate) unsafe fn destroy(&self) {
        // SAFETY: as the caller vouched.
        unsafe { self.loader.destroy_debug_utils_messenger(self.handle, None) };
    }
}

unsafe extern "system" fn callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    if data.is_null() || user.is_null() {
        return vk::FALSE;
    }
    // SAFETY: the layer passes a valid callback-data struct; `user` is the boxed log registered
    // in `create_info`, which outlives the messenger.
    let (data, log) = unsafe { (&*data, &*(user as *const ValidationLog)) };
    let text = unsafe { data.message_as_c_str() }
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let severity = if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        Severity::Error
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        Severity::Warning
    } else {
        Severity::Info
    };
    if severity == Severity::Error {
        eprintln!("vkxform: validation error: {text}");
    }
    let thread = std::thread::current().name().map(str::to_string);
    log.push(ValidationMessage {
        severity,
        text,
        thread,
    });
    vk::FALSE
}

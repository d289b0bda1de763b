//! The one error type of vkxform.
//!
//! It covers what a caller cannot rule out in advance: no usable Vulkan device, a device that
//! lacks something vkxform needs, bad input (named by argument and element index), memory
//! exhaustion, a lost device and a wait that ran past its timeout.

use ash::vk;
use std::time::Duration;

/// Crate-wide result alias.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Shell command that installs a Vulkan loader and Mesa's software driver on Debian and Ubuntu.
pub const INSTALL_HINT: &str =
    "install a Vulkan driver, e.g. `apt-get install libvulkan1 mesa-vulkan-drivers` \
     (Mesa lavapipe runs on any CPU)";

/// Everything that can go wrong in vkxform.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// No Vulkan loader, no driver, or no device that matches the selector.
    #[error("no usable Vulkan device: {reason}; {hint}")]
    NoDevice {
        /// What was missing.
        reason: String,
        /// How to fix it.
        hint: String,
    },
    /// The device lacks a limit, feature, layer or extension that the call needs.
    #[error("unsupported: {what}")]
    Unsupported {
        /// The missing capability, named as Vulkan names it.
        what: String,
    },
    /// An argument was rejected before any work was done.
    #[error("invalid input: `{argument}`{}: {reason}", index.map(|i| format!(" at index {i}")).unwrap_or_default())]
    InvalidInput {
        /// The argument, as named in the function signature (e.g. `points`, `tracks[3].times`).
        argument: String,
        /// The offending element, if the problem is one element.
        index: Option<usize>,
        /// What is wrong with it.
        reason: String,
    },
    /// Device or host memory ran out (`VK_ERROR_OUT_OF_DEVICE_MEMORY` / `_HOST_MEMORY`).
    #[error("out of {kind} memory while {during}")]
    OutOfMemory {
        /// `"device"` or `"host"`.
        kind: &'static str,
        /// What vkxform was doing.
        during: String,
    },
    /// The device was lost (driver crash, reset or removal); the `Gpu` must be recreated.
    #[error("Vulkan device lost while {during}")]
    DeviceLost {
        /// What vkxform was doing.
        during: String,
    },
    /// A host wait on the device ran past the configured timeout.
    #[error("timed out after {timeout:?} waiting for the device while {during}")]
    Timeout {
        /// The timeout in force.
        timeout: Duration,
        /// What vkxform was waiting for.
        during: String,
    },
    /// Any other Vulkan error code, with the call that returned it.
    #[error("Vulkan call {call} failed: {result}")]
    Vulkan {
        /// The Vulkan function.
        call: &'static str,
        /// The result code.
        result: vk::Result,
    },
}

impl Error {
    /// Builds an [`Error::InvalidInput`].
    pub fn invalid(argument: impl Into<String>, index: Option<usize>, reason: impl Into<String>) -> Self {
        Error::InvalidInput {
            argument: argument.into(),
            index,
            reason: reason.into(),
        }
    }

    /// Maps a `vk::Result` from `call` (made while doing `during`): out-of-memory codes become
    /// [`Error::OutOfMemory`], `ERROR_DEVICE_LOST` becomes [`Error::DeviceLost`], everything else
    /// [`Error::Vulkan`].
    pub(crate) fn vk(call: &'static str, during: &str, result: vk::Result) -> Self {
        match result {
            vk::Result::ERROR_OUT_OF_DEVICE_MEMORY => Error::OutOfMemory {
                kind: "device",
                during: during.to_string(),
            },
            vk::Result::ERROR_OUT_OF_HOST_MEMORY => Error::OutOfMemory {
                kind: "host",
                during: during.to_string(),
            },
            vk::Result::ERROR_DEVICE_LOST => Error::DeviceLost {
                during: during.to_string(),
            },
            result => Error::Vulkan { call, result },
        }
    }
}

/// Fails with [`Error::InvalidInput`] on `argument` unless it has as many elements as `other`.
pub(crate) fn check_len(argument: &str, got: usize, other: &str, expected: usize) -> Result<()> {
    if got != expected {
        return Err(Error::invalid(
            argument,
            None,
            format!("has {got} elements but `{other}` has {expected}"),
        ));
    }
    Ok(())
}

/// Attaches the Vulkan call name and context to a `VkResult`.
pub(crate) trait VkContext<T> {
    /// Converts the error with [`Error::vk`].
    fn ctx(self, call: &'static str, during: &str) -> Result<T>;
}

impl<T> VkContext<T> for std::result::Result<T, vk::Result> {
    fn ctx(self, call: &'static str, during: &str) -> Result<T> {
        self.map_err(|r| Error::vk(call, during, r))
    }
}

/// `(argument, index, reason)` of an `InvalidInput` error; panics on any other error. For tests.
#[cfg(test)]
pub(crate) fn test_parts(e: Error) -> (String, Option<usize>, String) {
    match e {
        Error::InvalidInput {
            argument,
            index,
            reason,
        } => (argument, index, reason),
        other => panic!("expected InvalidInput, got {other}"),
    }
}

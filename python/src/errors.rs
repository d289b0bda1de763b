//! vkxform errors as the Python exceptions of `vkxform._errors`, which name the argument.

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

/// The exception classes, looked up once in `vkxform._errors`.
struct Classes {
    base: Py<PyType>,
    invalid: Py<PyType>,
    no_device: Py<PyType>,
    timeout: Py<PyType>,
    memory: Py<PyType>,
    unsupported: Py<PyType>,
    device_lost: Py<PyType>,
    file: Py<PyType>,
}

static CLASSES: PyOnceLock<Classes> = PyOnceLock::new();

fn classes(py: Python<'_>) -> PyResult<&Classes> {
    CLASSES.get_or_try_init(py, || {
        let m = py.import("vkxform._errors")?;
        let get =
            |name: &str| -> PyResult<Py<PyType>> { Ok(m.getattr(name)?.cast_into::<PyType>()?.unbind()) };
        Ok(Classes {
            base: get("VkxformError")?,
            invalid: get("InvalidInputError")?,
            no_device: get("NoDeviceError")?,
            timeout: get("TimeoutError")?,
            memory: get("OutOfMemoryError")?,
            unsupported: get("UnsupportedError")?,
            device_lost: get("DeviceLostError")?,
            file: get("FileFormatError")?,
        })
    })
}

/// The Python name of a library argument: the `_buf` forms call the destination `dst`, Python
/// calls it `out`.
fn py_argument(argument: &str) -> String {
    match argument {
        "dst" => "out".to_string(),
        a => a.to_string(),
    }
}

fn raise<'py, A: pyo3::call::PyCallArgs<'py>>(py: Python<'py>, class: &Py<PyType>, args: A) -> PyErr {
    match class.bind(py).call1(args) {
        Ok(e) => PyErr::from_value(e),
        Err(e) => e,
    }
}

/// An `InvalidInputError` naming `argument` (and `index`, where one element is at fault).
pub fn invalid(py: Python<'_>, argument: &str, index: Option<usize>, reason: impl Into<String>) -> PyErr {
    let reason = reason.into();
    let argument = py_argument(argument);
    let at = index.map(|i| format!(" at index {i}")).unwrap_or_default();
    let message = format!("invalid input: `{argument}`{at}: {reason}");
    match classes(py) {
        Ok(c) => raise(py, &c.invalid, (message, argument, index, reason)),
        Err(e) => e,
    }
}

/// A plain `VkxformError` with `message`.
pub fn base(py: Python<'_>, message: impl Into<String>) -> PyErr {
    match classes(py) {
        Ok(c) => raise(py, &c.base, (message.into(),)),
        Err(e) => e,
    }
}

/// Runs `f`, turning a Rust panic into a `VkxformError` (a `PanicException` is not an
/// `Exception`, so `except Exception` would not catch it). Every entry point runs in one.
pub fn guard<T>(py: Python<'_>, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(base(
                py,
                format!("internal error in vkxform ({what}); the call did not complete. Please report it"),
            ))
        }
    }
}

/// A problem with a file: `kind` "io" (an `OSError`: `FileNotFoundError` and
/// `PermissionError` where the cause says so), "unsupported" (`UnsupportedError`) or "format"
/// (`FileFormatError`, naming the file).
pub fn file_error(
    py: Python<'_>,
    kind: &str,
    message: String,
    path: &std::path::Path,
    io: Option<std::io::ErrorKind>,
) -> PyErr {
    use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyPermissionError};
    let c = match classes(py) {
        Ok(c) => c,
        Err(e) => return e,
    };
    match kind {
        "io" => match io {
            Some(std::io::ErrorKind::NotFound) => PyFileNotFoundError::new_err(message),
            Some(std::io::ErrorKind::PermissionDenied) => PyPermissionError::new_err(message),
            _ => PyOSError::new_err(message),
        },
        "unsupported" => raise(py, &c.unsupported, (message.clone(), message)),
        _ => raise(py, &c.file, (message, path.to_path_buf())),
    }
}

/// Converts a library error into its Python exception.
pub fn to_py(py: Python<'_>, e: vkxform::Error) -> PyErr {
    let c = match classes(py) {
        Ok(c) => c,
        Err(err) => return err,
    };
    let message = e.to_string();
    match e {
        vkxform::Error::InvalidInput {
            argument,
            index,
            reason,
        } => invalid(py, &argument, index, reason),
        vkxform::Error::NoDevice { reason, hint } => raise(py, &c.no_device, (message, reason, hint)),
        vkxform::Error::Timeout { timeout, during } => {
            raise(py, &c.timeout, (message, timeout.as_secs_f64(), during))
        }
        vkxform::Error::OutOfMemory { kind, during } => raise(py, &c.memory, (message, kind, during)),
        vkxform::Error::Unsupported { what } => raise(py, &c.unsupported, (message, what)),
        vkxform::Error::DeviceLost { during } => raise(py, &c.device_lost, (message, during)),
        _ => raise(py, &c.base, (message,)),
    }
}

/// `Result` of the library into `PyResult`.
pub trait IntoPy<T> {
    /// Maps the error with [`to_py`].
    fn py(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoPy<T> for vkxform::Result<T> {
    fn py(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| to_py(py, e))
    }
}

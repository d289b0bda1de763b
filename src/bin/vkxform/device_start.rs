//! Starting the device on a thread of its own, while the command reads its input's header.

use vkxform::Gpu;

/// A device being started on its own thread (its start-up is a fixed cost of a few hundred
/// milliseconds, paid while the input's header is read); joined when dropped, so that no
/// early return leaves it starting.
pub struct DeviceStart(Option<std::thread::JoinHandle<vkxform::Result<Gpu>>>);

impl DeviceStart {
    /// Starts the device of `options`.
    pub fn spawn(options: vkxform::GpuOptions) -> DeviceStart {
        DeviceStart(Some(std::thread::spawn(move || Gpu::with_options(options))))
    }

    /// The device, once started.
    pub fn wait(mut self) -> vkxform::Result<Gpu> {
        match self.0.take().map(|h| h.join()) {
            Some(Ok(gpu)) => gpu,
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => Err(vkxform::Error::invalid("device", None, "already taken")),
        }
    }
}

impl Drop for DeviceStart {
    fn drop(&mut self) {
        if let Some(h) = self.0.take() {
            let _ = h.join();
        }
    }
}

//! How a sweep reports its progress without printing, and is told to stop.

/// Watches a sweep's progress: the command line draws a bar; the library prints nothing.
pub trait Watch: Sync {
    fn start(&self, _total: usize) {}
    fn done_one(&self) {}
    fn finish(&self) {}
    /// Whether the sweep should stop before its next job (its caller was interrupted): it
    /// then ends with [`crate::LabError::Stopped`].
    fn stop_asked(&self) -> bool {
        false
    }
}

/// [`crate::LabError::Stopped`] once `watch` asks the sweep to stop.
pub(crate) fn unless_stopped(watch: &dyn Watch) -> Result<(), crate::LabError> {
    if watch.stop_asked() {
        return Err(crate::LabError::Stopped);
    }
    Ok(())
}

/// Watching nothing.
pub struct Quietly;

impl Watch for Quietly {}

//! How a sweep reports its progress without printing.

/// Watches a sweep's progress: the command line draws a bar; the library prints nothing.
pub trait Watch: Sync {
    fn start(&self, _total: usize) {}
    fn done_one(&self) {}
    fn finish(&self) {}
}

/// Watching nothing.
pub struct Quietly;

impl Watch for Quietly {}

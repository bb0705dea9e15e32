//! Progress of a sweep: a bar on a terminal, plain lines (every tenth of the way) in a batch
//! log, on standard error either way.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};

use indicatif::{ProgressBar, ProgressStyle};

use tandem_lab::Watch;

use crate::shard::Shard;

pub struct Progress {
    what: &'static str,
    shard: Shard,
    bar: Option<ProgressBar>,
    total: AtomicUsize,
    done: AtomicUsize,
}

impl Progress {
    pub fn new(what: &'static str, shard: Shard) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(0);
            b.set_style(
                ProgressStyle::with_template("{prefix}{bar:40} {pos}/{len} {msg}, {eta} left")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            if shard != Shard::ALL {
                b.set_prefix(format!("shard {shard} "));
            }
            b.set_message(what);
            b
        });
        Progress {
            what,
            shard,
            bar,
            total: AtomicUsize::new(0),
            done: AtomicUsize::new(0),
        }
    }

    pub fn start(&self, total: usize) {
        if let Some(b) = &self.bar {
            b.set_length(total as u64);
        } else {
            self.total.store(total, Ordering::Relaxed);
            eprintln!("{}: {total} {} to run", self.label(), self.what);
        }
    }

    pub fn inc(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
            return;
        }
        let total = self.total.load(Ordering::Relaxed);
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let step = total.div_ceil(10).max(1);
        if done.is_multiple_of(step) || done == total {
            eprintln!("{}: {done}/{total} {}", self.label(), self.what);
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }

    fn label(&self) -> String {
        if self.shard == Shard::ALL {
            "tandem".into()
        } else {
            format!("shard {}", self.shard)
        }
    }
}

impl Watch for Progress {
    fn start(&self, total: usize) {
        Progress::start(self, total);
    }

    fn done_one(&self) {
        self.inc();
    }

    fn finish(&self) {
        Progress::finish(self);
    }
}

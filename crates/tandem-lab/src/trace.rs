//! `tandem run --trace FILE.csv`: one row per physics step of what safety saw and did.

use std::io::Write;

use tandem_cosim::{Recorder, SafetySample};

pub const HEADER: &str = "t,hand_x,hand_y,hand_z,robot_speed_mps,separation_m,nearest_region,\
                          protective_distance_m,speed_override,robot_state,contact_n";

/// Writes the trace; the first write error is kept and reported by [`Trace::finish`].
pub struct Trace<W: Write> {
    out: W,
    error: Option<std::io::Error>,
}

impl<W: Write> Trace<W> {
    pub fn new(mut out: W) -> Trace<W> {
        let error = writeln!(out, "{HEADER}").err();
        Trace { out, error }
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.out.flush()
    }
}

impl<W: Write> Recorder for Trace<W> {
    fn safety(&mut self, s: &SafetySample) {
        if self.error.is_some() {
            return;
        }
        let d = &s.decision;
        // The override in full: `stopped` is exactly 0, and a crawl must not print as 0.
        let row = writeln!(
            self.out,
            "{:.6},{:.5},{:.5},{:.5},{:.5},{:.5},{},{:.5},{},{},{:.1}",
            s.t,
            s.hand[0],
            s.hand[1],
            s.hand[2],
            s.robot_speed_mps,
            s.separation_m,
            s.nearest_region.name(),
            s.protective_distance_m,
            d.speed_override,
            d.state.name(),
            s.contact_n.unwrap_or(0.0)
        );
        self.error = row.err();
    }
}

//! A Gantt chart of an episode as SVG: a lane for the human and one for each robot.

use tandem_cosim::EpisodeResult;

/// The chart of `r`, from a scene with `robots` arms.
pub fn svg(r: &EpisodeResult, robots: usize, title: &str) -> String {
    let (left, right, lane, top) = (90.0, 30.0, 46.0, 50.0);
    let width = 900.0;
    let end = r.completion_s.max(1.0);
    let scale = (width - left - right) / end;
    let lanes: Vec<String> = std::iter::once("human".to_string())
        .chain((0..robots).map(|i| tandem_cosim::Agent::Robot(i).to_string()))
        .collect();
    let height = top + lane * lanes.len() as f64 + 50.0;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" font-family=\"sans-serif\" font-size=\"13\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{left}\" y=\"24\" font-size=\"15\">{}</text>\n",
        escape(title)
    );
    for (i, name) in lanes.iter().enumerate() {
        let y = top + lane * i as f64;
        s += &format!(
            "<text x=\"10\" y=\"{}\">{name}</text>\n",
            y + lane / 2.0 + 4.0
        );
        s += &format!(
            "<line x1=\"{left}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#ddd\"/>\n",
            y + lane,
            width - right,
            y + lane
        );
    }
    for a in &r.actions {
        let Some(i) = lanes.iter().position(|l| *l == a.agent.to_string()) else {
            continue;
        };
        let y = top + lane * i as f64 + 6.0;
        let (x, w) = (
            left + a.start_s * scale,
            ((a.end_s - a.start_s) * scale).max(1.0),
        );
        let fill = if i == 0 { "#4c9be8" } else { "#f28e2b" };
        s += &format!("<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{:.1}\" rx=\"4\" fill=\"{fill}\"/>\n", lane - 12.0);
        s += &format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"white\">{}</text>\n",
            x + 5.0,
            y + lane / 2.0,
            escape(&a.name)
        );
    }
    // The time axis, a tick a second.
    let axis = top + lane * lanes.len() as f64 + 10.0;
    s += &format!(
        "<line x1=\"{left}\" y1=\"{axis}\" x2=\"{}\" y2=\"{axis}\" stroke=\"black\"/>\n",
        width - right
    );
    let step = if end > 40.0 { 5 } else { 1 };
    for k in (0..=end.floor() as usize).step_by(step) {
        let x = left + k as f64 * scale;
        s += &format!(
            "<line x1=\"{x:.1}\" y1=\"{axis}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"black\"/>\n",
            axis + 5.0
        );
        s += &format!(
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{k}</text>\n",
            x,
            axis + 20.0
        );
    }
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">s</text>\n</svg>\n",
        width - right,
        axis + 20.0
    );
    s
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

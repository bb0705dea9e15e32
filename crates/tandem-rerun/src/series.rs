//! How each series is drawn, as what it is: a quantity sampled every frame as a line, a value
//! that holds until the next plan as steps, an event (an action's end, a contact) as points.
//! Styles are logged once, static, at the series' entity (rerun's way).

use re_sdk_types::archetypes::{SeriesLines, SeriesPoints};
use re_sdk_types::components::{Color, InterpolationMode, MarkerShape};

/// How a series is drawn.
pub(crate) enum Draw {
    /// Sampled every frame: a line.
    Line,
    /// Holds until the next sample: steps.
    Steps,
    /// An event: points, of a marker and a size.
    Points(MarkerShape, f32),
}

/// A series: its entity, its legend name, its colour, how it is drawn.
pub(crate) struct Series {
    pub path: &'static str,
    pub name: &'static str,
    pub rgb: [u8; 3],
    pub draw: Draw,
}

const BELIEF: [u8; 3] = [76, 155, 232];
const TRUTH: [u8; 3] = [235, 235, 235];
const ROBOT: [u8; 3] = [242, 142, 43];
const SAFETY: [u8; 3] = [214, 39, 40];

/// The series Tandem logs (the joints' are added per arm, as lines).
pub(crate) const SERIES: &[Series] = &[
    Series {
        path: "plots/belief/t0",
        name: "t̄ (belief)",
        rgb: BELIEF,
        draw: Draw::Line,
    },
    Series {
        path: "plots/belief/t0_interval/upper",
        name: "t̄ + 3σ",
        rgb: [160, 200, 240],
        draw: Draw::Line,
    },
    Series {
        path: "plots/belief/t0_interval/lower",
        name: "t̄ − 3σ",
        rgb: [160, 200, 240],
        draw: Draw::Line,
    },
    Series {
        path: "plots/belief/true_t0",
        name: "true remaining",
        rgb: TRUTH,
        draw: Draw::Points(MarkerShape::Circle, 1.5),
    },
    Series {
        path: "plots/plan/t0",
        name: "planned t̄₀",
        rgb: BELIEF,
        draw: Draw::Points(MarkerShape::Diamond, 4.0),
    },
    Series {
        path: "plots/plan/sigma0",
        name: "planned σ₀",
        rgb: [120, 120, 200],
        draw: Draw::Points(MarkerShape::Diamond, 4.0),
    },
    Series {
        path: "plots/plan/sigma_h",
        name: "mean σ_h",
        rgb: [44, 160, 44],
        draw: Draw::Steps,
    },
    Series {
        path: "plots/plan/makespan",
        name: "planned makespan",
        rgb: [148, 103, 189],
        draw: Draw::Steps,
    },
    Series {
        path: "plots/robot/estimate_s",
        name: "estimated",
        rgb: ROBOT,
        draw: Draw::Points(MarkerShape::Cross, 4.0),
    },
    Series {
        path: "plots/robot/executed_s",
        name: "executed",
        rgb: TRUTH,
        draw: Draw::Points(MarkerShape::Circle, 4.0),
    },
    Series {
        path: "plots/robot/half_width_s",
        name: "timing half-width",
        rgb: [200, 170, 120],
        draw: Draw::Points(MarkerShape::Plus, 4.0),
    },
    Series {
        path: "plots/robot/safety_factor",
        name: "safety forecast × planned",
        rgb: [150, 110, 200],
        draw: Draw::Points(MarkerShape::Diamond, 4.0),
    },
    Series {
        path: "plots/separation_m",
        name: "true separation",
        rgb: TRUTH,
        draw: Draw::Line,
    },
    Series {
        path: "plots/arm_separation_m",
        name: "arm–arm clearance",
        rgb: [127, 127, 127],
        draw: Draw::Line,
    },
    Series {
        path: "plots/safety/monitor_separation_m",
        name: "monitor's separation",
        rgb: BELIEF,
        draw: Draw::Line,
    },
    Series {
        path: "plots/safety/protective_distance_m",
        name: "S_p",
        rgb: SAFETY,
        draw: Draw::Line,
    },
    Series {
        path: "plots/safety/speed_override",
        name: "speed override",
        rgb: ROBOT,
        draw: Draw::Line,
    },
    Series {
        path: "plots/safety/robot_speed_mps",
        name: "arm speed",
        rgb: [188, 189, 34],
        draw: Draw::Line,
    },
    Series {
        path: "plots/safety/contact_force_n",
        name: "contact force",
        rgb: SAFETY,
        draw: Draw::Points(MarkerShape::Circle, 4.0),
    },
];

impl Series {
    /// The style to log, static, at [`Series::path`].
    pub(crate) fn style(&self) -> Box<dyn rerun::AsComponents> {
        let color = Color::from_rgb(self.rgb[0], self.rgb[1], self.rgb[2]);
        match self.draw {
            Draw::Line => Box::new(
                SeriesLines::new()
                    .with_names([self.name])
                    .with_colors([color])
                    .with_widths([1.5]),
            ),
            Draw::Steps => Box::new(
                SeriesLines::new()
                    .with_names([self.name])
                    .with_colors([color])
                    .with_widths([1.5])
                    .with_interpolation_mode(InterpolationMode::StepAfter),
            ),
            Draw::Points(marker, size) => Box::new(
                SeriesPoints::new()
                    .with_names([self.name])
                    .with_colors([color])
                    .with_markers([marker])
                    .with_marker_sizes([size]),
            ),
        }
    }
}

//! Recorded hand trajectories: reading `trial,t,x,y` CSV files and turning them into the
//! velocity samples the fit uses.

use std::collections::BTreeMap;

use crate::fit::{VelocityTrial, MIN_SAMPLES};
use crate::observe::velocities;

/// One trial as recorded: times and positions in the file's own units and origin.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    pub name: String,
    /// The file line of the trial's first row.
    pub first_line: u64,
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

impl Trial {
    /// The trial on its own clock and from its own first position, with velocities from a
    /// centred 7-sample least-squares window (see `observe::velocities`).
    pub fn velocity_trial(&self) -> VelocityTrial {
        let t: Vec<f64> = self.t.iter().map(|t| t - self.t[0]).collect();
        let vx = velocities(&t, &self.x, 3);
        let vy = velocities(&t, &self.y, 3);
        VelocityTrial { t, v: vec![vx, vy] }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CsvError {
    #[error("line {line}: {message}")]
    Malformed { line: u64, message: String },
    #[error("the header lacks column `{0}` (expected trial,t,x,y)")]
    MissingColumn(&'static str),
    #[error("line {line}: `{column}` is not a number: `{value}`")]
    NotANumber {
        line: u64,
        column: &'static str,
        value: String,
    },
    #[error("line {line}: time goes backwards within trial `{trial}`: {t} after {previous}")]
    TimeNotIncreasing {
        line: u64,
        trial: String,
        t: f64,
        previous: f64,
    },
    #[error("trial `{trial}` (from line {line}) has {got} samples; at least {min} are needed")]
    TooFewSamples {
        trial: String,
        line: u64,
        got: usize,
        min: usize,
    },
    #[error("the file has no samples")]
    Empty,
}

/// A row that was read but not kept: real loggers repeat a timestamp now and then (a frame
/// logged twice); two positions at one instant cannot both be right, so the first is kept.
#[derive(Debug, Clone, PartialEq)]
pub struct DroppedRow {
    pub line: u64,
    pub trial: String,
    pub t: f64,
    /// The row repeats the previous one exactly (time and position).
    pub exact_repeat: bool,
}

impl std::fmt::Display for DroppedRow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = if self.exact_repeat {
            "repeats the previous sample exactly"
        } else {
            "repeats the previous time with another position (the first is kept)"
        };
        write!(
            f,
            "line {}: trial `{}` at t = {}: {what}; dropped",
            self.line, self.trial, self.t
        )
    }
}

/// What a CSV file held: its trials, and the rows that were dropped (say so to the user).
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub trials: Vec<Trial>,
    pub dropped: Vec<DroppedRow>,
}

/// Reads a CSV with a header naming the columns `trial`, `t` (seconds), `x` and `y` (metres),
/// in any order (other columns are ignored). Rows of a trial keep their order; trials may come
/// in any order and are returned sorted by name. A row whose time equals the previous row's
/// (of the same trial) is dropped and reported; time going backwards is an error.
pub fn read_csv(text: &str) -> Result<Recording, CsvError> {
    let mut dropped = Vec::new();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| malformed(&e))?.clone();
    let column = |name: &'static str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or(CsvError::MissingColumn(name))
    };
    let (ci, ct, cx, cy) = (column("trial")?, column("t")?, column("x")?, column("y")?);
    let mut trials: BTreeMap<String, Trial> = BTreeMap::new();
    for record in reader.records() {
        let record = record.map_err(|e| malformed(&e))?;
        let line = record.position().map_or(0, |p| p.line());
        let field = |c: usize, name: &'static str| -> Result<f64, CsvError> {
            let raw = record.get(c).unwrap_or("");
            match raw.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(CsvError::NotANumber {
                    line,
                    column: name,
                    value: raw.to_string(),
                }),
            }
        };
        let name = record.get(ci).unwrap_or("").to_string();
        let (t, x, y) = (field(ct, "t")?, field(cx, "x")?, field(cy, "y")?);
        let trial = trials.entry(name.clone()).or_insert_with(|| Trial {
            name: name.clone(),
            first_line: line,
            t: Vec::new(),
            x: Vec::new(),
            y: Vec::new(),
        });
        if let Some(&previous) = trial.t.last() {
            if t == previous {
                let exact = trial.x.last() == Some(&x) && trial.y.last() == Some(&y);
                dropped.push(DroppedRow {
                    line,
                    trial: name,
                    t,
                    exact_repeat: exact,
                });
                continue;
            }
            if t < previous {
                return Err(CsvError::TimeNotIncreasing {
                    line,
                    trial: name,
                    t,
                    previous,
                });
            }
        }
        trial.t.push(t);
        trial.x.push(x);
        trial.y.push(y);
    }
    if trials.is_empty() {
        return Err(CsvError::Empty);
    }
    for trial in trials.values() {
        if trial.t.len() < MIN_SAMPLES {
            return Err(CsvError::TooFewSamples {
                trial: trial.name.clone(),
                line: trial.first_line,
                got: trial.t.len(),
                min: MIN_SAMPLES,
            });
        }
    }
    Ok(Recording {
        trials: trials.into_values().collect(),
        dropped,
    })
}

/// Writes trials as `trial,t,x,y` rows (times to 10 µs, positions to 10 µm), the format
/// [`read_csv`] reads.
pub fn write_csv(trials: &[Trial]) -> String {
    let mut out = String::from("trial,t,x,y\n");
    for trial in trials {
        for k in 0..trial.t.len() {
            out += &format!(
                "{},{:.5},{:.5},{:.5}\n",
                trial.name, trial.t[k], trial.x[k], trial.y[k]
            );
        }
    }
    out
}

fn malformed(e: &csv::Error) -> CsvError {
    let line = e.position().map_or(0, |p| p.line());
    CsvError::Malformed {
        line,
        message: e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize, trial: &str, t0: f64) -> String {
        (0..n)
            .map(|k| {
                format!(
                    "{trial},{},{},0.5\n",
                    t0 + k as f64 * 0.01,
                    k as f64 * 0.001
                )
            })
            .collect()
    }

    #[test]
    fn reads_interleaved_trials_with_columns_in_any_order() {
        let text = format!(
            "x,trial,y,t\n{}",
            rows(12, "b", 5.0)
                .lines()
                .chain(rows(10, "a", 0.0).lines())
                .map(|l| {
                    let f: Vec<&str> = l.split(',').collect();
                    format!("{},{},{},{}\n", f[2], f[0], f[3], f[1])
                })
                .collect::<String>()
        );
        let trials = read_csv(&text).unwrap().trials;
        assert_eq!(trials.len(), 2);
        assert_eq!(trials[0].name, "a");
        assert_eq!(trials[1].t.len(), 12);
        assert_eq!(trials[1].t[0], 5.0);
        let v = trials[1].velocity_trial();
        assert_eq!(v.t[0], 0.0);
        assert!((v.v[0][5] - 0.1).abs() < 1e-9);
    }

    #[test]
    fn repeated_timestamps_are_dropped_and_reported() {
        let ok = format!("trial,t,x,y\n{}", rows(12, "1", 0.0));
        // Line 5 logged twice, and line 8's time logged again with another position.
        let text = ok
            .replacen(
                "1,0.03,0.003,0.5\n",
                "1,0.03,0.003,0.5\n1,0.03,0.003,0.5\n",
                1,
            )
            .replacen(
                "1,0.06,0.006,0.5\n",
                "1,0.06,0.006,0.5\n1,0.06,0.0065,0.5\n",
                1,
            );
        let r = read_csv(&text).unwrap();
        assert_eq!(r.trials[0].t.len(), 12);
        assert_eq!(r.trials[0].x[6], 0.006, "the first of two is kept");
        assert_eq!(r.dropped.len(), 2);
        assert!(r.dropped[0].exact_repeat && r.dropped[0].line == 6);
        assert!(!r.dropped[1].exact_repeat && r.dropped[1].line == 10);
        assert!(
            r.dropped[1].to_string().contains("line 10"),
            "{}",
            r.dropped[1]
        );
    }

    #[test]
    fn errors_name_the_row() {
        let ok = format!("trial,t,x,y\n{}", rows(12, "1", 0.0));
        assert!(read_csv(&ok).is_ok());
        assert_eq!(
            read_csv("trial,t,x\n1,0,0\n"),
            Err(CsvError::MissingColumn("y"))
        );
        let bad = ok.replacen("1,0.03,0.003,0.5", "1,0.03,abc,0.5", 1);
        assert_eq!(
            read_csv(&bad),
            Err(CsvError::NotANumber {
                line: 5,
                column: "x",
                value: "abc".into()
            })
        );
        let back = ok.replacen("1,0.03,", "1,0.01,", 1);
        let e = read_csv(&back).unwrap_err();
        assert!(
            matches!(e, CsvError::TimeNotIncreasing { line: 5, .. }),
            "{e}"
        );
        let short = format!("trial,t,x,y\n{}", rows(9, "7", 0.0));
        assert_eq!(
            read_csv(&short).unwrap_err().to_string(),
            "trial `7` (from line 2) has 9 samples; at least 10 are needed"
        );
        assert_eq!(read_csv("trial,t,x,y\n"), Err(CsvError::Empty));
        let ragged = format!("{ok}1,0.5\n");
        assert!(
            matches!(
                read_csv(&ragged),
                Err(CsvError::Malformed { line: 14, .. })
                    | Err(CsvError::NotANumber { line: 14, .. })
            ),
            "{:?}",
            read_csv(&ragged)
        );
    }
}

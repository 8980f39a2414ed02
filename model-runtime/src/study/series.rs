//! Time histories read back from CSV (a run's `timeseries.csv`, a scene's reference) and
//! their differences on a common scale.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::StudyError;

/// Columns of a CSV with a `t` column, by name.
#[derive(Debug, Clone)]
pub struct History {
    pub t: Vec<f64>,
    pub columns: BTreeMap<String, Vec<f64>>,
}

impl History {
    /// Read `t` and the other columns; a cell that is not a number is an error at its
    /// `file:line:col`.
    pub fn read(path: &Path) -> Result<History, StudyError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| StudyError::Reference {
            at: file.clone(),
            message: format!("cannot read it: {e}"),
        })?;
        History::parse(&text, &file)
    }

    pub fn parse(text: &str, file: &str) -> Result<History, StudyError> {
        let bad = |line: usize, col: usize, message: String| StudyError::Reference {
            at: format!("{file}:{line}:{col}"),
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, head) = lines
            .next()
            .ok_or_else(|| bad(1, 1, "the file is empty; it needs a header `t,...`".into()))?;
        let names: Vec<String> = head.split(',').map(|h| h.trim().to_string()).collect();
        let Some(tcol) = names.iter().position(|n| n == "t") else {
            return Err(bad(
                1,
                1,
                format!(
                    "no column `t` in the header (columns: {})",
                    names.join(", ")
                ),
            ));
        };
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        for (i, line) in lines {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != names.len() {
                return Err(bad(
                    i + 1,
                    1,
                    format!("{} cells, the header has {}", cells.len(), names.len()),
                ));
            }
            let mut col = 1;
            for (k, c) in cells.iter().enumerate() {
                let x: f64 = c
                    .trim()
                    .parse()
                    .map_err(|_| bad(i + 1, col, format!("`{}` is not a number", c.trim())))?;
                cols[k].push(x);
                col += c.len() + 1;
            }
            let n = cols[tcol].len();
            if n > 1 && cols[tcol][n - 1] <= cols[tcol][n - 2] {
                return Err(bad(i + 1, 1, "t must increase from row to row".into()));
            }
        }
        if cols[tcol].len() < 2 {
            return Err(bad(1, 1, "fewer than two rows of data".into()));
        }
        let t = std::mem::take(&mut cols[tcol]);
        let columns = names
            .into_iter()
            .zip(cols)
            .enumerate()
            .filter(|(k, _)| *k != tcol)
            .map(|(_, c)| c)
            .collect();
        Ok(History { t, columns })
    }

    /// Linear interpolation of column `name` at `t` (inside the rows' span).
    fn at(&self, name: &str, t: f64) -> Option<f64> {
        let y = self.columns.get(name)?;
        let k = self.t.partition_point(|&s| s <= t);
        if k == 0 {
            return (t == self.t[0]).then_some(y[0]);
        }
        if k == self.t.len() {
            let last = self.t.len() - 1;
            return ((t - self.t[last]).abs() <= 1e-9 * t.abs().max(1.0)).then_some(y[last]);
        }
        let (t0, t1) = (self.t[k - 1], self.t[k]);
        let s = (t - t0) / (t1 - t0);
        Some(y[k - 1] + s * (y[k] - y[k - 1]))
    }

    pub fn end(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }
}

/// One channel's difference from the reference, over its max |reference|.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelError {
    pub channel: String,
    /// At the last sample.
    pub end: f64,
    /// Max over the samples.
    pub max: f64,
    /// Root mean square over the samples.
    pub l2: f64,
}

/// `run` against `reference` on `channels`, at the run's sample times, each channel
/// over max |reference| of that channel (`scale`).
pub fn compare(
    run: &History,
    reference: &History,
    channels: &[(String, f64)],
) -> Result<Vec<ChannelError>, String> {
    let mut out = Vec::new();
    for (name, scale) in channels {
        let y = run
            .columns
            .get(name)
            .ok_or_else(|| format!("the run has no channel `{name}`"))?;
        let (mut max, mut sum, mut end) = (0.0_f64, 0.0, 0.0);
        for (k, (&t, &x)) in run.t.iter().zip(y).enumerate() {
            let r = reference.at(name, t).ok_or_else(|| {
                format!(
                    "the reference covers t = {} to {} s; the run has a sample at {t} s",
                    reference.t[0],
                    reference.end()
                )
            })?;
            let d = (x - r).abs() / scale;
            // A non-finite sample is an infinite error, not a skipped one.
            let d = if d.is_finite() { d } else { f64::INFINITY };
            max = max.max(d);
            sum += d * d;
            if k + 1 == y.len() {
                end = d;
            }
        }
        out.push(ChannelError {
            channel: name.clone(),
            end,
            max,
            l2: (sum / y.len().max(1) as f64).sqrt(),
        });
    }
    Ok(out)
}

/// The channels to compare and their scales: `wanted` that the reference has with a
/// nonzero max |value| over t ≤ `t_end` (a scene shorter than its reference is measured
/// on its own span).
pub fn scales(
    reference: &History,
    wanted: &[String],
    t_end: f64,
) -> (Vec<(String, f64)>, Vec<String>) {
    let rows = reference
        .t
        .partition_point(|&t| t <= t_end * (1.0 + 1e-12) + 1e-12);
    let mut kept = Vec::new();
    let mut notes = Vec::new();
    for name in wanted {
        match reference.columns.get(name) {
            None => notes.push(format!("`{name}`: not in the reference")),
            Some(y) => {
                let s = y[..rows].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                if s > 0.0 && s.is_finite() {
                    kept.push((name.clone(), s));
                } else {
                    notes.push(format!(
                        "`{name}`: zero in the reference, no relative error"
                    ));
                }
            }
        }
    }
    (kept, notes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_interpolates_and_compares() {
        let r = History::parse("t,v_tip\n0,0\n1,2\n2,4\n", "r.csv").expect("parse");
        let run = History::parse("t,v_tip\n0,0\n0.5,1.5\n2,4\n", "run.csv").expect("parse");
        let e = compare(&run, &r, &[("v_tip".into(), 4.0)]).expect("compare");
        assert_eq!(e[0].max, 0.125);
        assert_eq!(e[0].end, 0.0);
        assert!((e[0].l2 - (0.125f64.powi(2) / 3.0).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn bad_cells_are_located() {
        let e = History::parse("t,v\n0,1\n1,x\n", "r.csv").expect_err("bad cell");
        assert_eq!(e.to_string(), "r.csv:3:3: `x` is not a number");
        let e = History::parse("v\n1\n", "r.csv").expect_err("no t");
        assert!(e.to_string().contains("no column `t`"), "{e}");
        let e = History::parse("t,v\n0,1\n0,2\n", "r.csv").expect_err("t not increasing");
        assert!(e.to_string().starts_with("r.csv:3:1"), "{e}");
    }

    #[test]
    fn a_run_past_the_reference_is_refused() {
        let r = History::parse("t,v\n0,1\n1,1\n", "r.csv").expect("parse");
        let run = History::parse("t,v\n0,1\n2,1\n", "run.csv").expect("parse");
        let e = compare(&run, &r, &[("v".into(), 1.0)]).expect_err("past the end");
        assert!(e.contains("covers t = 0 to 1 s"), "{e}");
    }
}

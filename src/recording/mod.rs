//! Recorded trajectories (motion capture, pedestrian datasets) to compare agents with and to
//! fit them to: reading them (`parse`: a documented CSV and the `frame ped_id x y` text
//! of the ETH/UCY pedestrian datasets, errors at file:line:column), putting them on the
//! simulation's time grid with headings and speeds where the file has none ([`resample`]),
//! and the displacement errors of simulated trajectories against them ([`compare`]).
//!
//! ```
//! use ipgsim::recording::{Recording, compare::displacement_errors};
//! let csv = "time,agent,x,y\n0,a,0,0\n1,a,1,0\n2,a,2,0\n";
//! let rec = Recording::parse_csv(csv, "walk.csv").unwrap();
//! let grid = rec.resample(0.5).unwrap();
//! assert_eq!(grid.tracks[0].states.len(), 5);
//! // A simulated walk 0.1 m to the side of the recorded one, on the same grid.
//! let simulated: Vec<Vec<[f64; 2]>> = vec![
//!     grid.tracks[0].states.iter().map(|s| [s.x, s.y + 0.1]).collect(),
//! ];
//! let e = displacement_errors(&grid, &simulated);
//! assert!((e.ade - 0.1).abs() < 1e-12 && (e.fde - 0.1).abs() < 1e-12);
//! ```

pub mod compare;
mod parse;
pub mod resample;

pub use resample::{Resampled, ResampledTrack};

use std::path::Path;

/// One recorded position of one agent, with its heading and speed when the file has them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Position x (m).
    pub x: f64,
    /// Position y (m).
    pub y: f64,
    /// Heading (rad), if recorded.
    pub theta: Option<f64>,
    /// Signed forward speed (m/s), if recorded.
    pub v: Option<f64>,
}

/// One agent's recorded samples, in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The agent's label in the file (`agent` column, or the pedestrian id).
    pub agent: String,
    /// Its samples, strictly increasing in time.
    pub samples: Vec<Sample>,
}

/// A recording: one track per agent, in order of first appearance in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Where it was read from (for messages).
    pub source: String,
    /// The agents' tracks.
    pub tracks: Vec<Track>,
}

/// The formats a recording can be read from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Format {
    /// `time,agent,x,y` with optional `theta,v` columns, a header line first (ipgsim's
    /// own `trajectory.csv` reads as one).
    Csv,
    /// The ETH/UCY text: `frame ped_id x y` per line, separated by spaces or tabs; time is
    /// `frame * frame_dt` (s).
    PedestrianText {
        /// Seconds per frame number (the distributed ETH/UCY files number frames at
        /// 25 per second and keep every tenth: 0.04 s).
        frame_dt: f64,
    },
}

/// Seconds per frame number of the ETH/UCY files as distributed (25 frames per second).
pub const PEDESTRIAN_FRAME_DT: f64 = 0.04;

/// A recording that cannot be read or used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    /// A line of the file is malformed: `source:line:column: message`.
    #[error("{file}:{line}:{column}: {message}")]
    Syntax {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column (characters).
        column: usize,
        /// What is wrong, and what is allowed.
        message: String,
    },
    /// The file as a whole cannot be used (empty, unreadable, a track too short).
    #[error("{file}: {message}")]
    Unusable {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
}

impl Recording {
    /// Reads the CSV format ([`Format::Csv`]) from `text`; `source` names it in errors.
    pub fn parse_csv(text: &str, source: &str) -> Result<Self, RecordingError> {
        parse::csv(text, source)
    }

    /// Reads the pedestrian text format ([`Format::PedestrianText`]) from `text`.
    pub fn parse_pedestrian(
        text: &str,
        source: &str,
        frame_dt: f64,
    ) -> Result<Self, RecordingError> {
        parse::pedestrian(text, source, frame_dt)
    }

    /// Reads a recording file in `format`.
    pub fn load(path: &Path, format: Format) -> Result<Self, RecordingError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| RecordingError::Unusable {
            file: source.clone(),
            message: format!("cannot read: {e}"),
        })?;
        match format {
            Format::Csv => parse::csv(&text, &source),
            Format::PedestrianText { frame_dt } => parse::pedestrian(&text, &source, frame_dt),
        }
    }

    /// The format a file's name suggests: `.csv` is [`Format::Csv`], anything else the
    /// pedestrian text with [`PEDESTRIAN_FRAME_DT`].
    pub fn format_of(path: &Path) -> Format {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
        {
            Format::Csv
        } else {
            Format::PedestrianText {
                frame_dt: PEDESTRIAN_FRAME_DT,
            }
        }
    }

    /// The recording on a time grid of step `dt` (s): see [`resample`].
    pub fn resample(&self, dt: f64) -> Result<Resampled, RecordingError> {
        resample::resample(self, dt, &resample::Filter::default())
    }
}

#[cfg(test)]
mod tests;

//! Reading recordings: the CSV format and the ETH/UCY pedestrian text, each error at its
//! line and column.

use std::collections::HashMap;

use super::{Recording, RecordingError, Sample, Track};

/// The CSV columns: required first, then optional.
const REQUIRED: [&str; 4] = ["time", "agent", "x", "y"];
const OPTIONAL: [&str; 2] = ["theta", "v"];
/// The other columns of ipgsim's own `trajectory.csv`, read past (rows whose `status` is
/// `removed` are skipped: the agent has left).
const IGNORED: [&str; 5] = ["step", "name", "vx", "vy", "status"];

fn syntax(source: &str, line: usize, column: usize, message: String) -> RecordingError {
    RecordingError::Syntax {
        file: source.to_string(),
        line,
        column,
        message,
    }
}

/// The fields of a CSV line with the 1-based column each starts at. Fields may be quoted
/// (`"a, b"`, `""` for a quote), as `trajectory.csv` writes names.
fn csv_fields(line: &str) -> Result<Vec<(usize, String)>, usize> {
    let chars: Vec<char> = line.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    loop {
        let start = i;
        let mut field = String::new();
        if chars.get(i) == Some(&'"') {
            i += 1;
            loop {
                match chars.get(i) {
                    None => return Err(start + 1), // unterminated quote
                    Some('"') if chars.get(i + 1) == Some(&'"') => {
                        field.push('"');
                        i += 2;
                    }
                    Some('"') => {
                        i += 1;
                        break;
                    }
                    Some(c) => {
                        field.push(*c);
                        i += 1;
                    }
                }
            }
            if i < chars.len() && chars[i] != ',' {
                return Err(i + 1);
            }
        } else {
            while i < chars.len() && chars[i] != ',' {
                field.push(chars[i]);
                i += 1;
            }
        }
        out.push((start + 1, field.trim().to_string()));
        if i >= chars.len() {
            return Ok(out);
        }
        i += 1; // the comma
    }
}

/// A finite number, or an error naming the field.
fn number(
    text: &str,
    name: &str,
    source: &str,
    line: usize,
    column: usize,
) -> Result<f64, RecordingError> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(syntax(
            source,
            line,
            column,
            format!("`{name}` must be a finite number, got `{text}`"),
        )),
        Err(_) => Err(syntax(
            source,
            line,
            column,
            format!("`{name}` must be a number, got `{text}`"),
        )),
    }
}

/// Collects samples per agent in order of first appearance; refuses a repeated time.
#[derive(Default)]
struct Tracks {
    index: HashMap<String, usize>,
    tracks: Vec<Track>,
    /// Per track: the line of each sample (for a repeated time's message).
    lines: Vec<Vec<usize>>,
}

impl Tracks {
    fn push(&mut self, agent: &str, sample: Sample, line: usize) {
        let k = *self.index.entry(agent.to_string()).or_insert_with(|| {
            self.tracks.push(Track {
                agent: agent.to_string(),
                samples: Vec::new(),
            });
            self.lines.push(Vec::new());
            self.tracks.len() - 1
        });
        self.tracks[k].samples.push(sample);
        self.lines[k].push(line);
    }

    /// The tracks sorted in time; a time given twice for one agent is an error at the
    /// second line.
    fn finish(mut self, source: &str) -> Result<Recording, RecordingError> {
        if self.tracks.is_empty() {
            return Err(RecordingError::Unusable {
                file: source.to_string(),
                message: "no samples".into(),
            });
        }
        for (track, lines) in self.tracks.iter_mut().zip(&self.lines) {
            let mut order: Vec<usize> = (0..track.samples.len()).collect();
            order.sort_by(|&a, &b| {
                let (sa, sb) = (&track.samples[a], &track.samples[b]);
                sa.t.total_cmp(&sb.t).then(lines[a].cmp(&lines[b]))
            });
            for w in order.windows(2) {
                if track.samples[w[0]].t == track.samples[w[1]].t {
                    let (first, second) = (lines[w[0]], lines[w[1]]);
                    return Err(syntax(
                        source,
                        second,
                        1,
                        format!(
                            "agent `{}` has a second sample at time {} (the first is on line {first})",
                            track.agent, track.samples[w[0]].t
                        ),
                    ));
                }
            }
            track.samples = order.iter().map(|&i| track.samples[i]).collect();
        }
        Ok(Recording {
            source: source.to_string(),
            tracks: self.tracks,
        })
    }
}

/// `time,agent,x,y[,theta,v]`: a header naming the columns (any order), then one sample
/// per line; blank lines and lines starting with `#` are skipped.
pub(super) fn csv(text: &str, source: &str) -> Result<Recording, RecordingError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.trim_start_matches('\u{feff}')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(RecordingError::Unusable {
            file: source.to_string(),
            message: format!(
                "empty: expected a header line `{}` (optional columns: {})",
                REQUIRED.join(","),
                OPTIONAL.join(", ")
            ),
        });
    };
    let fields = csv_fields(header)
        .map_err(|c| syntax(source, header_line, c, "unterminated quote".into()))?;
    let mut column_of: HashMap<&str, usize> = HashMap::new();
    for (k, (col, name)) in fields.iter().enumerate() {
        let known = REQUIRED
            .iter()
            .chain(&OPTIONAL)
            .chain(&IGNORED)
            .find(|n| **n == name.as_str());
        let Some(known) = known else {
            return Err(syntax(
                source,
                header_line,
                *col,
                format!(
                    "unknown column `{name}`: the columns are {} and optionally {} (and {}, read past, as in ipgsim's trajectory.csv)",
                    REQUIRED.join(", "),
                    OPTIONAL.join(", "),
                    IGNORED.join(", ")
                ),
            ));
        };
        if column_of.insert(known, k).is_some() {
            return Err(syntax(
                source,
                header_line,
                *col,
                format!("column `{name}` is named twice"),
            ));
        }
    }
    if let Some(missing) = REQUIRED.iter().find(|n| !column_of.contains_key(*n)) {
        return Err(syntax(
            source,
            header_line,
            1,
            format!(
                "the header has no `{missing}` column (required: {})",
                REQUIRED.join(", ")
            ),
        ));
    }
    let mut tracks = Tracks::default();
    for (line, text) in lines {
        let fields =
            csv_fields(text).map_err(|c| syntax(source, line, c, "unterminated quote".into()))?;
        if fields.len() != column_of.len() {
            let col = fields.last().map_or(1, |f| f.0);
            return Err(syntax(
                source,
                line,
                col,
                format!(
                    "{} fields, but the header has {} columns",
                    fields.len(),
                    column_of.len()
                ),
            ));
        }
        let get = |name: &str| column_of.get(name).map(|&k| &fields[k]);
        let num = |name: &str| -> Result<Option<f64>, RecordingError> {
            get(name)
                .map(|(col, text)| number(text, name, source, line, *col))
                .transpose()
        };
        // Not in the scene at that time (gone, or yet to enter).
        if get("status").is_some_and(|(_, s)| s == "removed" || s == "waiting") {
            continue;
        }
        let (t, x, y) = (num("time")?, num("x")?, num("y")?);
        let (agent_col, agent) = get("agent").expect("required");
        if agent.is_empty() {
            return Err(syntax(
                source,
                line,
                *agent_col,
                "`agent` is empty: give each agent a label".into(),
            ));
        }
        let sample = Sample {
            t: t.expect("required"),
            x: x.expect("required"),
            y: y.expect("required"),
            theta: num("theta")?,
            v: num("v")?,
        };
        tracks.push(agent, sample, line);
    }
    tracks.finish(source)
}

/// The ETH/UCY text: `frame ped_id x y` per line (spaces or tabs; ids and frames may be
/// written as decimals, `780.0`); time is `frame * frame_dt`.
pub(super) fn pedestrian(
    text: &str,
    source: &str,
    frame_dt: f64,
) -> Result<Recording, RecordingError> {
    if !(frame_dt > 0.0) || !frame_dt.is_finite() {
        return Err(RecordingError::Unusable {
            file: source.to_string(),
            message: format!("the seconds per frame must be positive, got {frame_dt}"),
        });
    }
    let mut tracks = Tracks::default();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let trimmed = raw.trim_start_matches('\u{feff}');
        if trimmed.trim().is_empty() || trimmed.trim_start().starts_with('#') {
            continue;
        }
        // Fields with their 1-based columns.
        let mut fields = Vec::new();
        let mut start = None;
        for (i, c) in trimmed.char_indices().chain([(trimmed.len(), ' ')]) {
            match (c.is_whitespace() || c == ',', start) {
                (true, Some(s)) => {
                    fields.push((trimmed[..s].chars().count() + 1, &trimmed[s..i]));
                    start = None;
                }
                (false, None) => start = Some(i),
                _ => {}
            }
        }
        if fields.len() != 4 {
            let col = fields.get(4).map_or(1, |f| f.0);
            return Err(syntax(
                source,
                line,
                col,
                format!(
                    "expected 4 fields `frame ped_id x y`, found {}",
                    fields.len()
                ),
            ));
        }
        let names = ["frame", "ped_id", "x", "y"];
        let mut v = [0.0; 4];
        for (j, (col, text)) in fields.iter().enumerate() {
            v[j] = number(text, names[j], source, line, *col)?;
        }
        let (frame_col, id_col) = (fields[0].0, fields[1].0);
        if v[0] < 0.0 || v[0].fract() != 0.0 {
            return Err(syntax(
                source,
                line,
                frame_col,
                format!("`frame` must be a whole number >= 0, got `{}`", fields[0].1),
            ));
        }
        if v[1].fract() != 0.0 {
            return Err(syntax(
                source,
                line,
                id_col,
                format!("`ped_id` must be a whole number, got `{}`", fields[1].1),
            ));
        }
        let sample = Sample {
            t: v[0] * frame_dt,
            x: v[2],
            y: v[3],
            theta: None,
            v: None,
        };
        tracks.push(&format!("{}", v[1] as i64), sample, line);
    }
    tracks.finish(source)
}

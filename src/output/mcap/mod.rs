//! A replay as an MCAP file for Foxglove (`ipgsim export DIR --mcap OUT`): JSON messages
//! with Foxglove's well-known JSON Schemas, so the episode opens beside robot logs.
//!
//! Topics (all in frame `world`, z = 0 the ground, metres, radians, headings as quaternions
//! about +z; log time = episode time from [`EPOCH_NS`]):
//!
//! | topic | schema | when |
//! | --- | --- | --- |
//! | [`MAP_TOPIC`] | `foxglove.SceneUpdate` | once at t = 0: boundary, obstacles, zones, goals |
//! | [`AGENTS_TOPIC`] | `foxglove.SceneUpdate` | t = 0 and whenever a status changes: bodies |
//! | [`LABELS_TOPIC`] | `foxglove.SceneUpdate` | with [`AGENTS_TOPIC`]: name labels |
//! | [`TF_TOPIC`] | `foxglove.FrameTransforms` | every exported frame: `world` -> `agent_<name>` |
//! | [`PLANS_TOPIC`] | `foxglove.SceneUpdate` | every exported frame with a planned trajectory |
//! | [`PREDICTIONS_TOPIC`] | `foxglove.SceneUpdate` | every exported frame with predictions of others |
//! | [`DIAGNOSTICS_TOPIC`] | `ipgsim.PlanDiagnostics` | one per agent and exported step with plans |
//! | [`EVENTS_TOPIC`] | `foxglove.Log` | each event, plus the episode's start and end |
//! | [`EVENT_MARKERS_TOPIC`] | `foxglove.SceneUpdate` | each step with events: markers |
//!
//! Agents' bodies are published in their own frames (`frame_locked`) and moved by `/tf`, so
//! a step costs one transform per agent, and Foxglove can follow an agent (display frame
//! `agent_<name>`). Every `/agents` message holds the whole state (removed agents deleted),
//! so the last one before a seek target draws it. Files: `foxglove` (the message types),
//! `scene` (what is drawn), `diagnostics` (the `/diagnostics` type and schema), `schemas/`
//! (Foxglove's JSON Schemas, copied unchanged). The `mcap` crate is used only here.

mod diagnostics;
mod foxglove;
mod scene;

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use self::foxglove::{
    FRAME_TRANSFORMS_SCHEMA, FrameTransform, FrameTransforms, LOG_INFO, LOG_SCHEMA, Log, Quat,
    SCENE_UPDATE_SCHEMA, Time, v3,
};
use crate::fsio::AtomicFile;
use crate::output::replay::Replay;

/// The scene: boundary, obstacles, zones, goals (`foxglove.SceneUpdate`, once).
pub const MAP_TOPIC: &str = "/map";
/// Agent bodies, in their frames (`foxglove.SceneUpdate`, at t = 0 and on status changes).
pub const AGENTS_TOPIC: &str = "/agents";
/// Agent name labels, in their frames (`foxglove.SceneUpdate`, with [`AGENTS_TOPIC`]).
pub const LABELS_TOPIC: &str = "/agents/labels";
/// `world` -> `agent_<name>` for every present agent (`foxglove.FrameTransforms`, per frame).
pub const TF_TOPIC: &str = "/tf";
/// Each agent's planned trajectory (`foxglove.SceneUpdate`, per exported step with plans).
pub const PLANS_TOPIC: &str = "/plans";
/// What each agent predicted the others would do (`foxglove.SceneUpdate`, with plans).
pub const PREDICTIONS_TOPIC: &str = "/predictions";
/// Planner diagnostics per agent and step (`ipgsim.PlanDiagnostics`, with plans).
pub const DIAGNOSTICS_TOPIC: &str = "/diagnostics";
/// Events as log lines (`foxglove.Log`): collisions, goals, planner errors, start and end.
pub const EVENTS_TOPIC: &str = "/events";
/// Where events happened (`foxglove.SceneUpdate`, markers kept for one second).
pub const EVENT_MARKERS_TOPIC: &str = "/events/markers";

/// Frame 0's log time (ns): episode time starts at the epoch, which Foxglove shows as
/// seconds from the start.
pub const EPOCH_NS: u64 = 0;

/// What to export.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct McapOptions {
    /// Export the recorded plans (`/plans`, `/predictions`, `/diagnostics`) when the replay
    /// has them (default true; ignored when it has none).
    pub plans: bool,
    /// Export every `every`-th frame (and always the last) of `/tf` and the plan topics
    /// (default 1: all). Status changes and events keep their exact times.
    pub every: usize,
}

impl Default for McapOptions {
    fn default() -> Self {
        Self {
            plans: true,
            every: 1,
        }
    }
}

impl McapOptions {
    /// Checks the options; the error names the bad field.
    pub fn validate(&self) -> Result<(), McapError> {
        if self.every == 0 {
            return Err(McapError::Options {
                field: "every",
                message: "must be at least 1 (1 exports every frame)".into(),
            });
        }
        Ok(())
    }
}

/// What an export wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct McapSummary {
    /// Messages written, all topics.
    pub messages: u64,
    /// Channels (topics) written.
    pub channels: usize,
    /// Time from the first to the last message (s).
    pub duration_s: f64,
    /// Size of the file (bytes).
    pub bytes: u64,
}

/// Why an export failed (nothing is left at the output path then).
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// An option is out of range.
    #[error("invalid MCAP export option `{field}`: {message}")]
    Options {
        /// The option's field name.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The replay cannot be exported as it is.
    #[error("cannot export the replay: {0}")]
    Replay(String),
    /// The output cannot be written.
    #[error("{path}: {source}")]
    Io {
        /// The output file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("{path}: MCAP: {source}")]
    Mcap {
        /// The output file.
        path: PathBuf,
        /// What the `mcap` crate reported.
        #[source]
        source: ::mcap::McapError,
    },
    /// A message could not be encoded as JSON.
    #[error("{topic}: cannot encode a message: {source}")]
    Encode {
        /// The message's topic.
        topic: &'static str,
        /// Why.
        #[source]
        source: serde_json::Error,
    },
}

/// Writes `replay` to `out` as MCAP (whole or not at all: a temporary file beside `out` is
/// renamed over it once complete).
pub fn write_mcap(
    replay: &Replay,
    opts: &McapOptions,
    out: &Path,
) -> Result<McapSummary, McapError> {
    opts.validate()?;
    check_replay(replay)?;
    let io = |source| McapError::Io {
        path: out.to_path_buf(),
        source,
    };
    if out.is_dir() {
        return Err(io(std::io::Error::other("is a directory")));
    }
    let file = AtomicFile::create(out).map_err(io)?;
    // `AtomicFile` cannot seek: the writer buffers each chunk (1 MiB) and writes it whole.
    let options = ::mcap::WriteOptions::new()
        .compression(None)
        .disable_seeking(true)
        .profile("")
        .library(format!("ipgsim {}", env!("CARGO_PKG_VERSION")));
    let writer = options
        .create(::mcap::write::NoSeek::new(file))
        .map_err(|e| mcap_error(out, e))?;
    let mut w = Out {
        w: writer,
        buf: Vec::with_capacity(1 << 16),
        seq: BTreeMap::new(),
        messages: 0,
        path: out,
    };
    let channels = export(replay, opts, &mut w)?;
    let messages = w.messages;
    let mut writer = w.w;
    let summary = writer.finish().map_err(|e| mcap_error(out, e))?;
    let file = writer.into_inner().into_inner();
    file.commit().map_err(io)?;
    let bytes = std::fs::metadata(out).map_err(io)?.len();
    let (start, end) = summary
        .stats
        .map_or((0, 0), |s| (s.message_start_time, s.message_end_time));
    Ok(McapSummary {
        messages,
        channels,
        duration_s: (end - start) as f64 * 1e-9,
        bytes,
    })
}

fn mcap_error(path: &Path, e: ::mcap::McapError) -> McapError {
    match e {
        ::mcap::McapError::Io(source) => McapError::Io {
            path: path.to_path_buf(),
            source,
        },
        source => McapError::Mcap {
            path: path.to_path_buf(),
            source,
        },
    }
}

fn check_replay(r: &Replay) -> Result<(), McapError> {
    let bad = |m: String| Err(McapError::Replay(m));
    if !(r.meta.dt > 0.0 && r.meta.dt.is_finite()) {
        return bad(format!("step length dt = {} is not positive", r.meta.dt));
    }
    let n = r.agents();
    if n > 0 && !r.states.len().is_multiple_of(n) {
        return bad(format!("{} states for {n} agents", r.states.len()));
    }
    if r.status.len() != r.states.len() {
        return bad(format!(
            "{} status codes for {} states",
            r.status.len(),
            r.states.len()
        ));
    }
    if let Some(p) = r.plans.records.iter().find(|p| p.agent as usize >= n) {
        return bad(format!(
            "a plan of agent {} at step {} ({n} agents)",
            p.agent, p.step
        ));
    }
    Ok(())
}

/// The writer, the reused encoding buffer and the per-channel sequence numbers.
struct Out<'p, W: Write + Seek> {
    w: ::mcap::Writer<W>,
    buf: Vec<u8>,
    seq: BTreeMap<u16, u32>,
    messages: u64,
    path: &'p Path,
}

/// A channel written to.
#[derive(Clone, Copy)]
struct Channel {
    id: u16,
    topic: &'static str,
}

impl<W: Write + Seek> Out<'_, W> {
    fn channel(
        &mut self,
        topic: &'static str,
        schema: &str,
        data: &str,
    ) -> Result<Channel, McapError> {
        let sid = self
            .w
            .add_schema(schema, "jsonschema", data.as_bytes())
            .map_err(|e| mcap_error(self.path, e))?;
        let id = self
            .w
            .add_channel(sid, topic, "json", &BTreeMap::new())
            .map_err(|e| mcap_error(self.path, e))?;
        Ok(Channel { id, topic })
    }

    fn emit<T: Serialize>(&mut self, ch: Channel, ns: u64, msg: &T) -> Result<(), McapError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg).map_err(|source| McapError::Encode {
            topic: ch.topic,
            source,
        })?;
        let seq = self.seq.entry(ch.id).or_insert(0);
        *seq += 1;
        let header = ::mcap::records::MessageHeader {
            channel_id: ch.id,
            sequence: *seq,
            log_time: ns,
            publish_time: ns,
        };
        self.w
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| mcap_error(self.path, e))?;
        self.messages += 1;
        Ok(())
    }
}

/// Writes the metadata, channels and every message in time order; returns the channels.
fn export<W: Write + Seek>(
    replay: &Replay,
    opts: &McapOptions,
    w: &mut Out<'_, W>,
) -> Result<usize, McapError> {
    let meta = &replay.meta;
    let n = replay.agents();
    let frames = replay.frames();
    let last = frames.saturating_sub(1);
    let every = opts.every;
    let ns = |f: usize| EPOCH_NS + (f as f64 * meta.dt * 1e9).round() as u64;
    let exported = |f: usize| f.is_multiple_of(every) || f == last;
    let next_exported = |f: usize| (f + every - f % every).min(last);

    w.w.write_metadata(&::mcap::records::Metadata {
        name: "ipgsim".into(),
        metadata: episode_metadata(replay, opts),
    })
    .map_err(|e| mcap_error(w.path, e))?;

    const SCENE: &str = "foxglove.SceneUpdate";
    let map = w.channel(MAP_TOPIC, SCENE, SCENE_UPDATE_SCHEMA)?;
    let moving = if n > 0 && frames > 0 {
        Some((
            w.channel(AGENTS_TOPIC, SCENE, SCENE_UPDATE_SCHEMA)?,
            w.channel(LABELS_TOPIC, SCENE, SCENE_UPDATE_SCHEMA)?,
            w.channel(
                TF_TOPIC,
                "foxglove.FrameTransforms",
                FRAME_TRANSFORMS_SCHEMA,
            )?,
        ))
    } else {
        None
    };
    let records = &replay.plans.records;
    let with_plans = opts.plans && !records.is_empty();
    let plans = if with_plans && records.iter().any(|p| p.trajectory.len() >= 2) {
        Some(w.channel(PLANS_TOPIC, SCENE, SCENE_UPDATE_SCHEMA)?)
    } else {
        None
    };
    let predictions = if with_plans && records.iter().any(|p| !p.predictions.is_empty()) {
        Some(w.channel(PREDICTIONS_TOPIC, SCENE, SCENE_UPDATE_SCHEMA)?)
    } else {
        None
    };
    let diagnostics = if with_plans {
        let schema = diagnostics::schema(&replay.plans.diagnostics);
        Some(w.channel(DIAGNOSTICS_TOPIC, diagnostics::SCHEMA_NAME, &schema)?)
    } else {
        None
    };
    let events = w.channel(EVENTS_TOPIC, "foxglove.Log", LOG_SCHEMA)?;
    let markers = if meta.events.is_empty() {
        None
    } else {
        Some(w.channel(EVENT_MARKERS_TOPIC, SCENE, SCENE_UPDATE_SCHEMA)?)
    };
    let channels = 2
        + 3 * usize::from(moving.is_some())
        + usize::from(plans.is_some())
        + usize::from(predictions.is_some())
        + usize::from(diagnostics.is_some())
        + usize::from(markers.is_some());

    // Events by step (stable: recorded order within a step); late ones at the last frame.
    let mut by_step: Vec<(usize, &crate::sim::Event)> = meta.events.iter().enumerate().collect();
    by_step.sort_by_key(|(_, e)| e.step);
    let mut next_event = 0;
    let marker_life = Time::from_ns((scene::EVENT_MARKER_S * 1e9) as u64);

    let t0 = Time::from_ns(ns(0));
    w.emit(map, ns(0), &scene::map_update(meta, t0))?;
    w.emit(
        events,
        ns(0),
        &Log {
            timestamp: t0,
            level: LOG_INFO,
            message: format!(
                "episode start: scene {}, seed {}, {n} agents, dt {} s",
                meta.scene, meta.seed, meta.dt
            ),
            name: "episode",
            file: "",
            line: 0,
        },
    )?;
    let agent_frames: Vec<String> = meta
        .agents
        .iter()
        .map(|a| scene::agent_frame(&a.name))
        .collect();
    let mut tf = FrameTransforms {
        transforms: Vec::with_capacity(n),
    };
    for f in 0..frames {
        let t_ns = ns(f);
        let t = Time::from_ns(t_ns);
        let status = replay.frame_status(f);
        if let Some((agents, labels, tf_ch)) = moving {
            if f == 0 || status != replay.frame_status(f - 1) {
                let (b, l) = scene::agents_update(meta, status, &agent_frames, t);
                w.emit(agents, t_ns, &b)?;
                w.emit(labels, t_ns, &l)?;
            }
            if exported(f) {
                tf.transforms.clear();
                for (i, s) in replay.frame(f).iter().enumerate() {
                    if status[i] == 3 {
                        continue;
                    }
                    tf.transforms.push(FrameTransform {
                        timestamp: t,
                        parent_frame_id: scene::WORLD,
                        child_frame_id: &agent_frames[i],
                        translation: v3(f64::from(s[0]), f64::from(s[1]), 0.0),
                        rotation: Quat::yaw(f64::from(s[2])),
                    });
                }
                w.emit(tf_ch, t_ns, &tf)?;
            }
        }
        if with_plans && exported(f) {
            let at = replay.plans_at(f);
            if !at.is_empty() {
                let step_ns = if f == last {
                    (every as f64 * meta.dt * 1e9).round() as u64
                } else {
                    ns(next_exported(f)) - t_ns
                };
                let (p, q) = scene::plan_updates(replay, at, t, Time::from_ns(step_ns));
                // Nothing to draw, nothing sent: the last ones expire by their lifetime.
                if let (Some(ch), false) = (plans, p.entities.is_empty()) {
                    w.emit(ch, t_ns, &p)?;
                }
                if let (Some(ch), false) = (predictions, q.entities.is_empty()) {
                    w.emit(ch, t_ns, &q)?;
                }
                if let Some(ch) = diagnostics {
                    for r in at {
                        w.emit(ch, t_ns, &diagnostics::message(replay, r, f, t))?;
                    }
                }
            }
        }
        let start = next_event;
        while next_event < by_step.len() && (by_step[next_event].1.step as usize <= f || f == last)
        {
            next_event += 1;
        }
        let here = &by_step[start..next_event];
        for (_, e) in here {
            w.emit(events, t_ns, &scene::event_log(meta, e, t))?;
        }
        if let (Some(ch), false) = (markers, here.is_empty()) {
            w.emit(ch, t_ns, &scene::event_markers(meta, here, t, marker_life))?;
        }
    }
    let end = ns(last);
    w.emit(
        events,
        end,
        &Log {
            timestamp: Time::from_ns(end),
            level: LOG_INFO,
            message: format!(
                "episode end: {} after {} steps ({:.3} s)",
                meta.end_reason,
                meta.steps,
                last as f64 * meta.dt
            ),
            name: "episode",
            file: "",
            line: 0,
        },
    )?;
    Ok(channels)
}

/// The MCAP metadata record `ipgsim`: where the episode came from.
fn episode_metadata(replay: &Replay, opts: &McapOptions) -> BTreeMap<String, String> {
    let m = &replay.meta;
    let mut out = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        out.insert(k.to_string(), v);
    };
    put("scene", m.scene.clone());
    put("source", m.source.clone());
    if let Some(d) = &m.description {
        put("description", d.clone());
    }
    put("seed", m.seed.to_string());
    put("dt", m.dt.to_string());
    put("steps", m.steps.to_string());
    put("frames", replay.frames().to_string());
    put("agents", replay.agents().to_string());
    put("end_reason", m.end_reason.clone());
    put("every", opts.every.to_string());
    put("plans", (opts.plans && m.has_plans).to_string());
    put("ipgsim_version", env!("CARGO_PKG_VERSION").to_string());
    out
}

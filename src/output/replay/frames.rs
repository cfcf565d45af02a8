//! An episode's frames as the outputs read them: [`FrameSource`], served from memory (a
//! [`Replay`]) or from a [`FrameSpool`], the file a run streams its frames into so that
//! its memory stays O(agents) however long it runs.
//!
//! Outputs read frames a column at a time (one state component of a block of agents over
//! every frame, agent-major), in blocks sized by [`block_agents`] so that no read holds
//! more than [`BLOCK_BYTES`].

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::ops::Range;
use std::path::Path;

use super::record::quantise;
use super::{Replay, STATE_SCALE, status_code};
use crate::sim::Simulation;

/// The most a block read holds, in bytes (the outputs' working set beside the world).
pub(super) const BLOCK_BYTES: usize = 8 << 20;

/// Frames of an episode: states on the grid of [`STATE_SCALE`] and status codes
/// ([`status_code`]) of every agent at every frame.
pub trait FrameSource {
    /// Number of agents.
    fn agents(&self) -> usize;
    /// Number of frames.
    fn frames(&self) -> usize;
    /// The simulation step of frame 0.
    fn first_step(&self) -> u64;
    /// Component `c` (0 x, 1 y, 2 theta, 3 v) of the agents in `agents`, in units of
    /// `1 / STATE_SCALE[c]`: agent-major, `frames()` values per agent.
    fn column(&self, c: usize, agents: Range<usize>) -> std::io::Result<Vec<i32>>;
    /// The status codes of the agents in `agents`, agent-major.
    fn status_column(&self, agents: Range<usize>) -> std::io::Result<Vec<u8>>;
    /// The status codes of every agent at the frames in `frames`, frame-major.
    fn status_frames(&self, frames: Range<usize>) -> std::io::Result<Vec<u8>>;
}

/// How many agents a block of `bytes_per_value` per agent and frame may hold (at least one).
pub(super) fn block_agents(source: &dyn FrameSource, bytes_per_value: usize) -> usize {
    let per_agent = (source.frames() * bytes_per_value).max(1);
    (BLOCK_BYTES / per_agent).clamp(1, source.agents().max(1))
}

/// The blocks of agents `0..agents` of at most `block` each.
pub(super) fn blocks(agents: usize, block: usize) -> impl Iterator<Item = Range<usize>> {
    (0..agents)
        .step_by(block.max(1))
        .map(move |a| a..(a + block.max(1)).min(agents))
}

impl FrameSource for Replay {
    fn agents(&self) -> usize {
        Replay::agents(self)
    }
    fn frames(&self) -> usize {
        Replay::frames(self)
    }
    fn first_step(&self) -> u64 {
        0
    }
    fn column(&self, c: usize, agents: Range<usize>) -> std::io::Result<Vec<i32>> {
        let (a, f) = (Replay::agents(self), Replay::frames(self));
        // Frames are on the grid already (FrameRecorder), so quantising again is exact.
        Ok(agents
            .flat_map(|agent| (0..f).map(move |frame| (agent, frame)))
            .map(|(agent, frame)| {
                quantise(self.states[frame * a + agent][c] as f64, STATE_SCALE[c])
            })
            .collect())
    }
    fn status_column(&self, agents: Range<usize>) -> std::io::Result<Vec<u8>> {
        let (a, f) = (Replay::agents(self), Replay::frames(self));
        Ok(agents
            .flat_map(|agent| (0..f).map(move |frame| self.status[frame * a + agent]))
            .collect())
    }
    fn status_frames(&self, frames: Range<usize>) -> std::io::Result<Vec<u8>> {
        let a = Replay::agents(self);
        Ok(self.status[frames.start * a..frames.end * a].to_vec())
    }
}

/// Frames streamed to an unnamed temporary file as a run goes: per frame, the four
/// quantised components of every agent (i32, little-endian, one plane per component),
/// then every agent's status code.
pub struct FrameSpool {
    out: BufWriter<File>,
    agents: usize,
    frames: usize,
    first_step: u64,
    row: Vec<u8>,
    /// The first write that failed: later frames are not written, and
    /// [`FrameSpool::finish`] returns it.
    failed: Option<std::io::Error>,
}

impl FrameSpool {
    /// A spool in `dir` (the run's output folder, so the frames take disk, not the memory
    /// of a RAM-backed temporary folder), holding the current frame.
    pub fn new(dir: &Path, sim: &Simulation) -> std::io::Result<Self> {
        let agents = sim.world().agents.len();
        let mut spool = Self {
            out: BufWriter::with_capacity(1 << 20, tempfile::tempfile_in(dir)?),
            agents,
            frames: 0,
            first_step: sim.world().step,
            row: Vec::with_capacity(17 * agents),
            failed: None,
        };
        spool.record(sim);
        match spool.failed.take() {
            Some(e) => Err(e),
            None => Ok(spool),
        }
    }

    /// Appends the current frame (after a failed write, nothing: see
    /// [`FrameSpool::finish`]).
    pub fn record(&mut self, sim: &Simulation) {
        if self.failed.is_some() {
            return;
        }
        let w = sim.world();
        self.row.clear();
        for (c, scale) in STATE_SCALE.iter().enumerate() {
            for s in &w.states {
                let v = [s.x, s.y, s.theta, s.v][c];
                self.row.extend(quantise(v, *scale).to_le_bytes());
            }
        }
        self.row.extend(w.status.iter().map(|s| status_code(*s)));
        match self.out.write_all(&self.row) {
            Ok(()) => self.frames += 1,
            Err(e) => self.failed = Some(e),
        }
    }

    /// The spooled frames, ready to read, or the error of the first write that failed.
    pub fn finish(self) -> std::io::Result<SpooledFrames> {
        if let Some(e) = self.failed {
            return Err(e);
        }
        let file = self.out.into_inner().map_err(|e| e.into_error())?;
        Ok(SpooledFrames {
            file,
            agents: self.agents,
            frames: self.frames,
            first_step: self.first_step,
        })
    }
}

/// The frames of a finished [`FrameSpool`] (the file goes when this is dropped).
pub struct SpooledFrames {
    file: File,
    agents: usize,
    frames: usize,
    first_step: u64,
}

/// Reads of less than this many bytes per frame go through whole chunks of frames.
const SEEK_MIN: usize = 4096;

impl SpooledFrames {
    fn frame_bytes(&self) -> usize {
        17 * self.agents
    }

    /// Calls `each(frame, bytes)` with the `len` bytes at `offset` within every frame.
    fn slices(
        &self,
        offset: usize,
        len: usize,
        frames: Range<usize>,
        mut each: impl FnMut(usize, &[u8]),
    ) -> std::io::Result<()> {
        let fb = self.frame_bytes();
        let mut file = &self.file;
        if len >= SEEK_MIN || fb <= len {
            let mut buf = vec![0u8; len];
            for f in frames {
                file.seek(SeekFrom::Start((f * fb + offset) as u64))?;
                file.read_exact(&mut buf)?;
                each(f, &buf);
            }
            return Ok(());
        }
        // Narrow slices: read whole runs of frames and cut them out.
        let per_chunk = ((1 << 20) / fb).max(1);
        let mut buf = vec![0u8; per_chunk * fb];
        let mut f = frames.start;
        while f < frames.end {
            let n = per_chunk.min(frames.end - f);
            file.seek(SeekFrom::Start((f * fb) as u64))?;
            file.read_exact(&mut buf[..n * fb])?;
            for k in 0..n {
                each(f + k, &buf[k * fb + offset..k * fb + offset + len]);
            }
            f += n;
        }
        Ok(())
    }
}

impl FrameSource for SpooledFrames {
    fn agents(&self) -> usize {
        self.agents
    }
    fn frames(&self) -> usize {
        self.frames
    }
    fn first_step(&self) -> u64 {
        self.first_step
    }
    fn column(&self, c: usize, agents: Range<usize>) -> std::io::Result<Vec<i32>> {
        let (nf, b) = (self.frames, agents.len());
        let mut out = vec![0i32; b * nf];
        let offset = 4 * (c * self.agents + agents.start);
        self.slices(offset, 4 * b, 0..nf, |f, bytes| {
            for (k, q) in bytes.chunks_exact(4).enumerate() {
                out[k * nf + f] = i32::from_le_bytes([q[0], q[1], q[2], q[3]]);
            }
        })?;
        Ok(out)
    }
    fn status_column(&self, agents: Range<usize>) -> std::io::Result<Vec<u8>> {
        let (nf, b) = (self.frames, agents.len());
        let mut out = vec![0u8; b * nf];
        let offset = 16 * self.agents + agents.start;
        self.slices(offset, b, 0..nf, |f, bytes| {
            for (k, s) in bytes.iter().enumerate() {
                out[k * nf + f] = *s;
            }
        })?;
        Ok(out)
    }
    fn status_frames(&self, frames: Range<usize>) -> std::io::Result<Vec<u8>> {
        let mut out = Vec::with_capacity(frames.len() * self.agents);
        self.slices(16 * self.agents, self.agents, frames, |_, bytes| {
            out.extend_from_slice(bytes)
        })?;
        Ok(out)
    }
}

/// Whether frame `f` of an agent's status column is on its drawn path: it is present,
/// or was removed at that frame (not while it waits to enter).
fn is_drawn(status: &[u8], f: usize) -> bool {
    let removed = status_code(crate::sim::AgentStatus::Removed);
    let waiting = status_code(crate::sim::AgentStatus::Waiting);
    status[f] != waiting && (status[f] != removed || f == 0 || status[f - 1] != removed)
}

/// Calls `each(i, path)` with every agent's drawn path, `(step, x, y)` of each frame
/// where it is present and of the frame it was removed at, reading the frames a block of
/// agents at a time.
pub fn for_each_path(
    frames: &dyn FrameSource,
    mut each: impl FnMut(usize, &[(u64, f64, f64)]),
) -> std::io::Result<()> {
    // Per agent and frame: x, y, status, and the path's (step, x, y).
    let block = block_agents(frames, 4 + 4 + 1 + 24);
    let nf = frames.frames().max(1);
    let mut path = Vec::new();
    for agents in blocks(frames.agents(), block) {
        let xs = frames.column(0, agents.clone())?;
        let ys = frames.column(1, agents.clone())?;
        let status = frames.status_column(agents.clone())?;
        for (k, i) in agents.enumerate() {
            let span = k * nf..(k + 1) * nf;
            let (xs, ys, status) = (&xs[span.clone()], &ys[span.clone()], &status[span]);
            path.clear();
            path.extend((0..xs.len()).filter(|&f| is_drawn(status, f)).map(|f| {
                (
                    frames.first_step() + f as u64,
                    xs[f] as f64 / STATE_SCALE[0],
                    ys[f] as f64 / STATE_SCALE[1],
                )
            }));
            each(i, &path);
        }
    }
    Ok(())
}

/// The steps along every agent's drawn path, summed (the status columns alone tell).
pub fn path_steps(frames: &dyn FrameSource) -> std::io::Result<usize> {
    let nf = frames.frames().max(1);
    let mut steps = 0;
    for agents in blocks(frames.agents(), block_agents(frames, 1)) {
        for status in frames.status_column(agents)?.chunks(nf) {
            let drawn = (0..status.len()).filter(|&f| is_drawn(status, f)).count();
            steps += drawn.saturating_sub(1);
        }
    }
    Ok(steps)
}

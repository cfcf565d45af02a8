//! The replay's arrays as a safetensors file (little-endian typed tensors after a JSON
//! header; `safetensors.numpy.load_file` reads it in Python). `plans.safetensors` holds
//! only the plan tensors; the data inside `replay.html` holds the whole replay.
//!
//! Tensors (A agents, F frames, R plan records):
//! - `states_delta` I32 [4, A, F]: component c (x, y, theta, v) of agent a, in units of
//!   `1 / STATE_SCALE[c]`, as differences from the frame before (the first frame's value
//!   itself): their running sum over frames, divided by the scale, is the state (small
//!   integers compress far better than `f32`); `status` U8 [F, A] (see
//!   [`status_code`](super::status_code));
//! - `plan_step`, `plan_agent` U32 [R]; `plan_status` I32 [R] (-1 none);
//! - `plan_diag_offsets` U32 [R+1] into `plan_diag_name` U16 [D] and `plan_diag_value` F32 [D];
//! - `plan_traj_offsets` U32 [R+1] into rows of `plan_traj` F32 [P, 4];
//! - `plan_pred_offsets` U32 [R+1] into `plan_pred_agent` U32 [Q]; prediction q's rows are
//!   `plan_pred_state_offsets` U32 [Q+1] into `plan_pred_states` F32 [S, 4].
//!
//! Metadata: `replay` (the [`ReplayMeta`] as JSON) or, in a plans file, `plans` (JSON
//! `{"format": "ipgsim-plans", "version": 1, "diagnostics": [...], "statuses": [...]}`).

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

use safetensors::tensor::{Dtype, Metadata, SafeTensors, TensorInfo, TensorView};

use super::frames::{BLOCK_BYTES, FrameSource, block_agents, blocks};
use super::record::dequantise;
use super::{PlanLog, PlanRecord, REPLAY_VERSION, Replay, ReplayMeta, STATE_SCALE};
use crate::fsio::write_atomic;

/// The plans file a run writes with `--record plans`.
pub const PLANS_FILE: &str = "plans.safetensors";

/// A replay or plans container that cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ContainerError(pub String);

fn bad(msg: impl Into<String>) -> ContainerError {
    ContainerError(msg.into())
}

/// Named little-endian tensors before serialisation.
#[derive(Default)]
struct Tensors(Vec<(String, Dtype, Vec<usize>, Vec<u8>)>);

impl Tensors {
    fn f32s(&mut self, name: &str, shape: Vec<usize>, v: impl Iterator<Item = f32>) {
        let b = v.flat_map(f32::to_le_bytes).collect();
        self.0.push((name.into(), Dtype::F32, shape, b));
    }
    fn u32s(&mut self, name: &str, v: &[u32]) {
        let b = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.0.push((name.into(), Dtype::U32, vec![v.len()], b));
    }
    fn i32s(&mut self, name: &str, v: &[i32]) {
        let b = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.0.push((name.into(), Dtype::I32, vec![v.len()], b));
    }
    fn u16s(&mut self, name: &str, v: &[u16]) {
        let b = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.0.push((name.into(), Dtype::U16, vec![v.len()], b));
    }
    fn serialize(&self, metadata: HashMap<String, String>) -> Vec<u8> {
        let views: Vec<(String, TensorView<'_>)> = self
            .0
            .iter()
            .map(|(n, d, s, b)| {
                let v = TensorView::new(*d, s.clone(), b).expect("sizes match shapes");
                (n.clone(), v)
            })
            .collect();
        safetensors::serialize(views, Some(metadata)).expect("header within limits")
    }
}

fn rows(v: &[[f32; 4]]) -> impl Iterator<Item = f32> + '_ {
    v.iter().flatten().copied()
}

fn add_plans(t: &mut Tensors, log: &PlanLog) {
    let r = &log.records;
    let steps: Vec<u32> = r.iter().map(|p| p.step).collect();
    let agents: Vec<u32> = r.iter().map(|p| p.agent).collect();
    let status: Vec<i32> = r
        .iter()
        .map(|p| p.status.map_or(-1, |s| s as i32))
        .collect();
    let offsets = |len: &dyn Fn(&PlanRecord) -> usize| -> Vec<u32> {
        let mut o = vec![0u32];
        for p in r {
            o.push(o[o.len() - 1] + len(p) as u32);
        }
        o
    };
    t.u32s("plan_step", &steps);
    t.u32s("plan_agent", &agents);
    t.i32s("plan_status", &status);
    t.u32s("plan_diag_offsets", &offsets(&|p| p.diagnostics.len()));
    let names: Vec<u16> = r
        .iter()
        .flat_map(|p| p.diagnostics.iter().map(|d| d.0))
        .collect();
    t.u16s("plan_diag_name", &names);
    let values = r.iter().flat_map(|p| p.diagnostics.iter().map(|d| d.1));
    t.f32s("plan_diag_value", vec![names.len()], values);
    t.u32s("plan_traj_offsets", &offsets(&|p| p.trajectory.len()));
    let traj_rows: usize = r.iter().map(|p| p.trajectory.len()).sum();
    let traj = r.iter().flat_map(|p| rows(&p.trajectory));
    t.f32s("plan_traj", vec![traj_rows, 4], traj);
    t.u32s("plan_pred_offsets", &offsets(&|p| p.predictions.len()));
    let preds: Vec<&(u32, Vec<[f32; 4]>)> = r.iter().flat_map(|p| &p.predictions).collect();
    let pred_agents: Vec<u32> = preds.iter().map(|p| p.0).collect();
    t.u32s("plan_pred_agent", &pred_agents);
    let mut so = vec![0u32];
    for p in &preds {
        so.push(so[so.len() - 1] + p.1.len() as u32);
    }
    t.u32s("plan_pred_state_offsets", &so);
    let n_states = so[so.len() - 1] as usize;
    let states = preds.iter().flat_map(|p| rows(&p.1));
    t.f32s("plan_pred_states", vec![n_states, 4], states);
}

/// The whole replay as safetensors bytes.
pub fn replay_bytes(replay: &Replay) -> Vec<u8> {
    let mut out = Vec::new();
    write_replay(&mut out, &replay.meta, replay, &replay.plans).expect("writes to memory");
    out
}

/// A tensor to write: its bytes, or a name for those streamed from the frames.
enum Data {
    Bytes(Vec<u8>),
    StatesDelta,
    Status,
}

/// Writes the replay of `meta`, `frames` and `plans` as safetensors bytes to `out`,
/// reading the frames a block of agents at a time: memory stays O(agents) for frames
/// spooled to disk. The bytes are those `safetensors::serialize` would give.
pub fn write_replay(
    out: &mut dyn Write,
    meta: &ReplayMeta,
    frames: &dyn FrameSource,
    plans: &PlanLog,
) -> std::io::Result<()> {
    let (f, a) = (frames.frames(), frames.agents());
    let mut t = Tensors::default();
    if meta.has_plans {
        add_plans(&mut t, plans);
    }
    let mut tensors: Vec<(String, Dtype, Vec<usize>, usize, Data)> =
        t.0.into_iter()
            .map(|(n, d, s, b)| (n, d, s, b.len(), Data::Bytes(b)))
            .collect();
    tensors.push((
        "states_delta".into(),
        Dtype::I32,
        vec![4, a, f],
        16 * a * f,
        Data::StatesDelta,
    ));
    tensors.push(("status".into(), Dtype::U8, vec![f, a], a * f, Data::Status));
    // The order and header of `safetensors::serialize`: by descending dtype, then name.
    tensors.sort_by(|l, r| r.1.cmp(&l.1).then(l.0.cmp(&r.0)));
    let mut offset = 0;
    let mut infos = Vec::with_capacity(tensors.len());
    for (name, dtype, shape, len, _) in &tensors {
        let info = TensorInfo {
            dtype: *dtype,
            shape: shape.clone(),
            data_offsets: (offset, offset + len),
        };
        offset += len;
        infos.push((name.clone(), info));
    }
    let json = serde_json::to_string(meta).expect("meta serialises");
    let header = Metadata::new(Some(HashMap::from([("replay".to_string(), json)])), infos)
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    let mut header = serde_json::to_string(&header)
        .map_err(std::io::Error::other)?
        .into_bytes();
    header.resize(header.len().next_multiple_of(8), b' ');
    out.write_all(&(header.len() as u64).to_le_bytes())?;
    out.write_all(&header)?;
    for (_, _, _, _, data) in tensors {
        match data {
            Data::Bytes(b) => out.write_all(&b)?,
            Data::StatesDelta => write_states_delta(out, frames)?,
            Data::Status => write_status(out, frames)?,
        }
    }
    Ok(())
}

/// `status` U8 [F, A]: runs of whole frames.
fn write_status(out: &mut dyn Write, frames: &dyn FrameSource) -> std::io::Result<()> {
    let (f, a) = (frames.frames(), frames.agents());
    let per = (BLOCK_BYTES / a.max(1)).max(1);
    for start in (0..f).step_by(per) {
        out.write_all(&frames.status_frames(start..(start + per).min(f))?)?;
    }
    Ok(())
}

/// `states_delta` I32 [4, A, F]: per component and agent, differences over frames.
fn write_states_delta(out: &mut dyn Write, frames: &dyn FrameSource) -> std::io::Result<()> {
    let (f, a) = (frames.frames(), frames.agents());
    let block = block_agents(frames, 4);
    let mut bytes = Vec::new();
    for c in 0..STATE_SCALE.len() {
        for agents in blocks(a, block) {
            let column = frames.column(c, agents)?;
            for per_agent in column.chunks(f.max(1)) {
                bytes.clear();
                let mut prev = 0i32;
                for &q in per_agent {
                    bytes.extend(q.wrapping_sub(prev).to_le_bytes());
                    prev = q;
                }
                out.write_all(&bytes)?;
            }
        }
    }
    Ok(())
}

#[derive(serde::Serialize, serde::Deserialize)]
struct PlansHeader {
    format: String,
    version: u32,
    diagnostics: Vec<String>,
    statuses: Vec<String>,
}

/// Writes `log` to `path` as a plans file (whole or not at all).
pub fn write_plans(path: &Path, log: &PlanLog) -> std::io::Result<()> {
    write_atomic(path, &plans_bytes(log))
}

/// The bytes of `plans.safetensors` for `log` (see [`write_plans`]).
pub fn plans_bytes(log: &PlanLog) -> Vec<u8> {
    let mut t = Tensors::default();
    add_plans(&mut t, log);
    let header = PlansHeader {
        format: "ipgsim-plans".into(),
        version: REPLAY_VERSION,
        diagnostics: log.diagnostics.clone(),
        statuses: log.statuses.clone(),
    };
    let json = serde_json::to_string(&header).expect("header serialises");
    t.serialize(HashMap::from([("plans".to_string(), json)]))
}

/// Reads a plans file written by [`write_plans`].
pub fn read_plans(bytes: &[u8]) -> Result<PlanLog, ContainerError> {
    let st = SafeTensors::deserialize(bytes).map_err(|e| bad(format!("not a plans file: {e}")))?;
    let (_, md) = SafeTensors::read_metadata(bytes).map_err(|e| bad(e.to_string()))?;
    let json = md
        .metadata()
        .as_ref()
        .and_then(|m| m.get("plans"))
        .ok_or_else(|| bad("not a plans file: no `plans` metadata"))?;
    let h: PlansHeader =
        serde_json::from_str(json).map_err(|e| bad(format!("bad `plans` metadata: {e}")))?;
    if h.format != "ipgsim-plans" || h.version != REPLAY_VERSION {
        return Err(bad(format!(
            "plans format {} version {} (this build reads ipgsim-plans version {REPLAY_VERSION})",
            h.format, h.version
        )));
    }
    let records = read_plan_records(&st, h.diagnostics.len(), h.statuses.len())?;
    Ok(PlanLog {
        diagnostics: h.diagnostics,
        statuses: h.statuses,
        records,
    })
}

/// Reads the whole replay back from [`replay_bytes`].
pub fn read_replay(bytes: &[u8]) -> Result<Replay, ContainerError> {
    let st = SafeTensors::deserialize(bytes).map_err(|e| bad(format!("not a replay: {e}")))?;
    let (_, md) = SafeTensors::read_metadata(bytes).map_err(|e| bad(e.to_string()))?;
    let json = md
        .metadata()
        .as_ref()
        .and_then(|m| m.get("replay"))
        .ok_or_else(|| bad("not a replay: no `replay` metadata"))?;
    let meta: ReplayMeta =
        serde_json::from_str(json).map_err(|e| bad(format!("bad `replay` metadata: {e}")))?;
    let a = meta.agents.len();
    let status = tensor(&st, "status", Dtype::U8)?.to_vec();
    let deltas = i32s(&st, "states_delta")?;
    if a == 0 || status.len() % a != 0 || deltas.len() != 4 * status.len() {
        return Err(bad("`states_delta` and `status` do not match the agents"));
    }
    if meta.state_scale != STATE_SCALE {
        return Err(bad(format!(
            "state_scale {:?} (this build reads {STATE_SCALE:?})",
            meta.state_scale
        )));
    }
    let f = status.len() / a;
    let mut states = vec![[0.0f32; 4]; f * a];
    for (c, scale) in STATE_SCALE.iter().enumerate() {
        for agent in 0..a {
            let mut q = 0i32;
            for frame in 0..f {
                q = q.wrapping_add(deltas[(c * a + agent) * f + frame]);
                states[frame * a + agent][c] = dequantise(q, *scale);
            }
        }
    }
    let plans = if meta.has_plans {
        let records = read_plan_records(&st, meta.diagnostics.len(), meta.statuses.len())?;
        PlanLog {
            diagnostics: meta.diagnostics.clone(),
            statuses: meta.statuses.clone(),
            records,
        }
    } else {
        PlanLog::default()
    };
    Ok(Replay {
        meta,
        states,
        status,
        plans,
    })
}

fn tensor<'a>(st: &SafeTensors<'a>, name: &str, dtype: Dtype) -> Result<&'a [u8], ContainerError> {
    let t = st
        .tensor(name)
        .map_err(|_| bad(format!("tensor `{name}` missing")))?;
    if t.dtype() != dtype {
        return Err(bad(format!(
            "tensor `{name}` is {:?}, not {dtype:?}",
            t.dtype()
        )));
    }
    Ok(t.data())
}

/// The elements of tensor `name` of type `dtype`, `N` little-endian bytes each.
fn values<T, const N: usize>(
    st: &SafeTensors<'_>,
    name: &str,
    dtype: Dtype,
    from_le: fn([u8; N]) -> T,
) -> Result<Vec<T>, ContainerError> {
    let b = tensor(st, name, dtype)?;
    Ok(b.chunks_exact(N)
        .map(|c| from_le(c.try_into().expect("chunks of N")))
        .collect())
}

fn i32s(st: &SafeTensors<'_>, name: &str) -> Result<Vec<i32>, ContainerError> {
    values(st, name, Dtype::I32, i32::from_le_bytes)
}

fn u32s(st: &SafeTensors<'_>, name: &str) -> Result<Vec<u32>, ContainerError> {
    values(st, name, Dtype::U32, u32::from_le_bytes)
}

fn f32_rows(st: &SafeTensors<'_>, name: &str) -> Result<Vec<[f32; 4]>, ContainerError> {
    let v = values(st, name, Dtype::F32, f32::from_le_bytes)?;
    if v.len() % 4 != 0 {
        return Err(bad(format!("tensor `{name}` is not rows of 4")));
    }
    Ok(v.chunks_exact(4)
        .map(|c| c.try_into().expect("rows of 4"))
        .collect())
}

/// The ranges `o[k]..o[k+1]` of an offsets tensor, checked against `len` items.
fn ranges(
    o: &[u32],
    n: usize,
    len: usize,
    name: &str,
) -> Result<Vec<std::ops::Range<usize>>, ContainerError> {
    let ok =
        o.len() == n + 1 && o[0] == 0 && o.windows(2).all(|w| w[0] <= w[1]) && o[n] as usize == len;
    if !ok {
        return Err(bad(format!("tensor `{name}` is not a valid offsets list")));
    }
    Ok(o.windows(2).map(|w| w[0] as usize..w[1] as usize).collect())
}

fn read_plan_records(
    st: &SafeTensors<'_>,
    n_diagnostics: usize,
    n_statuses: usize,
) -> Result<Vec<PlanRecord>, ContainerError> {
    let steps = u32s(st, "plan_step")?;
    let agents = u32s(st, "plan_agent")?;
    let status = i32s(st, "plan_status")?;
    let n = steps.len();
    if agents.len() != n || status.len() != n {
        return Err(bad("plan tensors of different lengths"));
    }
    let names = values(st, "plan_diag_name", Dtype::U16, u16::from_le_bytes)?;
    let diag_values = values(st, "plan_diag_value", Dtype::F32, f32::from_le_bytes)?;
    if diag_values.len() != names.len() || names.iter().any(|k| *k as usize >= n_diagnostics) {
        return Err(bad("plan diagnostics do not match their names"));
    }
    let diag = ranges(
        &u32s(st, "plan_diag_offsets")?,
        n,
        names.len(),
        "plan_diag_offsets",
    )?;
    let traj = f32_rows(st, "plan_traj")?;
    let traj_r = ranges(
        &u32s(st, "plan_traj_offsets")?,
        n,
        traj.len(),
        "plan_traj_offsets",
    )?;
    let pred_agent = u32s(st, "plan_pred_agent")?;
    let pred_r = ranges(
        &u32s(st, "plan_pred_offsets")?,
        n,
        pred_agent.len(),
        "plan_pred_offsets",
    )?;
    let pred_states = f32_rows(st, "plan_pred_states")?;
    let q = pred_agent.len();
    let state_r = ranges(
        &u32s(st, "plan_pred_state_offsets")?,
        q,
        pred_states.len(),
        "plan_pred_state_offsets",
    )?;
    let mut out = Vec::with_capacity(n);
    for r in 0..n {
        let s = status[r];
        if s >= n_statuses as i32 || s < -1 {
            return Err(bad("plan status out of range"));
        }
        out.push(PlanRecord {
            step: steps[r],
            agent: agents[r],
            status: (s >= 0).then_some(s as u32),
            diagnostics: diag[r]
                .clone()
                .map(|k| (names[k], diag_values[k]))
                .collect(),
            trajectory: traj[traj_r[r].clone()].to_vec(),
            predictions: pred_r[r]
                .clone()
                .map(|k| (pred_agent[k], pred_states[state_r[k].clone()].to_vec()))
                .collect(),
        });
    }
    Ok(out)
}

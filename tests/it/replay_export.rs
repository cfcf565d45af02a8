//! `ipgsim export --mcap`: a recorded run becomes an MCAP file Foxglove reads, with its
//! well-known JSON schemas, one message per frame, plan and event, in time order.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use ipgsim::output::mcap::{
    AGENTS_TOPIC, DIAGNOSTICS_TOPIC, EVENT_MARKERS_TOPIC, EVENTS_TOPIC, LABELS_TOPIC, MAP_TOPIC,
    McapError, McapOptions, PLANS_TOPIC, PREDICTIONS_TOPIC, TF_TOPIC, write_mcap,
};
use ipgsim::output::replay::{FrameRecorder, Replay, load_dir};
use serde_json::Value;

use crate::common;

/// `ipgsim run ipg_hallway --record plans --steps 40`, read back from its folder.
fn recorded_hallway(dir: &Path) -> Replay {
    let run = dir.join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_ipgsim"))
        .args(["run", "ipg_hallway", "--out"])
        .arg(&run)
        .args(["--record", "plans", "--steps", "40"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let replay = load_dir(&run).unwrap();
    assert!(replay.meta.has_plans);
    assert_eq!(replay.frames(), 41);
    replay
}

/// Two blind agents meet head-on (collision, `continue`), reach their goals and leave
/// (`on_goal: remove`).
fn head_on_with_removal() -> Replay {
    let yaml = common::open_scene(
        "on_collision: continue\non_goal: remove",
        "  - {name: east, profile: blind, start: {position: [-3, 0]}, goal: {position: [3, 0]}}\n  - {name: west, profile: blind, start: {position: [3, 0.1], heading: 3.14159}, goal: {position: [-3, 0]}}\n  - {name: idle, profile: blind, start: {position: [0, 5]}, goal: {position: [8, 5]}}\n",
    );
    let scene = common::scene(&yaml).unwrap();
    let mut sim = scene.simulation().unwrap();
    let mut frames = FrameRecorder::new(&sim);
    sim.run(|s| frames.record(s));
    let report = ipgsim::output::EpisodeReport::new(&scene, &sim);
    Replay::new(&scene, &report, frames, None)
}

/// One message as read back.
struct Msg {
    topic: String,
    log_time: u64,
    publish_time: u64,
    json: Value,
}

/// The file's summary, its messages in file order, and each topic's schema JSON.
fn read(path: &Path) -> (mcap::Summary, Vec<Msg>, BTreeMap<String, Value>) {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    let mut schemas = BTreeMap::new();
    let mut msgs = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        schemas
            .entry(topic.clone())
            .or_insert_with(|| serde_json::from_slice(&schema.data).expect("schema is JSON"));
        msgs.push(Msg {
            topic,
            log_time: m.log_time,
            publish_time: m.publish_time,
            json: serde_json::from_slice(&m.data).expect("message is JSON"),
        });
    }
    (summary, msgs, schemas)
}

/// Structural JSON Schema check (types, required fields, `oneOf` constants, bounds): the
/// subset Foxglove's schemas use.
fn check(schema: &Value, v: &Value, at: &str, errors: &mut Vec<String>) {
    if let Some(options) = schema.get("oneOf").and_then(Value::as_array) {
        let consts: Vec<&Value> = options.iter().filter_map(|o| o.get("const")).collect();
        if consts.len() == options.len() && !consts.contains(&v) {
            errors.push(format!("{at}: {v} is none of {consts:?}"));
        }
        return;
    }
    let ty = schema.get("type").and_then(Value::as_str).unwrap_or("");
    let ok = match ty {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "boolean" => v.is_boolean(),
        "integer" => v.is_u64() || v.is_i64(),
        "number" => v.is_number(),
        _ => true,
    };
    if !ok {
        errors.push(format!("{at}: {v} is not of type {ty}"));
        return;
    }
    if let Some(x) = v.as_f64() {
        if let Some(lo) = schema.get("minimum").and_then(Value::as_f64)
            && x < lo
        {
            errors.push(format!("{at}: {x} < {lo}"));
        }
        if let Some(hi) = schema.get("maximum").and_then(Value::as_f64)
            && x > hi
        {
            errors.push(format!("{at}: {x} > {hi}"));
        }
    }
    if let Some(obj) = v.as_object() {
        for r in schema
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let r = r.as_str().unwrap();
            if !obj.contains_key(r) {
                errors.push(format!("{at}: required field `{r}` missing"));
            }
        }
        let props = schema.get("properties").and_then(Value::as_object);
        for (k, x) in obj {
            match props.and_then(|p| p.get(k)) {
                Some(sub) => check(sub, x, &format!("{at}.{k}"), errors),
                None => match schema.get("additionalProperties") {
                    Some(sub) if sub.is_object() => check(sub, x, &format!("{at}.{k}"), errors),
                    _ => {}
                },
            }
        }
    }
    if let (Some(items), Some(arr)) = (schema.get("items"), v.as_array()) {
        for (i, x) in arr.iter().enumerate() {
            check(items, x, &format!("{at}[{i}]"), errors);
        }
    }
}

fn count(msgs: &[Msg], topic: &str) -> usize {
    msgs.iter().filter(|m| m.topic == topic).count()
}

fn ns(replay: &Replay, f: usize) -> u64 {
    (f as f64 * replay.meta.dt * 1e9).round() as u64
}

/// Frames at which the status row differs from the one before (and frame 0).
fn status_changes(replay: &Replay) -> usize {
    1 + (1..replay.frames())
        .filter(|&f| replay.frame_status(f) != replay.frame_status(f - 1))
        .count()
}

fn assert_valid_and_ordered(msgs: &[Msg], schemas: &BTreeMap<String, Value>) {
    let mut errors = Vec::new();
    for (k, m) in msgs.iter().enumerate() {
        check(
            &schemas[&m.topic],
            &m.json,
            &format!("{}#{k}", m.topic),
            &mut errors,
        );
        let ts = m.json["timestamp"]
            .as_object()
            .or_else(|| {
                // SceneUpdate and FrameTransforms stamp their entities and transforms.
                m.json["entities"]
                    .get(0)
                    .or_else(|| m.json["transforms"].get(0))
                    .and_then(|x| x["timestamp"].as_object())
            })
            .map(|t| t["sec"].as_u64().unwrap() * 1_000_000_000 + t["nsec"].as_u64().unwrap());
        if let Some(ts) = ts {
            assert_eq!(ts, m.log_time, "{}#{k}: stamp and log time agree", m.topic);
        }
        assert_eq!(m.log_time, m.publish_time);
    }
    assert!(
        errors.is_empty(),
        "{} schema violations, first: {:?}",
        errors.len(),
        &errors[..errors.len().min(5)]
    );
    assert!(
        msgs.windows(2).all(|w| w[0].log_time <= w[1].log_time),
        "log times never decrease"
    );
}

#[test]
fn a_recorded_run_exports_with_foxglove_schemas_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let replay = recorded_hallway(dir.path());
    let out = dir.path().join("hallway.mcap");
    let summary = write_mcap(&replay, &McapOptions::default(), &out).unwrap();
    let (file, msgs, schemas) = read(&out);

    // Channels and schemas.
    let expected: BTreeMap<&str, &str> = [
        (MAP_TOPIC, "foxglove.SceneUpdate"),
        (AGENTS_TOPIC, "foxglove.SceneUpdate"),
        (LABELS_TOPIC, "foxglove.SceneUpdate"),
        (TF_TOPIC, "foxglove.FrameTransforms"),
        (PLANS_TOPIC, "foxglove.SceneUpdate"),
        (PREDICTIONS_TOPIC, "foxglove.SceneUpdate"),
        (DIAGNOSTICS_TOPIC, "ipgsim.PlanDiagnostics"),
        (EVENTS_TOPIC, "foxglove.Log"),
    ]
    .into_iter()
    .chain(
        (!replay.meta.events.is_empty()).then_some((EVENT_MARKERS_TOPIC, "foxglove.SceneUpdate")),
    )
    .collect();
    let got: BTreeMap<&str, &str> = file
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().unwrap();
            assert_eq!(c.message_encoding, "json", "{}", c.topic);
            assert_eq!(s.encoding, "jsonschema", "{}", c.topic);
            (c.topic.as_str(), s.name.as_str())
        })
        .collect();
    assert_eq!(got, expected);
    for (topic, s) in &schemas {
        assert_eq!(
            s["title"],
            expected[topic.as_str()],
            "{topic}: schema title"
        );
    }
    let stats = file.stats.as_ref().unwrap();
    assert_eq!(summary.messages, stats.message_count);
    assert_eq!(summary.messages as usize, msgs.len());
    assert_eq!(summary.channels, file.channels.len());
    assert!((summary.duration_s - 40.0 * replay.meta.dt).abs() < 1e-9);
    assert_eq!(summary.bytes, std::fs::metadata(&out).unwrap().len());

    // Counts per topic.
    let frames = replay.frames();
    let planned: Vec<usize> = (0..frames)
        .filter(|&f| replay.plans_at(f).iter().any(|p| p.trajectory.len() >= 2))
        .collect();
    let predicted = (0..frames)
        .filter(|&f| replay.plans_at(f).iter().any(|p| !p.predictions.is_empty()))
        .count();
    assert!(predicted > 0 && !planned.is_empty());
    assert_eq!(count(&msgs, MAP_TOPIC), 1);
    assert_eq!(count(&msgs, TF_TOPIC), frames);
    assert_eq!(count(&msgs, AGENTS_TOPIC), status_changes(&replay));
    assert_eq!(count(&msgs, LABELS_TOPIC), status_changes(&replay));
    assert_eq!(count(&msgs, PLANS_TOPIC), planned.len());
    assert_eq!(count(&msgs, PREDICTIONS_TOPIC), predicted);
    assert_eq!(count(&msgs, DIAGNOSTICS_TOPIC), replay.plans.records.len());
    assert_eq!(count(&msgs, EVENTS_TOPIC), replay.meta.events.len() + 2);
    assert_valid_and_ordered(&msgs, &schemas);

    // The map: boundary, obstacles, goals.
    let map = &msgs.iter().find(|m| m.topic == MAP_TOPIC).unwrap().json;
    let ids: Vec<&str> = map["entities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["id"].as_str().unwrap())
        .collect();
    assert!(ids.contains(&"boundary"));
    assert_eq!(
        ids.iter().filter(|i| i.starts_with("obstacle/")).count(),
        replay.meta.obstacles.len()
    );
    for a in &replay.meta.agents {
        assert!(ids.contains(&format!("goal/{}", a.name).as_str()));
    }

    // Bodies: one cylinder of the agent's radius, centred on its own frame, which follows it.
    let bodies = &msgs.iter().find(|m| m.topic == AGENTS_TOPIC).unwrap().json;
    let entities = bodies["entities"].as_array().unwrap();
    assert_eq!(entities.len(), replay.agents());
    for (a, e) in replay.meta.agents.iter().zip(entities) {
        assert_eq!(e["id"], a.name.as_str());
        assert_eq!(e["frame_id"], format!("agent_{}", a.name).as_str());
        assert_eq!(e["frame_locked"], true);
        let c = &e["cylinders"][0];
        let d = c["size"]["x"].as_f64().unwrap();
        assert!((d - 2.0 * a.radius).abs() < 1e-6, "diameter {d}");
        assert_eq!(c["pose"]["position"]["x"].as_f64(), Some(0.0));
        assert_eq!(c["pose"]["position"]["y"].as_f64(), Some(0.0));
        assert_eq!(e["arrows"].as_array().unwrap().len(), 1);
    }
    for k in [0, 17, 40] {
        let tf = msgs
            .iter()
            .find(|m| m.topic == TF_TOPIC && m.log_time == ns(&replay, k))
            .unwrap();
        let transforms = tf.json["transforms"].as_array().unwrap();
        assert_eq!(transforms.len(), replay.agents());
        for (i, t) in transforms.iter().enumerate() {
            let s = replay.frame(k)[i];
            let name = &replay.meta.agents[i].name;
            assert_eq!(t["parent_frame_id"], "world");
            assert_eq!(t["child_frame_id"], format!("agent_{name}").as_str());
            let x = t["translation"]["x"].as_f64().unwrap();
            let y = t["translation"]["y"].as_f64().unwrap();
            assert_eq!(
                (x as f32, y as f32),
                (s[0], s[1]),
                "agent {name} at frame {k}"
            );
            assert_eq!(t["translation"]["z"].as_f64(), Some(0.0));
            let (qz, qw) = (
                t["rotation"]["z"].as_f64().unwrap(),
                t["rotation"]["w"].as_f64().unwrap(),
            );
            let theta = 2.0 * qz.atan2(qw);
            let diff = (theta - f64::from(s[2]) + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            assert!(diff.abs() < 1e-5, "heading of {name} at frame {k}");
        }
    }

    // Plans: the own trajectory as a line from the agent's position; diagnostics by name.
    let f = planned[planned.len() / 2];
    let plan = msgs
        .iter()
        .find(|m| m.topic == PLANS_TOPIC && m.log_time == ns(&replay, f))
        .unwrap();
    let records = replay.plans_at(f);
    let entities = plan.json["entities"].as_array().unwrap();
    assert_eq!(entities.len(), records.len());
    for (r, e) in records.iter().zip(entities) {
        assert_eq!(e["id"], replay.meta.agents[r.agent as usize].name.as_str());
        let pts = e["lines"][0]["points"].as_array().unwrap();
        assert_eq!(pts.len(), r.trajectory.len());
        assert_eq!(pts[0]["x"].as_f64().unwrap() as f32, r.trajectory[0][0]);
        assert!(e["lifetime"]["nsec"].as_u64().unwrap() > 0, "plans expire");
    }
    let diag: Vec<&Value> = msgs
        .iter()
        .filter(|m| m.topic == DIAGNOSTICS_TOPIC && m.log_time == ns(&replay, f))
        .map(|m| &m.json)
        .collect();
    assert_eq!(diag.len(), records.len());
    for (r, d) in records.iter().zip(diag) {
        let a = &replay.meta.agents[r.agent as usize];
        assert_eq!(d["agent"], a.name.as_str());
        assert_eq!(d["step"].as_u64(), Some(f as u64));
        for (k, v) in &r.diagnostics {
            let name = &replay.plans.diagnostics[*k as usize];
            if v.is_finite() {
                assert_eq!(d["values"][name].as_f64().unwrap() as f32, *v, "{name}");
            }
        }
        assert!(d["values"].get("cost").is_some() && d["values"].get("d_safe").is_some());
    }
    let diag_schema = &schemas[DIAGNOSTICS_TOPIC];
    assert!(diag_schema["properties"]["values"]["properties"]["cost"].is_object());
}

#[test]
fn events_become_log_lines_and_removed_agents_vanish() {
    let replay = head_on_with_removal();
    let kinds: Vec<&str> = replay
        .meta
        .events
        .iter()
        .map(|e| match e.kind {
            ipgsim::sim::EventKind::AgentCollision => "collision",
            ipgsim::sim::EventKind::GoalReached => "goal",
            _ => "other",
        })
        .collect();
    assert!(
        kinds.contains(&"collision") && kinds.contains(&"goal"),
        "{kinds:?}"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("head_on.mcap");
    write_mcap(&replay, &McapOptions::default(), &out).unwrap();
    let (file, msgs, schemas) = read(&out);
    assert_valid_and_ordered(&msgs, &schemas);
    let topics: Vec<&str> = file.channels.values().map(|c| c.topic.as_str()).collect();
    assert!(!topics.contains(&PLANS_TOPIC) && !topics.contains(&DIAGNOSTICS_TOPIC));

    // One log line per event at its step, naming its agents; plus start and end.
    let logs: Vec<&Msg> = msgs.iter().filter(|m| m.topic == EVENTS_TOPIC).collect();
    assert_eq!(logs.len(), replay.meta.events.len() + 2);
    for (e, m) in replay.meta.events.iter().zip(&logs[1..]) {
        assert_eq!(m.log_time, ns(&replay, e.step as usize));
        let text = m.json["message"].as_str().unwrap();
        for a in &e.agents {
            assert!(text.contains(&replay.meta.agents[a.0].name), "{text}");
        }
        let level = m.json["level"].as_u64().unwrap();
        assert_eq!(level, if e.kind.is_collision() { 4 } else { 2 }, "{text}");
    }
    let steps: std::collections::BTreeSet<u64> =
        replay.meta.events.iter().map(|e| e.step).collect();
    assert_eq!(count(&msgs, EVENT_MARKERS_TOPIC), steps.len());

    // After an agent is removed, /agents deletes it and /tf no longer moves its frame.
    let last = replay.frames() - 1;
    let removed: Vec<usize> = (0..replay.agents())
        .filter(|&i| replay.frame_status(last)[i] == 3)
        .collect();
    assert!(!removed.is_empty());
    let final_agents = &msgs.iter().rfind(|m| m.topic == AGENTS_TOPIC).unwrap().json;
    for &i in &removed {
        let name = replay.meta.agents[i].name.as_str();
        let deleted = final_agents["deletions"]
            .as_array()
            .unwrap()
            .iter()
            .any(|d| d["id"] == name && d["type"] == 0);
        assert!(deleted, "{name} deleted");
        assert!(
            final_agents["entities"]
                .as_array()
                .unwrap()
                .iter()
                .all(|e| e["id"] != name)
        );
        let tf = &msgs.iter().rfind(|m| m.topic == TF_TOPIC).unwrap().json;
        assert!(
            tf["transforms"]
                .as_array()
                .unwrap()
                .iter()
                .all(|t| t["child_frame_id"] != format!("agent_{name}").as_str())
        );
    }
    assert_eq!(count(&msgs, AGENTS_TOPIC), status_changes(&replay));
}

#[test]
fn every_strides_frames_and_keeps_the_last() {
    let dir = tempfile::tempdir().unwrap();
    let replay = recorded_hallway(dir.path());
    let out = dir.path().join("every.mcap");
    let opts = McapOptions {
        every: 7,
        ..McapOptions::default()
    };
    write_mcap(&replay, &opts, &out).unwrap();
    let (_, msgs, schemas) = read(&out);
    assert_valid_and_ordered(&msgs, &schemas);
    let last = replay.frames() - 1;
    let kept: Vec<usize> = (0..replay.frames())
        .filter(|f| f % 7 == 0 || *f == last)
        .collect();
    let tf_times: Vec<u64> = msgs
        .iter()
        .filter(|m| m.topic == TF_TOPIC)
        .map(|m| m.log_time)
        .collect();
    assert_eq!(
        tf_times,
        kept.iter().map(|&f| ns(&replay, f)).collect::<Vec<_>>()
    );
    let records: usize = kept.iter().map(|&f| replay.plans_at(f).len()).sum();
    assert_eq!(count(&msgs, DIAGNOSTICS_TOPIC), records);
    assert_eq!(count(&msgs, AGENTS_TOPIC), status_changes(&replay));

    // Without plans: no plan topics.
    let out = dir.path().join("no_plans.mcap");
    let opts = McapOptions {
        plans: false,
        ..McapOptions::default()
    };
    let s = write_mcap(&replay, &opts, &out).unwrap();
    let (file, msgs, _) = read(&out);
    assert_eq!(s.channels, file.channels.len());
    for t in [PLANS_TOPIC, PREDICTIONS_TOPIC, DIAGNOSTICS_TOPIC] {
        assert_eq!(count(&msgs, t), 0, "{t}");
        assert!(file.channels.values().all(|c| c.topic != t));
    }
    assert_eq!(count(&msgs, TF_TOPIC), replay.frames());
}

#[test]
fn bad_options_and_unwritable_paths_are_errors_that_leave_nothing() {
    let replay = head_on_with_removal();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.mcap");

    let bad = McapOptions {
        every: 0,
        ..McapOptions::default()
    };
    let e = bad.validate().unwrap_err();
    assert!(matches!(e, McapError::Options { field: "every", .. }));
    let e = write_mcap(&replay, &bad, &out).unwrap_err();
    assert!(e.to_string().contains("`every`"), "{e}");
    assert!(McapOptions::default().validate().is_ok());
    fn error_for_anyhow<E: std::error::Error + Send + Sync + 'static>() {}
    error_for_anyhow::<McapError>();

    let missing = dir.path().join("no_such_folder").join("x.mcap");
    let e = write_mcap(&replay, &McapOptions::default(), &missing).unwrap_err();
    assert!(matches!(e, McapError::Io { .. }), "{e:?}");
    assert!(
        e.to_string().contains(&missing.display().to_string()),
        "{e}"
    );

    let folder = dir.path().join("a_folder");
    std::fs::create_dir(&folder).unwrap();
    let e = write_mcap(&replay, &McapOptions::default(), &folder).unwrap_err();
    assert!(e.to_string().contains(&folder.display().to_string()), "{e}");

    let left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, vec!["a_folder".to_string()], "nothing else written");
    assert_eq!(std::fs::read_dir(&folder).unwrap().count(), 0);

    // A good export replaces an old file whole.
    std::fs::write(&out, b"old").unwrap();
    write_mcap(&replay, &McapOptions::default(), &out).unwrap();
    assert!(std::fs::read(&out).unwrap().starts_with(b"\x89MCAP0\r\n"));
}

#[test]
fn the_schema_check_catches_what_a_reader_would_reject() {
    let path = common::root().join("src/output/mcap/schemas/foxglove.SceneUpdate.json");
    let schema: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut errors = Vec::new();
    check(
        &schema,
        &serde_json::json!({"deletions": []}),
        "u",
        &mut errors,
    );
    assert!(errors[0].contains("`entities`"), "{errors:?}");
    errors.clear();
    let bad = serde_json::json!({"deletions": [{"timestamp": {"sec": 0, "nsec": 0}, "type": 7, "id": "a"}], "entities": []});
    check(&schema, &bad, "u", &mut errors);
    assert!(errors[0].contains("none of"), "{errors:?}");
}

//! The one place the YAML crate is used: parse a document into a typed value and
//! its span tree, turning every failure into a [`SceneError`] with file, line,
//! column and field path.

use super::SceneError;
use super::locate::{Node, SpanTree};
use serde::de::DeserializeOwned;
use serde_saphyr::Spanned;

/// A parsed YAML document.
pub struct Parsed<T> {
    pub value: T,
    pub spans: SpanTree,
}

/// Parses `text` (from `file`, for messages) into `T`.
pub fn parse<T: DeserializeOwned>(file: &str, text: &str) -> Result<Parsed<T>, SceneError> {
    // Pass 1: syntax and non-finite numbers, anywhere in the document.
    let tree: Spanned<Node> = deserialize(file, text)?;
    // Pass 2: the typed structure (unknown fields, wrong types, unknown planners).
    let value: T = deserialize(file, text)?;
    Ok(Parsed {
        value,
        spans: SpanTree::new(tree),
    })
}

/// Writes `value` as YAML.
pub fn to_string<T: serde::Serialize>(value: &T) -> Result<String, String> {
    serde_saphyr::to_string(value).map_err(|e| e.to_string())
}

/// The reader's safety limits for a document of `bytes`: the crate's defaults (250,000
/// nodes, a million events, 64 MiB of scalars), raised in proportion to the document's
/// size, so that a crowd of 100,000 agents reads while an alias bomb, which expands far
/// beyond its own size, is still refused.
fn options(bytes: usize) -> serde_saphyr::Options {
    let mut budget = serde_saphyr::budget::Budget::default();
    // Every node takes at least one byte of the text (plus a separator), and each
    // node at most a start and an end event; scalars are no longer than the text.
    budget.max_nodes = budget.max_nodes.max(bytes);
    budget.max_events = budget.max_events.max(2 * bytes);
    budget.max_total_scalar_bytes = budget.max_total_scalar_bytes.max(bytes);
    let mut options = serde_saphyr::Options::default();
    options.budget = Some(budget);
    options
}

fn deserialize<T: DeserializeOwned>(file: &str, text: &str) -> Result<T, SceneError> {
    let mut path = String::new();
    let result =
        serde_saphyr::with_deserializer_from_str_with_options(text, options(text.len()), |de| {
            serde_path_to_error::deserialize(de).map_err(|e| {
                path = e.path().to_string();
                e.into_inner()
            })
        });
    result.map_err(|e| {
        let at = e.location().map(|l| (l.line(), l.column()));
        let path = clean_path(&path);
        let message = describe(&path, &e.without_snippet().to_string());
        SceneError::located(file, at, path, message)
    })
}

/// Drops the `value` steps that the span wrapper adds to paths.
fn clean_path(p: &str) -> String {
    let mut out = Vec::new();
    for seg in p.split('.') {
        match seg {
            "" | "value" | "?" => {}
            s if s.starts_with("value[") => out.push(&s["value".len()..]),
            s => out.push(s),
        }
    }
    out.join(".").replace(".[", "[")
}

/// The parser's message without its own location prefix and repeated suffixes,
/// with planner-type errors reworded to list the known types.
fn describe(path: &str, raw: &str) -> String {
    let first = raw.lines().next().unwrap_or(raw);
    let mut msg = first;
    if let Some(rest) = msg.strip_prefix("error: ") {
        msg = rest;
    }
    // "line 5 column 13: message" -> "message"
    if msg.starts_with("line ")
        && let Some(k) = msg.find(": ")
    {
        msg = &msg[k + 2..];
    }
    // Nested errors repeat " at line X, column Y" once per level.
    let msg = match msg.find(" at line ") {
        Some(k) => &msg[..k],
        None => msg,
    };
    if (path.ends_with("planner.type") || path.ends_with("planner"))
        && msg.contains("unknown variant")
    {
        let given = msg.split('`').nth(1).unwrap_or("?");
        let known = crate::registry::Registry::with_current(|r| r.names());
        return format!(
            "unknown planner type `{given}`; known types: {}",
            known.join(", ")
        );
    }
    if let Some(breach) = msg.strip_prefix("budget breached: ") {
        // e.g. `Nodes { nodes: 250001 }`: the kind of limit and the count reached.
        let kind = breach
            .split([' ', '{'])
            .next()
            .unwrap_or(breach)
            .to_lowercase();
        let count: String = breach.chars().filter(char::is_ascii_digit).collect();
        return format!(
            "the document is larger than the YAML reader's safety limits allow ({count} {kind}); \
             the limits grow with the file's size, so this comes from aliases (`*name`) \
             that expand to far more than the file itself holds: write the values out"
        );
    }
    if let Some(rest) = msg.strip_prefix("duplicate mapping key: ") {
        let key = rest.split(',').next().unwrap_or(rest);
        return format!("duplicate key `{key}`");
    }
    if msg.starts_with("non-finite float") {
        let spelled = msg.split('`').nth(1).unwrap_or("?");
        return format!("non-finite number `{spelled}` is not allowed; use a finite value");
    }
    if msg.contains("missing field `type`") {
        let known = crate::registry::Registry::with_current(|r| r.names());
        return format!("planner needs a `type`; known types: {}", known.join(", "));
    }
    if msg.starts_with("tabs disallowed") {
        return "a tab in the indentation: YAML indents with spaces only; replace the tab by spaces"
            .to_string();
    }
    if msg.contains("expected mapping") || msg.contains("expected struct") {
        let field = path.rsplit('.').next().unwrap_or(path);
        let example = match field {
            "start" => " (e.g. `start: {position: [x, y]}`, optionally with `heading`, `speed`)",
            "goal" => " (e.g. `goal: {position: [x, y]}`, optionally with `tolerance`)",
            "boundary" => " (e.g. `boundary: {min: [x0, y0], max: [x1, y1]}`)",
            "limits" => " (e.g. `limits: {v_max: 1.2}`)",
            "perception" => " (e.g. `perception: {range: 10}`)",
            _ => "",
        };
        return format!(
            "expected a map of fields (`{{key: value, ...}}` or indented `key: value` lines){example}, \
             found something else ({msg})"
        );
    }
    msg.to_string()
}

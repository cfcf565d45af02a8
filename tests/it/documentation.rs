//! The reference docs agree with the code: every parameter of every built-in planner type
//! is in `docs/planners.md`'s table for it, and the table names no parameter that is not.

use ipgsim::PlannerConfig;

/// The first-column names (`` `name` ``) of the tables in the section `## `ty``.
fn documented(docs: &str, ty: &str) -> Vec<String> {
    let heading = format!("## `{ty}`");
    let start = docs
        .find(&heading)
        .unwrap_or_else(|| panic!("docs/planners.md has no section {heading}"));
    let body = &docs[start + heading.len()..];
    let body = &body[..body.find("\n## ").unwrap_or(body.len())];
    body.lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect()
}

/// Every parameter of a serialized config, nested ones dotted; a map-valued parameter whose
/// default is empty (e.g. `randomize`) is one name.
fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Object(m) if !m.is_empty() => {
            for (k, v) in m {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, v, out);
            }
        }
        _ => out.push(prefix.to_string()),
    }
}

fn default_config(ty: &str) -> Box<dyn PlannerConfig> {
    ipgsim::planner::linked_default_config(ty).unwrap()
}

#[test]
fn every_planner_parameter_is_documented_and_every_documented_one_exists() {
    let docs = std::fs::read_to_string(crate::common::root().join("docs/planners.md")).unwrap();
    for ty in ["blind", "external", "ipg", "orca"] {
        let mut fields = Vec::new();
        flatten(
            "",
            &serde_json::to_value(default_config(ty)).unwrap(),
            &mut fields,
        );
        fields.retain(|f| f != "type");
        let listed = documented(&docs, ty);
        for f in &fields {
            // A map-valued parameter may be documented by its entries (`randomize.x`).
            let entries = format!("{f}.");
            assert!(
                listed.contains(f) || listed.iter().any(|l| l.starts_with(&entries)),
                "`{ty}` parameter `{f}` is not in docs/planners.md's table (it has {listed:?})"
            );
        }
        for name in &listed {
            // A documented name is a field, a field inside a map-valued one (`randomize.x`),
            // or an optional field whose default is not written out: the config accepts it.
            let known = fields
                .iter()
                .any(|f| f == name || name.starts_with(&format!("{f}.")));
            if known {
                continue;
            }
            let top = name.split('.').next().unwrap();
            let probe = serde_json::json!({ "type": ty, top: null });
            let err = serde_json::from_value::<Box<dyn PlannerConfig>>(probe)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(
                !err.contains("unknown field"),
                "docs/planners.md documents `{name}` for `{ty}`, which has no such parameter"
            );
        }
    }
}

#[test]
fn the_defaults_are_what_an_empty_config_reads_as() {
    // One source of truth per planner: `Default` is the config `{type: NAME}` reads as.
    let defaults: [(&str, Box<dyn PlannerConfig>); 4] = [
        ("ipg", Box::new(ipgsim::ipg::IpgConfig::default())),
        ("orca", Box::new(ipgsim::orca::OrcaConfig::default())),
        ("blind", Box::new(ipgsim::planner::BlindConfig::default())),
        (
            "external",
            Box::new(ipgsim::planner::ExternalConfig::default()),
        ),
    ];
    for (ty, default) in defaults {
        assert_eq!(
            serde_json::to_value(default_config(ty)).unwrap(),
            serde_json::to_value(default).unwrap(),
            "{ty}"
        );
    }
}

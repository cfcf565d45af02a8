//! The library's modules form layers that only point down (ARCHITECTURE.md): a module
//! uses `crate::` items of lower layers only, so there is no cycle and no upward import.

/// Lowest first; modules in one row may not use each other.
const LAYERS: &[&[&str]] = &[
    &["geometry", "fsio", "builtin"],
    &["dynamics"],
    &["agent", "map", "spatial", "steering", "ilqr", "recording"],
    &["route"],
    &["planner"],
    &["plugin", "ipg"],
    &["orca", "registry"],
    &["sim"],
    &["scene"],
    &["eval"],
    &["output", "learn"],
    &["app"],
];

fn layer(module: &str) -> usize {
    LAYERS
        .iter()
        .position(|row| row.contains(&module))
        .unwrap_or_else(|| panic!("module `{module}` is in no layer of tests/it/layers.rs"))
}

/// The top-level module a file under `src/` belongs to (`None` for lib.rs and main.rs).
fn module_of(rel: &std::path::Path) -> Option<String> {
    let first = rel.components().next()?.as_os_str().to_str()?.to_string();
    let m = first.strip_suffix(".rs").unwrap_or(&first).to_string();
    (m != "lib" && m != "main").then_some(m)
}

fn rust_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn modules_only_use_lower_layers() {
    let src = crate::common::root().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut wrong = Vec::new();
    for f in &files {
        let Some(m) = module_of(f.strip_prefix(&src).unwrap()) else {
            continue;
        };
        let text = std::fs::read_to_string(f).unwrap();
        for (k, line) in text.lines().enumerate() {
            if line.trim_start().starts_with("//") {
                continue;
            }
            for part in line.split("crate::").skip(1) {
                let dep: String = part
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if dep.is_empty() || dep == m {
                    continue;
                }
                if layer(&dep) >= layer(&m) {
                    wrong.push(format!("{}:{}: `{m}` uses `{dep}`", f.display(), k + 1));
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "upward or sideways uses:\n{}",
        wrong.join("\n")
    );
}

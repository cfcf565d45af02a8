//! Random valid scenes (boundary, rotated rectangles, discs and triangles between two
//! zones, template agents of every built-in kind) read without error, write back as YAML
//! that reads to the same scene, and sample into concrete scenes that validate.

use proptest::prelude::*;

use crate::common::scene;
use ipgsim::eval::{SampleSpec, sample};

/// One obstacle in the middle band `|x| <= w`, `|y| <= h`: kind 0 rectangle, 1 disc,
/// 2 triangle; `(u, v)` its place in [0, 1]^2, `s` its size in [0, 1], `a` an angle.
fn obstacle(kind: u8, u: f64, v: f64, s: f64, a: f64, w: f64, h: f64) -> String {
    let (x, y) = ((2.0 * u - 1.0) * w, (2.0 * v - 1.0) * h);
    let size = 0.2 + 1.5 * s;
    match kind {
        0 => format!(
            "  - {{shape: rectangle, center: [{x}, {y}], size: [{size}, {}], angle: {a}}}\n",
            0.5 * size + 0.1
        ),
        1 => format!(
            "  - {{shape: circle, center: [{x}, {y}], radius: {}}}\n",
            0.5 * size
        ),
        _ => format!(
            "  - {{shape: polygon, vertices: [[{x}, {y}], [{}, {y}], [{x}, {}]]}}\n",
            x + size,
            y + size
        ),
    }
}

const PROFILES: [&str; 5] = ["blind", "ipg", "orca", "ipg_cautious", "blind_fast"];

fn scene_text(
    half: (f64, f64),
    obstacles: &[(u8, f64, f64, f64, f64)],
    agents: &[(usize, f64, f64)],
    seed: u64,
) -> String {
    let (hw, hh) = half;
    let mut t = format!(
        "name: random\nseed: {seed}\nmax_steps: 20\nboundary: {{min: [{}, {}], max: [{hw}, {hh}]}}\n\
         zones:\n  west: {{min: [{}, {}], max: [{}, {}]}}\n  east: {{min: [{}, {}], max: [{}, {}]}}\n",
        -hw,
        -hh,
        -hw + 0.5,
        -hh + 0.5,
        -hw + 3.0,
        hh - 0.5,
        hw - 3.0,
        -hh + 0.5,
        hw - 0.5,
        hh - 0.5,
    );
    // Obstacles keep out of the zones (and a metre more).
    let (w, h) = (hw - 5.0, hh - 1.0);
    if !obstacles.is_empty() {
        t.push_str("obstacles:\n");
        for &(k, u, v, s, a) in obstacles {
            t.push_str(&obstacle(k, u, v, s, a, w, h));
        }
    }
    t.push_str("agents:\n");
    for (i, &(p, u, v)) in agents.iter().enumerate() {
        // Template agents: west to east or back, one per lane of 1 m.
        let y = -hh + 1.0 + (i as f64) * 1.0 + 0.5 * v;
        let (x0, x1) = if i % 2 == 0 {
            (-hw + 1.5, hw - 1.5)
        } else {
            (hw - 1.5, -hw + 1.5)
        };
        t.push_str(&format!(
            "  - {{profile: {}, start: {{position: [{x0}, {y}], heading: {u}}}, goal: {{position: [{x1}, {y}]}}}}\n",
            PROFILES[p % PROFILES.len()]
        ));
    }
    t
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_valid_scenes_round_trip_and_sample(
        half in (9.0f64..30.0, 4.0f64..15.0),
        obstacles in prop::collection::vec((0u8..3, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, -3.0f64..3.0), 0..12),
        agents in prop::collection::vec((0usize..5, -3.0f64..3.0, 0.0f64..0.5), 1..4),
        seed in any::<u64>(),
        n in 1usize..6,
    ) {
        let text = scene_text(half, &obstacles, &agents, seed);
        let s = scene(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        // Written back and read again: the same scene, and the same text once more.
        let yaml = s.file.to_yaml().unwrap();
        let again = scene(&yaml).map_err(|e| TestCaseError::fail(format!("{e}\n{yaml}")))?;
        prop_assert_eq!(&again.file.to_yaml().unwrap(), &yaml);
        prop_assert_eq!(again.agents.len(), s.agents.len());
        for (a, b) in s.agents.iter().zip(&again.agents) {
            prop_assert_eq!(a.start, b.start);
            prop_assert_eq!(&a.spec.name, &b.spec.name);
            prop_assert_eq!(a.spec.radius.to_bits(), b.spec.radius.to_bits());
        }
        // Sampled into a concrete scene of n agents that validates, as a file and as a variant.
        let spec = SampleSpec { agents: Some(n), ..SampleSpec::default() };
        let file = sample(&s, &spec, seed).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        let written = file.to_yaml().unwrap();
        let concrete = scene(&written).map_err(|e| TestCaseError::fail(format!("{e}\n{written}")))?;
        prop_assert_eq!(concrete.agents.len(), n);
        let variant = s.variant(&file, "variant").map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(variant.file.to_yaml().unwrap(), concrete.file.to_yaml().unwrap());
    }
}

//! The paper's Table I, IPG rows: two IPG agents (`agents/ipg.yaml`) in 20 random
//! configurations of the standard hallway and of the T-intersection (seeds 0-19, which the
//! profile was never tuned on). The paper reports 20/20 and 19/20 successes without a
//! collision; these tests hold ipgsim to at least that (docs/results.md gives ours).

use ipgsim::eval::{EvalOptions, evaluate};

fn table1_ipg(scene: &str) -> (usize, usize, String) {
    let dir = tempfile::tempdir().unwrap();
    let opts = EvalOptions {
        scene: scene.into(),
        mixes: vec![vec!["ipg".into()]],
        agents: Some(2),
        seeds: 0..20,
        out: dir.path().to_path_buf(),
        solo: false,
        ..Default::default()
    };
    let r = evaluate(&opts).unwrap();
    let row = &r.summary[0];
    assert_eq!(row.episodes, 20);
    (row.success, row.collision, r.markdown)
}

#[test]
fn ipg_in_the_hallway_succeeds_as_in_the_paper() {
    let (success, collision, md) = table1_ipg("hallway_standard");
    assert_eq!(collision, 0, "{md}");
    assert_eq!(success, 20, "paper: 20/20\n{md}");
}

#[test]
fn ipg_at_the_t_intersection_succeeds_as_in_the_paper() {
    let (success, collision, md) = table1_ipg("t_intersection");
    assert_eq!(collision, 0, "{md}");
    assert!(success >= 19, "paper: 19/20, ipgsim {success}/20\n{md}");
}

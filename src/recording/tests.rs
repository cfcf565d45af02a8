//! Unit tests of `recording`: both formats, located errors, the grid, estimated motion
//! and displacement errors.

use super::compare::displacement_errors;
use super::resample::{Filter, resample};
use super::*;

fn syntax_at(e: RecordingError) -> (usize, usize, String) {
    match e {
        RecordingError::Syntax {
            line,
            column,
            message,
            ..
        } => (line, column, message),
        other => panic!("not a syntax error: {other}"),
    }
}

#[test]
fn csv_reads_columns_in_any_order_with_quoted_names_and_comments() {
    let text = "# a walk\nagent,y,x,time,v,theta\n\"b, 2\",1,0,0.5,1,0\na,0,0,0,1,0\n\na,0,1,1,1,0\n\"b, 2\",1,1,1.5,1,0\n";
    let r = Recording::parse_csv(text, "w.csv").unwrap();
    assert_eq!(r.tracks.len(), 2);
    assert_eq!(r.tracks[0].agent, "b, 2");
    assert_eq!(r.tracks[1].agent, "a");
    let a = &r.tracks[1].samples;
    assert_eq!((a[1].t, a[1].x, a[1].y, a[1].v), (1.0, 1.0, 0.0, Some(1.0)));
}

#[test]
fn csv_errors_name_line_column_and_what_is_allowed() {
    let (l, c, m) = syntax_at(Recording::parse_csv("time,agent,x,z\n", "r.csv").unwrap_err());
    assert_eq!((l, c), (1, 14));
    assert!(
        m.contains("unknown column `z`") && m.contains("time, agent, x, y"),
        "{m}"
    );
    let (l, c, m) = syntax_at(Recording::parse_csv("time,agent,x\n0,a,1\n", "r.csv").unwrap_err());
    assert_eq!((l, c), (1, 1));
    assert!(m.contains("no `y` column"), "{m}");
    let (l, c, m) = syntax_at(
        Recording::parse_csv("time,agent,x,y\n0,a,1,2\n1,a,oops,2\n", "r.csv").unwrap_err(),
    );
    assert_eq!((l, c), (3, 5));
    assert!(m.contains("`x` must be a number, got `oops`"), "{m}");
    let (l, _, m) =
        syntax_at(Recording::parse_csv("time,agent,x,y\n0,a,1,2\n0,a,1,3\n", "r.csv").unwrap_err());
    assert_eq!(l, 3);
    assert!(
        m.contains("second sample at time 0") && m.contains("line 2"),
        "{m}"
    );
    let (l, c, m) =
        syntax_at(Recording::parse_csv("time,agent,x,y\n0,a,1,2,9\n", "r.csv").unwrap_err());
    assert_eq!((l, c), (2, 9));
    assert!(m.contains("5 fields"), "{m}");
    let e = Recording::parse_csv("time,agent,x,y\n1,a,inf,2\n", "r.csv").unwrap_err();
    assert_eq!(
        e.to_string(),
        "r.csv:2:5: `x` must be a finite number, got `inf`"
    );
}

#[test]
fn pedestrian_text_reads_the_eth_layout() {
    // As distributed: tab-separated decimals, frames 10 apart (0.4 s at 0.04 s a frame).
    let text = "780.0\t1.0\t8.46\t3.59\n780.0\t2.0\t9.57\t3.79\n790.0\t1.0\t9.05\t3.62\n790.0\t2.0\t10.2\t3.7\n";
    let r = Recording::parse_pedestrian(text, "eth.txt", PEDESTRIAN_FRAME_DT).unwrap();
    assert_eq!(r.tracks.len(), 2);
    assert_eq!(r.tracks[0].agent, "1");
    let s = &r.tracks[0].samples;
    assert!((s[0].t - 31.2).abs() < 1e-9 && (s[1].t - 31.6).abs() < 1e-9);
    assert_eq!((s[1].x, s[1].y), (9.05, 3.62));
    let (l, c, m) = syntax_at(
        Recording::parse_pedestrian("780 1 8.4 3.5\n790 1.5 8.5 3.5\n", "p.txt", 0.04).unwrap_err(),
    );
    assert_eq!((l, c), (2, 5));
    assert!(m.contains("`ped_id` must be a whole number"), "{m}");
    let (l, c, m) =
        syntax_at(Recording::parse_pedestrian("780 1 8.4\n", "p.txt", 0.04).unwrap_err());
    assert_eq!((l, c), (1, 1));
    assert!(m.contains("expected 4 fields"), "{m}");
}

#[test]
fn the_grid_interpolates_and_estimates_heading_and_speed() {
    // North at 1 m/s from t = 0.2, stopping at t = 2.2 and standing until 3.
    let mut text = String::from("time,agent,x,y\n");
    for k in 0..=10 {
        let t = 0.2 + 0.2 * k as f64;
        text.push_str(&format!("{t},a,1,{}\n", 0.2 * k as f64));
    }
    text.push_str("3.0,a,1,2\n0,b,0,0\n3,b,3,0\n");
    let r = Recording::parse_csv(&text, "n.csv").unwrap();
    let g = resample(&r, 0.1, &Filter::default()).unwrap();
    assert_eq!(g.t0, 0.0);
    let a = &g.tracks[0];
    assert_eq!((a.first_step, a.end_step()), (2, 31));
    assert_eq!(g.steps(), 31);
    let mid = a.states[10]; // t = 1.2
    assert!((mid.y - 1.0).abs() < 1e-9 && (mid.x - 1.0).abs() < 1e-12);
    assert!((mid.v - 1.0).abs() < 1e-9, "{}", mid.v);
    assert!((mid.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    // Standing at the end: no speed, the heading held from the walk.
    let end = a.states[a.states.len() - 1];
    assert!(end.v < 1e-9 && (end.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    // b walks east over 3 s: heading 0, speed 1.
    let b = &g.tracks[1];
    assert_eq!(b.states.len(), 31);
    assert!((b.states[15].x - 1.5).abs() < 1e-9 && (b.states[15].v - 1.0).abs() < 1e-9);
}

#[test]
fn recorded_headings_and_speeds_are_interpolated_the_short_way_round() {
    let text = "time,agent,x,y,theta,v\n0,a,0,0,3.1,0.5\n1,a,1,0,-3.1,1.5\n";
    let g = Recording::parse_csv(text, "h.csv")
        .unwrap()
        .resample(0.5)
        .unwrap();
    let s = g.tracks[0].states[1];
    assert!((s.v - 1.0).abs() < 1e-12);
    // Halfway from 3.1 to -3.1 across pi, not through 0.
    assert!(
        (s.theta.abs() - std::f64::consts::PI).abs() < 1e-9,
        "{}",
        s.theta
    );
}

#[test]
fn a_track_between_two_steps_is_refused() {
    let text = "time,agent,x,y\n0,a,0,0\n1,a,1,0\n0.31,b,0,1\n0.38,b,0,2\n";
    let e = Recording::parse_csv(text, "s.csv")
        .unwrap()
        .resample(0.5)
        .unwrap_err();
    assert!(e.to_string().contains("agent `b`"), "{e}");
}

#[test]
fn displacement_errors_average_over_steps_and_hold_a_finished_simulation() {
    let text = "time,agent,x,y\n0,a,0,0\n2,a,2,0\n1,b,0,1\n2,b,0,2\n";
    let g = Recording::parse_csv(text, "d.csv")
        .unwrap()
        .resample(1.0)
        .unwrap();
    // a: exact; b (recorded at steps 1, 2) simulated 0.5 m off, its run ending at step 1.
    let sim = vec![
        vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
        vec![[9.0, 9.0], [0.5, 1.0]],
    ];
    let e = displacement_errors(&g, &sim);
    assert_eq!(e.agents[0].ade, 0.0);
    assert_eq!(e.agents[1].steps, 2);
    // Step 1: 0.5 m; step 2 (the run's last position held): hypot(0.5, 1).
    let far = 0.5f64.hypot(1.0);
    assert!((e.agents[1].ade - 0.5 * (0.5 + far)).abs() < 1e-12);
    assert!((e.agents[1].fde - far).abs() < 1e-12);
    assert!((e.ade - (0.5 + far) / 5.0).abs() < 1e-12);
    assert!((e.fde - 0.5 * far).abs() < 1e-12);
}

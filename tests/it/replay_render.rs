//! Pictures of a run: frames of a replay drawn as RGBA, the GIF animation (frame count,
//! size, motion), PNG stills, option errors, and `trajectory.svg` telling agents apart.

use std::collections::BTreeSet;

use ipgsim::Scene;
use ipgsim::output::gif::{
    GifError, GifOptions, frame_count, frame_indices, frame_stride, write_gif, write_png,
};
use ipgsim::output::raster::{Image, RasterOptions, draw_frame};
use ipgsim::output::replay::{FrameRecorder, PlanRecorder, Replay};
use ipgsim::output::{EpisodeReport, render_svg};

/// A built-in scene run for at most `steps` steps: its replay (with plans when asked),
/// and its SVG picture.
fn run(scene: &str, steps: u64, plans: bool) -> (Replay, String) {
    let mut s = Scene::load(scene).expect("built-in");
    s.set_max_steps(steps).unwrap();
    let mut sim = s.simulation().unwrap();
    let mut frames = FrameRecorder::new(&sim);
    let mut rec = plans.then(|| PlanRecorder::new(&sim));
    sim.run(|sim| {
        frames.record(sim);
        if let Some(r) = &mut rec {
            r.record(sim);
        }
    });
    let report = EpisodeReport::new(&s, &sim);
    let replay = Replay::new(&s, &report, frames, rec.map(PlanRecorder::finish));
    let svg = render_svg(&s, &report, &replay).unwrap();
    (replay, svg)
}

/// Every frame of a GIF as the viewer shows it (each drawn over the last), and the size.
fn decode_gif(path: &std::path::Path) -> (Vec<Vec<u8>>, u32, u32) {
    let mut o = gif::DecodeOptions::new();
    o.set_color_output(gif::ColorOutput::RGBA);
    let mut d = o.read_info(std::fs::File::open(path).unwrap()).unwrap();
    let (w, h) = (d.width() as usize, d.height() as usize);
    let mut canvas = vec![0u8; w * h * 4];
    let mut out = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        let fw = f.width as usize;
        for y in 0..f.height as usize {
            for x in 0..fw {
                let s = 4 * (y * fw + x);
                if f.buffer[s + 3] != 0 {
                    let t = 4 * ((y + f.top as usize) * w + x + f.left as usize);
                    canvas[t..t + 4].copy_from_slice(&f.buffer[s..s + 4]);
                }
            }
        }
        out.push(canvas.clone());
    }
    (out, w as u32, h as u32)
}

/// Pixel of world point `(x, y)` in a picture of `replay` (the renderer's layout: a
/// 10 px margin, the boundary fitted to the width and centred).
fn pixel_of(replay: &Replay, img: &Image, x: f64, y: f64) -> (u32, u32) {
    let b = replay.meta.boundary;
    let s = (img.width as f64 - 20.0) / b.width();
    let oy = (img.height as f64 - b.height() * s) / 2.0;
    let ox = (img.width as f64 - b.width() * s) / 2.0;
    (
        (ox + (x - b.min[0]) * s).round() as u32,
        (oy + (b.max[1] - y) * s).round() as u32,
    )
}

/// A point inside agent `a`'s body at frame `f`, beside its heading wedge.
fn body_point(replay: &Replay, img: &Image, f: usize, a: usize) -> (u32, u32) {
    let st = replay.frame(f)[a];
    let r = 0.7 * replay.meta.agents[a].radius;
    let (th, x, y) = (st[2] as f64, st[0] as f64, st[1] as f64);
    pixel_of(replay, img, x - r * th.sin(), y + r * th.cos())
}

/// IPG agents are drawn in #1f77b4 at 90 % over white (blue minus red: 134; a trail at
/// most 86).
fn bluish(p: [u8; 4]) -> bool {
    p[2] as i32 > p[0] as i32 + 110 && p[3] == 255
}

#[test]
fn the_gif_holds_every_strided_frame_and_the_last_at_the_asked_size() {
    let (replay, _) = run("ipg_hallway", 45, true);
    let n = replay.frames();
    assert_eq!(n, 46);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a.gif");
    let opts = GifOptions {
        raster: RasterOptions {
            width: 320,
            ..RasterOptions::default()
        },
        fps: 10.0,
        speed: 4.0,
        max_frames: None,
    };
    // dt 0.1 s: 4 s of simulation per second at 10 fps is every 4th step.
    assert_eq!(frame_stride(n, replay.meta.dt, &opts), 4);
    let summary = write_gif(&replay, &opts, &out).unwrap();
    assert_eq!(summary.stride, 4);
    // 0, 4, ..., 44 and the last, 45.
    assert_eq!(summary.frames, 45usize.div_ceil(4) + 1);
    assert_eq!(summary.frames, frame_count(n, 4));
    assert_eq!(*frame_indices(n, 4).last().unwrap(), 45);
    assert_eq!(summary.width, 320);
    // The 14 m x 5 m hallway fitted to 300 px plus the 10 px margins.
    let want_h = (300.0 / 14.0 * 5.0 + 20.0_f64).round() as u32;
    assert_eq!(summary.height, want_h);
    assert_eq!(summary.bytes, std::fs::metadata(&out).unwrap().len());

    let (frames, w, h) = decode_gif(&out);
    assert_eq!((w, h), (320, want_h));
    assert_eq!(frames.len(), summary.frames);
    // The agents moved: the first and last frames differ, where the left agent started.
    let img = draw_frame(&replay, 0, &opts.raster);
    let (px, py) = body_point(&replay, &img, 0, 0);
    let at = |f: &[u8]| {
        let k = 4 * (py * w + px) as usize;
        [f[k], f[k + 1], f[k + 2], f[k + 3]]
    };
    assert!(bluish(at(&frames[0])), "{:?}", at(&frames[0]));
    assert!(!bluish(at(frames.last().unwrap())));
    let changed = frames[0]
        .chunks_exact(4)
        .zip(frames.last().unwrap().chunks_exact(4))
        .filter(|(a, b)| a != b)
        .count();
    assert!(changed > 100, "{changed} pixels changed");
    // Nothing is left beside the file.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(names.len(), 1);
}

#[test]
fn max_frames_raises_the_stride_and_keeps_the_last_frame() {
    let (replay, _) = run("ipg_hallway", 45, false);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b.gif");
    let opts = GifOptions {
        raster: RasterOptions {
            width: 200,
            trail_seconds: 0.0,
            ..RasterOptions::default()
        },
        max_frames: Some(5),
        ..GifOptions::default()
    };
    let summary = write_gif(&replay, &opts, &out).unwrap();
    // 45 steps in at most 4 gaps: a stride of 12 gives 0, 12, 24, 36 and 45.
    assert_eq!((summary.stride, summary.frames), (12, 5));
    assert!((summary.playback_speed - 12.0).abs() < 1e-9);
    let (frames, w, _) = decode_gif(&out);
    assert_eq!((frames.len(), w), (5, 200));
    // Consecutive frames differ (the agents and the time counter moved).
    for k in 1..frames.len() {
        assert_ne!(frames[k - 1], frames[k], "frames {} and {k}", k - 1);
    }
}

#[test]
fn frames_show_where_agents_are_and_not_removed_ones() {
    let (mut replay, _) = run("ipg_hallway", 45, true);
    let opts = RasterOptions {
        width: 480,
        trail_seconds: 1.0,
        ..RasterOptions::default()
    };
    let early = draw_frame(&replay, 0, &opts);
    let late = draw_frame(&replay, 45, &opts);
    assert_eq!(early.rgba.len(), (early.width * early.height * 4) as usize);
    assert!(early.rgba.chunks_exact(4).all(|p| p[3] == 255), "opaque");
    assert_ne!(early, late);
    for a in 0..2 {
        let (x, y) = body_point(&replay, &early, 0, a);
        assert!(bluish(early.pixel(x, y)), "agent {a} drawn at its start");
        assert!(!bluish(late.pixel(x, y)), "agent {a} gone from its start");
        let (x, y) = body_point(&replay, &late, 45, a);
        assert!(bluish(late.pixel(x, y)), "agent {a} drawn where it is");
    }
    // A frame past the end is the last one.
    assert_eq!(draw_frame(&replay, 10_000, &opts), late);
    // The same agent marked removed is not drawn.
    let n = replay.agents();
    replay.status[45 * n] = 3;
    let gone = draw_frame(&replay, 45, &opts);
    let (x, y) = body_point(&replay, &gone, 45, 0);
    assert!(!bluish(gone.pixel(x, y)), "{:?}", gone.pixel(x, y));
    let (x, y) = body_point(&replay, &gone, 45, 1);
    assert!(bluish(gone.pixel(x, y)));
}

#[test]
fn a_png_still_is_written_and_a_missing_frame_is_an_error() {
    let (replay, _) = run("ipg_hallway", 10, false);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("still.png");
    let opts = RasterOptions {
        width: 240,
        ..RasterOptions::default()
    };
    let (w, h) = write_png(&replay, 10, &opts, &out).unwrap();
    assert_eq!(w, 240);
    assert!(h > 20);
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let e = write_png(&replay, 11, &opts, &dir.path().join("no.png")).unwrap_err();
    assert!(
        matches!(
            e,
            GifError::NoFrame {
                frame: 11,
                last: 10
            }
        ),
        "{e}"
    );
    assert!(!dir.path().join("no.png").exists());
    // A folder that does not exist: an io error naming the file.
    let bad = dir.path().join("missing").join("x.gif");
    let e = write_gif(&replay, &GifOptions::default(), &bad).unwrap_err();
    assert!(e.to_string().contains("x.gif"), "{e}");
}

#[test]
fn bad_options_name_the_field() {
    let field = |o: &GifOptions| o.validate().unwrap_err().field;
    let raster = |f: fn(&mut RasterOptions)| {
        let mut o = GifOptions::default();
        f(&mut o.raster);
        o
    };
    assert!(GifOptions::default().validate().is_ok());
    assert_eq!(field(&raster(|r| r.width = 0)), "width");
    assert_eq!(field(&raster(|r| r.width = 100_000)), "width");
    assert_eq!(
        field(&raster(|r| r.trail_seconds = f64::NAN)),
        "trail_seconds"
    );
    assert_eq!(field(&raster(|r| r.trail_seconds = -1.0)), "trail_seconds");
    let with = |f: fn(&mut GifOptions)| {
        let mut o = GifOptions::default();
        f(&mut o);
        o
    };
    assert_eq!(field(&with(|o| o.fps = 0.0)), "fps");
    assert_eq!(field(&with(|o| o.fps = 1000.0)), "fps");
    assert_eq!(field(&with(|o| o.speed = -1.0)), "speed");
    assert_eq!(field(&with(|o| o.speed = f64::INFINITY)), "speed");
    assert_eq!(field(&with(|o| o.max_frames = Some(1))), "max_frames");
    let e = with(|o| o.fps = 0.0).validate().unwrap_err();
    assert!(
        e.to_string().starts_with("fps: ") && e.message.contains("50"),
        "{e}"
    );

    // write_gif refuses them before writing anything.
    let (replay, _) = run("ipg_hallway", 3, false);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c.gif");
    let e = write_gif(&replay, &with(|o| o.speed = 0.0), &out).unwrap_err();
    assert!(
        matches!(e, GifError::Options(ref o) if o.field == "speed"),
        "{e}"
    );
    assert!(!out.exists());
}

/// `(data-agent, stroke)` of every path polyline of an SVG.
fn path_colours(svg: &str) -> Vec<(usize, String)> {
    let attr = |el: &str, name: &str| {
        let k = el.find(&format!(" {name}=\""))? + name.len() + 3;
        Some(el[k..k + el[k..].find('"')?].to_string())
    };
    svg.split("<polyline")
        .skip(1)
        .filter_map(|el| {
            let el = &el[..el.find("/>")?];
            Some((attr(el, "data-agent")?.parse().ok()?, attr(el, "stroke")?))
        })
        .collect()
}

#[test]
fn the_svg_gives_each_agent_its_colour_arrows_and_time_dots() {
    let (replay, svg) = run("ipg_hallway", 600, false);
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    let colours = path_colours(&svg);
    let agents: BTreeSet<usize> = colours.iter().map(|c| c.0).collect();
    assert_eq!(agents, BTreeSet::from([0, 1]), "one path each");
    let distinct: BTreeSet<&str> = colours.iter().map(|c| c.1.as_str()).collect();
    assert_eq!(
        distinct.len(),
        2,
        "two IPG agents, two colours: {colours:?}"
    );
    for (i, c) in &colours {
        // The start circle, goal cross and legend entry use the path's colour.
        assert!(
            svg.matches(&format!("stroke=\"{c}\"")).count() >= 3,
            "agent {i}'s marks"
        );
    }
    for i in 0..2 {
        let arrows = svg
            .split("<path class=\"arrow\"")
            .skip(1)
            .filter(|el| el[..el.find("/>").unwrap()].contains(&format!("data-agent=\"{i}\"")))
            .count();
        assert_eq!(arrows, 1, "one arrow path (three heads) for agent {i}");
    }
    // Time dots every second: as many as whole seconds each agent was in the picture,
    // each fifth one a ring.
    let secs: usize = (0..2)
        .map(|a| {
            (0..replay.frames())
                .filter(|&f| replay.frame_status(f)[a] != 3)
                .count()
                / 10
        })
        .sum();
    let marks = |class: &str| -> usize {
        svg.split(&format!("<path class=\"{class}\" d=\""))
            .skip(1)
            .map(|el| el[..el.find('"').unwrap()].matches("h0").count())
            .sum()
    };
    let dots = marks("time") + marks("time5");
    assert!(marks("time5") >= 4, "rings every 5 s");
    assert!(dots.abs_diff(secs) <= 2, "{dots} dots for {secs} s");
    assert!(svg.contains("dots every 1 s"));
    for name in ["left (ipg)", "right (ipg)"] {
        assert!(svg.contains(name), "legend lists {name}");
    }
}

#[test]
fn the_svg_of_many_agents_stays_small_and_compact() {
    let (replay, svg) = run("orca_circle", 400, false);
    let n = replay.agents();
    assert_eq!(n, 250);
    let colours = path_colours(&svg);
    let distinct: BTreeSet<&str> = colours.iter().map(|c| c.1.as_str()).collect();
    assert_eq!(distinct.len(), n, "one colour per agent");
    assert!(!svg.contains("class=\"legend\""), "no per-agent legend");
    assert!(svg.contains("250 agents, one colour each"));
    // 250 agents x 401 positions: every position written out would take over 1.4 MB
    // (the whole 4000-step run once made 21 MB); simplified paths and sparse dots stay
    // under 4 bytes per position (a whole run: under 1).
    let per_point = svg.len() as f64 / (n * replay.frames()) as f64;
    assert!(
        per_point < 4.0,
        "{} bytes, {per_point:.2} per position",
        svg.len()
    );
}

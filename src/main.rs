//! The `ipgsim` command line: parses arguments and calls [`ipgsim::app`].

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use ipgsim::app;
use ipgsim::registry::Registry;

#[derive(Parser)]
#[command(
    name = "ipgsim",
    version,
    about = "Simulate and evaluate interactive navigation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Load a planner plugin (a dynamic library); repeatable. IPGSIM_PLUGIN_PATH adds more.
    #[arg(long = "plugin", value_name = "PATH", global = true)]
    plugins: Vec<PathBuf>,
}

/// What `run --record` adds to the outputs.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum RecordWhat {
    /// Every planner's plan, predictions, diagnostics and status at every step.
    Plans,
}

/// Which episodes `eval --replays` keeps.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Replays {
    /// None.
    None,
    /// Collisions and timeouts.
    Failures,
    /// Every episode.
    All,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum FitObjective {
    /// Average displacement error.
    Ade,
    /// Final displacement error.
    Fde,
    /// ADE + FDE.
    AdeFde,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one episode; writes trajectory.csv, episode.json, trajectory.svg and
    /// replay.html (plus plans.safetensors with --record plans).
    Run {
        /// Scene file or built-in scene name (default: the built-in hallway demo).
        scene: Option<String>,
        /// Output folder (default: out/<scene name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace the scene's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Replace the scene's max_steps.
        #[arg(long)]
        steps: Option<u64>,
        /// Worker threads for planning (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Also record what planners returned each step: `plans` (own plan, predictions
        /// of others, diagnostics, status) into plans.safetensors and the replay.
        #[arg(long, value_enum)]
        record: Vec<RecordWhat>,
    },
    /// Sample a random interactive configuration from a scene's zones; prints the scene.
    Sample {
        /// Scene file or built-in scene name (needs at least two zones).
        scene: String,
        /// Seed of the configuration (and of the episode).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Agent profiles given to the sampled agents in order, cycling (default: the scene's agents).
        #[arg(long, value_delimiter = ',')]
        mix: Vec<String>,
        /// Number of agents (default: as many as the scene has).
        #[arg(long)]
        agents: Option<usize>,
        /// Switch an IPG strategy off (repeatable).
        #[arg(long)]
        ablate: Vec<String>,
        /// Replace the scene's max_steps.
        #[arg(long)]
        steps: Option<u64>,
        /// Write the scene to this file instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run many sampled episodes of a scene for agent mixes and ablations; writes
    /// DIR/episodes.jsonl (resumable), DIR/summary.{md,csv,svg}.
    Eval {
        /// Scene file or built-in scene name (needs at least two zones).
        scene: String,
        /// An agent mix: profiles given to the sampled agents in order, cycling;
        /// repeat to compare mixes (default: the scene's agents).
        #[arg(long)]
        mix: Vec<String>,
        /// Agents per episode (default: as many as the scene has).
        #[arg(long)]
        agents: Option<usize>,
        /// Seeds: A..B (B excluded), A..=B, or N (= 0..N).
        #[arg(long, default_value = "0..20", value_parser = parse_seeds)]
        seeds: std::ops::Range<u64>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Also run every mix with this IPG strategy switched off (repeatable; `a+b`
        /// switches both off in one variant).
        #[arg(long)]
        ablate: Vec<String>,
        /// Replace the scene's max_steps.
        #[arg(long)]
        steps: Option<u64>,
        /// Skip the solo runs behind the extra_time metric (faster).
        #[arg(long)]
        no_solo: bool,
        /// Replay this recording instead of sampling configurations (overrides the
        /// scene's `recording:`): each mix's agents start as recorded, head for the
        /// recorded last positions, and are scored by ADE/FDE too.
        #[arg(long)]
        recording: Option<PathBuf>,
        /// Keep replays (with recorded plans) of these episodes in DIR/replays/, linked
        /// from DIR/replays/index.html.
        #[arg(long, value_enum, default_value_t = Replays::None)]
        replays: Replays,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Fit agents' parameters to a recorded interaction: the simulation starts from the
    /// recorded first states, goals at the recorded last positions, and the parameters
    /// that minimise the displacement error are searched (Nelder-Mead, several starts,
    /// episodes in parallel); writes DIR/{fit.json,fit.svg,scene.yaml,profiles/AGENT.yaml}.
    Fit {
        /// The recording: CSV (`time,agent,x,y[,theta,v]`, e.g. a run's trajectory.csv)
        /// or, any other extension, pedestrian text (`frame ped_id x y`, ETH/UCY).
        recording: PathBuf,
        /// Scene file or built-in name: the map, and the recorded agents (matched by
        /// name, else by index) with their bodies and planners.
        #[arg(long)]
        scene: String,
        /// Parameters fitted per agent, comma-separated: body (radius, v_min, v_max,
        /// a_max, w_max) or planner ones by their path (safety_distance, deadlock.raise,
        /// goal_weights.0, time_horizon, ...).
        #[arg(long, value_delimiter = ',', required = true)]
        params: Vec<String>,
        /// Search ranges NAME=LOW:HIGH, comma-separated or repeated (default: the
        /// profile's or planner's randomize range, else half to twice the value).
        #[arg(long, value_delimiter = ',', value_parser = parse_bound)]
        bounds: Vec<(String, [f64; 2])>,
        /// Fit only these recorded agents (default: all).
        #[arg(long, value_delimiter = ',')]
        agents: Vec<String>,
        /// One set of values for all fitted agents.
        #[arg(long)]
        shared: bool,
        /// What to minimise.
        #[arg(long, value_enum, default_value_t = FitObjective::Ade)]
        objective: FitObjective,
        /// Time alignment: compare each agent's simulation shifted by up to this many
        /// seconds, whichever fits best (default 0: none).
        #[arg(long, default_value_t = 0.0)]
        align: f64,
        /// Optimiser starts (the scene's values first, then random points in the ranges).
        #[arg(long, default_value_t = 4)]
        starts: usize,
        /// Nelder-Mead iterations per start.
        #[arg(long, default_value_t = 40)]
        iterations: u64,
        /// Seed of the random starts.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Planner seeds (scene seeds, A..B, A..=B or N) every candidate is simulated
        /// with, errors averaged over them (default: the scene's seed only).
        #[arg(long, value_parser = parse_seeds)]
        seeds: Option<std::ops::Range<u64>>,
        /// Skip the first stage (each agent fitted alone against the others walking as
        /// recorded) and search in closed loop only.
        #[arg(long)]
        no_decouple: bool,
        /// Seconds per frame number of a pedestrian text recording (default 0.04, the
        /// ETH/UCY files' 25 per second).
        #[arg(long)]
        frame_dt: Option<f64>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Open the replay of a run folder (its replay.html), of an evaluation folder (its
    /// replays/index.html) or a replay page, in the system's browser.
    View {
        /// A run folder, an evaluation folder or a replay page.
        path: PathBuf,
        /// Only print the page's path.
        #[arg(long)]
        no_open: bool,
    },
    /// Draw a run's replay (its folder or replay page) as an animated GIF and/or a PNG still.
    Render {
        /// A run folder (its replay.html) or a replay page.
        path: PathBuf,
        /// The GIF file to write.
        #[arg(long, required_unless_present = "png")]
        gif: Option<PathBuf>,
        /// A PNG file to write with one frame.
        #[arg(long)]
        png: Option<PathBuf>,
        /// The frame of the PNG (default: the last).
        #[arg(long, requires = "png")]
        frame: Option<usize>,
        /// Frames per second of the GIF.
        #[arg(long, default_value_t = 10.0)]
        fps: f64,
        /// Simulated seconds per second of animation (faster when --max-frames caps it).
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Picture width (px); the height follows the map.
        #[arg(long, default_value_t = 960)]
        width: u32,
        /// Most frames in the GIF (0: no limit).
        #[arg(long, default_value_t = ipgsim::output::gif::DEFAULT_MAX_FRAMES)]
        max_frames: usize,
        /// Seconds of trail behind each agent (0: none).
        #[arg(long, default_value_t = 3.0)]
        trail: f64,
        /// Leave out the recorded plans and predictions.
        #[arg(long)]
        no_plans: bool,
    },
    /// Export a run's replay (its folder or replay page) as MCAP, with Foxglove's schemas.
    Export {
        /// A run folder (its replay.html) or a replay page.
        path: PathBuf,
        /// The MCAP file to write.
        #[arg(long)]
        mcap: PathBuf,
        /// Export every N-th frame (and the last); events keep their exact times.
        #[arg(long, default_value_t = 1)]
        every: usize,
        /// Leave out the recorded plans, predictions and diagnostics.
        #[arg(long)]
        no_plans: bool,
    },
    /// Check a scene file; exit 0 when usable, 2 with the error otherwise.
    Validate { scene: String },
    /// List the planner types with their parameters and defaults.
    Planners,
    /// List the plugin planner types with their config schemas.
    Plugins,
    /// List the built-in scenes and agent profiles with their descriptions.
    Builtins,
    /// Print the YAML of a built-in scene or profile, to start a new one from.
    Show {
        /// A built-in scene or profile name (`profile:NAME` when both exist).
        name: String,
    },
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("IPGSIM_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("error")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let registry = app::registry(&cli.plugins).map_err(anyhow::Error::from);
    match registry.and_then(|r| dispatch(&r, cli.command)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            let code = e
                .downcast_ref::<app::AppError>()
                .map(|a| a.exit_code())
                .unwrap_or(1);
            ExitCode::from(code as u8)
        }
    }
}

fn dispatch(registry: &Registry, command: Command) -> anyhow::Result<()> {
    match command {
        Command::Run {
            scene,
            out,
            seed,
            steps,
            threads,
            record,
        } => {
            use_threads(threads)?;
            let record_plans = record.contains(&RecordWhat::Plans);
            let r = app::run(
                registry,
                &app::RunOptions {
                    scene,
                    out,
                    seed,
                    steps,
                    progress: true,
                    record_plans,
                },
            )?;
            print!("{}", r.report.summary_table());
            println!(
                "wrote {}/{{trajectory.csv,episode.json,trajectory.svg,replay.html{}}}",
                r.out_dir.display(),
                if record_plans {
                    ",plans.safetensors"
                } else {
                    ""
                }
            );
        }
        Command::Sample {
            scene,
            seed,
            mix,
            agents,
            ablate,
            steps,
            out,
        } => {
            let spec = ipgsim::eval::SampleSpec {
                mix,
                agents,
                ablate,
            };
            let yaml = app::sample(registry, &scene, &spec, seed, steps, out.as_deref())?;
            match out {
                Some(p) => println!("wrote {}", p.display()),
                None => print!("{yaml}"),
            }
        }
        Command::Eval {
            scene,
            mix,
            agents,
            seeds,
            out,
            ablate,
            steps,
            no_solo,
            recording,
            replays,
            threads,
        } => {
            use_threads(threads)?;
            let opts = ipgsim::eval::EvalOptions {
                recording,
                scene,
                mixes: mix
                    .iter()
                    .map(|m| m.split(',').map(|p| p.trim().to_string()).collect())
                    .collect(),
                agents,
                seeds,
                out,
                ablate,
                steps,
                solo: !no_solo,
                registry: Some(registry.clone()),
                ..Default::default()
            };
            let t0 = std::time::Instant::now();
            let r = app::eval(&opts, true)?;
            print!("{}", r.markdown);
            println!(
                "\n{} episodes run, {} resumed, in {:.1} s; wrote {}/{{episodes.jsonl,summary.md,summary.csv,summary.svg}}",
                r.ran,
                r.resumed,
                t0.elapsed().as_secs_f64(),
                opts.out.display()
            );
            let keep = match replays {
                Replays::None => app::KeepReplays::None,
                Replays::Failures => app::KeepReplays::Failures,
                Replays::All => app::KeepReplays::All,
            };
            if let Some(w) = app::eval_replays(&opts, &r.records, keep)? {
                println!(
                    "kept {} replays; index: {}",
                    w.pages.len(),
                    w.index.display()
                );
            }
        }
        Command::Fit {
            recording,
            scene,
            params,
            bounds,
            agents,
            shared,
            objective,
            align,
            starts,
            iterations,
            seed,
            seeds,
            no_decouple,
            frame_dt,
            out,
            threads,
        } => {
            use ipgsim::eval::fit::{FitOptions, Objective};
            use_threads(threads)?;
            let format = match frame_dt {
                Some(frame_dt) if frame_dt.is_finite() && frame_dt > 0.0 => {
                    Some(ipgsim::recording::Format::PedestrianText { frame_dt })
                }
                Some(v) => {
                    anyhow::bail!("--frame-dt must be a positive number of seconds (got {v})")
                }
                None => None,
            };
            let cmd = app::FitCommand {
                recording,
                format,
                scene,
                options: FitOptions {
                    params,
                    bounds: bounds.into_iter().collect(),
                    agents,
                    shared,
                    objective: match objective {
                        FitObjective::Ade => Objective::Ade,
                        FitObjective::Fde => Objective::Fde,
                        FitObjective::AdeFde => Objective::AdeFde,
                    },
                    align,
                    starts,
                    iterations,
                    tolerance: FitOptions::default().tolerance,
                    seed,
                    seeds: seeds.map(|r| r.collect()).unwrap_or_default(),
                    decouple: !no_decouple,
                },
                out,
            };
            let t0 = std::time::Instant::now();
            let r = app::fit(registry, &cmd)?;
            print!("{}", app::fit_table(&r.fit, &cmd.out));
            println!("in {:.1} s", t0.elapsed().as_secs_f64());
        }
        Command::Render {
            path,
            gif,
            png,
            frame,
            fps,
            speed,
            width,
            max_frames,
            trail,
            no_plans,
        } => {
            let opts = ipgsim::output::gif::GifOptions {
                raster: ipgsim::output::raster::RasterOptions {
                    width,
                    trail_seconds: trail,
                    show_plans: !no_plans,
                    show_names: None,
                },
                fps,
                speed,
                max_frames: (max_frames > 0).then_some(max_frames),
            };
            let (anim, still) = app::render(
                &path,
                gif.as_deref(),
                png.as_deref().map(|p| (p, frame)),
                &opts,
            )?;
            if let (Some(s), Some(out)) = (anim, &gif) {
                println!(
                    "wrote {} ({} frames, {} x {} px, every {} steps: {:.1} x real time, {:.1} MB)",
                    out.display(),
                    s.frames,
                    s.width,
                    s.height,
                    s.stride,
                    s.playback_speed,
                    s.bytes as f64 / 1e6
                );
            }
            if let (Some((f, w, h)), Some(out)) = (still, &png) {
                println!("wrote {} (frame {f}, {w} x {h} px)", out.display());
            }
        }
        Command::Export {
            path,
            mcap,
            every,
            no_plans,
        } => {
            let opts = ipgsim::output::mcap::McapOptions {
                plans: !no_plans,
                every,
            };
            let s = app::export_mcap(&path, &mcap, &opts)?;
            println!(
                "wrote {} ({:.1} MB, {} messages on {} topics, {:.1} s)",
                mcap.display(),
                s.bytes as f64 / 1e6,
                s.messages,
                s.channels,
                s.duration_s
            );
        }
        Command::View { path, no_open } => {
            let page = app::view_page(&path)?;
            if no_open || !app::open_in_browser(&page) {
                println!("{}", page.display());
            } else {
                println!("opened {}", page.display());
            }
        }
        Command::Validate { scene } => println!("{}", app::validate(registry, &scene)?),
        Command::Planners => print!("{}", app::planners(registry)),
        Command::Plugins => print!("{}", app::plugins(registry)),
        Command::Builtins => print!("{}", app::builtins(registry)),
        Command::Show { name } => print!("{}", app::show(&name)?),
    }
    Ok(())
}

/// `A..B` (B excluded), `A..=B`, or `N` (= `0..N`).
fn parse_seeds(s: &str) -> Result<std::ops::Range<u64>, String> {
    let num = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| format!("`{t}` is not a seed (a whole number >= 0)"))
    };
    let r = if let Some((a, b)) = s.split_once("..=") {
        num(a)?..num(b)?.checked_add(1).ok_or("seed too large")?
    } else if let Some((a, b)) = s.split_once("..") {
        num(a)?..num(b)?
    } else {
        0..num(s)?
    };
    if r.is_empty() {
        return Err(format!(
            "`{s}` holds no seed; write A..B with A < B (B excluded)"
        ));
    }
    Ok(r)
}

/// Sets the worker thread count (`--threads`); default: all cores.
/// `NAME=LOW:HIGH`.
fn parse_bound(s: &str) -> Result<(String, [f64; 2]), String> {
    let bad = || format!("expected NAME=LOW:HIGH, e.g. v_max=0.8:1.6 (got `{s}`)");
    let (name, range) = s.split_once('=').ok_or_else(bad)?;
    let (lo, hi) = range.split_once(':').ok_or_else(bad)?;
    let num = |t: &str| t.trim().parse::<f64>().map_err(|_| bad());
    let (lo, hi) = (num(lo)?, num(hi)?);
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Err(format!(
            "`{s}`: LOW and HIGH must be finite numbers, LOW <= HIGH"
        ));
    }
    Ok((name.trim().to_string(), [lo, hi]))
}

fn use_threads(threads: Option<usize>) -> anyhow::Result<()> {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()?;
    }
    Ok(())
}

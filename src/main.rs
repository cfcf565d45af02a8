//! The `ipgsim` command line: parses arguments and calls [`ipgsim::app`].

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use ipgsim::app;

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

#[derive(Subcommand)]
enum Command {
    /// Simulate one episode; writes trajectory.csv, episode.json, trajectory.svg.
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
    },
    /// Check a scene file; exit 0 when usable, 2 with the error otherwise.
    Validate { scene: String },
    /// List the registered planner types.
    Planners,
    /// List the plugin planner types with their config schemas.
    Plugins,
    /// List the built-in scenes and agent profiles.
    Builtins,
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
    let loaded = app::load_plugins(&cli.plugins).map_err(anyhow::Error::from);
    match loaded.and_then(|()| dispatch(cli.command)) {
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

fn dispatch(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Run {
            scene,
            out,
            seed,
            steps,
            threads,
        } => {
            if let Some(n) = threads {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build_global()?;
            }
            let r = app::run(&app::RunOptions {
                scene,
                out,
                seed,
                steps,
                progress: true,
            })?;
            print!("{}", r.report.summary_table());
            println!(
                "wrote {}/{{trajectory.csv,episode.json,trajectory.svg}}",
                r.out_dir.display()
            );
        }
        Command::Validate { scene } => println!("{}", app::validate(&scene)?),
        Command::Planners => {
            for p in app::planners() {
                println!("{p}");
            }
        }
        Command::Plugins => print!("{}", app::plugins()),
        Command::Builtins => {
            println!("scenes:   {}", ipgsim::builtin::scenario_names().join(", "));
            println!("profiles: {}", ipgsim::builtin::profile_names().join(", "));
        }
    }
    Ok(())
}

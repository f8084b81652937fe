//! `craneswing`: the command-line front end.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use craneswing_bridge::{plot, report};
use craneswing_control::{simulate, Controller, Scenario};
use std::io::Write as _;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(name = "craneswing", version, about = "Vision-based swing sensing and Delayed Reference Control for cranes")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario in closed loop and compare controllers.
    Simulate(SimulateArgs),
}

#[derive(clap::Args)]
struct SimulateArgs {
    /// Built-in scenario (`test1`, `test2`) or a scenario TOML file.
    #[arg(long, default_value = "test1")]
    scenario: String,
    /// Controllers to run: off, drc, zv, zvd, ei, or all (comma-separated list allowed).
    #[arg(long, value_delimiter = ',', default_value = "all")]
    controller: Vec<String>,
    /// Put the default obstacle on the path (test1: a compliant barrier at 75 % of the
    /// second segment).
    #[arg(long)]
    obstacle: bool,
    /// Print one JSON object per run (the metrics contract) instead of the table.
    #[arg(long)]
    json: bool,
    /// Write CSV time series, metrics.jsonl and PNG plots into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_env("CRANESWING_LOG").unwrap_or_else(|_| "warn".into()))
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(a) => run_simulate(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// Load a scenario by built-in name or file path.
fn load_scenario(spec: &str) -> Result<Scenario> {
    if let Some(sc) = Scenario::builtin(spec) {
        return Ok(sc);
    }
    let path = Path::new(spec);
    if !path.exists() {
        bail!("scenario `{spec}` is neither a built-in (test1, test2) nor an existing file");
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("reading scenario {}", path.display()))?;
    Ok(Scenario::from_toml_str(&text, &path.display().to_string())?)
}

fn parse_controllers(names: &[String]) -> Result<Vec<Controller>> {
    let mut out = Vec::new();
    for n in names {
        if n == "all" {
            out.extend(Controller::ALL);
        } else {
            match Controller::from_name(n) {
                Some(c) => out.push(c),
                None => bail!("unknown controller `{n}`; use off, drc, zv, zvd, ei or all"),
            }
        }
    }
    out.dedup();
    Ok(out)
}

fn run_simulate(a: SimulateArgs) -> Result<()> {
    let mut sc = load_scenario(&a.scenario)?;
    if a.obstacle && sc.barrier.is_none() {
        sc.add_obstacle(1, 0.75).context("--obstacle")?;
    }
    let controllers = parse_controllers(&a.controller)?;
    let mut runs = Vec::new();
    for c in controllers {
        let run = simulate(&sc, c).with_context(|| format!("simulating {} with {}", sc.name, c.name()))?;
        runs.push(run);
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.json {
        for r in &runs {
            writeln!(out, "{}", report::metrics_json(r))?;
        }
    } else {
        write!(out, "{}", report::comparison_table(&runs))?;
    }
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let prefix = if sc.barrier.is_some() { format!("{}-obstacle", sc.name) } else { sc.name.clone() };
        let mut jsonl = String::new();
        for r in &mut runs {
            let p = dir.join(format!("{prefix}_{}.csv", r.controller.name()));
            report::write_run_csv(r, &p)?;
            jsonl.push_str(&report::metrics_json(r).to_string());
            jsonl.push('\n');
        }
        let mp = dir.join(format!("{prefix}_metrics.jsonl"));
        std::fs::write(&mp, jsonl).with_context(|| format!("writing {}", mp.display()))?;
        for r in &mut runs {
            r.scenario = prefix.clone();
        }
        let files = plot::scenario_plots(&runs, &sc.path, dir)?;
        if !a.json {
            writeln!(out, "wrote {} CSV files, {} and {} plots to {}", runs.len(), mp.display(), files.len(), dir.display())?;
        }
    }
    Ok(())
}

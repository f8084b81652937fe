//! `craneswing simulate`: closed-loop simulation, comparison, the robustness and random-path studies.

use super::*;
use anyhow::{Context, Result};
use craneswing_bridge::outln;
use craneswing_bridge::{parallel, plot, report};
use craneswing_control::Scenario;
use std::io::Write as _;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct SimulateArgs {
    /// Built-in scenario (`test1`, `test2`, `random-<seed>`: a case of the random-path study) or a scenario TOML file.
    #[arg(long, default_value = "test1")]
    scenario: String,
    /// Controllers to run: off, drc, drc-plus, zv, zvd, ei, or all (comma-separated list allowed).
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
    /// The robustness study instead: every controller on test1 and test2 under cable-length
    /// error, sensor latency, noise and mass ratio; CSV, Markdown and plots in --out.
    #[arg(long, conflicts_with_all = ["json", "scenario", "controller", "obstacle"])]
    sweep: bool,
    /// With --sweep: how many seeded random paths (seeds 0, 1, …) the random-path study runs
    /// off, drc and drc-plus on (0: none).
    #[arg(long, default_value_t = craneswing_control::sweep::RANDOM_CASES)]
    random_cases: u64,
    /// With --sweep: the random-path study's first seed (it runs FROM, FROM + 1, …). A range
    /// nobody has looked at is a held-out set.
    #[arg(long, default_value_t = 0)]
    random_from: u64,
    /// Put drc-plus's replans in force this many seconds after they are asked for, as a live
    /// loop's planner thread returns them (`live` and `demo` solve them on a thread of their
    /// own: 3–70 ms). Applies to drc-plus runs; with --sweep, to the random-path study only
    /// (the test1/test2 rows are solved in place). Without it replans are solved in place.
    #[arg(long, value_name = "SECONDS")]
    replan_delay: Option<f64>,
    /// Draw the sensor noise from another seed: K is XORed into the scenario's sensor seed
    /// (with --sweep, every case's; 0: as given). The same cases with another draw of the
    /// noise tell what a change does from what the draw does; `random.csv` records it.
    #[arg(long, value_name = "K", default_value_t = 0)]
    noise_seed: u64,
}

pub fn run(a: SimulateArgs) -> Result<()> {
    // Checked before the sweep's first rows, not after them.
    if let Some(d) = a.replan_delay {
        craneswing_control::sim::check_replan_delay(d)
            .context("--replan-delay (leave it out to solve replans in place)")?;
    }
    if a.sweep {
        let Some(end) = a.random_from.checked_add(a.random_cases) else {
            anyhow::bail!(
                "--random-from {} with --random-cases {} runs past the last seed",
                a.random_from,
                a.random_cases
            );
        };
        let dir = a.out.clone().unwrap_or_else(|| PathBuf::from("out/sweep"));
        let pb = progress_bar(0, "sweep");
        let bases = [Scenario::test1(), Scenario::test2()].map(|s| s.with_noise_seed(a.noise_seed));
        // Every run is independent: they share the machine's threads, the rows in order.
        let threads = parallel::available_threads();
        let mut bar = |d: usize, t: usize| {
            pb.set_length(t as u64);
            pb.set_position(d as u64);
        };
        let jobs = craneswing_control::sweep::sweep_jobs(&bases);
        let rows = parallel::run_indexed("sweep", jobs.len(), threads, &|i| jobs[i].run(), &mut bar)?;
        pb.finish_and_clear();
        let pb = progress_bar(0, "random paths");
        let seeds: Vec<u64> = (a.random_from..end).collect();
        let random = parallel::run_indexed(
            "random-paths",
            seeds.len(),
            threads,
            &|i| craneswing_control::sweep::random_row(seeds[i], a.replan_delay, a.noise_seed),
            &mut |d, t| {
                pb.set_length(t as u64);
                pb.set_position(d as u64);
            },
        )?;
        pb.finish_and_clear();
        let files = report::write_sweep(&rows, &random, &dir)?;
        outln!("{} runs; wrote {} files (sweep.csv, sweep.md, plots) to {}", rows.len(), files.len(), dir.display())?;
        return Ok(());
    }
    let sc = load_scenario_with_obstacle(&a.scenario, a.obstacle)?.with_noise_seed(a.noise_seed);
    let controllers = parse_controllers(&a.controller)?;
    let mut runs = Vec::new();
    for c in controllers {
        let run = craneswing_bridge::progress::simulate_with_bar(&sc, c, a.replan_delay, a.json)
            .with_context(|| format!("simulating {} with {}", sc.name, c.name()))?;
        runs.push(run);
    }
    let mut out = craneswing_bridge::stdout::stdout();
    if a.json {
        for r in &runs {
            writeln!(out, "{}", report::metrics_json(r))?;
        }
    } else {
        write!(out, "{}", report::comparison_table(&runs))?;
        // What drc-plus found out on its own, on stderr so that the table stays the table.
        for r in &runs {
            for e in &r.plus_events {
                if let Some(line) = report::plus_event_line(r.controller, e, sc.model_cable_length()) {
                    eprintln!("{line}");
                }
                if let Some(line) = report::replan_line(r.controller, e) {
                    tracing::info!("{line}");
                }
            }
        }
    }
    if let Some(dir) = &a.out {
        create_out_dir(dir)?;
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
            writeln!(
                out,
                "wrote {} CSV files, {} and {} plots to {}",
                runs.len(),
                mp.display(),
                files.len(),
                dir.display()
            )?;
        }
    }
    Ok(())
}

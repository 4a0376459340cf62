//! `cspr`: plan, verify and write dynamic trajectories for cable-suspended
//! parallel robots.
//!
//! Exit codes: 0 feasible, 3 planned but infeasible, 1 bad input or IO
//! error, 2 usage error.

mod output;
mod progress;

use cspr_plan::spec;

use anyhow::Context;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "cspr",
    version,
    about = "Dynamic trajectory planning for cable-suspended parallel robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Plan a trajectory from a JSON spec, verify it by inverse dynamics and
    /// write plan.json, report.json, trajectory.csv, trajectory.mcap (open it in
    /// Foxglove) and the SVG plots (tensions, motion, path) into the output directory.
    ///
    /// Exit status: 0 feasible, 3 planned but infeasible (report.json says
    /// where), 1 bad input or IO error.
    Plan {
        /// The spec file (see README.md and examples/).
        spec: PathBuf,
        /// Output directory (created if missing; existing outputs are replaced).
        #[arg(short, long, default_value = "out")]
        out: PathBuf,
        /// Do not print the summary.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Print the JSON Schema of the spec (point your editor at it for
    /// completion and checks: `cspr schema > cspr-spec.schema.json`).
    Schema,
}

/// A failure with its exit code.
#[derive(Debug)]
enum Failure {
    /// Bad input or IO error: exit 1.
    Input(anyhow::Error),
}

fn read_spec(path: &Path) -> anyhow::Result<spec::Spec> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading spec {}", path.display()))?;
    let value = spec::parse_json(&text).with_context(|| format!("spec {}", path.display()))?;
    spec::validate(&value).with_context(|| format!("spec {}", path.display()))
}

fn run_plan(spec_path: &Path, out: &Path, quiet: bool) -> Result<bool, Failure> {
    let spec = read_spec(spec_path).map_err(Failure::Input)?;
    let planned = cspr_plan::plan(&spec, &spec_path.display().to_string())
        .with_context(|| format!("spec {}", spec_path.display()))
        .map_err(Failure::Input)?;
    let mut files = vec![
        ("plan.json".to_string(), output::json_bytes(&planned.plan)),
        (
            "report.json".to_string(),
            output::json_bytes(&planned.report),
        ),
        ("trajectory.csv".to_string(), planned.csv.into_bytes()),
        ("trajectory.mcap".to_string(), planned.mcap),
    ];
    files.extend(
        planned
            .plots
            .into_iter()
            .map(|(n, svg)| (n, svg.into_bytes())),
    );
    files.extend(
        planned
            .extra_files
            .into_iter()
            .map(|(n, text)| (n, text.into_bytes())),
    );
    output::write_all(out, &files).map_err(Failure::Input)?;
    if !quiet {
        println!("cspr plan {}", spec_path.display());
        print!("{}", planned.summary);
        let names: Vec<String> = files
            .iter()
            .map(|(n, _)| out.join(n).display().to_string())
            .collect();
        println!("wrote       {}", names.join(", "));
    }
    Ok(planned.feasible)
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Plan { spec, out, quiet } => {
            progress::install(quiet);
            run_plan(&spec, &out, quiet)
        }
        Command::Schema => {
            let schema = cspr_plan::schema::spec_schema();
            print!("{}", String::from_utf8_lossy(&output::json_bytes(&schema)));
            Ok(true)
        }
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(3),
        Err(Failure::Input(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

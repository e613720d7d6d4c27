//! `terrawatt`, the command-line program: argument parsing, reading and writing files, and
//! nothing else. The work is done by the library crates (`terrain`, `energy`, `planners`, `nav`, `experiments`).
//!
//! Every command exits 0 on success and 1 with a one-paragraph error on stderr on bad input
//! (clap's usage errors exit 2). Output files are written to a temporary file beside the
//! destination and renamed into place, so a failed run never leaves a partial file.

#![allow(clippy::print_stdout, clippy::print_stderr, reason = "the binary is the edge that prints")]

mod args;
mod budget;
mod data;
mod estimate;
mod field;
mod inputs;
mod limits;
mod measure;
mod output;
mod plan;
mod simulate;
mod stdout;
mod study;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Energy-efficient navigation for ground robots on segmented terrain maps.
#[derive(Debug, Parser)]
#[command(name = "terrawatt", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Optimal (minimum-energy) path on an energy grid; prints JSON {cost_j, length_m, cells}.
    Plan(plan::PlanArgs),
    /// GP posterior (mean, variance) of the energy per metre at every cell from measurements.
    Estimate(estimate::EstimateArgs),
    /// One unit-distance measurement per cell visit from a robot log (t_s,x_m,y_m,voltage_v,current_a).
    Measure(measure::MeasureArgs),
    /// Runs a scenario's episode(s); prints a JSON array, one object per method.
    Simulate(simulate::SimulateArgs),
    /// Runs the simulated field test of a field file: ours against the shortest path on a farm
    /// map, learning from simulated telemetry; writes the table, figures and (--logs) the logs.
    Field(field::FieldArgs),
    /// Runs a study over generated environments; writes episodes.csv and summary.md.
    Study(study::StudyArgs),
    /// Joins study shards into the summary a single run gives.
    StudyMerge(study::MergeArgs),
    /// The cheapest path that fits an energy budget with a given confidence under the GP
    /// (and, with --return-to-start, the way back); prints JSON.
    Budget(budget::BudgetArgs),
    /// Real robot data into energy per metre (`terrawatt data borealtc`).
    Data {
        /// The dataset.
        #[command(subcommand)]
        dataset: data::DataCommand,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(args) => plan::run(&args),
        Command::Estimate(args) => estimate::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Measure(args) => measure::run(&args),
        Command::Field(args) => field::run(&args),
        Command::Study(args) => study::run(&args),
        Command::StudyMerge(args) => study::merge(&args),
        Command::Data { dataset } => data::run(&dataset),
        Command::Budget(args) => budget::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<stdout::ClosedPipe>().is_some() => ExitCode::SUCCESS,
        Err(e) => {
            use std::io::Write as _;
            // If even stderr is gone there is nobody to tell.
            let _ = writeln!(std::io::stderr(), "error: {}", report(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes in one paragraph: `context: cause: cause`, each cause once (a
/// cause whose text its parent already quotes is left out), OS error numbers dropped, control
/// characters (a file name's line break) escaped, each cause cut at 1000 characters.
fn report(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let mut text = cause.to_string();
        if let Some(io) = cause.downcast_ref::<std::io::Error>() {
            text = terrawatt_outputs::io_message(io);
        }
        let text = terrawatt_outputs::cut(&terrawatt_outputs::one_line(&strip_os_error(&text)), 1000);
        if text.is_empty() || out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// `… (os error 21)` → `…`, wherever it stands.
fn strip_os_error(text: &str) -> String {
    let mut s = text.to_owned();
    while let Some(i) = s.find(" (os error ") {
        let end = s[i..].find(')').map_or(s.len(), |j| i + j + 1);
        s.replace_range(i..end, "");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn causes_once_without_os_error_numbers() {
        let io = std::io::Error::from_raw_os_error(21);
        let e = anyhow::Error::new(io).context("cannot read x.csv").context("reading --energy");
        let r = report(&e);
        assert_eq!(r.matches("Is a directory").count(), 1, "{r}");
        assert!(!r.contains("os error"), "{r}");
        assert!(r.starts_with("reading --energy: cannot read x.csv"), "{r}");
        assert_eq!(strip_os_error("a (os error 2): b (os error 2)"), "a: b");
    }
}

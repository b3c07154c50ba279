//! `psnn-cli`: the psnn command line.
//!
//! Every argument is checked while it is parsed (ranges, lists, paths), so a bad one is a usage error
//! (exit code 2) before any work starts; a failure during the work exits with code 1.
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use psnn_cl::method::MethodId;

mod cmd_bench;
mod cmd_common;
mod cmd_data;
mod cmd_eval;
mod cmd_firmware;
mod cmd_import;
mod cmd_inspect;
mod cmd_merge;
mod cmd_posterior;
mod cmd_train;
mod cmd_tune;
mod model_file;
mod progress;
mod values;

#[derive(Parser)]
#[command(
    name = "psnn-cli",
    version = version(),
    about = "Probabilistic spiking networks with variational continual learning for tactile sensing",
    after_help = "Examples:\n  \
        psnn-cli eval                                  # every method, quick protocol, synthetic data\n  \
        psnn-cli train --method psnn-vcl --out m.psnn  # train and export one model\n  \
        psnn-cli inspect m.psnn                        # what the model file holds"
)]
struct Cli {
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long, global = true, value_name = "N", value_parser = values::count(1, 1024))]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the build (crate version and git commit) and the model format versions it reads and
    /// writes.
    #[command(after_help = "Example:\n  psnn-cli version")]
    Version,
    /// Train a PSNN method on the task sequence and write the model file psnn-core loads.
    #[command(after_help = "Examples:\n  \
        psnn-cli train --method psnn-vcl --seed 1 --out m.psnn --fixed-out m-fixed.psnn\n  \
        psnn-cli train --tasks 1 --out t1.psnn && psnn-cli train --resume-from t1.psnn --out all.psnn")]
    Train(cmd_train::TrainCmd),
    /// Train methods × seeds and evaluate them through psnn-core (f32 and fixed point).
    #[command(after_help = eval_after_help())]
    Eval(cmd_eval::EvalCmd),
    /// Assemble the table, JSON and figure of a sweep from the out-dirs of its `eval --shard` runs.
    #[command(after_help = "Example (three shards, run anywhere, then merged):\n  \
        psnn-cli merge shard1 shard2 shard3 --out merged   # after: psnn-cli eval --shard I/3 --out shardI")]
    Merge(cmd_merge::MergeCmd),
    /// Put the runs of results files into a run cache, so `eval` reuses them instead of training.
    ///
    /// A run is reused only where its key (method, seed, configuration, data content, code version)
    /// is the one `eval` computes: runs of other code or data are stored, never served.
    #[command(
        after_help = "Example (reuse the published runs, train only what they lack):\n  \
        psnn-cli import results/eval-paper.json --out results && psnn-cli eval --protocol paper"
    )]
    Import(cmd_import::ImportCmd),
    /// Describe a model file: header, format version, numeric type, layers, parameter counts, σ
    /// statistics, CRC.
    #[command(after_help = "Examples:\n  \
        psnn-cli inspect m.psnn\n  \
        psnn-cli inspect m.psnn --json          # the same as JSON on stdout")]
    Inspect(cmd_inspect::InspectCmd),
    /// Write the firmware's embedded model, test windows and expected output (firmware/assets).
    #[command(after_help = "Example:\n  \
        psnn-cli export-firmware --model m.psnn   # m.psnn from `psnn-cli train --out m.psnn`")]
    ExportFirmware(cmd_firmware::ExportFirmwareCmd),
    /// Grid-search any method's hyper-parameters (PSNN and ANN) on a validation carve-out of the
    /// training data.
    #[command(after_help = "Example:\n  \
        psnn-cli tune --methods psnn-vcl,ann-ewc --grid 'kl_scale=0.1,0.3;ewc_lambda=1e3' --seeds 1..3 --json tune.json")]
    Tune(cmd_tune::TuneCmd),
    /// Time the training of one method (s/epoch per task, total, peak memory) or of the ANN trunk.
    #[command(after_help = "Examples:\n  \
        psnn-cli bench --method psnn-vcl --epochs 5\n  \
        psnn-cli bench --trunk-batches 20")]
    Bench(cmd_bench::BenchCmd),
    /// Write a benchmark (default: the built-in synthetic one) in the published NeuTouch layout (npy +
    /// split files).
    #[command(after_help = "Example:\n  \
        psnn-cli gen-data --out /tmp/synthetic --data-seed 1 --per-class 10")]
    GenData(cmd_data::GenDataArgs),
    /// Print activity statistics of a benchmark (default: the built-in synthetic one).
    #[command(after_help = "Examples:\n  \
        psnn-cli data-stats --data /path/to/neutouch\n  \
        psnn-cli data-stats --data-seed 1 --difficulty 1.3 --json stats.json")]
    DataStats(cmd_data::DataStatsArgs),
    /// Train PSNN-VCL on a validation carve-out and print its posterior diagnostics after each task.
    Posterior(cmd_posterior::PosteriorCmd),
}

/// `--version`: the crate version and the git commit of the build.
fn version() -> &'static str {
    // Built once per process; clap needs a `'static` string.
    Box::leak(psnn_train::run_key::code_version().into_boxed_str())
}

/// The methods `eval` knows, one line each (from [`MethodId::ALL`]), and an example.
fn eval_after_help() -> String {
    let width = MethodId::ALL
        .iter()
        .map(|m| m.name().len())
        .max()
        .unwrap_or(0);
    let mut s = String::from("Methods (Table II order):\n");
    for m in MethodId::ALL {
        s += &format!(
            "  {:<width$}  {}: {}\n",
            m.name(),
            m.group(),
            m.description()
        );
    }
    s += "\nOutputs in OUT: eval-<name>.json (or --json; <name> is the protocol's, or says what ran), \
          the figures fig-<name>-acc, -bwt and -acc-matrix (.png and .svg; or --figure STEM), and \
          the run cache cache/.\n";
    s += "\nExamples:\n  \
        psnn-cli eval --methods psnn-vcl,ann-vcl --seeds 1,2 --epochs 5\n  \
        psnn-cli eval --protocol paper --data /path/to/neutouch --out results";
    s
}

/// The command line: every value-taking flag accepts negative numbers (so `--init-logvar -8` is
/// a value, and `--difficulty -1` gets its range's error rather than "unexpected argument").
fn command() -> clap::Command {
    Cli::command().mut_subcommands(|sc| {
        sc.mut_args(|a| {
            if a.get_action().takes_values() && !a.is_positional() {
                a.allow_negative_numbers(true)
            } else {
                a
            }
        })
    })
}

/// A reader that closed its end of stdout early (`psnn-cli inspect m.psnn | head -3`) ends the
/// process quietly with the shell's code for SIGPIPE (128 + 13), like other command-line tools,
/// instead of a panic message from `println!`.
fn exit_quietly_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let p = info.payload();
        let msg = p
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| p.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}

fn main() {
    exit_quietly_on_broken_pipe();
    let matches = command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    if let Some(n) = cli.threads {
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            exit_on_error(Err(format!("--threads: {e}")));
        }
    }
    match cli.command {
        Command::Version => {
            println!("psnn-cli {}", version());
            println!(
                "model format: writes version {}, reads versions 1..={}",
                psnn_core::model::FORMAT_VERSION,
                psnn_core::model::FORMAT_VERSION
            );
        }
        Command::Train(a) => exit_on_error(cmd_train::run(&a)),
        Command::Eval(a) => exit_on_error(cmd_eval::run(&a)),
        Command::Merge(a) => exit_on_error(cmd_merge::run(&a)),
        Command::Import(a) => exit_on_error(cmd_import::run(&a)),
        Command::Inspect(a) => exit_on_error(cmd_inspect::run(&a)),
        Command::ExportFirmware(a) => exit_on_error(cmd_firmware::run(&a)),
        Command::Tune(a) => exit_on_error(cmd_tune::run(&a)),
        Command::Bench(a) => exit_on_error(cmd_bench::run(&a)),
        Command::GenData(a) => exit_on_error(cmd_data::gen_data(&a)),
        Command::DataStats(a) => exit_on_error(cmd_data::data_stats(&a)),
        Command::Posterior(a) => exit_on_error(cmd_posterior::run(&a)),
    }
}

fn exit_on_error(r: Result<(), String>) {
    if let Err(e) = r {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_line_is_consistent() {
        command().debug_assert();
    }
}

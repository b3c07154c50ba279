//! `psnn-cli`: the psnn command line.
use clap::{Parser, Subcommand};

mod cmd_tune_ann;

#[derive(Parser)]
#[command(
    name = "psnn-cli",
    version,
    about = "Probabilistic spiking networks with variational continual learning for tactile sensing"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the version of the model format this build reads and writes.
    Version,
    /// Grid-search the ANN baselines' penalty strengths on a validation split of the training data.
    TuneAnn(cmd_tune_ann::TuneAnnArgs),
}

fn main() {
    let cli = Cli::parse();
    match cli.command {
        Command::Version => println!("psnn-cli {}", env!("CARGO_PKG_VERSION")),
        Command::TuneAnn(args) => {
            if let Err(e) = cmd_tune_ann::run(&args) {
                eprintln!("error: {e}");
                std::process::exit(2);
            }
        }
    }
}

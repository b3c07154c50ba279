//! `psnn-cli`: the psnn command line.
use clap::{Parser, Subcommand};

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
}

fn main() {
    let cli = Cli::parse();
    match cli.command {
        Command::Version => println!("psnn-cli {}", env!("CARGO_PKG_VERSION")),
    }
}

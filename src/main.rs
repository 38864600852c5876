//! The `torse` command line: parses arguments and calls the library.
use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "torse", version, about = "Developable surfaces for manufacturing: fit, convert, unfold")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Build the built-in conical duct piece, convert it exactly, and write its files.
    Demo {
        /// output folder
        #[arg(short, long, default_value = "torse-demo")]
        output: PathBuf,
    },
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("torse: error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Demo { output } => {
            let summary = torse::demo::run(&output)?;
            print!("{summary}");
            Ok(())
        }
    }
}

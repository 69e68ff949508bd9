//! `pbbot`: the command line. It only parses flags and wires the libraries together.

mod bench;
mod cli;
mod learn;
mod output;
mod paper;
mod rl;
mod serve;
mod watch;

use anyhow::Result;
use clap::Parser;

fn main() {
    // Behave like other command-line tools when the reader of stdout goes away (`| head`):
    // exit quietly instead of panicking on a failed write.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE at start-up, before any thread
    // exists, has no other effect.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::Cli::parse();
    if let Err(e) = run(args) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(args: cli::Cli) -> Result<()> {
    use cli::Command;
    match args.command {
        Command::Demo(a) => cli::demo(a),
        Command::Play(a) => cli::play(a),
        Command::Eval(a) => cli::eval(a),
        Command::Fit(a) => cli::fit(a),
        Command::Rules(a) => cli::rules(a),
        Command::Bench(a) => bench::run(a),
        Command::Collect(a) => learn::collect(a),
        Command::TrainPrior(a) => learn::train_prior(a),
        Command::Prior(a) => learn::explain(a),
        Command::TrainA3c(a) => rl::train_a3c(a),
        Command::Experiment(a) => paper::experiment(a),
        Command::Watch(a) => watch::watch(a),
        Command::Humans(a) => watch::humans(a),
        Command::Serve(a) => serve::serve(a),
    }
}

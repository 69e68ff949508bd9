//! `pbbot`: the command line. It parses flags (`args`), dispatches to one module per command
//! (`cmd`), and leaves the work to the library crates.

// Items are visible inside the binary only: `pub(crate)`, never a bare `pub`.
#![warn(unreachable_pub)]

mod args;
mod cmd;
mod games;
mod protocol;
mod summary;
mod ui;

use anyhow::Result;
use clap::Parser;
use clap::error::ErrorKind;

fn main() {
    // Behave like other command-line tools when the reader of stdout goes away (`| head`):
    // exit quietly instead of panicking on a failed write.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE at start-up, before any thread
    // exists, has no other effect.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    report_failed_prints_as_errors();
    let cli = match args::Cli::try_parse() {
        Ok(cli) => cli,
        // Help (asked for, or for a bare `pbbot`) and version as clap writes them; a bad flag
        // is one line.
        Err(e)
            if !e.use_stderr()
                || e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand =>
        {
            e.exit()
        }
        Err(e) => {
            eprintln!("{}", one_line(&e.render().to_string()));
            std::process::exit(2);
        }
    };
    if let Err(e) = run(cli.command) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// A table or line that cannot be printed (stdout redirected to a full disk) makes `println!`
/// panic; say so in one line and exit non-zero, as any other failed write is reported, instead
/// of a panic's backtrace note. Every other panic keeps the default report.
fn report_failed_prints_as_errors() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        match info
            .payload_as_str()
            .and_then(|m| m.strip_prefix("failed printing to "))
        {
            Some(what) => {
                use std::io::Write;
                let _ = writeln!(std::io::stderr(), "error: cannot write to {what}");
                std::process::exit(1);
            }
            None => default(info),
        }
    }));
}

/// clap's usage error on one line: its message and any tip or list of possible values, without
/// the usage block and the pointer to `--help`, which follows instead.
fn one_line(rendered: &str) -> String {
    let kept: Vec<&str> = rendered
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more information")
        })
        .collect();
    format!("{} (see --help)", kept.join(" "))
}

fn run(command: args::Command) -> Result<()> {
    use args::Command;
    match command {
        Command::Demo(a) => cmd::demo::run(a),
        Command::Play(a) => cmd::play::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Fit(a) => cmd::fit::run(a),
        Command::Rules(a) => cmd::rules::run(a),
        Command::Room(a) => cmd::room::run(a),
        Command::Bench(a) => cmd::bench::run(a),
        Command::Collect(a) => cmd::collect::run(a),
        Command::TrainPrior(a) => cmd::train_prior::run(a),
        Command::Prior(a) => cmd::prior::run(a),
        Command::TrainA3c(a) => cmd::train_a3c::run(a),
        Command::Experiment(a) => cmd::experiment::run(a),
        Command::Watch(a) => cmd::watch::run(a),
        Command::Humans(a) => cmd::humans::run(a),
        Command::Serve(a) => cmd::serve::run(a),
    }
}

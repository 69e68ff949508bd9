//! `pbbot watch` (the web viewer) and `pbbot humans` (the human baseline it records).

use crate::args::{WatchArgs, shipped};
use anyhow::{Context, Result, bail};
use std::net::TcpListener;

pub(crate) fn run(a: WatchArgs) -> Result<()> {
    if !["pb-cnn", "pb-uniform", "a3c", "human"].contains(&a.agent.as_str()) {
        bail!(
            "unknown agent `{}` (pb-cnn, pb-uniform, a3c, human)",
            a.agent
        );
    }
    flappy::Preset::from_name(&a.preset)?;
    // Missing models only remove their agents from the menu.
    let cnn = match prior::CnnPrior::load(&shipped(&a.prior)) {
        Ok(c) => Some(c),
        Err(e) => {
            eprintln!("note: pb-cnn unavailable: {e}");
            None
        }
    };
    let a3c = match a3c::agent::Policy::load(&shipped(&a.model)) {
        Ok(p) => Some(p),
        Err(e) => {
            eprintln!("note: a3c unavailable: {e}");
            None
        }
    };
    let players = viewer::session::Players {
        models: agents::Models { cnn, a3c },
    };
    if !players.available().contains(&a.agent.as_str()) {
        bail!("agent `{}` is unavailable: its model did not load", a.agent);
    }
    let listener = TcpListener::bind((a.host.as_str(), a.port))
        .with_context(|| format!("cannot listen on {}:{}", a.host, a.port))?;
    let addr = listener.local_addr()?;
    println!("pbbot watch: open http://{addr}/ (Ctrl-C to stop)");
    let server = viewer::Server::new(
        viewer::Config {
            preset: a.preset,
            humans_file: a.humans,
            default_agent: a.agent,
            log: a.verbose,
        },
        players,
    );
    server.serve(listener);
    Ok(())
}

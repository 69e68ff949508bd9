//! `pbbot serve`: the agent protocol over standard input/output or TCP (see docs/protocol.md).

use crate::args::ServeArgs;
use crate::protocol::{self, MAX_SESSIONS, SESSION_IDLE, session};
use anyhow::{Context, Result, bail};
use planner::agent::PbAgent;
use std::io::Write;
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Writes a line to the server's log (stderr). Unlike `eprintln!`, a log that cannot be
/// written (stderr on a full disk) does not panic: the server goes on serving its clients.
macro_rules! log {
    ($($line:tt)*) => {{
        let _ = writeln!(std::io::stderr(), $($line)*);
    }};
}

pub(crate) fn run(a: ServeArgs) -> Result<()> {
    if a.agent.agent == "pb-cnn" {
        // The protocol carries positions, not the frames φ(s) the CNN reads; playing on
        // would silently be PB-Uniform.
        bail!(
            "serve cannot run pb-cnn: the protocol sends positions, not the frames its CNN reads (use --agent pb-uniform)"
        );
    }
    // Every flag and file is checked once, before the first client: a session cannot fail
    // on them later.
    let make = a
        .agent
        .pb_maker()?
        .context("serve needs a planner agent: --agent pb-uniform")?;
    if a.stdio {
        let games = session(&*make, std::io::stdin().lock(), std::io::stdout().lock())?;
        log!("session ended after {games} games");
        return Ok(());
    }
    let Some(addr) = &a.tcp else {
        bail!("choose --stdio or --tcp ADDR");
    };
    let listener = TcpListener::bind(addr).with_context(|| format!("cannot listen on {addr}"))?;
    log!("listening on {}", listener.local_addr()?);
    let open = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for stream in listener.incoming() {
            let mut stream = match stream {
                Ok(s) => s,
                Err(e) => {
                    log!("connection failed: {e}");
                    // Out of file descriptors or similar: do not spin.
                    std::thread::sleep(std::time::Duration::from_millis(50));
                    continue;
                }
            };
            let peer = stream
                .peer_addr()
                .map(|p| p.to_string())
                .unwrap_or_default();
            if open.fetch_add(1, Ordering::SeqCst) >= MAX_SESSIONS {
                open.fetch_sub(1, Ordering::SeqCst);
                log!("{peer}: refused, {MAX_SESSIONS} sessions open");
                let busy = protocol::error(format!(
                    "server busy: {MAX_SESSIONS} sessions are open, try again later"
                ));
                let _ = stream.set_write_timeout(Some(std::time::Duration::from_secs(1)));
                let _ = writeln!(stream, "{busy}");
                continue;
            }
            let (make, open) = (&make, &open);
            scope.spawn(move || {
                serve_connection(&**make, stream, &peer);
                open.fetch_sub(1, Ordering::SeqCst);
            });
        }
    });
    Ok(())
}

/// One TCP session; whatever happens to it ends only it.
fn serve_connection(make: &(dyn Fn() -> PbAgent + Sync), stream: TcpStream, peer: &str) {
    if let Err(e) = stream.set_read_timeout(Some(SESSION_IDLE)) {
        log!("{peer}: cannot serve: {e}");
        return;
    }
    let reader = match stream.try_clone() {
        Ok(r) => r,
        Err(e) => {
            log!("{peer}: cannot serve: {e}");
            return;
        }
    };
    match session(make, reader, stream) {
        Ok(games) => log!("{peer}: session ended after {games} games"),
        Err(e) => log!("{peer}: session ended: {e}"),
    }
}

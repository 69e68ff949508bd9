//! Flags of `serve`.

use super::AgentArgs;
use clap::Args;

#[derive(Args)]
pub(crate) struct ServeArgs {
    #[command(flatten)]
    pub agent: AgentArgs,
    /// Serve one session on standard input / output.
    #[arg(long, conflicts_with = "tcp")]
    pub stdio: bool,
    /// Listen on this address (e.g. 127.0.0.1:7878); up to 16 sessions are served at once,
    /// each closed after 60 s without a message.
    #[arg(long, value_name = "ADDR")]
    pub tcp: Option<String>,
}

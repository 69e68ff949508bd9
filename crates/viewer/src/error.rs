//! The viewer's error: why a request was refused or a session could not start, in one line
//! for the page.

/// Why the server refused something.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A request, stream query or control message the server refuses; the message says why.
    #[error("{0}")]
    Request(String),
    /// The session's agent cannot be made (its model did not load).
    #[error(transparent)]
    Agent(#[from] agents::AgentError),
    /// The game's rules cannot be set up.
    #[error(transparent)]
    Rules(#[from] flappy::RulesError),
}

/// An [`Error::Request`] from a format string.
macro_rules! refused {
    ($($arg:tt)*) => { $crate::Error::Request(format!($($arg)*)) };
}

pub(crate) use refused;

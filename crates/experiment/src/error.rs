//! The experiment's error: what went wrong, in one line for the user, by kind.

/// Why a run, merge or report step failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Settings, a shard spec or result files that do not fit the run; the message says how.
    #[error("{0}")]
    Invalid(String),
    /// A file or folder that cannot be read, created or written.
    #[error("{0}")]
    Io(String),
    /// A chart or GIF that cannot be drawn.
    #[error("{0}")]
    Draw(String),
    /// An agent that cannot be made (a model file that does not load).
    #[error(transparent)]
    Agent(#[from] agents::AgentError),
    /// A3C training (for the learning curve) failed.
    #[error(transparent)]
    A3c(#[from] a3c::Error),
}

/// An [`Error::Invalid`] from a format string.
macro_rules! invalid {
    ($($arg:tt)*) => { $crate::Error::Invalid(format!($($arg)*)) };
}

/// An [`Error::Io`] from a format string.
macro_rules! io_error {
    ($($arg:tt)*) => { $crate::Error::Io(format!($($arg)*)) };
}

pub(crate) use {invalid, io_error};

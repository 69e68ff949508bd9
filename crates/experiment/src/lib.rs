//! The paper's experiments as one resumable, shardable pipeline.
//!
//! The grid is a list of [`Cell`]s — (stage, agent, planner mode, budget, game) — each one
//! seeded game. `--shard i/n` plays the cells whose index is i mod n; every finished cell is
//! appended to `<stage>.partial.jsonl` at once, so an interrupted run loses at most the games
//! in flight, and a complete stage is written atomically to `<stage>.json` with a fingerprint
//! of its settings: a stage whose file exists with the same fingerprint is skipped, one whose
//! settings changed is played again. [`merge`] unions shard folders; [`finish`] turns
//! complete stages into CSV/JSON tables, PNG/SVG charts and `report.md`.

// Library code reports errors; the few `expect`s left state an invariant in their message.
#![cfg_attr(not(test), deny(clippy::unwrap_used))]

pub mod charts;
mod error;
pub mod gif;
mod grid;
pub mod oracle;
pub mod report;
mod run;
pub mod stats;
mod summary;
pub mod survival;
pub mod worth;

pub use error::Error;
pub use grid::{AgentKind, BudgetKind, Cell, CellMode, CellResult, Settings, Shard, Stage, grid};
pub use report::{finish, write_oracle};
pub use run::{Reporter, StageFile, fingerprint_bytes, merge, read_stage, run, stage_fingerprint};
pub use summary::{SettingSummary, summarise};

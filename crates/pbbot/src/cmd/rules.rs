//! `pbbot rules`: a preset as TOML.

use crate::args::RulesArgs;
use anyhow::Result;
use flappy::Preset;

pub(crate) fn run(a: RulesArgs) -> Result<()> {
    print!("{}", Preset::from_name(&a.preset)?.rules().to_toml());
    Ok(())
}

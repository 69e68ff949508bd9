//! `pbbot collect`: record play (frames, actions, game boundaries) for the CNN prior.

use crate::args::{CollectArgs, check_count};
use crate::ui::{bar, check_writable};
use anyhow::{Context, Result};
use prior::dataset::Dataset;

pub(crate) fn run(a: CollectArgs) -> Result<()> {
    // 6.4 kB a frame: a million frames is 6.4 GB of dataset.
    check_count("--frames", a.frames as u64, 1_000_000)?;
    let rules = a.game.rules()?;
    let make = a.agent.factory()?;
    check_writable([a.out.as_path()])?;
    let progress = bar(
        a.frames as u64,
        "collect [{bar:30}] {pos}/{len} frames, {elapsed} (eta {eta})",
    );
    let ds = Dataset::collect(&*make, &rules, a.game.limits(), a.frames, a.seed, |n| {
        progress.set_position(n as u64)
    });
    progress.finish_and_clear();
    ds.save(&a.out)
        .with_context(|| format!("cannot write {}", a.out.display()))?;
    let games = ds.frames.last().map_or(0, |f| f.game + 1);
    let crashes = ds.frames.iter().filter(|f| f.crashed).count();
    println!(
        "wrote {} frames from {games} games ({crashes} crashes) by {} to {}",
        ds.frames.len(),
        ds.agent,
        a.out.display()
    );
    Ok(())
}

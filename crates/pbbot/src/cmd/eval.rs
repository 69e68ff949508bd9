//! `pbbot eval`: many seeded games of one agent, summarised (a table or JSON).

use crate::args::EvalArgs;
use crate::games::{evaluate, with_threads};
use crate::ui::{atomic_write, check_writable, print_table};
use anyhow::{Result, bail};

pub(crate) fn run(a: EvalArgs) -> Result<()> {
    check_writable(a.out.as_deref())?;
    let summary = with_threads(a.threads, || {
        let Some(end) = a.first_game.checked_add(a.games) else {
            bail!("--first-game plus --games must fit in 64 bits");
        };
        evaluate(&a.game, &a.agent, a.first_game..end, a.seed, a.json)
    })??;
    let json = serde_json::to_string_pretty(&summary)?;
    if let Some(out) = &a.out {
        atomic_write(out, json.as_bytes())?;
    }
    if a.json {
        println!("{json}");
    } else {
        print_table(&[summary]);
    }
    Ok(())
}

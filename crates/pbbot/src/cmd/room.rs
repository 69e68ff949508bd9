//! `pbbot room`: how much room a world's rules leave a perfect player, with the noise taken
//! out. A bot's losses in a world with no room say nothing about the bot.

use crate::args::RoomArgs;
use anyhow::Result;

pub(crate) fn run(a: RoomArgs) -> Result<()> {
    let rules = a.world.rules()?;
    let room = flappy::room(&rules)?;
    if a.json {
        println!("{}", serde_json::to_string(&room)?);
        return Ok(());
    }
    match room.margin {
        Some(m) if m.is_infinite() => {
            println!("room: unbounded (the bird can go around the pipes)")
        }
        Some(m) => println!(
            "room: at most {m:.2} px (the widest margin from every pipe edge that any sequence \
             of actions keeps, noise aside)"
        ),
        None => println!(
            "room: none (no sequence of actions passes, even without noise: no player passes \
             this pair of gaps)"
        ),
    }
    let (top, bottom) = room.gap_tops;
    let spacing = match room.pipe_spacing {
        Some(d) => format!("pipes {d:.1} px apart"),
        None => "only one pipe ever passes".to_string(),
    };
    println!(
        "searched: gap tops {top} then {bottom} px, and {bottom} then {top} (each pair one in {} \
         of a game's), {spacing}, {} frames in each pipe",
        room.gap_choices.saturating_mul(room.gap_choices),
        room.frames_in_a_pipe
    );
    if rules.flap_noise_std > 0.0 || rules.gravity_noise_std > 0.0 {
        println!(
            "noise: flap sd {}, gravity sd {} px/frame, not in the search",
            rules.flap_noise_std, rules.gravity_noise_std
        );
    }
    Ok(())
}

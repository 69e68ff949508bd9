//! `pbbot prior`: the prior's α on a must-climb and a must-fall frame (the paper's Figure 2).

use crate::args::{PriorArgs, shipped};
use anyhow::Result;
use prior::CnnPrior;

/// The paper's Figure 2 check: α on a frame where the bird must climb and one where it must
/// fall.
pub(crate) fn run(a: PriorArgs) -> Result<()> {
    let path = shipped(&a.prior);
    let mut cnn = CnnPrior::load(&path)?;
    println!(
        "α = (flap, idle) from {} (paper: climb ≈ (3.6, 16.8), fall ≈ (0.7, 19.7))",
        path.display()
    );
    for (label, stack) in prior::figure2::scenes() {
        let alpha = cnn.alpha_of(&stack);
        let (idle, flap) = (alpha[0], alpha[1]);
        println!(
            "{label}: α = ({flap:.2}, {idle:.2}), mean flap rate θ = {:.3}",
            flap / (flap + idle)
        );
    }
    Ok(())
}

//! One mid-game decision of Algorithm 1 at N = 256, in the planner's modes, so a slowdown of
//! the hot loop shows in one command: `cargo bench -p planner`. (`pbbot bench` reports the
//! throughput figures of docs/results.md; this is the regression check.)

use criterion::{Criterion, criterion_group, criterion_main};
use planner::flappy_sim::mid_game;
use planner::{Budget, Options, Viability, decide};
use std::hint::black_box;

fn decisions(c: &mut Criterion) {
    let modes = [
        ("improved", Options::improved()),
        (
            "improved-open-loop",
            Options {
                pilot: 0.0,
                ..Options::improved()
            },
        ),
        (
            // The default steers by the viability pass on this noiseless fit (`auto`).
            "improved-viability-off",
            Options {
                viability: Viability::Off,
                ..Options::improved()
            },
        ),
        ("paper", Options::paper()),
    ];
    let mut group = c.benchmark_group("decision_n256");
    for (name, opts) in modes {
        let sim = mid_game(&opts);
        let mut seed = 0u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                seed += 1;
                black_box(decide(
                    &sim,
                    &[1.0, 1.0],
                    Budget::Samples(256),
                    &opts,
                    seed,
                    &[],
                ))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, decisions);
criterion_main!(benches);

//! One mid-game decision of Algorithm 1 at N = 256, in the planner's modes, so a slowdown of
//! the hot loop shows in one command: `cargo bench -p planner`. (`pbbot bench` reports the
//! throughput figures of the README; this is the regression check.)

use criterion::{Criterion, criterion_group, criterion_main};
use flappy::agents::hover;
use flappy::{Env, Limits, Preset};
use physics::Observer;
use planner::flappy_sim::FlappySim;
use planner::{Budget, Options, decide};
use std::hint::black_box;

/// The bird a second into a game, pipes on screen, the physics fitted.
fn mid_game(opts: &Options) -> FlappySim {
    let mut env = Env::new(Preset::Dqn.rules(), Limits::default());
    let (mut obs, _) = env.reset(5);
    let mut observer = Observer::new();
    observer.new_game(&obs);
    for _ in 0..60 {
        let a = hover(&obs);
        obs = env.step(a).obs;
        observer.observe(a.index(), &obs);
    }
    FlappySim::new(&observer, &obs, opts)
}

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

"""Draws changed, unannounced physics files from the robustness issue's ranges, seeded.

The hand-written files in results/robust/ were chosen by people who knew the planner; these
are not chosen at all: each field is drawn uniformly from the issue's range (gravity 0.6-1.4,
flap -6...-11, max fall 8-14, pipe speed 2-5, gap 90-140) and the noise is one of none, the
flap noise (sd 0.3), the gravity noise (sd 0.1) or both, with equal odds. The same seed
writes the same files. `bash bench/robust-table.sh table` then plays every file there.

Usage: python3 bench/random_physics.py [--seed S] [--count K] [--out results/robust]
"""

import argparse
import pathlib
import random

RANGES = {
    "gravity": (0.6, 1.4),
    "flap_velocity": (-11.0, -6.0),
    "max_fall_velocity": (8.0, 14.0),
    "pipe_speed": (2.0, 5.0),
    "pipe_gap": (90.0, 140.0),
}
NOISES = [
    {},
    {"flap_noise_std": 0.3},
    {"gravity_noise_std": 0.1},
    {"flap_noise_std": 0.3, "gravity_noise_std": 0.1},
]


def draw(rng: random.Random) -> dict:
    """One physics file's fields: each range drawn uniformly (two decimals), then a noise."""
    fields = {name: round(rng.uniform(lo, hi), 2) for name, (lo, hi) in RANGES.items()}
    fields["pipe_gap"] = round(fields["pipe_gap"])
    fields.update(rng.choice(NOISES))
    return fields


def toml_text(seed: int, index: int, fields: dict) -> str:
    lines = [f"# Drawn by bench/random_physics.py --seed {seed} (file {index}): not hand-picked."]
    lines += [f"{name} = {value}" for name, value in fields.items()]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--count", type=int, default=2)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results/robust"))
    args = parser.parse_args()
    if args.count < 1:
        parser.error("--count must be at least 1")
    rng = random.Random(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    for index in range(args.count):
        path = args.out / f"random-{args.seed}-{index}.toml"
        text = toml_text(args.seed, index, draw(rng))
        tmp = path.with_suffix(".toml.tmp")
        tmp.write_text(text)
        tmp.replace(path)
        print(f"{path}: {' '.join(text.splitlines()[1:])}")


if __name__ == "__main__":
    main()

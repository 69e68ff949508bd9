"""Draws changed, unannounced physics files from the robustness issue's ranges, seeded.

The hand-written files in results/robust/ were chosen by people who knew the planner; these
are not chosen at all: each field is drawn uniformly from the issue's range (gravity 0.6-1.4,
flap -6...-11, max fall 8-14, pipe speed 2-5, gap 90-140) and the noise is one of none, the
flap noise (sd 0.3), the gravity noise (sd 0.1) or both, with equal odds. The same seed
writes the same files. `bash bench/robust-table.sh table` then plays every file there.

`--kinds variants` draws from the general-physics issue's classes as well, each with equal
odds: what a flap does (sets the velocity, adds to it, or moves the bird along a drawn path of
4-8 frames rising 30-70 px in all, a smooth bump), what the top of the screen does (clamps, lets the bird
through, kills), and the frame rate (30 fps, or 60 fps: the same world in half steps, so
gravity a quarter, velocities, moves and pipe speed half, a path twice as long). Those files
are named `variant-SEED-K.toml`.

Usage: python3 bench/random_physics.py [--seed S] [--count K] [--kinds physics|variants]
       [--out results/robust]
"""

import argparse
import math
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


FLAP_ADDS = (-9.0, -5.0)
PATH_FRAMES = (4, 8)
PATH_RISE = (30.0, 70.0)


def path_moves(frames: int, rise: float) -> list:
    """A flap's path: per-frame moves (px, negative up) over `frames` frames, shaped as one
    smooth rise of `rise` px in all."""
    weights = [math.sin(math.pi * (j + 0.5) / frames) for j in range(frames)]
    return [round(-rise * w / sum(weights), 2) for w in weights]


def draw_variant(rng: random.Random) -> dict:
    """One file of the general-physics classes: `draw`'s fields, then the flap's kind, the
    ceiling and the frame rate, each drawn with equal odds."""
    fields = draw(rng)
    kind = rng.choice(["set", "add", "path"])
    path = None
    if kind == "add":
        fields["flap_mode"] = "add"
        fields["flap_velocity"] = round(rng.uniform(*FLAP_ADDS), 2)
    elif kind == "path":
        fields["flap_mode"] = "path"
        path = (rng.randint(*PATH_FRAMES), rng.uniform(*PATH_RISE))
        del fields["flap_velocity"]
    fields["ceiling"] = rng.choice(["clamp", "none", "kills"])
    sixty_fps = rng.random() < 0.5
    if path is not None:
        frames, rise = path
        fields["flap_path"] = path_moves(2 * frames if sixty_fps else frames, rise)
    if sixty_fps:
        # 60 fps: each frame is half as long, so a velocity (px a frame) halves and an
        # acceleration (px a frame, a frame) quarters; the noises scale with what they jitter.
        for name, factor in [("gravity", 0.25), ("gravity_noise_std", 0.25),
                             ("flap_velocity", 0.5), ("max_fall_velocity", 0.5),
                             ("pipe_speed", 0.5), ("flap_noise_std", 0.5)]:
            if name in fields:
                fields[name] = round(fields[name] * factor, 4)
    return fields


def toml_value(value) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(str(v) for v in value) + "]"
    return str(value)


def toml_text(seed: int, index: int, fields: dict, kinds: str) -> str:
    flags = f"--seed {seed}" + (" --kinds variants" if kinds == "variants" else "")
    lines = [f"# Drawn by bench/random_physics.py {flags} (file {index}): not hand-picked."]
    lines += [f"{name} = {toml_value(value)}" for name, value in fields.items()]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--count", type=int, default=2)
    parser.add_argument("--kinds", choices=["physics", "variants"], default="physics")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results/robust"))
    args = parser.parse_args()
    if args.count < 1:
        parser.error("--count must be at least 1")
    rng = random.Random(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    drawn, prefix = (draw, "random") if args.kinds == "physics" else (draw_variant, "variant")
    for index in range(args.count):
        path = args.out / f"{prefix}-{args.seed}-{index}.toml"
        text = toml_text(args.seed, index, drawn(rng), args.kinds)
        tmp = path.with_suffix(".toml.tmp")
        tmp.write_text(text)
        tmp.replace(path)
        print(f"{path}: {' '.join(text.splitlines()[1:])}")


if __name__ == "__main__":
    main()

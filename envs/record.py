"""Save one Flappy Ball episode as a GIF or MP4.

    python -m envs.record --out fb.gif --seed 0 --param gravity=0.6 --param flap=-8 --steps 300

Actions come from a simple hand-made controller (flap when below the gap's centre,
go forward when slower than 8 px/step), or random ones with ``--policy random``.
"""

from __future__ import annotations

import argparse

import gymnasium
import imageio.v2 as imageio
import numpy as np

import envs  # noqa: F401
from envs.parameters import parse_assignments, positive_int


def heuristic(obs: np.ndarray) -> np.ndarray:
    """Flap when below the next gap's centre; forward when slow."""
    y, vy, vx, _, top, bottom = obs
    centre = top + (1 - top - bottom) / 2
    return np.array([y > centre + 0.02 and vy > 0.45, vx * 9 + 3 < 8], dtype=np.int8)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="flappy_ball.gif", help="output file (.gif or .mp4)")
    ap.add_argument("--seed", type=int, default=0, help="episode seed")
    ap.add_argument("--param", action="append", default=[], help="physical parameter NAME=VALUE (repeatable)")
    ap.add_argument("--steps", type=positive_int, default=500, help="steps to record (an episode is 500)")
    ap.add_argument("--policy", choices=["heuristic", "random"], default="heuristic")
    ap.add_argument("--fps", type=positive_int, default=30)
    args = ap.parse_args(argv)
    env = gymnasium.make("cskill/FlappyBall-v0", render_mode="rgb_array")
    try:
        obs, _ = env.reset(seed=args.seed, options={"params": parse_assignments(args.param)})
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    rng = np.random.default_rng(args.seed)
    frames = [env.render()]
    for _ in range(args.steps):
        act = heuristic(obs) if args.policy == "heuristic" else rng.integers(0, 2, 2)
        obs, _, _, truncated, info = env.step(act)
        frames.append(env.render())
        if truncated:
            break
    imageio.mimsave(args.out, frames, fps=args.fps) if args.out.endswith(".mp4") else \
        imageio.mimsave(args.out, frames, duration=1000 / args.fps, loop=0)
    print(f"saved {len(frames)} frames to {args.out}: pipes {info['pipes']}, hits {info['hits']}")


if __name__ == "__main__":
    main()

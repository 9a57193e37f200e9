"""Save one episode of any cskill env as a GIF or MP4.

    python -m envs.record --out fb.gif --seed 0 --param gravity=0.6 --param flap=-8 --steps 300
    python -m envs.record --env cskill/Driving-v0 --option track=B --policy reference --out b.gif
    python -m envs.record --policy run:results/drive/cs_seed0 --option track=B --param alpha=1.3 --out cs_b.gif

Policies: ``heuristic`` (Flappy Ball: flap when below the gap's centre, forward when
slower than 8 px/step), ``reference`` (driving: the fixed rangefinder controller),
``random``, or ``run:DIR``, a trained network, through the ``envs.policies`` entry
point that cskill installs (this package itself knows no networks).
"""

from __future__ import annotations

import argparse
import os
from importlib.metadata import entry_points
from pathlib import Path

import gymnasium
import imageio.v2 as imageio
import numpy as np

import envs  # noqa: F401
from envs.parameters import parse_assignments, positive_int


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"must be an integer in [0, 2**63), got {value}")
    return value


def heuristic(obs: np.ndarray) -> np.ndarray:
    """Flap when below the next gap's centre; forward when slow."""
    y, vy, vx, _, top, bottom = obs
    centre = top + (1 - top - bottom) / 2
    return np.array([y > centre + 0.02 and vy > 0.45, vx * 9 + 3 < 8], dtype=np.int8)


def _policy(name: str, env_id: str, seed: int):
    """(env_id, env kwargs, policy(obs, first)) for a policy name."""
    if name == "heuristic":
        return env_id, {}, lambda obs, first: heuristic(obs)
    if name == "reference":
        from envs.driving.reference import reference_action

        return "cskill/Driving-v0", {}, lambda obs, first: reference_action(obs)
    if name == "random":
        rng = np.random.default_rng(seed)
        space = gymnasium.make(env_id).action_space
        space.seed(int(rng.integers(2**31)))
        return env_id, {}, lambda obs, first: space.sample()
    kind, _, target = name.partition(":")
    loaders = {ep.name: ep for ep in entry_points(group="envs.policies")}
    if kind not in loaders or not target:
        raise SystemExit(
            f"error: unknown policy {name!r}; use heuristic, reference, random or "
            f"{'/'.join(f'{k}:PATH' for k in loaders) or 'run:DIR (needs cskill installed)'}"
        )
    try:
        return loaders[kind].load()(target)
    except (FileNotFoundError, ValueError) as err:
        raise SystemExit(f"error: {err}") from None


def _check_out(out: Path) -> None:
    """Refuse an --out that cannot be written as a .gif or .mp4, naming the fix."""
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise SystemExit(
            f"error: --out {out}: the recording is written as .gif or .mp4, not {out.suffix or 'no'} "
            "suffix; name the file NAME.gif or NAME.mp4"
        )
    if out.is_dir():
        raise SystemExit(f"error: --out {out} is a directory; name a file in it, e.g. {out / 'episode.gif'}")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        probe = out.with_name(f".{out.name}.{os.getpid()}.probe")
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise SystemExit(
            f"error: --out {out} cannot be written ({err.strerror or err}); choose a writable directory"
        ) from None


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="flappy_ball.gif", help="output file (.gif or .mp4)")
    ap.add_argument("--env", default="cskill/FlappyBall-v0", help="env id (a run: policy brings its own)")
    ap.add_argument("--seed", type=_seed, default=0, help="episode seed, an integer >= 0 (default: 0)")
    ap.add_argument("--param", action="append", default=[], help="physical parameter NAME=VALUE (repeatable)")
    ap.add_argument("--option", action="append", default=[], help="another reset option KEY=VALUE, e.g. track=B")
    ap.add_argument("--steps", type=positive_int, default=1000, help="most steps to record")
    ap.add_argument("--policy", default="heuristic", help="heuristic, reference, random or run:DIR")
    ap.add_argument("--fps", type=positive_int, default=30)
    args = ap.parse_args(argv)
    _check_out(Path(args.out))  # before the rollout: a bad --out costs nothing
    env_id, kwargs, policy = _policy(args.policy, args.env, args.seed)
    options = {}
    for item in args.option:
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"error: expected KEY=VALUE, got {item!r}")
        options[key] = value
    if "render_mode" in kwargs:
        raise SystemExit(
            f"error: the policy's env kwargs name render_mode={kwargs['render_mode']!r}; envs.record sets it"
        )
    try:
        env = gymnasium.make(env_id, render_mode="rgb_array", **kwargs)
    except gymnasium.error.Error as err:
        known = ", ".join(k for k in gymnasium.registry if k.startswith("cskill/"))
        raise SystemExit(f"error: --env {env_id}: {err} (cskill's envs: {known})") from None
    except (TypeError, ValueError) as err:
        raise SystemExit(f"error: {env_id} refuses the env kwargs {kwargs!r} ({str(err).splitlines()[0]})") from None
    try:
        obs, _ = env.reset(seed=args.seed, options={**options, "params": parse_assignments(args.param)})
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    frames, first, info = [env.render()], True, {}
    for _ in range(args.steps):
        obs, _, terminated, truncated, info = env.step(policy(obs, first))
        first = False
        frames.append(env.render())
        if terminated or truncated:
            break
    if Path(args.out).suffix.lower() == ".mp4":
        imageio.mimsave(args.out, frames, fps=args.fps)
    else:
        imageio.mimsave(args.out, frames, duration=1000 / args.fps, loop=0)
    shown = {k: v for k, v in info.items() if isinstance(v, (int, float, bool, np.integer, np.floating))}
    print(
        f"saved {len(frames)} frames to {args.out}: "
        + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in shown.items())
    )


if __name__ == "__main__":
    main()

"""A fixed rangefinder controller (no learning, no memory): the floor the driving domain is measured against.

Three lines: steer towards the side with more room (the +-35 deg rays, half weight on
the +-70 deg ones), three-quarter throttle while the road ahead is clear for 20 m,
coast otherwise. It reaches the target at nominal physics on track A, but not on the
whole generalization grid (too slow at low beta) nor on most of track B; the README
shows its success maps (``python -m envs.driving.reference``).
"""

from __future__ import annotations

import numpy as np


def reference_action(obs: np.ndarray) -> np.ndarray:
    """Rays (..., 5) -> tanh-style actions (..., 2), float32."""
    steer = np.clip(0.04 * (obs[..., 1] - obs[..., 3]) + 0.02 * (obs[..., 0] - obs[..., 4]), -1.0, 1.0)
    throttle = np.where(obs[..., 2] >= 20.0, 0.5, -1.0)
    return np.stack([steer, throttle], -1).astype(np.float32)


def success_map(track: str, steps: int = 35, low: float = 0.65, high: float = 1.35, **env_kwargs) -> dict:
    """The controller on an alpha x beta grid (one episode per point, batched): reached, f0, f1 as (steps, steps)."""
    import gymnasium
    from gymnasium.vector import AutoresetMode

    import envs  # noqa: F401

    axis = np.linspace(low, high, steps)
    alpha, beta = np.meshgrid(axis, axis, indexing="ij")
    vec = gymnasium.make_vec(
        "cskill/Driving-v0",
        num_envs=alpha.size,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.DISABLED,
        **env_kwargs,
    )
    obs, _ = vec.reset(options={"track": track, "params": {"alpha": alpha.ravel(), "beta": beta.ravel()}})
    done = np.zeros(alpha.size, dtype=bool)
    while not done.all():
        obs, _, terminated, truncated, info = vec.step(reference_action(obs))
        done |= terminated | truncated
    vec.close()
    shape = alpha.shape
    return {
        "alpha": axis,
        "beta": axis,
        "reached": info["reached"].reshape(shape),
        "f0": info["f0"].reshape(shape),
        "f1": info["f1"].reshape(shape),
    }


def heuristic_reference(
    names, params: np.ndarray, seeds: np.ndarray, options=None, chunk: int = 2048
) -> dict[str, np.ndarray]:
    """The study's floor hook (``references: {heuristic: ...}`` in conf/domain/drive.yaml): the fixed controller
    on episodes given as a parameter matrix (names order), seeds and per-episode reset options (``track``)."""
    import gymnasium
    from gymnasium.vector import AutoresetMode

    import envs  # noqa: F401

    keys = ("f0", "f1", "centre", "penalty", "steer_change", "reached")
    out: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    options = {k: np.asarray(v) for k, v in (options or {}).items()}
    for s in range(0, len(seeds), chunk):
        n = min(chunk, len(seeds) - s)
        vec = gymnasium.make_vec(
            "cskill/Driving-v0",
            num_envs=n,
            vectorization_mode="vector_entry_point",
            autoreset_mode=AutoresetMode.DISABLED,
        )
        try:
            opts = {k: v[s : s + n] for k, v in options.items()}
            obs, _ = vec.reset(
                seed=[int(x) for x in seeds[s : s + n]],
                options={
                    **opts,
                    "params": {
                        name: np.asarray(params[s : s + n, j], dtype=np.float64) for j, name in enumerate(names)
                    },
                },
            )
            done = np.zeros(n, dtype=bool)
            last = {k: np.zeros(n) for k in keys}
            while not done.all():
                obs, _, terminated, truncated, info = vec.step(reference_action(obs))
                ended = (terminated | truncated) & ~done
                for k in keys:
                    last[k] = np.where(ended, np.asarray(info[k], dtype=np.float64), last[k])
                done |= ended
        finally:
            vec.close()
        for k in keys:
            out[k].append(last[k])
    return {k: np.concatenate(v) for k, v in out.items()}


def main(argv=None) -> None:
    import argparse

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    parser = argparse.ArgumentParser(
        description="Success maps of the fixed reference controller on tracks A, "
        "A_rev and B over the 35 x 35 generalization grid."
    )
    parser.add_argument("--out", default="driving_reference.png", help="PNG to write")
    parser.add_argument("--steps", type=int, default=35, help="grid points per axis")
    args = parser.parse_args(argv)
    tracks = ("A", "A_rev", "B")
    fig, axes = plt.subplots(1, 3, figsize=(12, 4), constrained_layout=True)
    for ax, track in zip(axes, tracks):
        m = success_map(track, args.steps)
        a, b = m["alpha"], m["beta"]
        ax.imshow(
            m["reached"].T,
            origin="lower",
            extent=(a[0], a[-1], b[0], b[-1]),
            cmap="RdYlGn",
            vmin=0,
            vmax=1,
            aspect="auto",
        )
        ax.add_patch(plt.Rectangle((0.85, 0.85), 0.3, 0.3, fill=False, ls="--", color="k"))
        ax.set_title(f"track {track}: reached on {m['reached'].mean():.0%} of the grid")
        ax.set_xlabel("alpha (steering curve)")
        ax.set_ylabel("beta (torque curve)")
        print(
            f"{track}: reached {m['reached'].mean():.1%}, median f0 {np.median(m['f0']):.0f}, "
            f"median f1 {np.median(m['f1']):.0f}"
        )
    fig.suptitle("Fixed reference controller (green: target reached; dashed: training range)")
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

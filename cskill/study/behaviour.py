"""Behaviour analysis (the paper's Section 5, Figure 6, Table 3), through the Gymnasium API only.

Each network plays one episode of the behaviour task and one of the nominal task
(same seed, fresh memory); every step records the Context module's h_t and the
Skill module's output. Per module, one PCA is fitted on both runs' outputs
together (so the components are shared), each run is projected on its first two
components, and the per-step difference (behaviour - nominal) gives the mean
squared difference (MSD) and the standard deviation of the squared differences
(the spread of the MSD's terms; the paper's "+-"). Episodes of different lengths
are compared over their common steps.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import torch

from cskill.checkpoint import write_atomic
from cskill.domain import ActionMap, Domain
from cskill.network_file import Network


def play(net: Network, domain: Domain, params: dict, seed: int, frames: bool = False) -> dict:
    """One episode with fresh memory; returns module outputs, actions, positions (if the env reports them)."""
    beh = domain.cfg.behaviour
    module = net.module()
    env = domain.make_env(render_mode="rgb_array" if frames else None)
    obs, info = env.reset(seed=seed, options={"params": params})
    rec = {"context": [], "skill": [], "action": [], "path": [], "frames": [], "info0": info}
    module.reset_memory()
    done = False
    with torch.no_grad():
        while not done:
            out = module(torch.as_tensor(obs, dtype=torch.float32).reshape(1, -1))
            for key in ("context", "skill"):
                if key in out:
                    rec[key].append(out[key][0].numpy().copy())
            action = domain.map_actions(out["action"])[0]
            rec["action"].append(action)
            if frames:
                rec["frames"].append(env.render())
            obs, _, term, trunc, info = env.step(action)
            if beh.position_key and beh.position_key in info:
                rec["path"].append(info[beh.position_key])
            done = term or trunc
    rec["final_info"] = info
    env.close()
    return {k: (np.array(v) if isinstance(v, list) and k != "frames" else v) for k, v in rec.items()}


def pca_project(a: np.ndarray, b: np.ndarray, k: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Project a and b (steps x dims) on the first k principal components of both together."""
    both = np.vstack([a, b])
    mean = both.mean(0)
    _, _, vt = np.linalg.svd(both - mean, full_matrices=False)
    comps = vt[:k]
    return (a - mean) @ comps.T, (b - mean) @ comps.T


def msd(general: np.ndarray, nominal: np.ndarray, k: int = 2) -> list[tuple[float, float, float]]:
    """(MSD, std of the squared differences, std of the signed differences) per principal component."""
    n = min(len(general), len(nominal))
    pg, pn = pca_project(general[:n], nominal[:n], k)
    diff = pg - pn
    sq = diff**2
    return [(float(sq[:, c].mean()), float(sq[:, c].std()), float(diff[:, c].std())) for c in range(sq.shape[1])]


def action_label(action, domain: Domain) -> str:
    """A readable name of one env action (for threshold actions: which outputs fired)."""
    labels = domain.cfg.action_labels or [f"out{i}" for i in range(domain.n_act)]
    if domain.action is ActionMap.threshold:
        fired = [labels[i] for i, a in enumerate(np.atleast_1d(action)) if a]
        return "+".join(fired) if fired else "none"
    if domain.action is ActionMap.argmax:
        return labels[int(action)]
    return "continuous"


def analyse(chosen: dict[str, Network], domain: Domain, seed: int, out: Path, animate: bool) -> dict:
    """Table 3, action counts, a trajectory figure and animations for one network per architecture."""
    task = dict(domain.cfg.behaviour.task)
    rows, actions, runs = [], {}, {}
    for arch, net in chosen.items():
        general = play(net, domain, task, seed, frames=animate)
        nominal = play(net, domain, {}, seed)
        runs[arch] = general
        for module in ("context", "skill"):
            if len(general[module]):
                for c, (m, s, sd) in enumerate(msd(general[module], nominal[module]), 1):
                    rows.append((arch, f"{module.capitalize()}-PC{c}", m, s, sd))
        labels = [action_label(a, domain) for a in general["action"]]
        actions[arch] = {lab: labels.count(lab) for lab in sorted(set(labels))}
        if animate and general["frames"]:
            import imageio.v2 as imageio

            buf = io.BytesIO()
            imageio.mimsave(buf, general["frames"][::2], format="GIF", duration=66, loop=0)
            write_atomic(out / f"behaviour_{arch}.gif", buf.getvalue(), what="behaviour animation")
    return {
        "rows": rows,
        "actions": actions,
        "runs": runs,
        "chosen": {a: n.label for a, n in chosen.items()},
        "final_info": {a: {k: v for k, v in r["final_info"].items() if np.isscalar(v)} for a, r in runs.items()},
    }


def tables_md(result: dict) -> tuple[str, str]:
    """The Table 3 layout and the action counts as Markdown."""
    t = [
        "| network | PC | MSD | STD of squared diff. | STD of signed diff. (the paper's +-) |",
        "|---|---|---|---|---|",
    ]
    t += [
        f"| {arch.upper()} ({result['chosen'][arch]}) | {pc} | {m:.3f} | +-{s:.3f} | +-{sd:.3f} |"
        for arch, pc, m, s, sd in result["rows"]
    ]
    labels = sorted({lab for c in result["actions"].values() for lab in c})
    a = ["| network | " + " | ".join(labels) + " | outcome |", "|---|" + "---|" * (len(labels) + 1)]
    for arch, counts in result["actions"].items():
        outcome = ", ".join(f"{k} {v}" for k, v in result["final_info"][arch].items())
        a.append(f"| {arch.upper()} | " + " | ".join(str(counts.get(lab, 0)) for lab in labels) + f" | {outcome} |")
    return "\n".join(t), "\n".join(a)


def _obstacles(run: dict, key: str | None) -> np.ndarray:
    """The rectangles a run met: the last step's info when it has them (where they depend on the play), else the
    reset info's; rows with NaN (not spawned) dropped."""
    if not key:
        return np.zeros((0, 4))
    found = run["final_info"].get(key, run["info0"].get(key))
    obs = np.asarray(found if found is not None else np.zeros((0, 4)), dtype=np.float64).reshape(-1, 4)
    return obs[~np.isnan(obs).any(axis=1)]


def trajectory_figure(result: dict, domain: Domain):
    """Each architecture's path on the behaviour task, over the obstacles the env reports (or None). When the
    obstacles depend on the play, each architecture gets its own panel over the obstacles it met."""
    from matplotlib.patches import Rectangle

    from cskill.figure import subplots

    beh = domain.cfg.behaviour
    if not beh.position_key:
        return None
    runs = result["runs"]
    obstacles = {arch: _obstacles(run, beh.obstacles_key) for arch, run in runs.items()}
    first = next(iter(obstacles.values()))
    shared = all(o.shape == first.shape and np.array_equal(o, first) for o in obstacles.values())
    panels = [list(runs)] if shared else [[arch] for arch in runs]
    fig, axes = subplots(
        len(panels), 1, figsize=(11, 3.2 if shared else 1.0 + 2.0 * len(panels)), dpi=90, sharex=True, squeeze=False
    )
    xmax = 0.0
    for ax, archs in zip(axes[:, 0], panels):
        obs = obstacles[archs[0]]
        for x0, y0, x1, y1 in obs:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="tab:green", alpha=0.5))
        for arch in archs:
            pos = np.asarray(runs[arch]["path"])
            if len(pos):
                ax.plot(pos[:, 0], pos[:, 1], label=arch.upper(), linewidth=1.2)
                xmax = max(xmax, pos[:, 0].max())
        if beh.y_down:
            top = float(obs[:, 3].max()) if len(obs) else ax.get_ylim()[1]
            ax.set_ylim(top, 0)
        ax.set_ylabel(f"{beh.position_key}[1]" + (" (downwards)" if beh.y_down else ""))
        ax.legend(fontsize=8, loc="upper right")
    axes[0, 0].set_xlim(0, xmax + 50)
    axes[-1, 0].set_xlabel(f"{beh.position_key}[0]")
    axes[0, 0].set_title(f"{domain.name}: behaviour task {dict(beh.task)}", fontsize=9)
    fig.tight_layout()
    return fig

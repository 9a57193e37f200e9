"""Copy each finished run's small outputs from a campaign directory into results/ (for committing).

    python tools/collect_results.py /work/campaign/fb results/fb

Per finished run (final/summary.json present): config.yaml, final/summary.json,
final/network.pt (a baseline run's final/agent.pt) and final/curve.csv go to
results/DOMAIN/ARCH_seedN/. No checkpoints, no per-episode training tables. Runs still
going are listed. Baseline campaigns: python tools/collect_results.py /work/campaign/baseline_fb results/fb
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path


def collect(campaign: Path, out: Path) -> None:
    done, going = [], []
    for run in sorted(p for p in campaign.iterdir() if p.is_dir()):
        summary = run / "final" / "summary.json"
        if not summary.exists():
            going.append(run.name)
            continue
        s = json.loads(summary.read_text())
        dest = out / f"{s['arch']}_seed{s['seed']}"
        dest.mkdir(parents=True, exist_ok=True)
        shutil.copy2(run / "config.yaml", dest / "config.yaml")
        weights = "agent.pt" if (run / "final" / "agent.pt").exists() else "network.pt"
        for name in ("summary.json", weights, "curve.csv"):
            shutil.copy2(run / "final" / name, dest / name)
        budget = f"{s['generations']} generations" if "generations" in s else f"{s['timesteps']} env steps"
        rule = f"met at {s['rule_met_at']}" if s["rule_met"] else f"not met in {budget}"
        done.append(f"{dest.name}: rule {rule}, {s['wall_time_s'] / 60:.0f} min")
    print("\n".join(["finished:", *done, "still going:", *going]))


if __name__ == "__main__":
    collect(Path(sys.argv[1]), Path(sys.argv[2]))

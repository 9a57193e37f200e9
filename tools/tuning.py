"""Each architecture's setting from its tuning runs, chosen on validation episodes only.

    python tools/tuning.py ll       # results/ll_tune_*/: a table, and each architecture's choice

A tuning folder ``results/DOMAIN_tune_SETTING/`` holds one run per architecture (``rppo-cs_seed7``, ...)
trained with that setting on a seed outside the study's seeds. Per architecture, the setting whose run's
validation means (fresh episodes of the training distribution, recorded in its ``summary.json``; never the
test grid) the domain's own final-selection rule picks among those of the other settings, exactly as it picks
the final network among a population: for LL and FB the best performance among the runs that meet the safety
rule on validation, else the safest. Every architecture gets the same grid, seed and budget.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"
sys.path.insert(0, str(ROOT))  # the checkout's cskill, run as a script
from cskill.summary import RunSummary  # noqa: E402


def runs(domain: str, results: Path = RESULTS) -> dict[str, dict[str, RunSummary]]:
    """{architecture group: {setting: its run's summary}} of the domain's tuning folders."""
    out: dict[str, dict[str, RunSummary]] = {}
    for folder in sorted(results.glob(f"{domain}_tune_*")):
        setting = folder.name.split("_tune_", 1)[1]
        for path in sorted(folder.glob("*_seed*/summary.json")):
            s = RunSummary.read(path)
            out.setdefault(s.arch, {})[setting] = s
    return out


def choose(domain_name: str, found: dict[str, dict[str, RunSummary]]) -> dict[str, str]:
    """Per architecture, the setting the domain's selection rule picks on the validation means."""
    import numpy as np

    from cskill.config import load_domain
    from cskill.domain import Domain

    domain = Domain(load_domain(domain_name))
    chosen = {}
    for arch, by_setting in found.items():
        settings = sorted(by_setting)
        scores = np.array([[by_setting[k].validation_mean(o) for o in domain.obj_names] for k in settings])
        chosen[arch] = settings[domain.select_final(scores)]
    return chosen


def table(domain_name: str, found: dict[str, dict[str, RunSummary]], chosen: dict[str, str]) -> list[str]:
    names = None
    out = []
    for arch in sorted(found):
        for setting, s in sorted(found[arch].items()):
            names = names or list(s.validation["scores"])[:2]
            rule = f"met at {s.rule_met_at:,}" if s.rule_met else f"not met in {s.trained:,}"
            out.append(
                f"| {arch} | {setting} | {rule} | "
                + " | ".join(f"{s.validation_mean(n):.2f}" for n in names)
                + f" | {'**chosen**' if chosen[arch] == setting else ''} |"
            )
    head = ["| group | setting | rule (env steps) | " + " | ".join(f"validation {n}" for n in names or []) + " | |"]
    return head + ["|" + "---|" * (4 + len(names or []))] + out


def main(argv: list[str] | None = None) -> dict[str, str]:
    args = argv if argv is not None else sys.argv[1:]
    if len(args) != 1 or args[0] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0 if args and args[0] in ("-h", "--help") else 2)
    found = runs(args[0])
    if not found:
        sys.exit(f"error: no tuning runs in {RESULTS}/{args[0]}_tune_*/")
    chosen = choose(args[0], found)
    print("\n".join(table(args[0], found, chosen)))
    return chosen


if __name__ == "__main__":
    main()

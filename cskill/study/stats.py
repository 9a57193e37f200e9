"""The study's statistics: the training seed is the unit of replication; per-episode tests are descriptive.

- Per group (architecture; runs that missed their rule form their own group):
  each network's mean and median over the test grid, then across seeds the mean,
  the standard deviation and a bootstrap interval of the mean.
- Per pair of architectures: an exact permutation test on the difference of the
  per-seed means, Mann-Whitney U, and a bootstrap interval of the difference
  (all scipy's own), with two effect sizes: Hedges' g and the probability that a
  seed of the first beats a seed of the second.
- The paper's claim (CS better than C and than S), read off those tests per
  objective as the analysis plan fixed it: holds, not reproduced, reversed, or
  not testable (fewer than two seeds a side), in each analysis the study has.
- Per-episode Wilcoxon signed-rank tests between networks of the same training
  seed (descriptive: the episodes of one network are not independent samples of
  its architecture).
- The paper's view: one network per architecture, chosen before testing by its
  validation score (fresh training-range episodes), never by its test score.
"""

from __future__ import annotations

from math import comb
from pathlib import Path

import numpy as np
from scipy import stats

from cskill.domain import Domain, TaskSet
from cskill.evaluation import Evaluator, Genomes, Table, mean_scores
from cskill.evaluation.engine import concat_tables, sort_table
from cskill.evaluation.evaluators import MAX_SLOTS
from cskill.network_file import Network
from cskill.study import episode_cache
from cskill.study.families import adjust_family, advantage_bound
from cskill.study.power import detectable_difference, permutation_p
from cskill.study.runs import UNFINISHED, family, group, is_agent

PAIRS = (
    ("cs", "s"),
    ("cs", "c"),
    ("c", "s"),
    ("cs", "s_large"),
    ("s_large", "s"),
    # the gradient-RL baselines against CS and against S (no memory at all; FB's best evolved architecture)
    ("cs", "recurrent_ppo"),
    ("cs", "ppo_stack"),
    ("s", "recurrent_ppo"),
    ("s", "ppo_stack"),
    ("recurrent_ppo", "ppo_stack"),
    # evolution's architectures trained by PPO (algo=ppo_arch): the claim among them, each against its evolved
    # twin, and PPO-CS against the LSTM baseline of the same optimizer
    ("ppo-cs", "ppo-c"),
    ("ppo-cs", "ppo-s"),
    ("ppo-c", "ppo-s"),
    ("cs", "ppo-cs"),
    ("c", "ppo-c"),
    ("s", "ppo-s"),
    ("ppo-cs", "recurrent_ppo"),
    # the same, every architecture by one RecurrentPPO with one critic (algo=rppo_arch)
    ("rppo-cs", "rppo-c"),
    ("rppo-cs", "rppo-s"),
    ("rppo-c", "rppo-s"),
    ("cs", "rppo-cs"),
    ("c", "rppo-c"),
    ("s", "rppo-s"),
    ("rppo-cs", "recurrent_ppo"),
)
_EXACT_LIMIT = 200_000  # permutations enumerated exactly up to this many


def evaluate_networks(
    nets: list[Network],
    domain: Domain,
    tasks: TaskSet,
    evaluator: Evaluator,
    progress=None,
    cache_dir: str | Path | None = None,
    batch_episodes: int = 2 * MAX_SLOTS,
) -> Table:
    """Play every network on every test episode, batched per architecture; the table's ``network`` column.

    With ``cache_dir`` each network's part is read from there when it was played before with the same
    code, domain and episodes, and stored there as soon as it is played (:mod:`cskill.study.episode_cache`);
    networks are then played in batches of about ``batch_episodes`` episodes (enough to fill the vector
    envs; a network is never split), so an interrupted study loses at most the batch in progress.
    """
    cached: dict[int, Table] = {}
    paths: dict[int, Path] = {}
    keys: dict[int, str] = {}
    need = tuple(f"f{j}" for j in range(len(domain.obj_names))) + tuple(domain.metric_names) + ("task", "episode")
    if cache_dir is not None:
        fingerprint = episode_cache.code_fingerprint(domain)
        for i, n in enumerate(nets):
            keys[i] = episode_cache.key(n, domain, tasks, fingerprint)
            paths[i] = episode_cache.path_of(Path(cache_dir), domain, n, keys[i])
            part = episode_cache.load(paths[i], tasks.n_episodes, keys[i], need)
            if part is not None:
                cached[i] = part
                if progress:
                    progress(tasks.n_tasks)
    parts = [{**part, "network": np.full(tasks.n_episodes, i)} for i, part in cached.items()]

    def played(idx: np.ndarray, part: Table) -> None:
        part["network"] = idx[part.pop("individual")]
        parts.append(part)
        for i in idx[np.isin(idx, list(paths))]:  # stored at once: a later interruption keeps it
            rows = part["network"] == i
            episode_cache.save(paths[int(i)], {k: v[rows] for k, v in part.items() if k != "network"}, keys[int(i)])

    per_batch = max(1, -(-batch_episodes // tasks.n_episodes)) if cache_dir is not None else len(nets)
    evolved = [i for i, n in enumerate(nets) if not is_agent(n) and i not in cached]
    for arch in sorted({nets[i].arch for i in evolved}):
        same = np.array([i for i in evolved if nets[i].arch == arch])
        for start in range(0, len(same), per_batch):
            idx = same[start : start + per_batch]
            genomes = np.stack([nets[i].genome for i in idx]).astype(np.float32)
            played(idx, evaluator.evaluate(Genomes(arch, genomes), tasks, progress))
    for i, n in enumerate(nets):  # baseline agents: one player each, on the same episodes
        if is_agent(n) and i not in cached:
            played(np.array([i]), evaluator.evaluate(n.players(), tasks, progress))
    return sort_table(concat_tables(parts), "network")


def columns(domain: Domain) -> list[tuple[str, str]]:
    """(table column, name) of every objective and metric."""
    return [(f"f{j}", name) for j, name in enumerate(domain.obj_names)] + [(m, m) for m in domain.metric_names]


# --------------------------------------------------------------- per episode
def paired(table: Table, a: int, b: int, column: str) -> np.ndarray:
    """Per-episode differences a - b of one column; episodes aligned by (task, episode)."""
    ta, tb = (table[column][table["network"] == n] for n in (a, b))
    if len(ta) != len(tb):
        raise ValueError(f"networks {a} and {b} did not play the same episodes")
    return ta - tb


def wilcoxon(diff: np.ndarray) -> dict[str, float]:
    """Wilcoxon signed-rank test of paired differences, with the matched-pairs rank-biserial effect size.

    Zero differences are dropped (Wilcox's method). ``effect`` = (W+ - W-) / (W+ + W-)
    in [-1, 1]: +1 when every non-zero difference is positive.
    """
    d = np.asarray(diff, dtype=np.float64)
    nz = d[d != 0]
    out = {
        "n": int(len(d)),
        "n_nonzero": int(len(nz)),
        "median_diff": float(np.median(d)) if len(d) else float("nan"),
        "mean_diff": float(np.mean(d)) if len(d) else float("nan"),
    }
    if len(nz) == 0:
        return {**out, "W_plus": 0.0, "W_minus": 0.0, "effect": 0.0, "p": 1.0}
    ranks = stats.rankdata(np.abs(nz))
    w_plus, w_minus = float(ranks[nz > 0].sum()), float(ranks[nz < 0].sum())
    p = float(stats.wilcoxon(nz, zero_method="wilcox").pvalue)
    return {**out, "W_plus": w_plus, "W_minus": w_minus, "effect": (w_plus - w_minus) / (w_plus + w_minus), "p": p}


def better(diff_stat: dict[str, float], sense: str) -> bool:
    """Does the first network of the pair win (lower for 'min', higher for 'max'), significantly (p < 0.05)?"""
    sign = -1 if sense == "min" else 1
    return diff_stat["p"] < 0.05 and sign * diff_stat["effect"] > 0


def ablations_in(names) -> list[str]:
    """The ablations among group names (``ARCH@NAME``, ``ARCH@NAME-unfinished``), sorted."""
    return sorted({n.split("@", 1)[1].removesuffix(UNFINISHED) for n in names if "@" in n})


def pairs_of(names) -> list[tuple[str, str]]:
    """The pairs a study tests among the groups ``names``: :data:`PAIRS` among the paper protocol's groups and
    among each ablation's (``ARCH@NAME``), then each ablation's group against the paper protocol's group of the
    same architecture (``cs@NAME`` vs ``cs``)."""
    names = set(names)
    out = [(a, b) for a, b in PAIRS if a in names and b in names]
    ablations = ablations_in(names)
    for ab in ablations:
        out += [(f"{a}@{ab}", f"{b}@{ab}") for a, b in PAIRS if {f"{a}@{ab}", f"{b}@{ab}"} <= names]
    for ab in ablations:
        out += [(g, g.split("@")[0]) for g in sorted(names) if g.endswith(f"@{ab}") and g.split("@")[0] in names]
    return out


def groups_of(nets: list[Network], by_arch: bool = False) -> dict[str, list[int]]:
    """Network indices per group (architecture, or ARCH-unfinished; ``by_arch``: architecture alone), in seed
    order."""
    key = family if by_arch else group
    out: dict[str, list[int]] = {}
    for i in sorted(range(len(nets)), key=lambda i: (key(nets[i]), nets[i].seed)):
        out.setdefault(key(nets[i]), []).append(i)
    return out


def compare_episodes(table: Table, nets: list[Network], domain: Domain) -> dict:
    """Descriptive per-episode Wilcoxon tests per pair and objective: per training seed and pooled."""
    groups, result = groups_of(nets), {}
    for a, b in pairs_of(groups):
        by_a, by_b = ({nets[i].seed: i for i in groups[x]} for x in (a, b))
        seeds = sorted(set(by_a) & set(by_b))
        if not seeds:
            continue
        entry = {}
        for j, ob in enumerate(domain.objectives):
            per_seed = {s: wilcoxon(paired(table, by_a[s], by_b[s], f"f{j}")) for s in seeds}
            pooled = wilcoxon(np.concatenate([paired(table, by_a[s], by_b[s], f"f{j}") for s in seeds]))
            wins = sum(better(st, ob.sense.value) for st in per_seed.values())
            entry[ob.name] = {
                "pooled": pooled,
                "per_seed": per_seed,
                "seeds": seeds,
                "first_wins_on": wins,
                "first_wins_most": wins > len(seeds) / 2,
            }
        result[f"{a}-{b}"] = entry
    return result


# ----------------------------------------------------------------- per seed
def network_scores(table: Table, n_nets: int, column: str = "f0", how: str = "mean") -> np.ndarray:
    """Each network's mean (or median) of one column over all its test episodes."""
    if how == "mean":
        return mean_scores(table, n_nets, "network", (column,))[:, 0]
    return np.array([np.median(table[column][table["network"] == i]) for i in range(n_nets)])


def _bootstrap(samples: tuple[np.ndarray, ...], statistic, seed: int, n_boot: int) -> tuple[float, float]:
    if any(len(s) < 2 for s in samples) or all(np.ptp(s) == 0 for s in samples):
        return float("nan"), float("nan")
    res = stats.bootstrap(
        samples,
        statistic,
        n_resamples=n_boot,
        method="percentile",
        vectorized=True,
        paired=False,
        random_state=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _mean(x, axis=-1):
    return np.mean(x, axis=axis)


def _diff_of_means(x, y, axis=-1):
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


def seed_summary(
    table: Table, nets: list[Network], domain: Domain, seed: int, n_boot: int, by_arch: bool = False
) -> dict:
    """Per group and column: each network's mean and median, then across seeds mean, std and a 95 % interval
    (``by_arch``: every run of an architecture in one group, whether or not it met its rule)."""
    out = {}
    for g, idx in groups_of(nets, by_arch).items():
        entry = {}
        for col, name in columns(domain):
            means = network_scores(table, len(nets), col)[idx]
            medians = network_scores(table, len(nets), col, "median")[idx]
            lo, hi = _bootstrap((means,), _mean, seed, n_boot)
            entry[name] = {
                "mean": float(means.mean()),
                "std": float(means.std(ddof=1)) if len(idx) > 1 else 0.0,
                "ci95": [lo, hi],
                "median_of_medians": float(np.median(medians)),
                "per_seed": {nets[i].seed: float(m) for i, m in zip(idx, means)},
                "per_seed_median": {nets[i].seed: float(m) for i, m in zip(idx, medians)},
            }
        out[g] = entry
    return out


def seed_tests(summary: dict, domain: Domain, seed: int, n_boot: int) -> dict:
    """Per pair of architectures and column: tests on the per-seed means (seeds as the unit)."""
    senses = {ob.name: ob.sense.value for ob in domain.objectives}
    result = {}
    for a, b in pairs_of(summary):
        entry = {}
        for _, name in columns(domain):
            x = np.array(list(summary[a][name]["per_seed"].values()))
            y = np.array(list(summary[b][name]["per_seed"].values()))
            entry[name] = _two_samples(x, y, senses.get(name, "min"), seed, n_boot)
        result[f"{a}-{b}"] = entry
    return result


def hedges_g(x: np.ndarray, y: np.ndarray) -> float:
    """Standardized difference of means (first minus second) over the pooled sample standard deviation, with
    Hedges' small-sample correction J = 1 - 3 / (4 (n1 + n2) - 9); NaN below two seeds a side or when neither
    group varies."""
    n1, n2 = len(x), len(y)
    if n1 < 2 or n2 < 2:
        return float("nan")
    pooled = np.sqrt(((n1 - 1) * np.var(x, ddof=1) + (n2 - 1) * np.var(y, ddof=1)) / (n1 + n2 - 2))
    if pooled == 0:
        return float("nan")
    return float((np.mean(x) - np.mean(y)) / pooled * (1 - 3 / (4 * (n1 + n2) - 9)))


def prob_first_better(x: np.ndarray, y: np.ndarray, sense: str) -> float:
    """The probability that a random seed of the first group beats a random seed of the second in the
    column's sense (lower for 'min'), ties counting half: Mann-Whitney's U over n1 n2, the common-language
    effect size (0.5 = no difference)."""
    if len(x) == 0 or len(y) == 0:
        return float("nan")
    d = np.subtract.outer(np.asarray(x, float), np.asarray(y, float))
    wins = (d < 0) if sense == "min" else (d > 0)
    return float((wins.sum() + 0.5 * (d == 0).sum()) / d.size)


def _two_samples(x: np.ndarray, y: np.ndarray, sense: str, seed: int, n_boot: int) -> dict:
    out = {
        "n_first": int(len(x)),
        "n_second": int(len(y)),
        "mean_diff": float(x.mean() - y.mean()),
        "hedges_g": hedges_g(x, y),
        "prob_first_better": prob_first_better(x, y, sense),
    }
    if len(x) < 2 or len(y) < 2:
        return {
            **out,
            "perm_p": float("nan"),
            "mw_U": float("nan"),
            "mw_p": float("nan"),
            "ci95": [float("nan"), float("nan")],
            "first_better": False,
            "note": "fewer than 2 seeds in a group: no seed-level test",
        }
    exact = comb(len(x) + len(y), len(x)) <= _EXACT_LIMIT
    perm = stats.permutation_test(
        (x, y),
        _diff_of_means,
        permutation_type="independent",
        vectorized=True,
        n_resamples=np.inf if exact else 99_999,
        alternative="two-sided",
        random_state=np.random.default_rng(seed),
    )
    mw = stats.mannwhitneyu(x, y, alternative="two-sided")
    lo, hi = _bootstrap((x, y), _diff_of_means, seed, n_boot)
    sign = -1 if sense == "min" else 1
    better = bool(perm.pvalue < 0.05 and sign * out["mean_diff"] > 0)
    return {
        **out,
        "perm_p": float(perm.pvalue),
        "perm_exact": bool(exact),
        "mw_U": float(mw.statistic),
        "mw_p": float(mw.pvalue),
        "ci95": [lo, hi],
        "first_better": better,
    }


# the paper's claim: Context+Skill beats each of its ablations; read for the evolved networks always, and for
# the same architectures trained by PPO (ppo_arch) when a study has them
CLAIM_PAIRS = (
    ("cs", "c"),
    ("cs", "s"),
    ("rppo-cs", "rppo-c"),
    ("rppo-cs", "rppo-s"),
    ("ppo-cs", "ppo-c"),
    ("ppo-cs", "ppo-s"),
)
OPTIONAL_CLAIM = ("ppo-", "rppo-")  # the pairs of these prefixes are read only when one of their groups is there
ANALYSES = {  # name: (what it is, where its groups and seed tests are in a study's stats)
    "primary": ("runs that met their rule (the paper's grouping)", ("groups",), ("seed_tests",)),
    "all_runs": ("all runs of each architecture", ("all_runs", "groups"), ("all_runs", "seed_tests")),
    "feasible": (
        "runs that met their rule, on the feasible part of the grid",
        ("references", "feasible_seed_summary"),
        ("references", "feasible_seed_tests"),
    ),
    "feasible_all_runs": (
        "all runs, on the feasible part of the grid",
        ("references", "feasible_all_runs_seed_summary"),
        ("references", "feasible_all_runs_seed_tests"),
    ),
}


def _at(st: dict, path: tuple[str, ...]):
    for k in path:
        if not isinstance(st, dict) or k not in st:
            return None
        st = st[k]
    return st


def verdict(e: dict | None, sense: str) -> str:
    """One seed-level test's reading of the claim 'the first is better': ``holds`` (better, permutation
    p < 0.05), ``reversed`` (worse, p < 0.05), ``not reproduced`` (p >= 0.05) or ``not testable`` (no test:
    fewer than two seeds on a side)."""
    p = None if e is None else e.get("perm_p")
    if p is None or not np.isfinite(p):  # None: a NaN read back from a stats.json
        return "not testable"
    if e["perm_p"] >= 0.05:
        return "not reproduced"
    sign = -1 if sense == "min" else 1
    return "holds" if sign * e["mean_diff"] > 0 else "reversed"


def verdict_power(first: dict, second: dict) -> dict:
    """What a verdict's seed-level test could see, from the two groups' per-seed means: their pooled standard
    deviation, the smallest difference of means the test detects with 80 % power at p < 0.05 (normal per-seed
    means with that spread, :func:`cskill.study.power.detectable_difference`; ``inf`` when no p below 0.05 is
    possible with so few seeds), and the other two-sided p (``perm_p_abs``: the share of relabellings with
    ``|T| >= |t|``; ``perm_p``, which the verdict uses, is twice the smaller one-sided p). The two p agree for
    equal groups."""
    x, y = np.array(list(first.values()), float), np.array(list(second.values()), float)
    n1, n2 = len(x), len(y)
    if n1 < 2 or n2 < 2:
        return {}
    sd = float(np.sqrt(((n1 - 1) * x.var(ddof=1) + (n2 - 1) * y.var(ddof=1)) / (n1 + n2 - 2)))
    return {
        "pooled_sd": sd,
        "detectable_80": detectable_difference(n1, n2, sd),
        "perm_p_abs": permutation_p(x, y)["absolute"],
    }


def claim(st: dict, domain: Domain) -> dict:
    """The paper's claim per analysis, pair (CS vs C, CS vs S) and objective, read off the study's seed-level
    tests as the analysis plan fixed it. The verdict reads the uncorrected p; each analysis is one family
    (``tests``: its size), with Holm's and Benjamini-Hochberg's adjusted p beside each row's
    (:func:`cskill.study.families.adjust_family`) and CS's largest compatible advantage."""
    senses = {ob.name: ob.sense.value for ob in domain.objectives}
    out = {}
    for name, (what, groups_at, tests_at) in ANALYSES.items():
        groups, tests = _at(st, groups_at), _at(st, tests_at)
        if groups is None:
            continue
        rows = []
        ablations = [(f"cs@{ab}", f"{o}@{ab}") for ab in ablations_in(groups) for o in ("c", "s")]
        for a, b in [*CLAIM_PAIRS, *ablations]:
            if (a.startswith(OPTIONAL_CLAIM) or "@" in a) and not ({a, b} & set(groups)):
                continue
            for obj in domain.obj_names:
                e = (tests or {}).get(f"{a}-{b}", {}).get(obj)
                seeds = [len(groups[g][obj]["per_seed"]) if g in groups else 0 for g in (a, b)]
                row = {
                    "pair": f"{a}-{b}",
                    "objective": obj,
                    "sense": senses[obj],
                    "verdict": verdict(e, senses[obj]),
                    "seeds": seeds,
                }
                if e is not None:
                    row.update(
                        {k: e[k] for k in ("mean_diff", "ci95", "perm_p", "hedges_g", "prob_first_better") if k in e}
                    )
                    row.update(verdict_power(groups[a][obj]["per_seed"], groups[b][obj]["per_seed"]))
                    row.update(advantage_bound(groups[a][obj]["per_seed"], groups[b][obj]["per_seed"], senses[obj]))
                rows.append(row)
        family = adjust_family(rows)  # cskill.study.families
        out[name] = {"what": what, "rows": rows, "tests": family, "family": f"{st.get('domain', domain.name)}/{name}"}
    return out


# ------------------------------------------------------------ paper's view
def validation_choice(nets: list[Network], domain: Domain, by_arch: bool = False) -> dict[str, int]:
    """Per architecture, the network the paper would test, chosen by validation scores only.

    The domain's final-selection rule on each network's validation means (fresh
    training-range episodes, recorded when its run finished); runs without
    validation scores are skipped. Among finished runs (the paper's grouping), or with
    ``by_arch`` among all runs of an architecture, met rule or not (the secondary analysis).
    """
    chosen = {}
    for g, idx in groups_of(nets, by_arch).items():
        if g.endswith(UNFINISHED):
            continue
        have = [i for i in idx if nets[i].summary is not None and nets[i].summary.validation is not None]
        if not have:
            continue
        scores = np.array([[nets[i].summary.validation_mean(name) for name in domain.obj_names] for i in have])
        chosen[g] = have[domain.select_final(scores)]
    return chosen


def paper_view(table: Table, nets: list[Network], domain: Domain, by_arch: bool = False) -> dict:
    """The chosen networks' per-episode differences per pair and objective (descriptive Wilcoxon); ``by_arch``:
    chosen among all runs of each architecture."""
    chosen = validation_choice(nets, domain, by_arch)
    out = {"chosen": {g: nets[i].label for g, i in chosen.items()}, "pairs": {}}
    for a, b in pairs_of(chosen):
        if a in chosen and b in chosen:
            out["pairs"][f"{a}-{b}"] = {
                ob.name: wilcoxon(paired(table, chosen[a], chosen[b], f"f{j}"))
                for j, ob in enumerate(domain.objectives)
            }
    return out


# ------------------------------------------------- outside the training ranges
SHELLS = ("inside", "0-1/3 out", "1/3-2/3 out", "2/3-1 out")  # how far out of the training box, see train_distance


def train_distance(table: Table, domain: Domain) -> np.ndarray:
    """Per episode, how far its parameter values lie outside the training ranges: 0 inside all of them, 1 on the
    edge of the generalization range. Per parameter, the distance beyond the nearer training bound divided by
    that side's gap to the generalization bound (0 inside the training range); the largest over parameters."""
    out = np.zeros(len(table[domain.names[0]]))
    for name in domain.names:
        p = domain.cfg.parameters[name]
        (tlo, thi), (glo, ghi) = p.train, p.general
        x = np.asarray(table[name], np.float64)
        below = np.where(x < tlo, (tlo - x) / max(tlo - glo, 1e-12), 0.0)
        above = np.where(x > thi, (x - thi) / max(ghi - thi, 1e-12), 0.0)
        out = np.maximum(out, np.maximum(below, above))
    return np.where(out < 1e-9, 0.0, out)  # a grid value on a training bound is inside


def shell_of(distance: np.ndarray) -> np.ndarray:
    """The index in :data:`SHELLS` of each distance: 0 inside, then thirds of the way to the range's edge."""
    return np.where(distance <= 0, 0, np.clip(np.ceil(distance * 3 - 1e-9), 1, 3)).astype(int)


def by_distance(table: Table, nets: list[Network], domain: Domain) -> dict:
    """Descriptive: per architecture (every run, met rule or not) and objective, each seed's mean over the
    episodes of each shell of :func:`train_distance`, and across seeds their mean and standard deviation; how
    many grid points each shell holds. Where an architecture's scores fall off outside the training ranges.
    When the domain has a safety rule, also ``safe_share``: the share of episodes that meet it on their own
    (one episode's scores against the rule's thresholds), per shell and over the whole grid (``all``)."""
    shell = shell_of(train_distance(table, domain))
    first = table["network"] == 0
    points = {SHELLS[k]: int(np.unique(table["task"][first & (shell == k)]).size) for k in range(len(SHELLS))}
    out = {"points": points, "groups": {}}
    columns = {f"f{j}": table[f"f{j}"] for j in range(len(domain.objectives))}
    if domain.cfg.safety:
        out["safety"] = " and ".join(f"{r.objective} {r.op} {r.value:g}" for r in domain.cfg.safety)
        columns["safe"] = domain.safe(np.stack([table["f0"], table["f1"]], axis=1)).astype(np.float64)
    names = [k for k in SHELLS if points[k]]  # the shells with points, in order
    rank = np.cumsum([points[k] > 0 for k in SHELLS]) - 1  # a shell's place among them
    n = len(nets)
    # (network, shell) means of every column in one pass: the table grouped by network x shell
    per = mean_scores(
        {"key": table["network"] * len(names) + rank[shell], **columns}, n * len(names), "key", tuple(columns)
    ).reshape(n, len(names), len(columns))
    whole = mean_scores({"network": table["network"], **columns}, n, "network", tuple(columns))

    def across(idx, means) -> dict:
        return {
            "mean": float(np.mean(means)),
            "std": float(np.std(means, ddof=1)) if len(idx) > 1 else 0.0,
            "per_seed": {nets[i].seed: float(m) for i, m in zip(idx, means)},
        }

    for g, idx in groups_of(nets, by_arch=True).items():
        entry = {
            ob.name: {k: across(idx, per[idx, s, j]) for s, k in enumerate(names)}
            for j, ob in enumerate(domain.objectives)
        }
        if "safe" in columns:
            c = list(columns).index("safe")
            entry["safe_share"] = {
                **{k: across(idx, per[idx, s, c]) for s, k in enumerate(names)},
                "all": across(idx, whole[idx, c]),
            }
        out["groups"][g] = entry
    return out

"""The held-out benchmark's statistics, read from its summary rows (offroad_sim.adaptation.heldout).

A unit of replication is a pair (pipeline seed, source seed): each method's metric is averaged over that pair's
evaluation episodes (the same reset seeds for every method), then differences between methods are paired over
the pairs both have, with a Student-t 95% interval. A verdict is "supported" when the interval lies on the
claim's side of 0, "contradicted" when it lies on the other side, "undecided" when it contains 0.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats

from carol.statistics import t_interval as carol_t_interval

Row = dict[str, Any]
Pair = tuple[int, int]
"""(pipeline seed, source seed)."""
Sweep = dict[float, dict[Pair, float]]
"""Sweep weight -> pair -> success of that fixed weight."""
METRICS = {"success": True, "roll": False, "pitch": False}
"""Metric -> whether higher is better (success rate; mean |roll| and |pitch|, degrees)."""
NO_WORSE = 0.02
"""The margin of "CARoL quality is no worse than CARoL" (success)."""
BLEND_MARGIN = 0.05
"""The success by which a blend must beat both endpoints of the sweep for blending to be required."""
HALF_WIDTH = 0.03
"""The half-width a headline success difference should reach (seeds_needed)."""


def metric(row: Row, name: str) -> float:
    """`name` of one row: the success rate, or the mean |roll| or |pitch| in degrees."""
    if name == "success":
        return row["successes"] / row["episodes"]
    return float(row[f"{name}_mean_deg"])


def pair_values(rows: list[Row], target: str, method: str, name: str = "success") -> dict[Pair, float]:
    """(pipeline seed, source seed) -> `name` of `method` on `target`."""
    return {(r["pipeline_seed"], r["source_seed"]): metric(r, name) for r in rows
            if r["target"] == target and r["method"] == method}  # fmt: skip


def t_interval(values: np.ndarray) -> dict[str, float] | None:
    """Mean and Student-t 95% interval of `values` (n; None with fewer than 2 values): carol.t_interval as JSON."""
    found = carol_t_interval(values)
    return None if found is None else {"mean": found.mean, "low": found.low, "high": found.high, "n": found.n}


def verdict(interval: dict[str, float] | None, higher_is_better: bool) -> str:
    """supported / contradicted / undecided for the claim "a beats b" read from the interval of a - b."""
    if interval is None or interval["low"] <= 0 <= interval["high"]:
        return "undecided"
    return "supported" if (interval["low"] > 0) == higher_is_better else "contradicted"


def paired(a: dict[Pair, float], b: dict[Pair, float]) -> dict[str, float] | None:
    """t_interval of a - b over the pairs both have."""
    common = sorted(set(a) & set(b))
    return t_interval(np.array([a[p] - b[p] for p in common]))


def seeds_needed(interval: dict[str, float] | None, half_width: float = HALF_WIDTH) -> int | None:
    """About how many pairs give a 95% interval of `half_width` at the interval's spread (normal quantile)."""
    if interval is None:
        return None
    sd = (interval["high"] - interval["low"]) / 2 * math.sqrt(interval["n"]) / stats.t.ppf(0.975, interval["n"] - 1)
    return max(int(interval["n"]), math.ceil((1.96 * sd / half_width) ** 2))


def fixed_methods(rows: list[Row], target: str) -> dict[float, str]:
    """Sweep weight -> its method name, of the fixed-weight rows on `target`."""
    return {r["weight_concrete"]: r["method"] for r in rows
            if r["target"] == target and r["method"].startswith("fixed w=")}  # fmt: skip


def sweep_values(rows: list[Row], target: str) -> Sweep:
    """The sweep on `target`, on the pairs that every one of its weights has (a partly run sweep compares
    its weights on the same pairs)."""
    sweep = {w: pair_values(rows, target, m) for w, m in fixed_methods(rows, target).items()}
    common = set.intersection(*(set(values) for values in sweep.values())) if sweep else set()
    return {w: {p: v for p, v in values.items() if p in common} for w, values in sweep.items()} if common else {}


def cross_fitted(sweep: Sweep, weights: set[float]) -> tuple[dict[Pair, float], dict[int, float]]:
    """(pair -> success of the best of `weights`, parity -> that weight): two-fold by pipeline-seed parity, the
    weight reported on even seeds is the best on the odd ones and vice versa, so no pair's evaluation episodes
    choose its own weight (ties: the weight nearest 0.5, then the smaller). Pairs of every source seed share
    one choice per parity."""
    chosen: dict[int, float] = {}
    for parity in (0, 1):
        folds = {w: [v for (s, _), v in sweep[w].items() if s % 2 != parity] for w in weights & set(sweep)}
        scores = {w: float(np.mean(v)) for w, v in folds.items() if v}
        if scores:
            chosen[parity] = max(scores, key=lambda w: (scores[w], -abs(w - 0.5), -w))
    values = {p: v for w in chosen.values() for p, v in sweep[w].items() if chosen.get(p[0] % 2) == w}
    return values, chosen


def oracle_mixture(rows: list[Row], target: str) -> tuple[dict[Pair, float], dict[int, float]]:
    """cross_fitted over every sweep weight: the oracle mixture's success per pair and its weight per parity.
    Empty without sweep rows."""
    sweep = sweep_values(rows, target)
    return cross_fitted(sweep, set(sweep))


def blend_claims(rows: list[Row], target: str) -> dict[str, dict[str, Any]]:
    """Whether blending is required on `target`: the best weight strictly inside (0, 1) (cross_fitted) minus
    each endpoint, fixed w=0.0 and fixed w=1.0, less BLEND_MARGIN; blending is required where both are
    supported. Empty without both endpoints, a weight inside and a choice for both parities."""
    sweep = sweep_values(rows, target)
    inside, chosen = cross_fitted(sweep, {w for w in sweep if 0 < w < 1})
    if not {0.0, 1.0} <= set(sweep) or set(chosen) != {0, 1}:
        return {}
    table: dict[str, dict[str, Any]] = {}
    for end in (0.0, 1.0):
        diff = paired(inside, sweep[end])
        shifted = None if diff is None else {**diff, **{k: diff[k] - BLEND_MARGIN for k in ("mean", "low", "high")}}
        table[f"B success: best inside weight - fixed w={end} - {BLEND_MARGIN}"] = {
            "interval": shifted, "verdict": verdict(shifted, True), "inside_weights": chosen}  # fmt: skip
    return table


def comparisons(rows: list[Row], target: str) -> dict[str, dict[str, Any]]:
    """The claims on `target`, each with its interval and verdict: C3 (CARoL vs the best SK on success, |roll|,
    |pitch|), C4 (CARoL vs PD and vs LfS, LfS x10), CARoL quality's (quality_claims), CARoL whole's expected
    success against CARoL (whole_expected), the regret to the oracle mixture and the distance to the ceiling
    (both: other minus CARoL, so the claim is that it is small; their verdicts read CARoL's side) and whether
    blending is required (blend_claims)."""
    carol = {m: pair_values(rows, target, "CARoL", m) for m in METRICS}
    sk = [m for m in ("SK concrete", "SK grass") if pair_values(rows, target, m)]
    best_sk = max(sk, key=lambda m: np.mean(list(pair_values(rows, target, m).values()))) if sk else None
    table: dict[str, dict[str, Any]] = {}
    if best_sk is not None:
        for name, higher in METRICS.items():
            diff = paired(carol[name], pair_values(rows, target, best_sk, name))
            table[f"C3 {name}: CARoL - {best_sk}"] = {"interval": diff, "verdict": verdict(diff, higher)}
    for other in ("PD", "LfS", "LfS x10"):
        diff = paired(carol["success"], pair_values(rows, target, other))
        table[f"C4 success: CARoL - {other}"] = {"interval": diff, "verdict": verdict(diff, True)}
    table.update(quality_claims(rows, target, best_sk))
    diff = paired(whole_expected(rows, target), carol["success"])
    table["W success: CARoL whole (expected) - CARoL"] = {"interval": diff, "verdict": verdict(diff, True)}
    oracle, chosen = oracle_mixture(rows, target)
    for label, reference in (("regret: oracle mixture - CARoL", oracle),
                             ("ceiling - CARoL", pair_values(rows, target, "ceiling"))):  # fmt: skip
        diff = paired(reference, carol["success"])
        table[label] = {"interval": diff, "verdict": verdict(diff, False)}
    table["regret: oracle mixture - CARoL"].update(oracle_weights=chosen, oracle=oracle)
    table.update(blend_claims(rows, target))
    for name, entry in table.items():  # HALF_WIDTH is a success rate's: not for the angles
        angle = name.startswith(("C3 roll", "C3 pitch"))
        entry["pairs_for_half_width"] = None if angle else seeds_needed(entry["interval"])
    return table


def quality_claims(rows: list[Row], target: str, best_sk: str | None) -> dict[str, dict[str, Any]]:
    """CARoL quality's success against CARoL (better; and no worse than CARoL - NO_WORSE) and the best SK."""
    quality = pair_values(rows, target, "CARoL quality")
    carol = pair_values(rows, target, "CARoL")
    diff = paired(quality, carol)
    no_worse = None if diff is None else {**diff, **{k: diff[k] + NO_WORSE for k in ("mean", "low", "high")}}
    table = {"Q success: CARoL quality - CARoL": {"interval": diff, "verdict": verdict(diff, True)},
             f"Q success: CARoL quality - CARoL + {NO_WORSE}": {"interval": no_worse,
                                                                "verdict": verdict(no_worse, True)}}  # fmt: skip
    if best_sk is not None:
        diff = paired(quality, pair_values(rows, target, best_sk))
        table[f"Q success: CARoL quality - {best_sk}"] = {"interval": diff, "verdict": verdict(diff, True)}
    return table


def whole_expected(rows: list[Row], target: str) -> dict[Pair, float]:
    """Pair -> CARoL whole's expected success (carol.EpisodeBlend: one source per episode, drawn by CARoL's
    weight w): w x SK concrete + (1 - w) x SK grass on the pair's evaluation episodes, exact over the draw."""
    concrete, grass = (pair_values(rows, target, m) for m in ("SK concrete", "SK grass"))
    weights = {(r["pipeline_seed"], r["source_seed"]): r["weight_concrete"] for r in rows
               if r["target"] == target and r["method"] == "CARoL" and r["weight_concrete"] is not None}  # fmt: skip
    return {p: w * concrete[p] + (1 - w) * grass[p] for p, w in weights.items() if p in concrete and p in grass}


def episodes_to_success(curve: list[dict[str, float]], success: float) -> int | None:
    """The episodes driven when an adaptation curve's on-policy success (one value per iteration, over that
    iteration's episodes) first reaches `success`; None when it never does."""
    for point in curve:
        if point["success"] >= success:
            return int(point["episodes"])
    return None


def lfs_episodes(rows: list[Row], target: str, curves: dict[Pair, list[dict[str, float]]]) -> dict[str, Any]:
    """Episodes LfS x10 needs to reach CARoL's held-out success, per pair with both: the median over the pairs
    that reach it, and how many pairs never do within its budget."""
    carol = pair_values(rows, target, "CARoL")
    reached = [episodes_to_success(curves[p], carol[p]) for p in sorted(set(carol) & set(curves))]
    hits = [n for n in reached if n is not None]
    return {"pairs": len(reached), "never": len(reached) - len(hits),
            "median_episodes": float(np.median(hits)) if hits else None}  # fmt: skip


def method_table(rows: list[Row], target: str) -> dict[str, dict[str, Any]]:
    """Method -> its success (t interval over pairs), mean |roll| and |pitch| and mean weight_concrete."""
    names = sorted({r["method"] for r in rows if r["target"] == target})
    table = {}
    for name in names:
        mine = [r for r in rows if r["target"] == target and r["method"] == name]
        weights = [r["weight_concrete"] for r in mine if r["weight_concrete"] is not None]
        table[name] = {"success": t_interval(np.array([metric(r, "success") for r in mine])), "pairs": len(mine),
                       "roll": float(np.mean([metric(r, "roll") for r in mine])),
                       "pitch": float(np.mean([metric(r, "pitch") for r in mine])),
                       "weight_concrete": float(np.mean(weights)) if weights else None}  # fmt: skip
    return table


def context_weights(rows: list[Row]) -> dict[str, Any]:
    """C2, the context weights follow friction: per fixed-friction target the mean of CARoL's w(concrete) over
    pairs, and over the pairs that have every fixed friction how many have weights non-decreasing in friction
    (Spearman's rho of friction and the mean weights too)."""
    carol = [r for r in rows if r["method"] == "CARoL" and r["friction"] is not None]
    by_pair: dict[Pair, dict[float, float]] = {}
    for r in carol:
        by_pair.setdefault((r["pipeline_seed"], r["source_seed"]), {})[r["friction"]] = r["weight_concrete"]
    frictions = sorted({r["friction"] for r in carol})
    means = {f: float(np.mean([w[f] for w in by_pair.values() if f in w])) for f in frictions}
    complete = [w for w in by_pair.values() if len(w) == len(frictions)]
    monotone = sum(all(np.diff([w[f] for f in frictions]) >= 0) for w in complete)
    rho = float(stats.spearmanr(frictions, [means[f] for f in frictions])[0]) if len(frictions) > 2 else None
    return {"mean_weight": means, "pairs_complete": len(complete), "pairs_monotone": monotone, "spearman": rho}


def context_markdown(rows: list[Row]) -> str:
    """The C2 table: CARoL's mean w(concrete) per fixed friction, monotone pairs and Spearman's rho."""
    found = context_weights(rows)
    frictions = list(found["mean_weight"])
    rho = "n/a" if found["spearman"] is None else f"{found['spearman']:.3f}"
    return "\n".join([
        "## C2: the context weights follow friction", "",
        "| friction | " + " | ".join(f"{f:.2f}" for f in frictions) + " |", "|---" * (len(frictions) + 1) + "|",
        "| CARoL's mean w(concrete) | " + " | ".join(f"{w:.3f}" for w in found["mean_weight"].values()) + " |", "",
        f"Weights non-decreasing in friction on {found['pairs_monotone']} of {found['pairs_complete']} pairs with "
        f"every friction; Spearman's rho (friction, mean weight) {rho}.",
    ])  # fmt: skip


def both(verdicts: list[str]) -> str:
    """The verdict of "every one of these claims holds": supported when all are, contradicted when one is,
    undecided otherwise (and without claims)."""
    if verdicts and all(v == "supported" for v in verdicts):
        return "supported"
    return "contradicted" if "contradicted" in verdicts else "undecided"


def sweep_markdown(rows: list[Row], targets: list[str]) -> str:
    """The sweep table: per target with sweep rows, the mean success of each fixed weight, the oracle mixture's
    (its weights by parity), CARoL's with its mean weight on the same pairs, the regret with its verdict and
    whether blending is required (`both` of the blend claims' verdicts)."""
    sweeps = {t: sweep for t in targets if (sweep := sweep_values(rows, t))}
    if not sweeps:
        return "## The weight sweep\n\nNo sweep units yet."
    weights = sorted({w for sweep in sweeps.values() for w in sweep})
    lines = ["## The weight sweep (success; Algorithm 1 with fixed w(concrete))", "",
             "| target | pairs | " + " | ".join(f"w={w:.1f}" for w in weights) + " | oracle mixture (w) | CARoL (w) | "
             "regret: oracle - CARoL | blending required |", "|---" * (len(weights) + 6) + "|"]  # fmt: skip
    for target, sweep in sweeps.items():
        table = comparisons(rows, target)
        cells = [f"{np.mean(list(sweep[w].values())):.3f}" if w in sweep else "" for w in weights]
        pairs = set(next(iter(sweep.values())))  # every weight has the same pairs (sweep_values)
        regret = table["regret: oracle mixture - CARoL"]
        oracle = regret["oracle"]
        carol = on_pairs(rows, target, "CARoL", pairs)
        carol_weight = "n/a" if carol is None or carol[1] is None else f"{carol[1]:.2f}"
        carol_cell = "n/a" if carol is None else f"{carol[0]:.3f} ({carol_weight})"
        blends = [e["verdict"] for name, e in table.items() if name.startswith("B success")]
        chosen = _by_parity(regret["oracle_weights"])
        oracle_cell = f"{np.mean(list(oracle.values())):.3f} ({chosen})" if oracle else "n/a"
        lines.append(f"| {target} | {len(pairs)} | " + " | ".join(cells) + f" | {oracle_cell} | {carol_cell} | "
                     f"{_cell(regret['interval'])} {regret['verdict']} | {both(blends)} |")  # fmt: skip
    return "\n".join(lines)


def markdown(rows: list[Row], target: str, curves: dict[Pair, list[dict[str, float]]] | None = None) -> str:
    """The tables of one target: every method, then the claims with intervals and verdicts, the oracle
    mixture's weights and (with LfS x10's `curves`) the episodes LfS needs to reach CARoL's success."""
    lines = [f"## {target}", "", "| method | pairs | success [95% t] | abs roll deg | abs pitch deg | w(concrete) |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for name, row in method_table(rows, target).items():
        weight = "" if row["weight_concrete"] is None else f"{row['weight_concrete']:.2f}"
        lines.append(f"| {name} | {row['pairs']} | {_cell(row['success'])} | {row['roll']:.1f} | {row['pitch']:.1f} "
                     f"| {weight} |")  # fmt: skip
    lines += ["", "| claim | difference [95% t] | pairs | verdict | pairs for +-0.03 |", "|---|---|---|---|---|"]
    table = comparisons(rows, target)
    for name, entry in table.items():
        n = entry["interval"]["n"] if entry["interval"] else 0
        lines.append(f"| {name} | {_cell(entry['interval'])} | {n} | {entry['verdict']} | "
                     f"{entry['pairs_for_half_width'] or ''} |")  # fmt: skip
    chosen = table["regret: oracle mixture - CARoL"]["oracle_weights"]
    lines += ["", f"Oracle mixture's weight (reported on even / odd pipeline seeds, chosen on the others): "
                  f"{_by_parity(chosen)}."]  # fmt: skip
    inside = next((e["inside_weights"] for e in table.values() if "inside_weights" in e), None)
    if inside is not None:
        lines.append(f"Best weight inside (0, 1), chosen the same way: {_by_parity(inside)}.")
    if curves:
        lfs = lfs_episodes(rows, target, curves)
        lines.append(f"LfS x10 reaches CARoL's success (on-policy) after a median {lfs['median_episodes']} "
                     f"episodes; {lfs['never']} of {lfs['pairs']} pairs never within its budget.")  # fmt: skip
    return "\n".join(lines)


def on_pairs(rows: list[Row], target: str, method: str, pairs: set[Pair]) -> tuple[float, float | None] | None:
    """(mean success, mean weight_concrete or None) of `method` on `target` over those of `pairs` it has;
    None when it has none."""
    mine = [r for r in rows if r["target"] == target and r["method"] == method
            and (r["pipeline_seed"], r["source_seed"]) in pairs]  # fmt: skip
    if not mine:
        return None
    weights = [r["weight_concrete"] for r in mine if r["weight_concrete"] is not None]
    return float(np.mean([metric(r, "success") for r in mine])), float(np.mean(weights)) if weights else None


def _by_parity(chosen: dict[int, float]) -> str:
    """The weight chosen for even / odd pipeline seeds."""
    return " / ".join(f"{chosen[p]:.1f}" if p in chosen else "n/a" for p in (0, 1))


def _cell(value: dict[str, float] | None) -> str:
    return "n/a" if value is None else f"{value['mean']:.3f} [{value['low']:.3f}, {value['high']:.3f}]"

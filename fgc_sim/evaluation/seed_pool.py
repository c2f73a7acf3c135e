"""B minus A over training seeds: each seed's paired difference, their spread, one interval for both.

A learned policy's success rate depends on its training seed as much as on the attempts it
is scored on (issue 20: FGC-GraspNet HPM minus FCM was +15.8 points at one seed, +6.7 at
another). A paired interval from one seed pair says nothing about the seed. Given, for each
training seed ``s``, the paired per-attempt differences ``d_s`` of B's and A's networks of
that seed (on the same attempts), this module reports

- each seed's difference (with its own paired interval, ``paired.compare_outcomes``);
- the between-seed standard deviation of those differences;
- one interval over seeds and attempts together: a two-way bootstrap that resamples the
  seeds with replacement and the attempt pairs (within objects or scenes; one draw shared
  by every seed when, as in ``fgc-sim-eval``, all seeds ran on the same attempts), and
  takes percentiles of the mean difference. With ``k`` seeds the seed level
  has only ``k`` distinct draws, so with two or three seeds the interval is honest about
  how little they pin down rather than narrow;
- a t interval over the per-seed differences (``k - 1`` degrees of freedom), the textbook
  random-effects answer, for comparison.

``pool_results`` reads the ``results.json`` files of ``fgc-sim-eval --compare`` runs, one
per seed, and pools the named policy pair in each (single objects: success; clutter: each
attempt's success rate over its rounds). A seed may bring several runs (``a.json+b.json``,
e.g. the same protocol at other master seeds ``--seed``): their attempts are concatenated,
each run's attempts kept apart, so more attempts per seed narrow the attempt part of the
interval; each run counts for the protocols it holds; where one network ran under two names (its
registered name at one master seed, an ad-hoc one at another), ``--alias LABEL=AS`` reads the one
as the other. ``python -m
fgc_sim.evaluation.seed_pool`` prints the Markdown table (see ``--help``).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from fgc_sim.evaluation.paired import pair_records, pair_values


@dataclass
class SeedDifference:
    """One training seed's B minus A on its paired attempts."""

    seed_label: str
    pairs: int
    rate_a: float
    rate_b: float
    difference: float
    ci: tuple[float, float]  # paired bootstrap within strata, this seed's attempts only


@dataclass
class PooledDifference:
    """B minus A pooled over training seeds."""

    protocol: str
    label_a: str
    label_b: str
    seeds: list[SeedDifference]
    mean_difference: float  # mean of the per-seed differences (each seed weighs the same)
    between_seed_sd: float  # sd of the per-seed differences (nan for one seed)
    ci: tuple[float, float]  # two-level bootstrap, seeds then attempts
    t_ci: tuple[float, float] | None  # t interval over the per-seed differences (None for one seed)
    confidence: float = 0.95

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _draw_within(strata: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices resampled with replacement inside each stratum (the design kept)."""
    return np.concatenate([rng.choice(idx, size=idx.size) for idx in _groups(strata)])


def _groups(strata: np.ndarray) -> list[np.ndarray]:
    return [np.flatnonzero(strata == s) for s in np.unique(strata)]


def pool_differences(
    differences: Sequence[np.ndarray],
    strata: Sequence[np.ndarray],
    seed_labels: Sequence[str],
    label_a: str = "A",
    label_b: str = "B",
    protocol: str = "single",
    rates: Sequence[tuple[float, float]] | None = None,
    n_boot: int = 4000,
    confidence: float = 0.95,
    seed: int = 0,
) -> PooledDifference:
    """Pool per-seed paired differences ``differences[s]`` (attempts grouped by ``strata[s]``)."""
    if not differences:
        raise ValueError("no training seed to pool")
    rng = np.random.default_rng(seed)
    lo_q, hi_q = 100 * (1 - confidence) / 2, 100 * (1 + confidence) / 2
    ds = [np.asarray(d, float) for d in differences]
    sts = [np.asarray(st) for st in strata]
    per_seed: list[SeedDifference] = []
    for k, (d, st) in enumerate(zip(ds, sts)):
        boot = [float(d[_draw_within(st, rng)].mean()) for _ in range(n_boot)]
        ra, rb = rates[k] if rates is not None else (float("nan"), float("nan"))
        per_seed.append(
            SeedDifference(
                seed_label=seed_labels[k],
                pairs=int(d.size),
                rate_a=ra,
                rate_b=rb,
                difference=float(d.mean()),
                ci=(float(np.percentile(boot, lo_q)), float(np.percentile(boot, hi_q))),
            )
        )
    means = np.array([s.difference for s in per_seed])
    k = means.size
    # Every seed's networks faced the same attempts (same object drops and piles): one draw of the
    # attempts per replicate serves every seed, so attempt noise shared by the seeds is not averaged away.
    shared = all(st.shape == sts[0].shape and np.array_equal(st, sts[0]) for st in sts)
    two_level = []
    for _ in range(n_boot):
        drawn = rng.integers(0, k, size=k)
        common = _draw_within(sts[0], rng) if shared else None
        two_level.append(
            np.mean([ds[i][common if common is not None else _draw_within(sts[i], rng)].mean() for i in drawn])
        )
    t_ci = None
    sd = float(np.std(means, ddof=1)) if k > 1 else float("nan")
    if k > 1:
        half = float(stats.t.ppf((1 + confidence) / 2, k - 1)) * sd / math.sqrt(k)
        t_ci = (float(means.mean() - half), float(means.mean() + half))
    return PooledDifference(
        protocol=protocol,
        label_a=label_a,
        label_b=label_b,
        seeds=per_seed,
        mean_difference=float(means.mean()),
        between_seed_sd=sd,
        ci=(float(np.percentile(two_level, lo_q)), float(np.percentile(two_level, hi_q))),
        t_ci=t_ci,
        confidence=confidence,
    )


def _read_results(path: str) -> dict[str, Any]:
    """A results.json, parsed once while it is unchanged (the CLI checks and then pools the same files)."""
    return _parse(path, Path(path).stat().st_mtime_ns)


@functools.cache
def _parse(path: str, mtime_ns: int) -> dict[str, Any]:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def _policy(results: dict[str, Any], label: str, path: str, aliases: Mapping[str, str] | None = None) -> dict[str, Any]:
    """The policy ``label`` of a results file: by its label, its name, or a label ``aliases`` maps to it."""
    aliases = aliases or {}
    for p in results["policies"]:
        if label in (p["label"], p.get("name"), aliases.get(p["label"])):
            return p
    have = ", ".join(p["label"] for p in results["policies"])
    raise ValueError(f"{path}: no policy {label!r} (it holds {have})")


#: Joins the results.json files of one training seed (``a.json+b.json``).
RUN_SEPARATOR = "+"


def _paired_run(
    path: str, a: str, b: str, protocol: str, aliases: Mapping[str, str] | None = None
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """A's and B's outcomes on the attempts of one run, and each attempt's stratum (object or scene)."""
    results = _read_results(path)
    pa, pb = _policy(results, a, path, aliases), _policy(results, b, path, aliases)
    if protocol not in pa or protocol not in pb:
        raise ValueError(f"{path}: {a} or {b} has no {protocol} results")
    ra, rb = pa[protocol]["records"], pb[protocol]["records"]
    if protocol == "single":
        xa, xb, keys = pair_records(ra, rb)
        return xa.astype(float), xb.astype(float), [str(key[0]) for key in keys]
    va, vb, keys = pair_values(ra, rb, ("scene", "attempt"), "rate")
    return va, vb, [str(key[0]) for key in keys]


def pool_results(
    runs: Sequence[tuple[str, str, str]],
    protocol: str = "single",
    aliases: Mapping[str, str] | None = None,
    **kwargs: Any,
) -> PooledDifference:
    """``runs``: (results.json path or paths joined by ``+``, policy A, policy B) per training
    seed; B minus A pooled. ``aliases`` maps a label in some file to the label the run names
    (one network evaluated under two names, e.g. its registered name at another master seed)."""
    diffs, strata, labels, rates = [], [], [], []
    for spec, a, b in runs:
        # A seed's runs each bring the protocols they ran (e.g. single-only runs beside a full one).
        paths = [path for path in str(spec).split(RUN_SEPARATOR) if _has(path, a, b, protocol, aliases)]
        if not paths:
            raise ValueError(f"{spec}: no run holds {protocol} results of both {a} and {b}")
        parts = [_paired_run(path, a, b, protocol, aliases) for path in paths]
        va = np.concatenate([part[0] for part in parts])
        vb = np.concatenate([part[1] for part in parts])
        diffs.append(vb - va)
        # Strata stay the objects (scenes): another run's attempts are more draws of the same ones.
        strata.append(np.array([st for part in parts for st in part[2]]))
        runs_label = " + ".join(Path(path).parent.name for path in paths)
        labels.append(f"{a} / {b} ({runs_label})")
        rates.append((float(va.mean()), float(vb.mean())))
    a0, b0 = runs[0][1], runs[0][2]
    return pool_differences(diffs, strata, labels, a0, b0, protocol, rates, **kwargs)


def _has(spec: str, a: str, b: str, protocol: str, aliases: Mapping[str, str] | None = None) -> bool:
    """Some run of ``spec`` holds ``protocol`` results of both policies (each run names both)."""
    policies = [
        (_policy(_read_results(path), a, path, aliases), _policy(_read_results(path), b, path, aliases))
        for path in spec.split(RUN_SEPARATOR)
    ]
    return any(protocol in pa and protocol in pb for pa, pb in policies)


def render(pooled: Sequence[PooledDifference]) -> str:
    """Markdown: one row per seed, then the pooled row, per protocol (points, B minus A)."""

    def pts(x: float) -> str:
        return f"{100 * x:+.1f}"

    lines = []
    for p in pooled:
        conf = round(100 * p.confidence)
        lines += [
            f"### {p.protocol}: {p.label_b} minus {p.label_a}, over {len(p.seeds)} training seeds",
            "",
            f"| training seed (run) | pairs | A | B | B - A [{conf} % paired bootstrap] |",
            "|---|---:|---:|---:|---|",
        ]
        for s in p.seeds:
            lines.append(
                f"| {s.seed_label} | {s.pairs} | {100 * s.rate_a:.1f} % | {100 * s.rate_b:.1f} % | "
                f"{pts(s.difference)} [{pts(s.ci[0])}, {pts(s.ci[1])}] |"
            )
        t = f"; t over seeds [{pts(p.t_ci[0])}, {pts(p.t_ci[1])}]" if p.t_ci else ""
        sd = "n/a" if math.isnan(p.between_seed_sd) else f"{100 * p.between_seed_sd:.1f}"
        lines += [
            f"| **pooled** (seeds weigh alike) | | | | **{pts(p.mean_difference)} [{pts(p.ci[0])}, {pts(p.ci[1])}]** "
            f"(seeds and attempts resampled){t} |",
            "",
            f"Between-seed sd of the difference: {sd} points.",
            "",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m fgc_sim.evaluation.seed_pool",
        description="Pool a policy pair's paired difference over training seeds (one fgc-sim-eval run per seed).",
    )
    parser.add_argument(
        "runs",
        nargs="+",
        metavar="RESULTS:A:B",
        help="a results.json (or several joined by '+', the same seed's runs at other --seed) and the two "
        "policy labels in it, e.g. eval/hpm_vs_fcm/results.json:fgc-fcm:fgc-hpm",
    )
    parser.add_argument("--out", help="also write the Markdown here and the numbers as JSON beside it")
    parser.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    parser.add_argument(
        "--alias",
        action="append",
        default=[],
        metavar="LABEL=AS",
        help="read policy LABEL in any results file as AS (one network run under two names, e.g. its "
        "registered name in a run at another --seed); repeatable",
    )
    args = parser.parse_args(argv)
    aliases = {}
    for item in args.alias:
        label, sep, target = item.partition("=")
        if not sep or not label or not target:
            parser.error(f"--alias {item!r}: expected LABEL=AS")
        aliases[label] = target
    runs = []
    for spec in args.runs:
        parts = spec.rsplit(":", 2)
        if len(parts) != 3:
            parser.error(f"{spec!r}: expected RESULTS:A:B")
        runs.append((parts[0], parts[1], parts[2]))
    try:
        protocols = [p for p in ("single", "clutter") if all(_has(path, a, b, p, aliases) for path, a, b in runs)]
        if not protocols:
            raise ValueError("no protocol that every run holds for both policies")
        pooled = [pool_results(runs, protocol, aliases, seed=args.seed) for protocol in protocols]
    except (OSError, ValueError, KeyError) as exc:
        parser.exit(2, f"{parser.prog}: error: {exc}\n")
    text = render(pooled)
    print(text)
    if args.out:
        out = Path(args.out)
        out.write_text(text + "\n", encoding="utf-8")
        out.with_suffix(".json").write_text(json.dumps([p.as_dict() for p in pooled], indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``results.json``: configuration, per-attempt records and aggregates, in a stable layout.

The file is a pure function of the :class:`EvalConfig` (and of the code): records are in
job order, whatever the worker count, and key order is fixed by construction. Wall-clock
measurements live only under keys named ``timings`` or ending in ``_time``;
:func:`strip_timings` removes them, after which two runs with the same seed compare equal
byte for byte. How the run was made (command line, workers, output folder, start time)
goes to ``run.json`` instead.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from fgc_sim.evaluation.aggregate import aggregate_clutter, aggregate_single
from fgc_sim.evaluation.config import EvalConfig, Job

FORMAT = "fgc-sim-eval/1"


def is_timing_key(key: str) -> bool:
    return key == "timings" or key.endswith("_time")


def strip_timings(value: Any) -> Any:
    """A copy of a results structure without its wall-clock fields."""
    if isinstance(value, dict):
        return {k: strip_timings(v) for k, v in value.items() if not is_timing_key(k)}
    if isinstance(value, list):
        return [strip_timings(v) for v in value]
    return value


def build_results(
    config: EvalConfig, jobs: list[Job], records: dict[int, dict[str, Any]], partial: bool
) -> dict[str, Any]:
    out: dict[str, Any] = {"format": FORMAT, "partial": bool(partial), "config": config.as_dict(), "policies": []}
    for p_index, spec in enumerate(config.policies):
        entry: dict[str, Any] = {
            "label": spec.label,
            "name": spec.name,
            "privileged": spec.privileged,
            "selection": spec.selection,
        }
        if spec.selection != "top1":
            entry["selection_k"] = spec.selection_k
        for protocol in config.protocols:
            mine = [
                records[j.index]
                for j in jobs
                if j.policy_index == p_index and j.protocol == protocol and j.index in records
            ]
            planned = sum(1 for j in jobs if j.policy_index == p_index and j.protocol == protocol)
            aggregate = aggregate_single(config, mine) if protocol == "single" else aggregate_clutter(config, mine)
            entry[protocol] = {
                "attempts_planned": planned,
                "attempts_done": len(mine),
                "aggregate": aggregate,
                "records": mine,
            }
        out["policies"].append(entry)
    return out


def _depth(value: Any) -> int:
    if isinstance(value, dict):
        return 1 + max((_depth(v) for v in value.values()), default=0)
    if isinstance(value, list):
        return 1 + max((_depth(v) for v in value), default=0)
    return 0


def _pretty(value: Any, indent: int) -> str:
    """JSON with shallow containers (a record, a grasp row, an interval) kept on one line."""
    if _depth(value) <= 2:
        return json.dumps(value, allow_nan=False, ensure_ascii=True)
    pad, inner = " " * indent, " " * (indent + 1)
    if isinstance(value, dict):
        items = [f"{inner}{json.dumps(str(k))}: {_pretty(v, indent + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    items = [inner + _pretty(v, indent + 1) for v in value]
    return "[\n" + ",\n".join(items) + "\n" + pad + "]"


def dumps(results: dict[str, Any]) -> str:
    """The results file's text: stable key order (by construction), one line per attempt / round."""
    return _pretty(results, 0) + "\n"


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(path: str | Path) -> dict[str, Any]:
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def merge(parts: list[tuple[str, dict[str, Any]]]) -> dict[str, Any]:
    """One results structure holding the policies of several runs, for side-by-side tables.

    ``parts`` are ``(source, results)`` pairs. Why a check: rows of one table must come from
    the same protocol, so every setting except the policy list (seed, strictness, objects,
    attempts, scenes, episode) has to agree; a mismatch raises naming the source and the
    setting. The merge holds the protocols every run ran (a single-object run merges with the
    single-object half of a run of both), and raises when the runs share none. A policy label
    that appears twice keeps its first occurrence.
    """
    from fgc_sim.evaluation.config import PROTOCOLS

    if not parts:
        raise ValueError("nothing to merge")
    first_source, first = parts[0]
    common = [p for p in first["config"]["protocols"] if all(p in res["config"]["protocols"] for _, res in parts)]
    if not common:
        ran = "; ".join(f"{source}: {', '.join(res['config']['protocols'])}" for source, res in parts)
        raise ValueError(f"the runs share no protocol ({ran})")
    dropped = set(PROTOCOLS) - set(common)
    # objects_info describes the objects a run used (it differs between protocols): merged below
    keys = [k for k in first["config"] if k not in {"policies", "protocols", "objects_info", *dropped}]
    config = {k: v for k, v in first["config"].items() if k not in dropped}
    config |= {"policies": [], "protocols": common, "objects_info": {}}
    out: dict[str, Any] = {"format": FORMAT, "partial": False, "config": config, "policies": []}
    seen: set[str] = set()
    for source, res in parts:
        if res.get("format") != FORMAT:
            raise ValueError(f"{source}: not an fgc-sim-eval results file (format {res.get('format')!r})")
        for k in keys:
            if res["config"].get(k) != first["config"].get(k):
                raise ValueError(
                    f"{source}: setting {k!r} differs from {first_source}: "
                    f"{res['config'].get(k)!r} vs {first['config'].get(k)!r}"
                )
        for object_id, info in (res["config"].get("objects_info") or {}).items():
            if config["objects_info"].setdefault(object_id, info) != info:
                raise ValueError(f"{source}: object {object_id} differs from an earlier run's ({info!r})")
        out["partial"] = out["partial"] or bool(res.get("partial"))
        for spec, entry in zip(res["config"]["policies"], res["policies"]):
            if entry["label"] in seen:
                continue
            seen.add(entry["label"])
            config["policies"].append(spec)
            out["policies"].append({k: v for k, v in entry.items() if k not in dropped})
    config["objects_info"] = config["objects_info"] or first["config"].get("objects_info")
    return out

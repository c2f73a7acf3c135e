"""fgc-sim-eval: run the paper's grasping protocols on a policy and write its tables.

    fgc-sim-eval --labels hpm                        # Table 2 + Table 3 for fgc-hpm
    fgc-sim-eval --compare fcm hpm                   # fgc-fcm vs fgc-hpm side by side
    fgc-sim-eval --policy mypkg.mod:MyPolicy --protocol clutter --video
    fgc-sim-eval --policy oracle --quick             # smoke test: a few attempts
    fgc-sim-eval --policy oracle --benchmark real    # the shipped YCB scans: 42 objects, 4 scenes
    fgc-sim-eval --resume runs/eval/fgc-hpm          # finish an interrupted run
    fgc-sim-eval --labels hpm --backend ray --ray-address auto   # on a Ray cluster (docs/scaling.md)

Outputs in --out (default runs/eval/<policy>): records.jsonl (every attempt as it
finishes), results.json, run.json, table_single.md, table_clutter.md, summary.md,
success.png (and MP4s with --video, graspnetAPI-style plan files with --dump). A folder
that is not empty is refused unless --overwrite (start again) or --resume (continue).
Ctrl-C or SIGTERM stops the run with partial results (exit 130 / 143); a broken policy
or object stops it before anything is written (exit 2); a run in which every attempt of
a policy crashed exits 1. See docs/protocol.md.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from pathlib import Path
from typing import Any

from fgc_sim.cli.common import (
    EXIT_ALL_CRASHED,
    UsageError,
    add_backend_flags,
    check_out_dir,
    command,
    fail,
    make_out_dir,
    make_parser,
    open_backend,
    positive_int,
    remove_outputs,
)

LABEL_SETS = ("fcm", "hpm")
#: Policy family whose -fcm / -hpm variants --labels picks when --policy is not given.
DEFAULT_FAMILY = "fgc"
QUICK_SINGLE = (2, 2)  # objects, attempts per object
QUICK_CLUTTER = (1, 1)  # scenes, attempts per scene
PROG = "fgc-sim-eval"
#: Where outputs go without --out (git-ignored: a default run never touches the committed eval/ tables).
DEFAULT_OUT_ROOT = Path("runs") / "eval"
SELECTIONS = ("top1", "reachable")
DEFAULT_SELECTION_K = 10
#: Flags that shape the results: --resume takes them from the interrupted run instead.
RESULT_FLAGS = (
    "policy",
    "labels",
    "compare",
    "policy_arg",
    "protocol",
    "objects",
    "scenes",
    "attempts",
    "episode",
    "strict",
    "seed",
    "quick",
    "objects_dir",
    "selection",
    "selection_k",
    "video",
    "dump",
)
#: Exit status of a run stopped by a signal (the shell's 128 + signal number).
SIGNAL_EXIT = {"SIGINT": 130, "SIGTERM": 143}


def _parser() -> argparse.ArgumentParser:
    p = make_parser(PROG, __doc__)
    who = p.add_argument_group("what to evaluate")
    who.add_argument(
        "--policy",
        metavar="NAME",
        help="registered policy name (see --list-policies), an entry point of group "
        "'fgc_sim.policies', or 'module:Class'. Without it: derived from --labels "
        "(hpm -> fgc-hpm, fcm -> fgc-fcm). With --labels, NAME-<labels> is used",
    )
    who.add_argument(
        "--labels", choices=LABEL_SETS, help="grasp-label set the policy was trained on (picks fgc-hpm / fgc-fcm)"
    )
    who.add_argument(
        "--compare",
        nargs="+",
        metavar="A",
        help="several policies side by side: label sets (fcm, hpm -> fgc-fcm, fgc-hpm; or "
        "--policy's family) or policy names",
    )
    who.add_argument(
        "--policy-arg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="keyword argument for the policy constructor (VALUE parsed as JSON if it can be); repeatable; "
        "name=... also labels the policy in the tables",
    )
    who.add_argument("--list-policies", action="store_true", help="print the registered policy names and exit")
    how = p.add_argument_group("protocol")
    how.add_argument(
        "--protocol", choices=("single", "clutter", "all"), default="all", help="which of the paper's protocols to run"
    )
    how.add_argument(
        "--benchmark",
        choices=("paper", "real"),
        default="paper",
        help="paper: the paper's 8 objects and 4 scenes (envs/single.toml, clutter-*.toml; the shipped YCB "
        "scan where an id has one, else a stand-in); real: the shipped YCB scans only (envs/real-single.toml, "
        "real-clutter-*.toml)",
    )
    how.add_argument(
        "--objects", nargs="+", metavar="ID", help="single: a subset of object ids (default: the benchmark's set)"
    )
    how.add_argument(
        "--standins",
        action="store_true",
        help="use the procedural stand-in for ids that also have a shipped YCB scan (banana 5, apple 12)",
    )
    how.add_argument(
        "--scenes",
        nargs="+",
        metavar="SCENE",
        help="clutter: a subset of scenes: clutter-1 .. clutter-4 (or 1 .. 4), or scene .toml files "
        "(default: all four)",
    )
    how.add_argument(
        "--attempts",
        type=positive_int,
        metavar="N",
        help="attempts per object / per scene (default: the TOML's, 30 and 10)",
    )
    how.add_argument(
        "--episode",
        choices=("paper", "vgn"),
        default="paper",
        help="clutter episode: paper = 5 rounds; vgn = until clear or 2 consecutive failures (adds GSR and DR columns)",
    )
    how.add_argument("--strict", action="store_true", help="success also needs the object to survive a shake")
    how.add_argument(
        "--noise-free",
        action="store_true",
        help="switch off the [uncertainty] of envs/world.toml (depth noise, calibration and pose errors, "
        "mass / friction spread); see docs/physics.md",
    )
    how.add_argument("--seed", type=int, default=0, help="master seed; every attempt's seeds derive from it")
    how.add_argument(
        "--quick",
        action="store_true",
        help=f"smoke test: {QUICK_SINGLE[0]} objects x {QUICK_SINGLE[1]} attempts, "
        f"{QUICK_CLUTTER[0]} scene x {QUICK_CLUTTER[1]} attempt (unless set explicitly)",
    )
    how.add_argument(
        "--objects-dir",
        metavar="DIR",
        help="GraspNet-1Billion models/ folder: load the real meshes under the same ids; an objects.toml beside "
        "them gives names and masses (format: fgc_sim/sim/objects/manifest.py), else masses are estimated",
    )
    how.add_argument(
        "--selection",
        choices=SELECTIONS,
        default="top1",
        help="which planned row the arm executes: top1 = the best-scored one (the paper); reachable = the best "
        "of the first --selection-k rows that passes the executor's IK and collision pre-check",
    )
    how.add_argument(
        "--selection-k",
        type=positive_int,
        metavar="K",
        help=f"rows --selection reachable may try (default {DEFAULT_SELECTION_K})",
    )
    run = p.add_argument_group("running")
    run.add_argument(
        "--workers",
        type=positive_int,
        metavar="N",
        help="worker processes (1 runs in this process; with --backend ray, Ray actors); default: the cores "
        "this process may use, or the CPUs of the cluster at --ray-address",
    )
    add_backend_flags(run)
    run.add_argument("--out", metavar="DIR", help=f"output folder (default {DEFAULT_OUT_ROOT}/<policy>)")
    run.add_argument(
        "--overwrite", action="store_true", help="replace the results in a non-empty --out (its other files stay)"
    )
    run.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the interrupted run in DIR: its settings come from DIR/records.jsonl, only the "
        "missing attempts run; only --workers, --backend, --ray-address and --no-progress may be given with it",
    )
    run.add_argument(
        "--video",
        nargs="?",
        const="",
        default=None,
        metavar="DIR",
        help="MP4s of the first attempt per object / scene: benchmark and side camera, captioned "
        "(folder without DIR: <out>/videos)",
    )
    run.add_argument(
        "--dump",
        metavar="DIR",
        help="write every plan in graspnetAPI's dump layout: DIR/<policy>/<attempt>/realsense/<round>.npy, "
        "(N, 17) rows in the camera frame",
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument(
        "--merge",
        nargs="+",
        metavar="DIR",
        help="run nothing: write side-by-side tables (into --out) of the policies in these "
        "earlier output folders, which must share every protocol setting (the protocols all of them ran are kept)",
    )
    return p


build_parser = _parser  # the name every fgc-sim command's parser has


def _known(name: str) -> bool:
    from fgc_sim.policies import registry

    return name in registry.available()


def policy_name(policy: str | None, labels: str | None) -> str:
    """The registry name meant by ``--policy`` and ``--labels``."""
    if policy is None:
        return f"{DEFAULT_FAMILY}-{labels or 'hpm'}"
    if labels is None:
        return policy
    if any(policy.endswith(f"-{s}") for s in LABEL_SETS):
        if policy.endswith(f"-{labels}"):
            return policy
        raise UsageError(f"--policy {policy} and --labels {labels} disagree")
    if ":" in policy:
        raise UsageError(f"--labels cannot be applied to {policy!r}; pass the label set as --policy-arg instead")
    candidate = f"{policy}-{labels}"
    if not _known(candidate):
        raise UsageError(f"policy {policy!r} has no {labels!r} variant ({candidate!r} is not registered)")
    return candidate


def parse_policy_args(items: list[str]) -> tuple[tuple[str, Any], ...]:
    """``--policy-arg KEY=VALUE`` items as sorted (key, value) pairs, VALUE parsed as JSON where it can be."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--policy-arg expects KEY=VALUE, got {item!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return tuple(sorted(out.items()))


def policy_specs(args: argparse.Namespace):
    from fgc_sim.evaluation.config import PolicySpec

    kwargs = parse_policy_args(args.policy_arg)
    if args.compare:
        if args.labels:
            raise UsageError("--labels and --compare do not go together; list the label sets in --compare")
        if args.policy and not any(item in LABEL_SETS for item in args.compare):
            raise UsageError(
                "with --compare, --policy names the family of the label sets (e.g. --policy graspnet "
                "--compare fcm hpm); list policy names in --compare itself"
            )
        names = [policy_name(args.policy, item) if item in LABEL_SETS else item for item in args.compare]
    else:
        names = [policy_name(args.policy, args.labels)]
    if len(set(names)) != len(names):
        raise UsageError(f"--compare lists a policy twice: {' '.join(names)}")
    # --policy-arg name=... labels the policy in the tables (as in fgc-sim-ap); it names one policy only.
    label = dict(kwargs).get("name")
    if label is not None and len(names) > 1:
        raise UsageError("--policy-arg name=... labels a single policy; it cannot go with --compare of several")
    selection = getattr(args, "selection", "top1")
    k_given = getattr(args, "selection_k", None)
    if selection == "top1" and k_given is not None:
        raise UsageError("--selection-k applies to --selection reachable only")
    k = 1 if selection == "top1" else (k_given or DEFAULT_SELECTION_K)
    suffix = "" if selection == "top1" else f"-reachable{k}"
    return tuple(
        PolicySpec((name + suffix) if label is None else str(label), name, kwargs, selection=selection, selection_k=k)
        for name in names
    )


def _check_policies(specs) -> None:
    from fgc_sim.policies import registry

    for spec in specs:
        try:
            registry.resolve(spec.name)
        except (KeyError, ImportError, ValueError) as exc:
            msg = exc.args[0] if exc.args else str(exc)
            raise UsageError(f"cannot load policy {spec.name!r}: {msg}") from None


def _parse_objects(values: list[str] | None) -> list[int] | None:
    if not values:
        return None
    out = []
    for v in values:
        for part in v.split(","):
            if not part.strip():
                continue
            try:
                out.append(int(part))
            except ValueError:
                raise UsageError(f"--objects: {part!r} is not an object id") from None
    return out


def _check_model_folder(object_id: int, objects_dir: str) -> None:
    from fgc_sim.sim.objects.manifest import read_manifest

    entry = read_manifest(objects_dir).get(object_id)
    path = (
        Path(objects_dir) / entry.mesh if entry is not None and entry.mesh else Path(objects_dir) / f"{object_id:03d}"
    )
    if not path.exists():
        raise UsageError(f"--objects: object {object_id}: {path} does not exist in --objects-dir")


def object_info(ids: list[int], objects_dir: str | None, standins: bool) -> tuple[tuple[int, dict[str, Any]], ...]:
    """(id, name / origin / mass / mass source) of every object, in id order; an unknown id is a usage error."""
    from fgc_sim.sim.objects.asset import identify_object

    out = []
    for object_id in sorted(set(ids)):
        try:
            who = identify_object(object_id, objects_dir, standins)
            if who.origin == "external":
                assert objects_dir is not None  # "external" is an objects_dir model
                _check_model_folder(object_id, objects_dir)
            out.append((object_id, who.as_dict()))
        except KeyError as exc:
            raise UsageError(f"object {object_id}: {exc.args[0]}") from None
        except ValueError as exc:  # a malformed objects.toml
            raise UsageError(str(exc)) from None
    return tuple(out)


def _scene_names(values: list[str] | None) -> list[str] | None:
    if not values:
        return None
    out = []
    for v in values:
        for part in v.split(","):
            part = part.strip()
            if part:
                out.append(f"clutter-{part}" if part.isdigit() else part)
    return out


def build_config(args: argparse.Namespace):
    from fgc_sim.evaluation import paper
    from fgc_sim.evaluation.config import EvalConfig, SceneSpec

    protocols = ("single", "clutter") if args.protocol == "all" else (args.protocol,)
    objects_dir = str(Path(args.objects_dir).expanduser()) if args.objects_dir else None
    if objects_dir and not Path(objects_dir).is_dir():
        what = "does not exist" if not Path(objects_dir).exists() else "is not a folder"
        raise UsageError(f"--objects-dir {objects_dir}: {what}")
    single_definition, benchmark_scenes = paper.BENCHMARKS[args.benchmark]
    default_objects, default_attempts = paper.single_defaults(single_definition)
    objects = _parse_objects(args.objects)
    if objects is None:
        objects = list(default_objects[: QUICK_SINGLE[0]] if args.quick else default_objects)
    attempts_single = args.attempts or (QUICK_SINGLE[1] if args.quick else default_attempts)
    names = _scene_names(args.scenes)
    if names is None:
        names = list(benchmark_scenes[: QUICK_CLUTTER[0]] if args.quick else benchmark_scenes)
    scenes = []
    for name in names if "clutter" in protocols else []:
        try:
            objs, attempts, rounds = paper.clutter_defaults(name)
        except (FileNotFoundError, ValueError) as exc:
            raise UsageError(f"--scenes: {exc}") from None
        attempts = args.attempts or (QUICK_CLUTTER[1] if args.quick else attempts)
        scenes.append(SceneSpec(name, tuple(objs), attempts, rounds))
    if args.seed < 0:
        raise UsageError("--seed must be >= 0")
    used = (objects if "single" in protocols else []) + [i for s in scenes for i in s.objects]
    return EvalConfig(
        policies=policy_specs(args),
        protocols=protocols,
        objects=tuple(objects) if "single" in protocols else (),
        attempts_single=attempts_single,
        scenes=tuple(scenes),
        episode=args.episode,
        strict=args.strict,
        noise_free=args.noise_free,
        seed=args.seed,
        objects_dir=objects_dir,
        quick=args.quick,
        standins=args.standins,
        object_info=object_info(used, objects_dir, args.standins),
    )


def default_out(config) -> Path:
    labels = [p.label for p in config.policies]
    from fgc_sim.evaluation.config import safe_name

    return DEFAULT_OUT_ROOT / safe_name("_vs_".join(labels))


def _print_headline(results: dict[str, Any], out: Path) -> None:
    from fgc_sim.evaluation.report import NOT_RUN, ci, pct

    for p in results["policies"]:
        parts = []
        for protocol in ("single", "clutter"):
            if protocol in p:
                a = p[protocol]["aggregate"]["all"]
                if not a["attempts"]:
                    parts.append(f"{protocol} {NOT_RUN}")
                    continue
                parts.append(f"{protocol} {pct(a['rate'])} {ci(a['ci95'])} over {a['attempts']} attempts")
                crashed = a["reasons"].get("crashed", 0)
                if crashed:
                    parts.append(f"{crashed} crashed {'attempts' if protocol == 'single' else 'rounds'}")
        print(f"{p['label']}: " + "; ".join(parts))
    print(f"wrote {out / 'summary.md'} (results.json, records.jsonl, tables, success.png)")


def all_crashed(results: dict[str, Any]) -> list[tuple[str, str]]:
    """(label, first crash detail) of every policy none of whose attempts or rounds got past a crash."""
    out = []
    for p in results["policies"]:
        outcomes: list[str | None] = []
        details: list[str] = []
        for protocol in ("single", "clutter"):
            for r in p.get(protocol, {}).get("records", []):
                if protocol == "single":
                    outcomes.append(r.get("outcome"))
                    details.append(r.get("detail", ""))
                else:
                    rounds = r.get("rounds", [])
                    outcomes += [rd.get("outcome") for rd in rounds]
                    details += [rd.get("detail", "") for rd in rounds]
                    if r.get("end") == "crashed" and not rounds:  # set-up crash: counted, not skipped
                        outcomes.append("crashed")
                        details.append(r.get("detail", ""))
        if outcomes and all(o == "crashed" for o in outcomes):
            out.append((p["label"], next((d for d in details if d), "no detail recorded")))
    return out


def merge_folders(folders: list[str], out_arg: str | None, overwrite: bool, argv: list[str]) -> int:
    """``--merge``: tables of several earlier runs side by side, without running anything."""
    from fgc_sim.evaluation import results as res
    from fgc_sim.evaluation.evaluate import OUTPUT_FILES, write_outputs

    if out_arg is None:
        raise UsageError("--merge needs --out")
    out = check_out_dir(out_arg, overwrite=overwrite)
    parts = []
    for folder in folders:
        path = Path(folder) / "results.json"
        if not path.is_file():
            raise UsageError(f"--merge: {path} not found (run fgc-sim-eval --out {folder} first)")
        try:
            parts.append((str(folder), res.load(path)))
        except (OSError, ValueError) as exc:
            raise UsageError(f"--merge: {path} is not readable JSON ({exc})") from None
    try:
        merged = res.merge(parts)
    except (ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"cannot merge: {exc}") from None
    run_info = {"command": shlex.join([PROG, *argv]), "merged_from": [str(f) for f in folders]}
    make_out_dir(out)
    if overwrite:
        remove_outputs(out, OUTPUT_FILES)
    write_outputs(merged, run_info, out)
    _print_headline(merged, out)
    return 0


def _resume_config(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """The interrupted run's configuration (from DIR/records.jsonl); result flags given with --resume are refused."""
    from fgc_sim.evaluation.config import EvalConfig
    from fgc_sim.evaluation.evaluate import read_header
    from fgc_sim.evaluation.records import RecordLogError

    if args.overwrite:
        raise UsageError("--resume continues a run and --overwrite starts one again: pick one")
    given = [f for f in RESULT_FLAGS if getattr(args, f) != parser.get_default(f)]
    if given:
        flags = ", ".join("--" + f.replace("_", "-") for f in given)
        raise UsageError(f"--resume takes every setting from the interrupted run; drop {flags}")
    if args.out is not None and Path(args.out) != Path(args.resume):
        raise UsageError(f"--resume {args.resume} and --out {args.out} name different folders")
    folder = Path(args.resume).expanduser()
    if not folder.is_dir():
        raise UsageError(f"--resume {folder}: no such folder")
    try:
        return EvalConfig.from_dict(read_header(folder)["config"])
    except (RecordLogError, KeyError, TypeError, ValueError) as exc:
        raise UsageError(f"--resume {folder}: {exc}") from None


def _output_folders(args: argparse.Namespace, out: Path) -> tuple[Path | None, Path | None]:
    """(video folder, dump folder) of a new run, checked like --out (a resumed run keeps its own)."""
    video_dir = dump_dir = None
    if args.video is not None:
        video_dir = check_out_dir(args.video, flag="--video", overwrite=args.overwrite) if args.video else None
        video_dir = video_dir or out / "videos"
    if args.dump is not None:
        dump_dir = check_out_dir(args.dump, flag="--dump", overwrite=args.overwrite)
    return video_dir, dump_dir


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _parser()
    args = parser.parse_args(argv)
    if args.list_policies:
        from fgc_sim.policies import registry

        print("\n".join(registry.available()))
        return 0
    if args.merge:
        return merge_folders(args.merge, args.out, args.overwrite, argv)
    if os.getcwd() not in sys.path and "" not in sys.path:
        # --policy mymodule:MyPolicy from the current folder (spawned workers inherit it)
        sys.path.insert(0, os.getcwd())
    import fgc_sim  # noqa: F401  (MUJOCO_GL before mujoco is imported anywhere)
    from fgc_sim.evaluation.preflight import PreflightError, close_policies, preflight

    resume = args.resume is not None
    if resume:
        config = _resume_config(args, parser)
        out = check_out_dir(args.resume, flag="--resume", allow_existing=True)
        video_dir = dump_dir = None  # the run's own, from records.jsonl
    else:
        config = build_config(args)
        out = check_out_dir(args.out or default_out(config), overwrite=args.overwrite)
        video_dir, dump_dir = _output_folders(args, out)
    _check_policies(config.policies)
    try:
        checked, policies = preflight(config)
    except PreflightError as exc:
        raise UsageError(str(exc)) from None
    if resume and checked.as_dict() != config.as_dict():
        close_policies(policies)
        raise UsageError(f"--resume {out}: a policy's privileged declaration changed since the run started")
    config = checked
    from fgc_sim.evaluation.runner import defer_signals

    with defer_signals() as late:  # from here on a signal ends the run cleanly, never mid-write
        status = _run_checked(args, argv, config, out, policies, video_dir, dump_dir, resume)
    if late and status == 0:  # the signal came after the last attempt: the outputs are complete
        print(f"{late[-1]} received after the last attempt: the results in {out} are complete", file=sys.stderr)
        return SIGNAL_EXIT.get(late[-1], 130)
    return status


def _run_checked(
    args: argparse.Namespace,
    argv: list[str],
    config: Any,
    out: Path,
    policies: dict[int, Any],
    video_dir: Path | None,
    dump_dir: Path | None,
    resume: bool,
) -> int:
    """Run a pre-flighted configuration and write its outputs; the exit status."""
    from fgc_sim.evaluation.evaluate import OUTPUT_FILES, evaluate
    from fgc_sim.evaluation.preflight import close_policies
    from fgc_sim.evaluation.records import RecordLogError
    from fgc_sim.parallel.backend import InProcess

    try:
        backend = open_backend(args, args.workers)
    except UsageError:
        close_policies(policies)
        raise
    make_out_dir(out)
    if args.overwrite:
        remove_outputs(out, OUTPUT_FILES)
    cmd = shlex.join([PROG, *argv])
    in_process = isinstance(backend, InProcess)  # the pre-flight's instances run the jobs (and are closed by the run)
    if not in_process:
        close_policies(policies)
    try:
        results, run_info = evaluate(
            config,
            out,
            workers=backend.workers,
            backend=backend,
            video_dir=video_dir,
            dump_dir=dump_dir,
            progress=not args.no_progress,
            command=cmd,
            resume=resume,
            policies=policies if in_process else None,
        )
    except RecordLogError as exc:  # --resume: the log does not fit the run (checked before anything is written)
        raise UsageError(f"--resume {out}: {exc}") from None
    finally:
        backend.close()
    _print_headline(results, out)
    for err in run_info["video_errors"]:
        print(f"warning: video not written: {err}", file=sys.stderr)
    if results["partial"]:
        signal_name = run_info.get("interrupted") or "SIGINT"
        print(
            f"interrupted ({signal_name}): partial results ({run_info['attempts_done']}/{run_info['attempts_planned']} "
            f"attempts) in {out}; continue with: {PROG} --resume {shlex.quote(str(out))}",
            file=sys.stderr,
        )
        return SIGNAL_EXIT.get(signal_name, 130)
    broken = all_crashed(results)
    for label, detail in broken:
        fail(PROG, f"every attempt of {label} crashed; first: {detail}", EXIT_ALL_CRASHED)
    return EXIT_ALL_CRASHED if broken else 0


def _ignore_signals_until_exit() -> None:
    """After ``main`` returns the outputs are complete (or a partial run says so): a SIGINT or
    SIGTERM during the interpreter's shutdown, which can take seconds under load, would only
    turn the exit status into the signal's; as a script it is ignored from here on."""
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


if __name__ == "__main__":
    exit_status = main()
    _ignore_signals_until_exit()
    sys.exit(exit_status)

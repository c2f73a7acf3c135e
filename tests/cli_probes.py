"""Bad inputs walked through every fgc-sim command: each must stop with exit 2, one line on stderr, nothing written.

    python tests/cli_probes.py --write docs/probes.md     # the probe table in the docs

``tests/test_cli_probes.py`` runs the same probes and asserts the rule; this script writes
what they printed into ``docs/probes.md``. Each probe runs the console script's ``main``
in this process (as ``pip``'s entry point calls it) inside a scratch folder holding the
broken inputs: missing, empty, truncated and non-torch checkpoints, GraspNet ``models/``
folders with a missing, an empty and a corrupt mesh, a file where a folder is wanted, a
non-empty output folder.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import os
import shlex
import sys
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: Placeholder for the scratch folder in messages and command lines (its real path changes every run).
TMP = "<tmp>"
#: A path root may "write" by permission bits but where no folder can be made.
PROC_OUT = "/proc/fgc-sim-probe"


@dataclass(frozen=True)
class Probe:
    command: str  # console script, e.g. "fgc-sim-eval"
    what: str  # the bad input, in words
    argv: tuple[str, ...]  # "{tmp}" stands for the scratch folder
    expect: int = 2
    #: Modules the probe runs without, as if not installed (e.g. the optional ``ray``).
    hide: tuple[str, ...] = ()
    #: Environment variables set while the probe runs (e.g. the ranks torchrun sets).
    env: tuple[tuple[str, str], ...] = ()


def _eval(what: str, *argv: str, expect: int = 2) -> Probe:
    """An fgc-sim-eval probe: one single-object attempt in this process unless ``argv`` says otherwise."""
    base = {"--protocol": "single", "--objects": "5", "--attempts": "1", "--workers": "1", "--out": "{tmp}/eval_out"}
    extra = [x for flag, value in base.items() if flag not in argv for x in (flag, value)]
    return Probe("fgc-sim-eval", what, (*argv, *extra, "--no-progress"), expect)


class ExplodingPolicy:
    """Builds fine, fails at every plan: the run records each crash and exits 1 (not 0)."""

    name = "exploding"

    def plan(self, observation):
        raise RuntimeError("plan() exploded on purpose")


PROBES: tuple[Probe, ...] = (
    # fgc-sim-eval: policies
    _eval("unknown policy name", "--policy", "no-such-policy"),
    _eval("module:Class that does not import", "--policy", "no_such_module:Policy"),
    _eval("missing checkpoint", "--policy", "network", "--policy-arg", "checkpoint={tmp}/missing.pt"),
    _eval("empty checkpoint (0 bytes)", "--policy", "network", "--policy-arg", "checkpoint={tmp}/empty.pt"),
    _eval("truncated checkpoint", "--policy", "network", "--policy-arg", "checkpoint={tmp}/truncated.pt"),
    _eval("checkpoint that is a text file", "--policy", "network", "--policy-arg", "checkpoint={tmp}/text.pt"),
    _eval(
        "ensemble of checkpoints of two configurations",
        "--policy",
        "network",
        "--policy-arg",
        'checkpoint=["{tmp}/fgc-hpm.pt", "{tmp}/fgc-wide-hpm.pt"]',
    ),
    _eval("misspelt --policy-arg key", "--policy", "random", "--policy-arg", "num_grasp=5"),
    _eval("--policy-arg without =", "--policy", "random", "--policy-arg", "num_grasps"),
    _eval("--policy and --labels disagree", "--policy", "fgc-fcm", "--labels", "hpm"),
    _eval("unknown --labels", "--labels", "xyz"),
    # fgc-sim-eval: objects and scenes
    _eval("--objects-dir that does not exist", "--policy", "random", "--objects-dir", "{tmp}/nothing"),
    _eval("--objects-dir without the object's folder", "--policy", "random", "--objects-dir", "{tmp}/models_missing"),
    _eval("--objects-dir with an empty mesh", "--policy", "random", "--objects-dir", "{tmp}/models_empty"),
    _eval("--objects-dir with a corrupt mesh", "--policy", "random", "--objects-dir", "{tmp}/models_corrupt"),
    Probe(
        "fgc-sim-eval", "object id without a stand-in", ("--policy", "random", "--objects", "999", "--out", "{tmp}/o")
    ),
    Probe("fgc-sim-eval", "object id that is not a number", ("--policy", "random", "--objects", "banana")),
    Probe("fgc-sim-eval", "unknown clutter scene", ("--policy", "random", "--protocol", "clutter", "--scenes", "9")),
    _eval("--attempts 0", "--policy", "random", "--attempts", "0"),
    _eval("--workers 0", "--policy", "random", "--workers", "0"),
    Probe(
        "fgc-sim-eval",
        "--backend ray without Ray installed",
        _eval("", "--policy", "random", "--backend", "ray").argv,
        hide=("ray",),
    ),
    _eval("--ray-address that is not one", "--policy", "random", "--ray-address", "my cluster"),
    _eval("--ray-address where no cluster answers", "--policy", "random", "--ray-address", "127.0.0.1:1"),
    _eval("negative --seed", "--policy", "random", "--seed", "-1"),
    _eval("--selection-k without --selection reachable", "--policy", "random", "--selection-k", "3"),
    _eval("unknown flag", "--policy", "random", "--no-such-flag"),
    _eval("policy that fails at every plan (runs, then exit 1)", "--policy", "cli_probes:ExplodingPolicy", expect=1),
    # fgc-sim-eval: output folders
    _eval("--out is a file", "--policy", "random", "--out", "{tmp}/afile"),
    _eval("--out under a file", "--policy", "random", "--out", "{tmp}/afile/sub"),
    _eval("--out in /proc", "--policy", "random", "--out", PROC_OUT),
    _eval("--out not empty (no --overwrite)", "--policy", "random", "--out", "{tmp}/full"),
    _eval("--video folder is a file", "--policy", "random", "--video", "{tmp}/afile"),
    _eval("--dump folder is a file", "--policy", "random", "--dump", "{tmp}/afile"),
    Probe("fgc-sim-eval", "--resume of a folder that does not exist", ("--resume", "{tmp}/nothing")),
    Probe("fgc-sim-eval", "--resume of a folder without records.jsonl", ("--resume", "{tmp}/full")),
    Probe("fgc-sim-eval", "--resume with a result flag", ("--resume", "{tmp}/full", "--labels", "hpm")),
    Probe("fgc-sim-eval", "--resume with --overwrite", ("--resume", "{tmp}/full", "--overwrite")),
    Probe("fgc-sim-eval", "--merge without --out", ("--merge", "{tmp}/full")),
    Probe("fgc-sim-eval", "--merge of a folder without results", ("--merge", "{tmp}/full", "--out", "{tmp}/m")),
    # fgc-sim-label
    Probe("fgc-sim-label", "object id without a stand-in", ("--objects", "999", "--out", "{tmp}/l")),
    Probe("fgc-sim-label", "mesh file that does not exist", ("--objects", "{tmp}/missing.obj", "--out", "{tmp}/l")),
    Probe("fgc-sim-label", "corrupt mesh file", ("--objects", "{tmp}/garbage.obj", "--out", "{tmp}/l")),
    Probe(
        "fgc-sim-label", "corrupt mesh in --objects-dir", ("--objects", "5", "--objects-dir", "{tmp}/models_corrupt")
    ),
    Probe("fgc-sim-label", "--density 0", ("--objects", "5", "--density", "0")),
    Probe("fgc-sim-label", "--out is a file", ("--objects", "5", "--out", "{tmp}/afile")),
    Probe("fgc-sim-label", "--out not empty (no --overwrite)", ("--objects", "5", "--out", "{tmp}/full")),
    Probe("fgc-sim-label", "--workers 0", ("--objects", "5", "--workers", "0")),
    Probe(
        "fgc-sim-label", "--backend ray without Ray installed", ("--objects", "5", "--backend", "ray"), hide=("ray",)
    ),
    Probe("fgc-sim-label", "--ray-address that is not one", ("--objects", "5", "--ray-address", "headnode")),
    # fgc-sim-scene
    Probe("fgc-sim-scene", "unknown scene", ("--scene", "clutter-9", "--out", "{tmp}/s")),
    Probe("fgc-sim-scene", "scene file that is not TOML", ("--scene", "{tmp}/garbage.obj", "--out", "{tmp}/s")),
    Probe("fgc-sim-scene", "object id without a stand-in", ("--objects", "999", "--out", "{tmp}/s")),
    Probe("fgc-sim-scene", "--objects-dir that does not exist", ("--objects-dir", "{tmp}/nothing", "--out", "{tmp}/s")),
    Probe(
        "fgc-sim-scene", "missing mesh in --objects-dir", ("--objects-dir", "{tmp}/models_missing", "--out", "{tmp}/s")
    ),
    Probe(
        "fgc-sim-scene", "corrupt mesh in --objects-dir", ("--objects-dir", "{tmp}/models_corrupt", "--out", "{tmp}/s")
    ),
    Probe("fgc-sim-scene", "--out is a file", ("--out", "{tmp}/afile")),
    Probe("fgc-sim-scene", "--out in /proc", ("--out", PROC_OUT)),
    Probe("fgc-sim-scene", "--out not empty (no --overwrite)", ("--out", "{tmp}/full")),
    # fgc-sim-dataset
    Probe("fgc-sim-dataset", "--out is a file", ("--out", "{tmp}/afile")),
    Probe("fgc-sim-dataset", "--train-scenes 0", ("--out", "{tmp}/d", "--train-scenes", "0")),
    Probe("fgc-sim-dataset", "--objects-per-scene MIN > MAX", ("--out", "{tmp}/d", "--objects-per-scene", "5", "3")),
    Probe("fgc-sim-dataset", "unknown split", ("--out", "{tmp}/d", "--splits", "test_unseen")),
    Probe("fgc-sim-dataset", "--workers 0", ("--out", "{tmp}/d", "--workers", "0")),
    Probe(
        "fgc-sim-dataset", "negative --extra-train-per-family", ("--out", "{tmp}/d", "--extra-train-per-family", "-1")
    ),
    Probe(
        "fgc-sim-dataset",
        "--scan-variants without --real-objects",
        ("--out", "{tmp}/d", "--scan-variants", "2"),
    ),
    Probe("fgc-sim-dataset", "no --out", ()),
    Probe(
        "fgc-sim-dataset",
        "--backend ray without Ray installed",
        ("--out", "{tmp}/d", "--backend", "ray"),
        hide=("ray",),
    ),
    Probe("fgc-sim-dataset", "--ray-address with port 0", ("--out", "{tmp}/d", "--ray-address", "10.0.0.1:0")),
    # fgc-sim-train
    Probe(
        "fgc-sim-train",
        "--batch-size 3 under torchrun with 2 processes",
        ("--data", "{tmp}/fakedata", "--out", "{tmp}/t", "--batch-size", "3"),
        env=(("RANK", "0"), ("WORLD_SIZE", "2"), ("LOCAL_RANK", "0"), ("LOCAL_WORLD_SIZE", "2")),
    ),
    Probe("fgc-sim-train", "--data that does not exist", ("--data", "{tmp}/nothing", "--out", "{tmp}/t")),
    Probe("fgc-sim-train", "--out is a file", ("--data", "{tmp}/fakedata", "--out", "{tmp}/afile")),
    Probe("fgc-sim-train", "--epochs not a number", ("--epochs", "many", "--out", "{tmp}/t")),
    Probe("fgc-sim-train", "unknown --model", ("--model", "resnet", "--out", "{tmp}/t")),
    Probe("fgc-sim-train", "no --out", ("--data", "{tmp}/fakedata")),
    Probe(
        "fgc-sim-train",
        "negative --snapshot-every",
        ("--data", "{tmp}/fakedata", "--out", "{tmp}/t", "--snapshot-every", "-1"),
    ),
    Probe(
        "fgc-sim-train",
        "zero --score-rank-temperature",
        ("--data", "{tmp}/fakedata", "--out", "{tmp}/t", "--score-rank-temperature", "0"),
    ),
    # fgc-sim-ap
    Probe("fgc-sim-ap", "--data that does not exist", ("--data", "{tmp}/nothing", "--policy", "random")),
    Probe("fgc-sim-ap", "--data without dataset.json", ("--data", "{tmp}/full", "--policy", "random")),
    Probe(
        "fgc-sim-ap", "unknown policy", ("--data", "{tmp}/fakedata", "--policy", "no-such-policy", "--out", "{tmp}/a")
    ),
    Probe(
        "fgc-sim-ap",
        "truncated checkpoint",
        ("--data", "{tmp}/fakedata", "--policy", "network", "--policy-arg", "checkpoint={tmp}/truncated.pt"),
    ),
    Probe(
        "fgc-sim-ap",
        "misspelt --policy-arg key",
        ("--data", "{tmp}/fakedata", "--policy", "random", "--policy-arg", "num_grasp=5", "--out", "{tmp}/a"),
    ),
    Probe("fgc-sim-ap", "--max-views 0", ("--data", "{tmp}/fakedata", "--policy", "random", "--max-views", "0")),
    Probe("fgc-sim-ap", "--out is a file", ("--data", "{tmp}/fakedata", "--policy", "random", "--out", "{tmp}/afile")),
    Probe(
        "fgc-sim-ap",
        "--out not empty (no --overwrite/--keep)",
        ("--data", "{tmp}/fakedata", "--policy", "random", "--out", "{tmp}/full"),
    ),
    # fgc-sim-physics-sweep
    Probe("fgc-sim-physics-sweep", "unknown setting", ("--settings", "mu_9", "--out", "{tmp}/sw")),
    Probe("fgc-sim-physics-sweep", "--seeds not a number", ("--seeds", "0", "one", "--out", "{tmp}/sw")),
    Probe(
        "fgc-sim-physics-sweep",
        "--backend ray without Ray installed",
        ("--settings", "base", "--backend", "ray", "--out", "{tmp}/sw"),
        hide=("ray",),
    ),
    Probe("fgc-sim-physics-sweep", "--ray-address without a port", ("--ray-address", "head", "--out", "{tmp}/sw")),
    # fgc-sim-validate-labels
    Probe(
        "fgc-sim-validate-labels",
        "--backend ray without Ray installed",
        ("--objects", "5", "--backend", "ray", "--out", "{tmp}/v"),
        hide=("ray",),
    ),
    Probe(
        "fgc-sim-validate-labels",
        "--ray-address that is a URL",
        ("--ray-address", "http://head:8265", "--out", "{tmp}/v"),
    ),
    Probe("fgc-sim-validate-labels", "object id without a stand-in", ("--objects", "999", "--out", "{tmp}/v")),
    Probe(
        "fgc-sim-validate-labels",
        "corrupt mesh in --objects-dir",
        ("--objects", "5", "--objects-dir", "{tmp}/models_corrupt", "--out", "{tmp}/v"),
    ),
    Probe("fgc-sim-validate-labels", "--out is a file", ("--out", "{tmp}/afile")),
    Probe("fgc-sim-validate-labels", "--out not empty (no --overwrite)", ("--out", "{tmp}/full")),
    Probe("fgc-sim-validate-labels", "--reanalyse without validation.json", ("--reanalyse", "--out", "{tmp}/nothing")),
    Probe("fgc-sim-validate-labels", "--grasps-per-pose 0", ("--grasps-per-pose", "0", "--out", "{tmp}/v")),
    # fgc-sim-physics-sweep
    Probe("fgc-sim-physics-sweep", "--out is a file", ("--out", "{tmp}/afile")),
    Probe("fgc-sim-physics-sweep", "--poses 0", ("--poses", "0", "--out", "{tmp}/s")),
    Probe("fgc-sim-physics-sweep", "--report-only on a folder with no sweep", ("--report-only", "--out", "{tmp}/full")),
    Probe(
        "fgc-sim-physics-sweep",
        "--skip-protocol and --skip-labels together",
        ("--skip-protocol", "--skip-labels", "--out", "{tmp}/s"),
    ),
)


def make_inputs(tmp: Path) -> None:
    """The broken inputs the probes name, under ``tmp``."""
    tmp.mkdir(parents=True, exist_ok=True)
    (tmp / "afile").write_text("a file, not a folder\n")
    (tmp / "full").mkdir()
    (tmp / "full" / "notes.txt").write_text("an earlier run's file\n")
    (tmp / "empty.pt").write_bytes(b"")
    (tmp / "text.pt").write_text("not a checkpoint\n")
    shipped = (ROOT / "policies" / "fgc-hpm" / "model.pt").read_bytes()
    (tmp / "truncated.pt").write_bytes(shipped[: len(shipped) // 3])
    (tmp / "fgc-hpm.pt").write_bytes(shipped)  # an ensemble of it and the wide RD-head's checkpoint is refused
    (tmp / "fgc-wide-hpm.pt").write_bytes((ROOT / "policies" / "fgc-wide-hpm" / "model.pt").read_bytes())
    (tmp / "garbage.obj").write_bytes(b"\x00\x01 this is not a mesh \xff\xfe\n" * 20)
    (tmp / "models_missing").mkdir()
    for name, data in (("models_empty", b""), ("models_corrupt", b"ply\nformat nonsense\n\x00\xff")):
        for oid in ("005", "012", "039", "044", "067"):
            (tmp / name / oid).mkdir(parents=True)
            (tmp / name / oid / "nontextured.ply").write_bytes(data)
    data = tmp / "fakedata"  # passes fgc-sim-ap's folder check (dataset.json, a shard name per split)
    data.mkdir()
    (data / "dataset.json").write_text('{"config": {}}\n')
    for split in ("test_seen", "test_similar", "test_novel"):
        (data / split).mkdir()
        (data / split / "scene_0000.npz").write_bytes(b"")


def entry_points() -> dict[str, Callable[[list[str]], int]]:
    """Console script name -> its ``main``, from pyproject.toml's [project.scripts]."""
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    out = {}
    for name, target in scripts.items():
        module, _, attr = target.partition(":")
        out[name] = getattr(importlib.import_module(module), attr)
    return out


def _snapshot(tmp: Path) -> set[tuple[str, int, int]]:
    return {(str(p.relative_to(tmp)), p.stat().st_size, p.stat().st_mtime_ns) for p in tmp.rglob("*")}


@dataclass
class Outcome:
    probe: Probe
    code: int
    stderr: str
    stdout: str
    wrote: list[str]

    @property
    def message(self) -> str:
        return self.stderr.strip()


def run_probe(probe: Probe, tmp: Path, mains: dict[str, Callable[[list[str]], int]]) -> Outcome:
    """Run one probe in this process, in ``tmp`` (its working folder too); what it printed and wrote."""
    argv = [a.replace("{tmp}", str(tmp)) for a in probe.argv]
    before = _snapshot(tmp)
    err, out = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(tmp)  # default output folders (runs/...) would land here
    hidden = {name: sys.modules.get(name) for name in probe.hide}
    for name in probe.hide:
        sys.modules[name] = None  # type: ignore[assignment]  # "import ray" now raises ImportError
    saved_env = {name: os.environ.get(name) for name, _ in probe.env}
    os.environ.update(dict(probe.env))
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                code = mains[probe.command](argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 1
            except Exception as exc:  # noqa: BLE001 - a traceback is exactly what a probe must not see
                import traceback

                traceback.print_exc(file=err)
                code = f"traceback ({type(exc).__name__})"  # type: ignore[assignment]
    finally:
        os.chdir(cwd)
        for name, module in hidden.items():
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module
        for name, value in saved_env.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    wrote = sorted({p for p, _, _ in _snapshot(tmp) - before})
    text = err.getvalue().replace(str(tmp), TMP)
    return Outcome(probe, code, text, out.getvalue().replace(str(tmp), TMP), wrote)


def run_all(tmp: Path) -> list[Outcome]:
    make_inputs(tmp)
    mains = entry_points()
    return [run_probe(p, tmp, mains) for p in PROBES]


def table(outcomes: list[Outcome]) -> str:
    def cell(text: str) -> str:
        return text.replace("|", "\\|").replace("\n", " / ")

    rows = [
        "# Bad-input probes",
        "",
        "Every console script given broken input (a flag, a checkpoint, a mesh, a folder) must stop before",
        "writing anything, with ONE line on stderr and exit status 2. This table is written by",
        "",
        "```",
        "python tests/cli_probes.py --write docs/probes.md",
        "```",
        "",
        "and `tests/test_cli_probes.py` asserts the rule for every row (and that every console script in",
        f"pyproject.toml is probed). `{TMP}` is the scratch folder holding the broken inputs: missing, empty,",
        "truncated (a third of the shipped fgc-hpm checkpoint) and text checkpoints; GraspNet `models/`",
        "folders with a missing, an empty (0 bytes) and a corrupt mesh; a file where a folder is wanted; a",
        "non-empty output folder (`full/`).",
        "",
        f"{len(outcomes)} probes; exit 0: {sum(1 for o in outcomes if o.code == 0)}; "
        f"exit 2 with one line and nothing written: {sum(1 for o in outcomes if ok(o) and o.code == 2)}; "
        f"exit 1 with one line (a policy that builds but crashes on every attempt: the run is recorded): "
        f"{sum(1 for o in outcomes if ok(o) and o.code == 1)}.",
        "",
        "| command | bad input | command line | exit | message (stderr) |",
        "|---|---|---|---|---|",
    ]
    for o in outcomes:
        line = shlex.join([o.probe.command, *(a.replace("{tmp}", TMP) for a in o.probe.argv)])
        line = " ".join([*(f"{k}={v}" for k, v in o.probe.env), line])
        hidden = f" (with {', '.join(o.probe.hide)} not importable)" if o.probe.hide else ""
        rows.append(
            f"| `{o.probe.command}` | {cell(o.probe.what)} | `{cell(line)}`{hidden} | {o.code} | {cell(o.message)} |"
        )
    return "\n".join(rows) + "\n"


def ok(o: Outcome) -> bool:
    """The rule: the expected exit status and exactly one line on stderr; for exit 2 also nothing written."""
    if o.code != o.probe.expect or len(o.message.splitlines()) != 1:
        return False
    return o.probe.expect != 2 or (not o.wrote and not o.stdout.strip())


def main(argv: list[str] | None = None) -> int:
    import tempfile

    parser = argparse.ArgumentParser(description="Run the bad-input probes of every fgc-sim command.")
    parser.add_argument("--write", type=Path, help="write the probe table (Markdown) here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="fgc-sim-probes-") as tmp:
        outcomes = run_all(Path(tmp))
    text = table(outcomes)
    if args.write:
        args.write.write_text(text)
    else:
        print(text)
    bad = [o for o in outcomes if not ok(o)]
    for o in bad:
        print(
            f"FAILED: {o.probe.command} {o.probe.what}: exit {o.code}, {o.message[:300]!r}, wrote {o.wrote}",
            file=sys.stderr,
        )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())

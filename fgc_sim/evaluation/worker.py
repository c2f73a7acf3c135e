"""Runs jobs: one grasp attempt (single) or one clutter attempt (all its rounds) per job.

Every worker process owns its environments and policy instances, created on first use
(EGL contexts are made lazily by the environment, inside the process that renders). A
job never raises: an exception in the policy or the environment becomes a record with
reason ``crashed`` and a traceback summary, and a crashed environment is rebuilt for the
next job. ``KeyboardInterrupt`` is not caught here: the runner turns it into a partial
results file.

What a policy is shown: observations without ground truth, and ``reset(None, seed)``,
unless its spec is privileged (its class declares ``requires_privileged``): then the
environment's ground-truth keys are on and ``reset`` gets the unwrapped environment.
Which row is executed: the first (``top1``), or with ``reachable`` the first of the best
``k`` that passes the executor's own IK and collision pre-check.
"""

from __future__ import annotations

import inspect
import math
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from fgc_sim.control.outcome import Reason
from fgc_sim.evaluation.config import EvalConfig, Job, PolicySpec, safe_name
from fgc_sim.evaluation.dump import write_plan
from fgc_sim.evaluation.video import VIDEO_FPS, AttemptRecorder
from fgc_sim.grasp.grasp_row import ROW_SIZE

#: Hard bound on clutter rounds, whatever the episode rule says.
MAX_ROUNDS = 50


def clean(value: Any) -> Any:
    """JSON-safe copy: numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return clean(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)


def crash_fields(exc: BaseException, stage: str) -> dict[str, Any]:
    """``detail`` (one line) and ``traceback`` (the last frames) of an exception."""
    message = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    frames = [
        f for f in traceback.extract_tb(exc.__traceback__) if "fgc_sim/evaluation/" not in f.filename.replace("\\", "/")
    ]
    frames = frames[-4:]
    summary = [f"{Path(f.filename).name}:{f.lineno} in {f.name}" for f in frames]
    return {"detail": f"{stage}: {type(exc).__name__}: {message}"[:500], "traceback": summary}


def check_rows(rows: Any) -> np.ndarray:
    """A policy's plan as an (N, 17) float array; anything else is a policy error."""
    arr = np.asarray(rows, dtype=np.float64)
    if arr.ndim == 1 and arr.size == ROW_SIZE:
        arr = arr.reshape(1, ROW_SIZE)
    if arr.size == 0:
        return np.zeros((0, ROW_SIZE))
    if arr.ndim != 2 or arr.shape[1] != ROW_SIZE:
        raise ValueError(f"plan() must return an (N, {ROW_SIZE}) array, got shape {arr.shape}")
    return arr


def no_grasp_detail(policy: Any) -> str:
    """Why a policy proposed nothing: its optional ``no_grasp_reason`` (the oracle's), else a generic line."""
    reason = getattr(policy, "no_grasp_reason", "")
    return f"the policy proposed no grasp: {reason}" if reason else "the policy proposed no grasp"


def reset_policy(policy: Any, env: Any, seed: int) -> None:
    """Call the optional ``reset``: ``reset(env, seed=...)``, or ``reset()`` if it takes nothing.

    ``env`` is the unwrapped environment for a privileged policy and None for the others.
    """
    reset = getattr(policy, "reset", None)
    if not callable(reset):
        return
    params: Mapping[str, Any]
    try:
        params = inspect.signature(reset).parameters
    except (TypeError, ValueError):
        params = {"env": None, "seed": None}
    if not params:
        reset()
    elif "seed" in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        reset(env, seed=seed)
    else:
        reset(env)


def select_row(rows: np.ndarray, spec: PolicySpec, precheck: Any) -> tuple[int, int]:
    """(index of the row to execute, rows pre-checked) under the spec's selection rule.

    ``top1``: row 0, nothing checked. ``reachable``: the first of rows 0 .. k-1 for which
    ``precheck(row)`` returns "" (the executor's IK and collision pre-check); row 0 when
    none passes, so the attempt then fails for the top row's own reason.
    """
    if spec.selection == "top1" or len(rows) == 0:
        return 0, 0
    k = min(spec.selection_k, len(rows))
    for i in range(k):
        if not precheck(rows[i]):
            return i, i + 1
    return 0, k


class Worker:
    """Per-process state: environments and policies, built on first use."""

    def __init__(
        self,
        config: EvalConfig,
        video_dir: str | None = None,
        dump_dir: str | None = None,
        policies: dict[int, Any] | None = None,
        on_round: Any = None,
    ):
        """``policies``: instances already built (the pre-flight's, in-process); ``on_round(job_index)``
        is called after every executed grasp (single attempt or clutter round), for the progress bar."""
        self.config = config
        self.video_dir = Path(video_dir) if video_dir else None
        self.dump_dir = Path(dump_dir) if dump_dir else None
        self.on_round = on_round
        self._envs: dict[tuple[str, bool], Any] = {}
        self._policies: dict[int, Any] = dict(policies or {})

    # -- resources -------------------------------------------------------------------------
    def env(self, protocol: str, privileged: bool = False):
        """The protocol's environment; ``privileged`` ones add the ground-truth observation keys."""
        key = (protocol, bool(privileged))
        if key not in self._envs:
            import gymnasium as gym

            import fgc_sim  # noqa: F401  (registers the environments, sets MUJOCO_GL)
            from fgc_sim.envs import CLUTTER_ID, SINGLE_ID

            kwargs: dict[str, Any] = {
                "objects_dir": self.config.objects_dir,
                "standins": self.config.standins,
                "strict": self.config.strict,
                **({"uncertainty": "none"} if self.config.noise_free else {}),
                "render_mode": "rgb_array" if self.video_dir else None,
                "privileged": bool(privileged),
                "disable_env_checker": True,
            }
            if protocol == "single":
                self._envs[key] = gym.make(SINGLE_ID, **kwargs)
            else:
                self._envs[key] = gym.make(CLUTTER_ID, episode=self.config.episode, **kwargs)
        return self._envs[key]

    def drop_env(self, protocol: str, privileged: bool = False) -> None:
        env = self._envs.pop((protocol, bool(privileged)), None)
        if env is not None:
            try:
                env.close()
            except Exception:  # noqa: BLE001 - already broken; a fresh one is built next time
                pass

    def policy(self, index: int):
        if index not in self._policies:
            from fgc_sim.policies import registry

            spec = self.config.policies[index]
            self._policies[index] = registry.load(spec.name, **dict(spec.kwargs))
        return self._policies[index]

    def close(self) -> None:
        for policy in self._policies.values():
            close = getattr(policy, "close", None)
            if callable(close):
                try:
                    close()
                except Exception:  # noqa: BLE001
                    pass
        for protocol, privileged in list(self._envs):
            self.drop_env(protocol, privileged)

    # -- jobs ------------------------------------------------------------------------------
    def run(self, job: Job) -> tuple[dict[str, Any], dict[str, Any]]:
        """Run one job: (record for results.json, side information such as the video file)."""
        t0 = time.perf_counter()
        side: dict[str, Any] = {}
        try:
            record = self._single(job, side) if job.protocol == "single" else self._clutter(job, side)
        except Exception as exc:  # noqa: BLE001 - a harness bug must not end the run either
            record = lost_record(job, crash_fields(exc, "harness"))
            self.drop_env(job.protocol, self._spec(job).privileged)
        record["timings"]["attempt"] = time.perf_counter() - t0
        return clean(record), side

    def _spec(self, job: Job) -> PolicySpec:
        return self.config.policies[job.policy_index]

    def _round_done(self, job: Job) -> None:
        if self.on_round is not None:
            self.on_round(job.index)

    def _start(self, job: Job, record: dict[str, Any], options: dict[str, Any]):
        """Reset env and policy; returns (env, policy, obs) or None after recording a crash."""
        spec = self._spec(job)
        try:
            env = self.env(job.protocol, spec.privileged)
            t = time.perf_counter()
            obs, info = env.reset(seed=job.seed, options=options)
            record["timings"]["reset"] = time.perf_counter() - t
        except Exception as exc:  # noqa: BLE001
            record.update(outcome=Reason.CRASHED.value, success=False, **crash_fields(exc, "env.reset"))
            self.drop_env(job.protocol, spec.privileged)
            return None
        try:
            policy = self.policy(job.policy_index)
            reset_policy(policy, env.unwrapped if spec.privileged else None, job.policy_seed)
        except Exception as exc:  # noqa: BLE001
            record.update(outcome=Reason.CRASHED.value, success=False, **crash_fields(exc, "policy setup"))
            return None
        return env, policy, obs

    def _plan(self, job: Job, policy: Any, obs: Any, entry: dict[str, Any], ann: int) -> np.ndarray:
        t = time.perf_counter()
        try:
            rows = check_rows(policy.plan(obs))
        finally:
            entry["timings"]["plan"] = time.perf_counter() - t
        if self.dump_dir is not None:
            try:
                write_plan(self.dump_dir, safe_name(self._spec(job).label), job.tag(), ann, rows, obs["extrinsics"])
            except OSError as exc:  # a full disk loses the dump file, not the attempt
                entry["dump_error"] = f"{type(exc).__name__}: {exc}"
        return rows

    def _select(self, job: Job, env: Any, rows: np.ndarray, entry: dict[str, Any]) -> np.ndarray:
        """The row to execute under the policy's selection rule; with ``reachable``, its rank is recorded."""
        spec = self._spec(job)
        if spec.selection == "top1":
            return rows[0]
        t = time.perf_counter()
        index, checked = select_row(rows, spec, env.unwrapped.world.executor.precheck)
        entry["timings"]["precheck"] = time.perf_counter() - t
        entry["selected_rank"] = index
        entry["prechecked"] = checked
        return rows[index]

    @staticmethod
    def _fill(entry: dict[str, Any], rows: np.ndarray, info: dict[str, Any]) -> None:
        entry["num_grasps"] = int(len(rows))
        rank = int(entry.get("selected_rank", 0))
        entry["grasp"] = rows[rank].tolist() if len(rows) else None
        entry["outcome"] = info.get("outcome")
        entry["success"] = bool(info.get("success", False))
        entry["grasped_object_id"] = info.get("grasped_object_id")
        entry["detail"] = info.get("detail", "")
        entry["lift_height"] = info.get("lift_height", 0.0)
        entry["physics_steps"] = info.get("physics_steps", 0)
        # issue 20: the strict test and the pose error; contact: where an aborting push was
        for key in ("strict_success", "grip_rotation", "grip_slip", "pose_error", "contact"):
            if key in info:
                entry[key] = info[key]
        timings = info.get("timings")
        if timings is not None:
            entry["timings"].update(timings.as_dict() if hasattr(timings, "as_dict") else dict(timings))

    def _recorder(self, job: Job, env: Any, side: dict[str, Any]) -> AttemptRecorder | None:
        if job.video is None or self.video_dir is None:
            return None
        try:
            title = f"{self._spec(job).label} | {job.item if job.protocol == 'clutter' else f'object {job.item}'}"
            rec = AttemptRecorder(env, f"{title} attempt {job.attempt}")
            rec.caption = "dropped and settled"
            rec.grab(repeat=VIDEO_FPS // 2)
            rec.attach()
            return rec
        except Exception as exc:  # noqa: BLE001 - a video is never worth an attempt; say why there is none
            side["video_error"] = f"{job.video}: {type(exc).__name__}: {exc}"
            return None

    @staticmethod
    def _caption(rec: AttemptRecorder | None, text: str, repeat: int = 0) -> None:
        """Set the video caption (and hold the current view ``repeat`` frames under it)."""
        if rec is None:
            return
        rec.caption = text
        if repeat:
            try:
                rec.grab(repeat=repeat)
            except Exception:  # noqa: BLE001 - a video is never worth an attempt
                pass

    def _finish_video(self, job: Job, rec: AttemptRecorder | None, side: dict[str, Any]) -> None:
        if rec is None or self.video_dir is None or job.video is None:  # _recorder checked both
            return
        rec.close()
        try:
            rec.write(self.video_dir / job.video)
            side["video"] = job.video
        except Exception as exc:  # noqa: BLE001
            side["video_error"] = f"{job.video}: {type(exc).__name__}: {exc}"

    @staticmethod
    def _outcome_text(prefix: str, info: dict[str, Any]) -> str:
        detail = info.get("detail") or ""
        return f"{prefix}{info.get('outcome')}" + (f" - {detail}" if detail else "")

    def _single(self, job: Job, side: dict[str, Any]) -> dict[str, Any]:
        record: dict[str, Any] = {
            "object_id": int(job.item),
            "attempt": job.attempt,
            "seed": job.seed,
            "policy_seed": job.policy_seed,
            "outcome": None,
            "success": False,
            "grasped_object_id": None,
            "detail": "",
            "lift_height": 0.0,
            "num_grasps": 0,
            "grasp": None,
            "physics_steps": 0,
            "timings": {},
        }
        started = self._start(job, record, {"object_id": int(job.item)})
        if started is None:
            return record
        env, policy, obs = started
        try:
            rows = self._plan(job, policy, obs, record, ann=0)
        except Exception as exc:  # noqa: BLE001
            record.update(outcome=Reason.CRASHED.value, **crash_fields(exc, "policy.plan"))
            return record
        rec = self._recorder(job, env, side)
        try:
            if len(rows) == 0:
                _, _, _, _, info = env.unwrapped.skip_attempt(Reason.NO_GRASP, no_grasp_detail(policy))
            else:
                row = self._select(job, env, rows, record)
                self._caption(rec, f"executing the grasp of rank {record.get('selected_rank', 0)} (score {row[0]:.3g})")
                _, _, _, _, info = env.step(row)
            self._caption(rec, self._outcome_text("", info), repeat=VIDEO_FPS)
        except Exception as exc:  # noqa: BLE001
            record.update(
                num_grasps=int(len(rows)),
                grasp=rows[int(record.get("selected_rank", 0))].tolist() if len(rows) else None,
                outcome=Reason.CRASHED.value,
                **crash_fields(exc, "env.step"),
            )
            if rec is not None:
                rec.close()
            self.drop_env(job.protocol, self._spec(job).privileged)
            return record
        self._fill(record, rows, info)
        self._finish_video(job, rec, side)
        self._round_done(job)
        return record

    def _clutter(self, job: Job, side: dict[str, Any]) -> dict[str, Any]:
        scene = next(s for s in self.config.scenes if s.name == job.item)
        record: dict[str, Any] = {
            "scene": scene.name,
            "object_ids": list(scene.objects),
            "attempt": job.attempt,
            "seed": job.seed,
            "policy_seed": job.policy_seed,
            "outcome": None,
            "successes": 0,
            "rounds_executed": 0,
            "rate": 0.0,
            "end": None,
            "rounds": [],
            "timings": {},
        }
        started = self._start(job, record, {"scene": scene.name})
        if started is None:
            record["end"] = "crashed"
            return record
        env, policy, obs = started
        rec = self._recorder(job, env, side)
        end = None
        for k in range(1, MAX_ROUNDS + 1):
            entry: dict[str, Any] = {
                "round": k,
                "outcome": None,
                "success": False,
                "grasped_object_id": None,
                "detail": "",
                "lift_height": 0.0,
                "num_grasps": 0,
                "grasp": None,
                "physics_steps": 0,
                "remaining": [],
                "timings": {},
            }
            record["rounds"].append(entry)
            try:
                rows = self._plan(job, policy, obs, entry, ann=k - 1)
            except Exception as exc:  # noqa: BLE001 - a failed round; the pile is untouched
                fields = crash_fields(exc, "policy.plan")
                rows = None
            try:
                if rows is None:
                    obs, _, terminated, truncated, info = env.unwrapped.skip_attempt(Reason.CRASHED, fields["detail"])
                elif len(rows) == 0:
                    obs, _, terminated, truncated, info = env.unwrapped.skip_attempt(
                        Reason.NO_GRASP, no_grasp_detail(policy)
                    )
                else:
                    row = self._select(job, env, rows, entry)
                    self._caption(
                        rec,
                        f"round {k}: executing the grasp of rank {entry.get('selected_rank', 0)} (score {row[0]:.3g})",
                    )
                    obs, _, terminated, truncated, info = env.step(row)
                self._caption(rec, self._outcome_text(f"round {k}: ", info), repeat=VIDEO_FPS // 2)
            except Exception as exc:  # noqa: BLE001 - the env is in an unknown state: end the attempt
                entry.update(outcome=Reason.CRASHED.value, **crash_fields(exc, "env.step"))
                if rows is not None and len(rows):
                    entry.update(num_grasps=int(len(rows)), grasp=rows[int(entry.get("selected_rank", 0))].tolist())
                if rec is not None:
                    rec.close()
                rec = None
                self.drop_env(job.protocol, self._spec(job).privileged)
                end = "crashed"
                break
            self._fill(entry, rows if rows is not None else np.zeros((0, ROW_SIZE)), info)
            if rows is None:
                entry["traceback"] = fields["traceback"]
            entry["remaining"] = [int(i) for i in info.get("object_ids", [])]
            self._round_done(job)
            if terminated:
                end = "cleared"
                break
            if truncated:
                last_two = record["rounds"][-2:]
                two_failures = len(last_two) == 2 and not any(r["success"] for r in last_two)
                end = "two_failures" if self.config.episode == "vgn" and two_failures else "rounds"
                break
        else:
            end = "round_limit"
        successes = sum(1 for r in record["rounds"] if r["success"])
        record.update(
            successes=successes,
            rounds_executed=len(record["rounds"]),
            rate=successes / scene.rounds if scene.rounds else 0.0,
            end=end,
            outcome="crashed" if end == "crashed" else "completed",
        )
        for key in ("plan", "render", "physics", "ik", "execute"):
            values = [r["timings"].get(key, 0.0) for r in record["rounds"]]
            record["timings"][key] = float(sum(values))
        self._finish_video(job, rec, side)
        return record


def lost_record(job: Job, fields: dict[str, Any]) -> dict[str, Any]:
    """The record of a job that produced nothing but an error (``fields``: detail, traceback)."""
    base = {"attempt": job.attempt, "seed": job.seed, "policy_seed": job.policy_seed, "outcome": Reason.CRASHED.value}
    if job.protocol == "single":
        return {"object_id": int(job.item), **base, "success": False, **fields, "timings": {}}
    return {
        "scene": job.item,
        **base,
        "successes": 0,
        "rounds_executed": 0,
        "rate": 0.0,
        "end": "crashed",
        **fields,
        "rounds": [],
        "timings": {},
    }


# -- backend entry points (fgc_sim.parallel.Task) ---------------------------------------------
def setup_worker(config: EvalConfig, video_dir: str | None, dump_dir: str | None, report: Any = None) -> Worker:
    """A worker process's state (``Task.setup``): its Worker; every finished round goes to ``report(job index)``."""
    return Worker(config, video_dir, dump_dir, on_round=report)


def run_job(worker: Worker, job: Job) -> tuple[int, dict[str, Any], dict[str, Any]]:
    """One job in a worker process (``Task.run``): (job index, record, side information)."""
    record, side = worker.run(job)
    return job.index, record, side

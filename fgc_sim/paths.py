"""Where fgc-sim finds its shipped files and keeps its caches."""

from __future__ import annotations

import os
from pathlib import Path

#: Repository root: ``assets/``, ``envs/``, ``policies/`` and ``eval/`` live beside the package.
PROJECT_ROOT = Path(__file__).resolve().parent.parent


def _shipped_dir(name: str, env_var: str) -> Path:
    path = Path(os.environ.get(env_var, PROJECT_ROOT / name))
    if not path.is_dir():
        raise FileNotFoundError(
            f"fgc-sim's {name}/ folder was not found at {path}; install the project from its "
            f"repository with `pip install -e .` or point {env_var} at a copy"
        )
    return path


def assets_dir() -> Path:
    """MJCF models and generated object assets (``$FGC_SIM_ASSETS`` overrides)."""
    return _shipped_dir("assets", "FGC_SIM_ASSETS")


def envs_dir() -> Path:
    """Benchmark definitions as TOML (``$FGC_SIM_ENVS`` overrides)."""
    return _shipped_dir("envs", "FGC_SIM_ENVS")


def cache_dir() -> Path:
    """Root of all caches: ``$FGC_SIM_CACHE``, default ``~/.cache/fgc-sim``."""
    root = Path(os.environ.get("FGC_SIM_CACHE", Path.home() / ".cache" / "fgc-sim"))
    root.mkdir(parents=True, exist_ok=True)
    return root

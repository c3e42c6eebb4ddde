"""Profiles (quick/full) and project-local paths.

``ZPT_PROFILE=quick|full`` picks the profile; quick is the default whenever ``CI`` is set.
Caches live inside the checkout (``.cache/``) so that CI, the notebooks and the command line
reuse them, and nothing is written to the user's home by default.
"""

from __future__ import annotations

import os
from pathlib import Path

PROFILES = ("quick", "full")

#: The repository root (the folder holding ``zpt_lib``).
REPO_ROOT = Path(__file__).resolve().parent.parent

#: The developer set of real, third-party characters and mocap, vendored with their licences
#: (``examples/realdata/README.md``), so a plain clone has them.
REALDATA = REPO_ROOT / "examples" / "realdata"


def profile(name: str | None = None) -> str:
    """Return the active profile: ``name`` if given, else ``$ZPT_PROFILE``, else quick in CI."""
    chosen = name or os.environ.get("ZPT_PROFILE") or ("quick" if os.environ.get("CI") else "full")
    if chosen not in PROFILES:
        raise ValueError(f"unknown profile {chosen!r}: use one of {', '.join(PROFILES)}")
    return chosen


def cache_dir(*parts: str) -> Path:
    """A folder under ``$ZPT_CACHE_DIR`` (default ``<repo>/.cache``), created on first use."""
    root = Path(os.environ.get("ZPT_CACHE_DIR", REPO_ROOT / ".cache"))
    path = root.joinpath(*parts)
    path.mkdir(parents=True, exist_ok=True)
    return path


def default_data_dir(profile_name: str | None = None) -> Path:
    """Where ``python -m data_gen build`` writes by default: ``<repo>/data/<profile>``."""
    return Path(os.environ.get("ZPT_DATA_DIR", REPO_ROOT / "data")) / profile(profile_name)

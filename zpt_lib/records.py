"""Recorded results: ``{"command", "commit", "machine", "date", "metrics"}`` JSON files (design
section 6), written by the benchmarks (``benchmarks/results/NAME.json``) and by ``zpt eval``."""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

from zpt_lib.config import REPO_ROOT


def machine() -> str:
    """CPU model, core count, OS and Python: what the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}")


def commit() -> str:
    """The repository's commit, with ``-dirty`` when tracked files differ from it (results written
    by other benchmarks, under ``benchmarks/results``, do not count: they are outputs, not code)."""
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                             cwd=REPO_ROOT).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".",
                                ":(exclude)benchmarks/results"], capture_output=True, text=True, cwd=REPO_ROOT).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_record(path, metrics: dict, command: str | None = None) -> Path:
    """Write ``path`` (JSON) atomically with the command line, commit, machine and date."""
    from zpt_lib.io import atomic_path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"command": command or " ".join([Path(sys.executable).name] + sys.argv), "commit": commit(),
               "machine": machine(), "date": datetime.datetime.now().isoformat(timespec="seconds"),
               "metrics": metrics}
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(payload, indent=1))
    return path

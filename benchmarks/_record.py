"""Shared by the benchmarks: write ``benchmarks/results/NAME.json`` with command, commit, machine."""

from __future__ import annotations

import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
sys.path.insert(0, str(RESULTS.parent.parent))

from zpt_lib.records import write_record  # noqa: E402


def record(name: str, metrics: dict) -> Path:
    return write_record(RESULTS / f"{name}.json", metrics)

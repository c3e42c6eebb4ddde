"""Checkpoints (design section 3): ``torch.save`` of a plain state dict, plus a JSON beside it with
the config, the data seed, the git commit and the metrics measured after training.

Loading is always ``map_location="cpu"``, ``weights_only=True`` and strict; a checkpoint of another
architecture fails with a message that names the keys (or shapes) that differ.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from zpt_lib.errors import ZptError


class CheckpointError(ZptError):
    """A checkpoint that cannot be loaded into the model asked for."""

    exit_code = 4


def git_commit(cwd=None) -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=cwd or Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def json_path(path) -> Path:
    path = Path(path)
    return path.with_suffix(".json")


def save_checkpoint(path, state_dict: dict, info: dict) -> Path:
    """Write ``path`` (the state dict) and ``path.json`` (``info`` plus the commit), atomically."""
    import torch

    from zpt_lib.io import atomic_path

    path = Path(path)
    info = {"commit": git_commit(), **info}
    with atomic_path(path) as tmp:
        torch.save(state_dict, tmp)
    with atomic_path(json_path(path)) as tmp:
        tmp.write_text(json.dumps(info, indent=1, sort_keys=True))
    return path


def read_info(path) -> dict:
    if not Path(path).is_file():
        raise CheckpointError(f"{path}: no such checkpoint")
    jp = json_path(path)
    if not jp.is_file():
        raise CheckpointError(f"{path}: its JSON ({jp.name}) is missing; a checkpoint needs both files")
    return json.loads(jp.read_text())


def read_config(path, config_class, what: str):
    """``(config_class(**info["config"]), info)`` of a checkpoint, or a clear error when its JSON
    does not describe ``what`` (another kind of model)."""
    info = read_info(path)
    try:
        return config_class(**info["config"]), info
    except (TypeError, KeyError) as err:
        raise CheckpointError(f"{path}: its config does not describe {what} ({err})") from err


def load_state(model, path) -> None:
    """Load the state dict at ``path`` into ``model`` strictly, with a clear message on mismatch."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:
        raise CheckpointError(f"{path}: not a readable checkpoint ({err})") from err
    expected = model.state_dict()
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    shapes = sorted(k for k in set(expected) & set(state) if tuple(expected[k].shape) != tuple(state[k].shape))
    if missing or unexpected or shapes:
        lines = [f"{path}: the checkpoint is for another architecture"]
        if missing:
            lines.append("  missing keys: " + ", ".join(missing))
        if unexpected:
            lines.append("  unexpected keys: " + ", ".join(unexpected))
        for k in shapes:
            lines.append(f"  {k}: checkpoint {tuple(state[k].shape)} vs model {tuple(expected[k].shape)}")
        raise CheckpointError("\n".join(lines))
    model.load_state_dict(state, strict=True)

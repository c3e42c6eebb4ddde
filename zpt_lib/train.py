"""Training entry points (``zpt train shape``). The one place in zpt_lib that reads the synthetic
dataset written by ``data_gen`` (design section 1).

Shape training data (paper Sec. 4.1): the Anny training bodies with their parts (labelled) plus the
stylized training pool in rest pose (occupancy only: their GT parts are never read here).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np


@dataclass
class ShapeTrainConfig:
    steps: int = 12_000
    characters_per_step: int = 8
    occupancy_points: int = 1024
    surface_points: int = 512
    lr: float = 1e-3
    final_lr_share: float = 0.05
    seed: int = 0
    log_every: int = 50
    checkpoint_every: int = 1000
    #: extra labelled copies of each training body with cartoon proportions (0: bodies as they are).
    #: With bodies at human proportions only, parts reach about 60% on the stylized test pool
    #: (checkpoints/bodies_only); see the README and benchmarks/results/parts.json.
    proportion_copies: int = 4


QUICK_TRAIN = ShapeTrainConfig(steps=300, characters_per_step=6, occupancy_points=1024, surface_points=512,
                               log_every=10, checkpoint_every=10_000, proportion_copies=0)

#: Seeds of the proportion-augmented copies (disjoint from every dataset pool).
PROPORTION_SEED = 60_000


@dataclass
class ShapeData:
    """Per training character: occupancy samples, surface samples with parts (or -1), a flag."""

    names: list
    occupancy_points: list
    occupancy_inside: list
    surface_points: list
    surface_parts: list
    labelled: np.ndarray


def _surface_with_parts(character, n, rng, labelled: bool):
    from zpt_lib.geometry import sample_surface

    points, face_index, bary = sample_surface(character.vertices, character.faces, n, rng)
    if not labelled:
        return points, np.full(n, -1, np.int64)
    corner = character.faces[face_index, bary.argmax(1)]  # the part of the nearest corner
    return points, character.parts[corner]


def load_shape_data(data_dir, surface_points: int = 20_000, seed: int = 0, proportion_copies: int = 0,
                    occupancy_points: int = 20_000) -> ShapeData:
    """Read the labelled training bodies and the unlabelled stylized training pool of a dataset.

    ``proportion_copies`` adds, per training body, that many labelled copies with cartoon
    proportions (bones scaled as in ``data_gen.stylized``; no accessories): labelled human bodies
    over a wider range of proportions. The stylized characters' own labels are never read.
    """
    from data_gen.build import load_character_file
    from data_gen.stylized import proportioned_body, random_proportions
    from zpt_lib.geometry import sample_occupancy

    data_dir = Path(data_dir)
    manifest_path = data_dir / "manifest.json"
    if not manifest_path.is_file():
        raise FileNotFoundError(f"{data_dir}: no manifest.json; build the data first: "
                                f"python -m data_gen build --out {data_dir}")
    manifest = json.loads(manifest_path.read_text())
    entries = [(e["file"], True) for e in manifest["bodies"]["train"]]
    entries += [(e["file"], False) for e in manifest.get("stylized", {}).get("train", [])]
    rng = np.random.default_rng(seed)
    data = ShapeData([], [], [], [], [], np.zeros(0, bool))
    def add(name, c, occ_points, occ_inside, labelled):
        pts, parts = _surface_with_parts(c, surface_points, rng, labelled)
        data.names.append(name)
        data.occupancy_points.append(occ_points.astype(np.float32))
        data.occupancy_inside.append(occ_inside)
        data.surface_points.append(pts.astype(np.float32))
        data.surface_parts.append(parts)

    labelled_flags = []
    for file, labelled in entries:
        c = load_character_file(data_dir / file)
        add(file, c, c.meta["occupancy_points"], c.meta["occupancy_inside"], labelled)
        labelled_flags.append(labelled)
        if labelled:
            for k in range(proportion_copies):
                aug_rng = np.random.default_rng([PROPORTION_SEED, len(data.names), k])
                copy = proportioned_body(c, random_proportions(aug_rng))
                pts, inside = sample_occupancy(copy.vertices, copy.faces, occupancy_points, aug_rng)
                add(f"{file}#proportions{k}", copy, pts, inside, True)
                labelled_flags.append(True)
    data.labelled = np.asarray(labelled_flags, bool)
    return data


def _batch(data: ShapeData, rng, cfg: ShapeTrainConfig):
    """Half labelled bodies, half unlabelled stylized characters (when both exist)."""
    import torch

    labelled_ids = np.flatnonzero(data.labelled)
    other_ids = np.flatnonzero(~data.labelled)
    half = cfg.characters_per_step // 2 if len(other_ids) else cfg.characters_per_step
    ids = np.concatenate([rng.choice(labelled_ids, half),
                          rng.choice(other_ids, cfg.characters_per_step - half) if len(other_ids) else []]).astype(int)
    pts, inside, parts = [], [], []
    for i in ids:
        o = rng.integers(len(data.occupancy_points[i]), size=cfg.occupancy_points)
        s = rng.integers(len(data.surface_points[i]), size=cfg.surface_points)
        pts.append(np.concatenate([data.occupancy_points[i][o], data.surface_points[i][s]]))
        inside.append(np.concatenate([data.occupancy_inside[i][o].astype(np.int64), np.full(len(s), -1)]))
        parts.append(np.concatenate([np.full(len(o), -1), data.surface_parts[i][s]]))
    t = lambda a, dt: torch.as_tensor(np.stack(a), dtype=dt)  # noqa: E731
    return (torch.as_tensor(ids), t(pts, torch.float32), t(inside, torch.long), t(parts, torch.long),
            torch.as_tensor(data.labelled[ids]))


def train_shape(data: ShapeData, shape_config=None, train_config: ShapeTrainConfig = ShapeTrainConfig(),
                out=None, progress: bool = True, resume: bool = True) -> dict:
    """Train the shape auto-decoder; writes ``out`` (+ JSON, loss curve) when given.

    Resumable: with ``resume``, an ``out`` checkpoint from an unfinished run of the same config
    continues from its step. Returns the training record (losses, metrics, seconds).
    """
    import torch
    from tqdm.auto import tqdm

    from zpt_lib.shape import ShapeConfig, build_model, shape_loss

    shape_config = shape_config or ShapeConfig()
    torch.manual_seed(train_config.seed)
    rng = np.random.default_rng(train_config.seed)
    model = build_model(shape_config)
    codes = torch.nn.Parameter(torch.randn(len(data.names), shape_config.code_dim) * shape_config.code_init_std)
    opt = torch.optim.Adam([{"params": model.parameters()}, {"params": [codes]}], lr=train_config.lr)
    record = {"losses": [], "steps": [], "seconds": 0.0, "start_step": 0}
    state_path = Path(str(out) + ".state") if out else None
    if resume and state_path and state_path.is_file():
        state = torch.load(state_path, map_location="cpu", weights_only=False)
        if state["shape_config"] == shape_config.to_dict() and state["train_config"] == asdict(train_config):
            model.load_state_dict(state["model"])
            codes.data.copy_(state["codes"])
            opt.load_state_dict(state["opt"])
            record = state["record"]
            rng = state["rng"]
    start_step = record["steps"][-1] + 1 if record["steps"] else 0
    t0 = time.perf_counter() - record["seconds"]
    bar = tqdm(range(start_step, train_config.steps), desc="shape", disable=not progress,
               initial=start_step, total=train_config.steps)
    running = None
    for step in bar:
        share = train_config.final_lr_share + (1 - train_config.final_lr_share) * \
            0.5 * (1 + np.cos(np.pi * step / train_config.steps))
        for g in opt.param_groups:
            g["lr"] = train_config.lr * share
        ids, pts, inside, parts, labelled = _batch(data, rng, train_config)
        out_ = model(pts, codes[ids])
        terms = shape_loss(out_, pts, inside, parts, labelled, codes[ids], shape_config)
        opt.zero_grad()
        terms["total"].backward()
        opt.step()
        values = {k: float(v.detach()) for k, v in terms.items()}
        running = values if running is None else {k: 0.9 * running.get(k, v) + 0.1 * v for k, v in values.items()}
        if step % train_config.log_every == 0 or step == train_config.steps - 1:
            record["steps"].append(step)
            record["losses"].append(running)
            bar.set_postfix(loss=f"{running['total']:.4f}")
        if state_path and (step + 1) % train_config.checkpoint_every == 0 and step + 1 < train_config.steps:
            record["seconds"] = time.perf_counter() - t0
            from zpt_lib.io import atomic_path

            with atomic_path(state_path) as tmp:
                torch.save({"model": model.state_dict(), "codes": codes.data, "opt": opt.state_dict(),
                            "record": record, "rng": rng, "shape_config": shape_config.to_dict(),
                            "train_config": asdict(train_config)}, tmp)
    record["seconds"] = time.perf_counter() - t0
    model.eval()
    record["metrics"] = training_metrics(model, codes.detach(), data)
    if out:
        _write_shape_outputs(out, model, codes.detach(), data, shape_config, train_config, record)
        if state_path and state_path.exists():
            state_path.unlink()
    record["model"], record["codes"] = model, codes.detach()
    return record


def training_metrics(model, codes, data: ShapeData, n: int = 8) -> dict:
    """Occupancy IoU and part accuracy on (the first ``n`` of) the training characters."""
    from zpt_lib.shape import occupancy_iou, predict

    ious, accs = [], []
    for i in range(min(n, len(data.names))):
        ious.append(occupancy_iou(model, codes[i], data.occupancy_points[i][:20000], data.occupancy_inside[i][:20000]))
        if data.labelled[i]:
            pred = predict(model, codes[i], data.surface_points[i][:5000])["parts"].argmax(1)
            accs.append(float((pred == data.surface_parts[i][:5000]).mean()))
    return {"train_iou": float(np.mean(ious)), "train_body_part_accuracy": float(np.mean(accs)) if accs else None}


def _write_shape_outputs(out, model, codes, data, shape_config, train_config, record):
    """The checkpoint, its JSON (config, data, commit, metrics, time, machine) and a loss curve."""
    from zpt_lib.shape import save_shape

    out = Path(out)
    info = {"kind": "shape", "n_codes": len(data.names), "train_config": asdict(train_config),
            "data": {"characters": data.names, "labelled": data.labelled.tolist(), "seed": train_config.seed},
            "metrics": record["metrics"], "trained_seconds": record["seconds"], "trained_on": machine_description(),
            "loss_curve": {"steps": record["steps"], "losses": record["losses"]}}
    save_shape(out, model, codes, info)
    save_loss_curve(out.with_suffix(".loss.png"), record, title=out.stem)


def save_loss_curve(path, record, title=""):
    """A PNG of the loss terms against the step."""
    from matplotlib.figure import Figure  # no pyplot: works in scripts and notebooks alike

    from zpt_lib.io import atomic_path

    fig = Figure(figsize=(6, 3.5))
    ax = fig.subplots()
    for key in record["losses"][0]:
        ax.plot(record["steps"], [l[key] for l in record["losses"]], label=key)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("loss (running mean)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")


def machine_description() -> str:
    import os
    import platform

    import torch

    device = "cuda" if torch.cuda.is_available() else "cpu"
    return f"{platform.machine()} {os.cpu_count()} cores, torch {torch.__version__} on {device}"

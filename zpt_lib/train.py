"""Training entry points (``zpt train shape``). The one place in zpt_lib that reads the synthetic
dataset written by ``data_gen`` (design section 1).

Shape training data (paper Sec. 4.1): the Anny training bodies with their parts (labelled) plus the
stylized training pool in rest pose (occupancy only: their GT parts are never read here).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from zpt_lib.parts import PART_NAMES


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
    #: extra labelled game-like copies of each training body (``data_gen.game``: chibi, blocky, mech,
    #: low-poly, weapons; 0: none, the shipped decoder's setting)
    game_copies: int = 0
    #: extra labelled suited (astronaut-like) copies of each training body (``data_gen.game.suited_copy``:
    #: a puffed suit with cuffs, collar, backpack, big head, blaster; 0: none, the shipped decoder's setting)
    suited_copies: int = 0
    #: real characters of the developer set added as unlabelled shape data (occupancy only, as the
    #: paper adds RigNet's and Mixamo's characters): :data:`REAL_SHAPE_TRAINING` or none, the shipped
    #: decoder's setting. ``zpt eval`` leaves them out of the ``real`` suite (``zpt_lib.evaluate.real_suite``).
    real_characters: tuple = ()
    #: extra labelled copies of each labelled body (proportioned and game-like ones too) at a rest drawn
    #: from the range real characters rest in (``data_gen.rests``; 0: every body in its T-pose, the
    #: shipped decoder's setting). The pose field then also learns on them, with these learnt codes.
    rest_copies: int = 0


QUICK_TRAIN = ShapeTrainConfig(steps=300, characters_per_step=6, occupancy_points=1024, surface_points=512,
                               log_every=10, checkpoint_every=10_000, proportion_copies=0)

#: The full profile's shape steps for quadrupeds. A decoder trained 12,000 steps on the animals
#: fits them closer (train IoU 0.82 against 0.61) and reads hippo parts as well (85% against 83%),
#: but a pose field trained on its features poses the held-out hippos worse than doing nothing
#: (held-out PMD 13.3 against 8.5; 3.3 at 500 steps with the 6,000-step decoder):
#: checkpoints/logs/experiment_shape12000_pose.json beside checkpoints/pose_quadruped.json.
QUADRUPED_SHAPE_STEPS = 6_000


def shape_train_config(profile_name: str, category: str = "human") -> ShapeTrainConfig:
    """The shape training settings of a profile for a category: no proportion copies for animals
    (the copies are made of human bodies), and :data:`QUADRUPED_SHAPE_STEPS` in their full profile."""
    if profile_name == "quick":
        return QUICK_TRAIN
    if category == "quadruped":
        return replace(ShapeTrainConfig(), steps=QUADRUPED_SHAPE_STEPS, proportion_copies=0)
    return ShapeTrainConfig()

#: Seeds of the proportion-augmented copies (disjoint from every dataset pool), and of the game copies'
#: occupancy samples (their recipes have seeds of their own, ``data_gen.game.GAME_COPY_SEED``).
PROPORTION_SEED = 60_000
GAME_OCCUPANCY_SEED = 61_000
SUITED_OCCUPANCY_SEED = 63_000
#: Seeds of the drawn-rest copies, the shape data's and the pose field's own (:func:`rested_copy`).
REST_COPY_SEED = 62_000


#: The developer set's characters that may train the shape decoder, unlabelled (their rigs and
#: parts are never read): the two humanoids without clips, so the ``real`` suite keeps every pair
#: (a written list; ``zpt_lib.evaluate.real_suite`` leaves them out of the suite, a test checks it).
#: The four astronauts share one body and one skeleton: none of them is here, or the other three
#: would be all but seen.
REAL_SHAPE_TRAINING = ("quaternius/Adventurer_male.glb", "quaternius/Witch_female.glb")
REAL_OCCUPANCY_SEED = 62_000


def body_index(manifest: dict, file: str) -> int:
    """The position of a training body in the dataset's manifest (what its game copies are seeded by)."""
    return [e["file"] for e in manifest["bodies"]["train"]].index(file)


@dataclass
class ShapeData:
    """Per training character: occupancy samples, surface samples with parts (or -1), a flag."""

    names: list
    occupancy_points: list
    occupancy_inside: list
    surface_points: list
    surface_parts: list
    labelled: np.ndarray
    #: the dataset's parts (the manifest's ``part_names``): the shape decoder's P predicts one of them
    part_names: list = field(default_factory=list)


def _surface_with_parts(character, n, rng, labelled: bool):
    from zpt_lib.geometry import sample_surface

    points, face_index, bary = sample_surface(character.vertices, character.faces, n, rng)
    if not labelled:
        return points, np.full(n, -1, np.int64)
    corner = character.faces[face_index, bary.argmax(1)]  # the part of the nearest corner
    return points, character.parts[corner]


def load_shape_data(data_dir, surface_points: int = 20_000, seed: int = 0, proportion_copies: int = 0,
                    occupancy_points: int = 20_000, game_copies: int = 0, real_characters=(),
                    rest_copies: int = 0, suited_copies: int = 0) -> ShapeData:
    """Read the labelled training bodies and the unlabelled stylized training pool of a dataset.

    ``proportion_copies`` adds, per training body, that many labelled copies with cartoon
    proportions (bones scaled as in ``data_gen.stylized``; no accessories): labelled human bodies
    over a wider range of proportions. ``game_copies`` adds that many labelled game-like copies
    (:func:`data_gen.game.game_copy`), ``suited_copies`` that many suited ones
    (:func:`data_gen.game.suited_copy`). ``rest_copies`` adds, per labelled body (copies included),
    that many labelled copies at a drawn rest (:func:`rested_copy`). ``real_characters`` (paths under ``examples/realdata``, of
    :data:`REAL_SHAPE_TRAINING` only) adds those meshes unlabelled. The stylized characters' own
    labels are never read, nor the real characters' rigs.
    """
    from data_gen.build import load_character_file
    from data_gen.game import game_copy, suited_copy
    from data_gen.stylized import proportioned_body, random_proportions
    from zpt_lib.geometry import sample_occupancy

    data_dir = Path(data_dir)
    manifest_path = data_dir / "manifest.json"
    if not manifest_path.is_file():
        raise FileNotFoundError(f"{data_dir}: no manifest.json; build the data first: "
                                f"python -m data_gen build --out {data_dir}")
    manifest = json.loads(manifest_path.read_text())
    if (proportion_copies or game_copies or suited_copies or rest_copies) and manifest.get("category", "human") != "human":
        raise ValueError(f"{data_dir}: proportion, game, suited and rest copies are made of human bodies; this dataset "
                         f"holds {manifest['category']}s (use proportion_copies=0, game_copies=0, suited_copies=0, "
                         f"rest_copies=0)")
    entries = [(e["file"], True) for e in manifest["bodies"]["train"]]
    entries += [(e["file"], False) for e in manifest.get("stylized", {}).get("train", [])]
    rng = np.random.default_rng(seed)
    data = ShapeData([], [], [], [], [], np.zeros(0, bool), list(manifest.get("part_names", PART_NAMES)))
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
        group = [(file, c)]
        if labelled:
            for k in range(proportion_copies):
                aug_rng = np.random.default_rng([PROPORTION_SEED, len(data.names), k])
                copy = proportioned_body(c, random_proportions(aug_rng))
                pts, inside = sample_occupancy(copy.vertices, copy.faces, occupancy_points, aug_rng)
                add(f"{file}#proportions{k}", copy, pts, inside, True)
                labelled_flags.append(True)
                group.append((f"{file}#proportions{k}", copy))
            for kind, copies, make, occupancy_seed in (("game", game_copies, game_copy, GAME_OCCUPANCY_SEED),
                                             ("suited", suited_copies, suited_copy, SUITED_OCCUPANCY_SEED)):
                for k in range(copies):
                    copy = make(c, body_index(manifest, file), k)
                    aug_rng = np.random.default_rng([occupancy_seed, len(data.names), k])
                    pts, inside = sample_occupancy(copy.vertices, copy.faces, occupancy_points, aug_rng)
                    add(f"{file}#{kind}{k}", copy, pts, inside, True)
                    labelled_flags.append(True)
                    group.append((f"{file}#{kind}{k}", copy))
            for name, body in group:
                for k in range(rest_copies):
                    copy = rested_copy(body, len(data.names), k).body
                    aug_rng = np.random.default_rng([REST_COPY_SEED, len(data.names), k])
                    pts, inside = sample_occupancy(copy.vertices, copy.faces, occupancy_points, aug_rng)
                    add(f"{name}#rest{k}", copy, pts, inside, True)
                    labelled_flags.append(True)
    for k, name in enumerate(real_characters):
        c = real_shape_character(name)
        pts, inside = sample_occupancy(c.vertices, c.faces, occupancy_points,
                                       np.random.default_rng([REAL_OCCUPANCY_SEED, k]))
        add(f"realdata/{name}", c, pts, inside, False)
        labelled_flags.append(False)
    data.labelled = np.asarray(labelled_flags, bool)
    return data


def rested_copy(body, index: int, k: int):
    """The ``k``-th drawn-rest copy (:class:`data_gen.rests.RestedBody`) of ``body``, made for entry
    ``index`` of a training set: its rest is drawn from the seed ``[REST_COPY_SEED, index, k]``, so the
    pose field's data rebuilds the shape data's copies from their names."""
    from data_gen.rests import draw_rest, rested_body

    return rested_body(body, draw_rest(np.random.default_rng([REST_COPY_SEED, index, k])), f"{body.name}#rest{k}")


def real_shape_character(name: str):
    """A developer-set character of :data:`REAL_SHAPE_TRAINING` as shape data: its mesh in the
    normalised frame, the rig dropped. Any other name is refused (it belongs to the ``real`` suite)."""
    from zpt_lib.character import Character
    from zpt_lib.config import REALDATA
    from zpt_lib.io import load_character

    if name not in REAL_SHAPE_TRAINING:
        raise ValueError(f"{name}: not one of the real characters kept for shape training "
                         f"({', '.join(REAL_SHAPE_TRAINING)}); the others are the real suite's")
    c = load_character(REALDATA / name)
    return Character(c.vertices, c.faces, name=c.name)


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
                out=None, progress: bool = True, resume: bool = True, start_from=None) -> dict:
    """Train the shape auto-decoder; writes ``out`` (+ JSON, loss curve) when given.

    Resumable: with ``resume``, an ``out`` checkpoint from an unfinished run of the same config
    continues from its step. ``start_from``: a shape checkpoint of the same configuration whose
    decoder, and whose codes of the characters it shares with ``data``, training starts from
    (fine-tuning: new characters, such as added copies, start from fresh codes, and so do copies
    that moved in the list, whose seeds hold their place; the optimiser and the learning-rate
    schedule start afresh). Returns the training record (losses, metrics, seconds).
    """
    import torch

    from zpt_lib.io import atomic_path
    from zpt_lib.shape import ShapeConfig, build_model, shape_loss
    from zpt_lib.training import new_record, train_loop

    shape_config = shape_config or ShapeConfig()
    torch.manual_seed(train_config.seed)
    rng = np.random.default_rng(train_config.seed)
    model = build_model(shape_config)
    codes = torch.nn.Parameter(torch.randn(len(data.names), shape_config.code_dim) * shape_config.code_init_std)
    record = new_record(start_step=0)
    if start_from:
        record["started_from"] = _shape_start_from(model, codes, data.names, shape_config, start_from)
    opt = torch.optim.Adam([{"params": model.parameters()}, {"params": [codes]}], lr=train_config.lr)
    state_path = Path(str(out) + ".state") if out else None
    if resume and state_path and state_path.is_file():
        state = torch.load(state_path, map_location="cpu", weights_only=False)
        if state["shape_config"] == shape_config.to_dict() and state["train_config"] == asdict(train_config):
            model.load_state_dict(state["model"])
            codes.data.copy_(state["codes"])
            opt.load_state_dict(state["opt"])
            record = state["record"]
            rng = state["rng"]

    def loss_at(step):
        ids, pts, inside, parts, labelled = _batch(data, rng, train_config)
        return shape_loss(model(pts, codes[ids]), pts, inside, parts, labelled, codes[ids], shape_config)

    def checkpoint(step):
        with atomic_path(state_path) as tmp:
            torch.save({"model": model.state_dict(), "codes": codes.data, "opt": opt.state_dict(), "record": record,
                        "rng": rng, "shape_config": shape_config.to_dict(), "train_config": asdict(train_config)}, tmp)

    train_loop(opt, train_config, loss_at, record, "shape", progress, checkpoint if state_path else None)
    model.eval()
    record["metrics"] = training_metrics(model, codes.detach(), data)
    if out:
        _write_shape_outputs(out, model, codes.detach(), data, shape_config, train_config, record)
        if state_path and state_path.exists():
            state_path.unlink()
    record["model"], record["codes"] = model, codes.detach()
    return record


def _shape_start_from(model, codes, names, shape_config, path) -> dict:
    """Load the decoder at ``path`` into ``model`` and its codes of the characters of ``names`` it was
    trained on into ``codes`` (in place); its configuration must match. Returns what was carried over."""
    import torch

    from zpt_lib.errors import ZptError
    from zpt_lib.shape import load_shape

    start, start_codes, info = load_shape(path)
    if start.config.to_dict() != shape_config.to_dict():
        raise ZptError(f"{path}: a shape decoder of another configuration (sizes, parts, losses) than the one to "
                       "train; fine-tuning needs the same one")
    model.load_state_dict(start.state_dict(), strict=True)
    shared = carried_codes(names, info["data"]["characters"])
    with torch.no_grad():
        for mine, index in shared:
            codes[mine] = start_codes[index]
    return {"checkpoint": str(path), "codes_carried": len(shared), "codes_new": len(names) - len(shared)}


def carried_codes(names, their_names) -> list:
    """``(mine, theirs)`` index pairs of the entries of ``names`` that are the same body as an entry of
    ``their_names``. A file is the same character under its name wherever it stands; a copy
    ("file#proportions0", "file#proportions0#rest0") is drawn from a seed that holds its place in the
    list (:func:`load_shape_data`), so under the same name it is the same body only when it and each
    copy it was made from stand at the same places."""
    theirs = {name: i for i, name in enumerate(their_names)}
    mine = {name: i for i, name in enumerate(names)}

    def same_body(name):
        pieces = name.split("#")
        chain = ["#".join(pieces[:k]) for k in range(2, len(pieces) + 1)]
        return name in theirs and all(c in theirs and theirs[c] == mine.get(c) for c in chain)

    return [(i, theirs[name]) for i, name in enumerate(names) if same_body(name)]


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
            "started_from": record.get("started_from"),
            "loss_curve": {"steps": record["steps"], "losses": record["losses"]}}
    save_shape(out, model, codes, info)
    save_loss_curve(out.with_suffix(".loss.png"), record, title=out.stem)


def save_loss_curve(path, record, title=""):
    """A PNG of the loss terms against the step."""
    from matplotlib.figure import (
        Figure,  # no pyplot: works in scripts and notebooks alike
    )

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


# ---------------------------------------------------------------------------------------------
# The pose prior (``zpt train prior``)
# ---------------------------------------------------------------------------------------------

#: How many generated training clips per motion feed the prior (beyond the dataset's own poses).
PRIOR_CLIPS_PER_MOTION = {"quick": 6, "full": 60}


#: category -> its pose library: modules with the same names (JOINT_NAMES, JOINT_LIMITS, MOTIONS,
#: make_clip, clip_seeds, random_pose, mirror_pose), so one training code serves every category
POSE_LIBRARIES = {"human": "data_gen.poses", "quadruped": "data_gen.quadruped_poses"}


def dataset_category(data_dir) -> str:
    """The category a dataset folder holds ("human" unless its manifest says otherwise)."""
    manifest = Path(data_dir) / "manifest.json"
    return json.loads(manifest.read_text()).get("category", "human") if manifest.is_file() else "human"


def pose_module(category: str = "human"):
    """The pose library module of ``category`` (see :data:`POSE_LIBRARIES`)."""
    import importlib

    if category not in POSE_LIBRARIES:
        raise ValueError(f"unknown category {category!r}: choose from {', '.join(POSE_LIBRARIES)}")
    return importlib.import_module(POSE_LIBRARIES[category])


def pose_library(data_dir, clips_per_motion: int, seed: int = 0, category: str = "human") -> np.ndarray:
    """Training poses (P, J, 3) in degrees: the dataset's pose library (when ``data_dir`` is
    given), generated training clips (seeds below the test range) and extra random poses; every
    pose also mirrored."""
    pose_lib = pose_module(category)
    library = [np.load(Path(data_dir) / "poses" / "train.npz")["euler"]] if data_dir is not None else []
    for motion in pose_lib.MOTIONS:
        for clip_seed in pose_lib.clip_seeds("train", clips_per_motion):
            library.append(pose_lib.make_clip(motion, clip_seed).euler)
    rng = np.random.default_rng([seed, 7])
    for spread in (0.3, 0.6, 0.9):
        library.append(pose_lib.random_pose(rng, 20 * clips_per_motion * len(pose_lib.MOTIONS) // 3, spread))
    euler = np.concatenate(library).astype(np.float32)
    return np.concatenate([euler, pose_lib.mirror_pose(euler).astype(np.float32)])


def held_out_clip_poses(per_motion: int = 2, category: str = "human", split: str = "test") -> np.ndarray:
    """Every frame (P, J, 3) of ``per_motion`` held-out clips of each motion: the ``"test"`` clips
    (read by ``zpt eval`` only) or the ``"validation"`` clips (what training watches and settings
    are chosen on)."""
    pose_lib = pose_module(category)
    return np.concatenate([pose_lib.make_clip(m, s).euler for m in pose_lib.MOTIONS
                           for s in pose_lib.clip_seeds(split, per_motion)])


def prior_config_from_data(data_dir, category: str = "human"):
    """The prior's skeleton: the category's joint names and parents, the moving joints (non-zero
    limits) and the mean rest joints of the training bodies (humans: the dataset's; quadrupeds:
    the first 20 animals of the training pool, generated here)."""
    from zpt_lib.prior import PriorConfig

    pose_lib = pose_module(category)
    joints, parents = [], None
    if category == "human":
        data_dir = Path(data_dir)
        manifest = json.loads((data_dir / "manifest.json").read_text())
        for entry in manifest["bodies"]["train"]:
            with np.load(data_dir / entry["file"]) as z:
                joints.append(z["joints"])
                parents = z["joint_parents"].tolist()
    else:
        from data_gen import quadrupeds as Q

        for seed in Q.quadruped_pool_seeds("train", 20):
            joints.append(Q.make_quadruped(Q.sample_quadruped_params(seed, "train"), resolution=32).joints)
        parents = Q.QUADRUPED_PARENTS.tolist()
    active = np.flatnonzero(np.ptp(pose_lib.JOINT_LIMITS, axis=-1).max(-1) > 0).tolist()
    return PriorConfig(joint_names=list(pose_lib.JOINT_NAMES), parents=parents, active=active,
                       mean_rest_joints=np.mean(joints, axis=0).round(6).tolist())


def train_pose_prior(data_dir, train_config=None, out=None, profile_name: str = "full",
                     progress: bool = True, category: str = "human") -> dict:
    """Train the pose prior of ``category`` on :func:`pose_library`; report its reconstruction
    error on held-out clips; write ``out`` (+ JSON, loss curve) when given. Returns the record
    (with the prior). Quadrupeds need no dataset (``data_dir`` None): their poses are generated."""
    from data_gen.poses import euler_to_rotmat
    from zpt_lib.prior import (
        PriorTrainConfig,
        reconstruction_error,
        save_prior,
        train_prior,
    )

    train_config = train_config or PriorTrainConfig()
    config = prior_config_from_data(data_dir, category)
    euler = pose_library(data_dir if category == "human" else None, PRIOR_CLIPS_PER_MOTION[profile_name],
                         train_config.seed, category)
    rotations = euler_to_rotmat(euler).float().numpy()
    prior, record = train_prior(rotations, config, train_config, progress=progress)
    held_out = euler_to_rotmat(held_out_clip_poses(category=category, split="validation")).float().numpy()
    record["metrics"] = {"held_out_clips": reconstruction_error(prior, held_out), "held_out_split": "validation",
                         "training_poses": reconstruction_error(prior, rotations[:: max(1, len(rotations) // 5000)])}
    if out:
        out = Path(out)
        save_prior(out, prior, {"train_config": asdict(train_config), "metrics": record["metrics"],
                                "data": {"category": category, "poses": int(len(euler)),
                                         "dataset": Path(data_dir).name if category == "human" else "generated",
                                         "clips_per_motion": PRIOR_CLIPS_PER_MOTION[profile_name], "seed": train_config.seed},
                                "trained_seconds": record["seconds"], "trained_on": machine_description(),
                                "loss_curve": {"steps": record["steps"], "losses": record["losses"]}})
        save_loss_curve(out.with_suffix(".loss.png"), record, title=out.stem)
    record["prior"] = prior
    return record


# ---------------------------------------------------------------------------------------------
# The pose field (``zpt train pose``): pairs on the fly, resumable, one CPU or DDP
# ---------------------------------------------------------------------------------------------

@dataclass
class PoseTrainConfig:
    steps: int = 7_000
    pairs_per_step: int = 16
    points_per_pair: int = 1024
    lr: float = 1e-3
    final_lr_share: float = 0.03
    #: share of the pairs whose pose is a code drawn from the prior (the rest: the pose library)
    prior_sample_share: float = 0.5
    #: noise added to the training bodies' shape codes (fitted codes of new characters are inexact)
    code_noise: float = 0.02
    seed: int = 0
    log_every: int = 50
    eval_every: int = 500
    checkpoint_every: int = 500


QUICK_POSE_TRAIN = PoseTrainConfig(steps=150, pairs_per_step=8, points_per_pair=512, log_every=10,
                                   eval_every=50, checkpoint_every=10_000)


@dataclass
class PoseTrainData:
    """Rigged bodies (with their shape codes from the shape checkpoint) and pose-library codes.

    ``bodies`` are T-posed: a target pose is applied to them. ``rests`` (when given) holds each
    body's rest, the mesh the field sees (with its joints there): the body itself, or the body at a
    drawn rest (:func:`data_gen.rests.rested_body`) whose target pose is still absolute."""

    names: list
    bodies: list
    shape_codes: np.ndarray
    library_codes: np.ndarray
    rests: list | None = None

    def rest_of(self, b: int):
        return self.bodies[b] if self.rests is None else self.rests[b]


def load_pose_data(data_dir, shape_checkpoint, prior, profile_name: str = "full", seed: int = 0,
                   rest_copies: int = 0, game_pairs: bool = True, rest_pairs: bool = True,
                   fitted_codes: bool = False, progress: bool = True) -> PoseTrainData:
    """Rigged training bodies with their shape codes, and the pose library encoded by ``prior``.

    When ``data_dir`` holds every body the shape checkpoint was trained on (the full dataset), the
    bodies are those (and their proportioned copies, rebuilt from the same seeds) with the codes
    learnt for them. Otherwise (the quick dataset) they are the dataset's own training bodies with
    codes fitted by the shape module, as for any new character. The poses are the library of the
    dataset's category (its manifest's ``category``: humans or quadrupeds).

    Drawn-rest copies (#18 item 2: the field learns to read the rest off the mesh, the target pose
    stays absolute): those the shape checkpoint was trained on (``ShapeTrainConfig.rest_copies``)
    come with their learnt codes; ``rest_copies`` adds, per T-posed body, that many more, each with a
    code fitted by the shape module as for a new character (:func:`rested_copy`).

    ``game_pairs=False`` leaves out the game-like copies the shape checkpoint was trained on
    (``ShapeTrainConfig.game_copies``): the field then trains on the other bodies alone, read through
    a shape module that has seen game-like ones. ``rest_pairs=False`` likewise leaves out the
    drawn-rest copies it was trained on (``ShapeTrainConfig.rest_copies``): a field that sees every
    body at its T-pose, read through a shape module that knows other rests.

    ``fitted_codes=True`` gives every body the code the shape module fits to it as to a new character
    (:func:`zpt_lib.shape.fit_character`, cached on disk) in place of the one learnt for it in training:
    the kind of code M is handed at test time, which the decoder reads differently (a learnt code is
    tuned with the parts too, a fitted one to the occupancy alone; ``benchmarks/candidate_field.py``).
    """
    from data_gen.build import load_character_file
    from data_gen.game import game_copy, suited_copy
    from data_gen.poses import euler_to_rotmat
    from data_gen.stylized import proportioned_body, random_proportions
    from zpt_lib.prior import encode
    from zpt_lib.shape import fit_character, load_shape

    data_dir = Path(data_dir)
    category = dataset_category(data_dir)
    if rest_copies and category != "human":
        from zpt_lib.errors import ZptError

        raise ZptError(f"{data_dir}: drawn-rest copies are made of human bodies (arms, elbows, knees); this dataset "
                       f"holds {category}s (use rest_copies=0)")
    shape_model, codes, info = load_shape(shape_checkpoint)
    names, labelled = info["data"]["characters"], info["data"]["labelled"]
    body_files = [n for n, is_body in zip(names, labelled) if is_body and "#" not in n]
    bodies, rests, body_codes, kept, base, by_name = [], [], [], [], None, {}
    if all((data_dir / f).is_file() for f in body_files):
        manifest = json.loads((data_dir / "manifest.json").read_text())  # the game copies' seeds
        for i, (name, is_body) in enumerate(zip(names, labelled)):
            if not is_body or ("#game" in name and not game_pairs) or ("#rest" in name and not rest_pairs):
                continue
            at_rest = None
            if "#rest" in name:  # a drawn-rest copy of the entry named before it (made by load_shape_data)
                of, k = name.rsplit("#rest", 1)
                rested = rested_copy(by_name[of], i, int(k))
                body, at_rest = rested.t_pose, rested.body
            elif "#proportions" in name:
                k = int(name.split("#proportions")[1])
                body = proportioned_body(base, random_proportions(np.random.default_rng([PROPORTION_SEED, i, k])))
            elif "#game" in name:
                file, k = name.split("#game")
                body = game_copy(base, body_index(manifest, file), int(k))
            elif "#suited" in name:
                file, k = name.split("#suited")
                body = suited_copy(base, body_index(manifest, file), int(k))
            else:
                body = base = load_character_file(data_dir / name)
            by_name[name] = body
            bodies.append(body)
            rests.append(body if at_rest is None else at_rest)
            body_codes.append(codes[i].numpy())
            kept.append(name)
    else:
        manifest_path = data_dir / "manifest.json"
        if not manifest_path.is_file():
            raise FileNotFoundError(f"{data_dir}: no manifest.json; build the data first: "
                                    f"python -m data_gen build --out {data_dir}")
        for entry in json.loads(manifest_path.read_text())["bodies"]["train"]:
            body = load_character_file(data_dir / entry["file"])
            bodies.append(body)
            rests.append(body)
            body_codes.append(fit_character(shape_model, body, init=codes).code)
            kept.append(entry["file"])
    if rest_copies:
        t_posed = [i for i in range(len(bodies)) if rests[i] is bodies[i]]
        for name, rested, code in _rest_copies(shape_model, codes, bodies, kept, t_posed, rest_copies, progress):
            kept.append(name)
            bodies.append(rested.t_pose)
            rests.append(rested.body)
            body_codes.append(code)
    if fitted_codes:
        from tqdm.auto import tqdm

        learnt = [i for i, name in enumerate(kept) if "#fitted_rest" not in name]  # the copies' are fitted already
        for i in tqdm(learnt, desc="codes fitted as for a new character", disable=not progress):
            body_codes[i] = fit_character(shape_model, rests[i], init=codes).code
    euler = pose_library(data_dir, PRIOR_CLIPS_PER_MOTION[profile_name], seed, category)
    rotations = euler_to_rotmat(euler).float().numpy()
    library_codes = np.concatenate([encode(prior, rotations[a:a + 8192]) for a in range(0, len(rotations), 8192)])
    at_rest = None if all(r is b for r, b in zip(rests, bodies)) else rests
    return PoseTrainData(kept, bodies, np.stack(body_codes).astype(np.float32), library_codes.astype(np.float32),
                         at_rest)


def _rest_copies(shape_model, codes, bodies, names, which, copies: int, progress: bool):
    """[(name, :class:`data_gen.rests.RestedBody`, fitted code)], ``copies`` per body of ``which``
    (indices), each rest drawn from its own seed; the fits are cached on disk like any character's."""
    from tqdm.auto import tqdm

    from zpt_lib.shape import fit_character

    out = []
    for i, k in tqdm([(i, k) for i in which for k in range(copies)], desc="drawn-rest copies (shape fits)",
                     disable=not progress):
        rested = rested_copy(bodies[i], i, k)
        out.append((f"{names[i]}#fitted_rest{k}", rested, fit_character(shape_model, rested.body, init=codes).code))
    return out


class PairSampler:
    """Training pairs on the fly (design section 3): a body, a pose code, surface points by
    barycentric coordinates; the posed points are the same coordinates on the body posed by LBS
    with the code's decoded rotations (from its T-pose, whatever rest the field sees it at). Also
    returns each point's skinning weights and the joints at rest."""

    def __init__(self, data: PoseTrainData, prior, cfg: PoseTrainConfig, rng):
        self.data, self.prior, self.cfg, self.rng = data, prior, cfg, rng
        from zpt_lib.geometry import face_areas

        self.cum_areas = []
        for b in range(len(data.bodies)):  # points spread by area over the mesh the field sees
            rest = data.rest_of(b)
            a = np.cumsum(face_areas(rest.vertices, rest.faces))
            self.cum_areas.append(a / a[-1])

    def _points(self, b: int, n: int):
        body = self.data.bodies[b]
        face = np.minimum(np.searchsorted(self.cum_areas[b], self.rng.random(n)), len(body.faces) - 1)
        r1, r2 = np.sqrt(self.rng.random(n)), self.rng.random(n)
        bary = np.stack([1 - r1, r1 * (1 - r2), r1 * r2], 1).astype(np.float32)
        corners = body.faces[face]  # (n, 3)
        return corners, bary

    def sample(self):
        import torch

        from zpt_lib.skeleton import forward_kinematics

        cfg, data = self.cfg, self.data
        B, n = cfg.pairs_per_step, cfg.points_per_pair
        body_ids = self.rng.integers(len(data.bodies), size=B)
        from_prior = self.rng.random(B) < cfg.prior_sample_share
        codes = np.where(from_prior[:, None], self.rng.standard_normal((B, data.library_codes.shape[1])),
                         data.library_codes[self.rng.integers(len(data.library_codes), size=B)]).astype(np.float32)
        corner_xyz, rest_xyz, corner_w, bary, joints, rest_joints = [], [], [], [], [], []
        for b in body_ids:
            corners, bc = self._points(b, n)
            body, at_rest = data.bodies[b], data.rest_of(b)  # posed from the T-pose, seen at its rest
            corner_xyz.append(body.vertices[corners])
            rest_xyz.append(at_rest.vertices[corners])
            corner_w.append(body.skin_weights[corners])
            bary.append(bc)
            joints.append(body.joints)
            rest_joints.append(at_rest.joints)
        corner_xyz = torch.as_tensor(np.stack(corner_xyz))  # (B, n, 3, 3)
        corner_w = torch.as_tensor(np.stack(corner_w))  # (B, n, 3, J)
        bary_t = torch.as_tensor(np.stack(bary))[..., None]  # (B, n, 3, 1)
        joints_t = torch.as_tensor(np.stack(joints), dtype=torch.float32)
        m = torch.as_tensor(codes)
        with torch.no_grad():
            rotations = self.prior.decode(m)
            _, transforms = forward_kinematics(rotations, joints_t, self.prior.config.parents)
            blended = torch.einsum("bncj,bjrk->bncrk", corner_w, transforms[..., :3, :])
            posed_corners = (blended[..., :3] @ corner_xyz.unsqueeze(-1)).squeeze(-1) + blended[..., 3]
        rest = (torch.as_tensor(np.stack(rest_xyz)) * bary_t).sum(2)
        posed = (posed_corners * bary_t).sum(2)
        weights = (corner_w * bary_t).sum(2)
        noise = cfg.code_noise * self.rng.standard_normal((B, data.shape_codes.shape[1])).astype(np.float32)
        s = torch.as_tensor(data.shape_codes[body_ids] + noise)
        return {"x": rest, "s": s, "m": m, "offsets": posed - rest, "weights": weights,
                "joints": torch.as_tensor(np.stack(rest_joints), dtype=torch.float32)}


@dataclass
class PoseEvalSet:
    """Held-out pairs: validation bodies (shape codes fitted, never seen in training), poses of
    validation clips (their codes from the prior's encoder), and the GT posed vertices by LBS with the clips'
    own rotations. ``vertex_index`` picks the vertices evaluated (all of them for the benchmark)."""

    names: list
    rest: list
    shape_codes: np.ndarray
    pose_codes: np.ndarray
    targets: list  # per body: (P, n, 3)
    vertex_index: list

    def pmd(self, field) -> float:
        from zpt_lib.metrics import pmd
        from zpt_lib.pose import deform

        return float(np.mean([pmd(deform(field, rest, s, self.pose_codes), target)
                              for rest, s, target in zip(self.rest, self.shape_codes, self.targets)]))

    def do_nothing_pmd(self) -> float:
        from zpt_lib.metrics import pmd

        return float(np.mean([pmd(np.broadcast_to(rest, t.shape), t) for rest, t in zip(self.rest, self.targets)]))


def pose_eval_set(data_dir, shape_model, prior, n_bodies: int | None = None, clips_per_motion: int = 2,
                  frame_stride: int = 10, n_vertices: int | None = None, seed: int = 0) -> PoseEvalSet:
    """Build a :class:`PoseEvalSet` from the dataset's validation bodies and validation clips (what
    training is watched on; the test pools are for ``zpt eval`` only)."""
    from data_gen.build import load_character_file
    from data_gen.poses import euler_to_rotmat
    from zpt_lib.prior import encode
    from zpt_lib.shape import fit_character
    from zpt_lib.skeleton import pose_character

    data_dir = Path(data_dir)
    manifest = json.loads((data_dir / "manifest.json").read_text())
    if "validation" not in manifest["bodies"]:
        raise ValueError(f"{data_dir}: the dataset has no validation bodies (it was built before they existed); "
                         "rebuild it with 'python -m data_gen build'")
    entries = manifest["bodies"]["validation"][:n_bodies]
    euler = held_out_clip_poses(clips_per_motion, manifest.get("category", "human"), "validation")[::frame_stride]
    rotations = euler_to_rotmat(euler)
    codes = encode(prior, rotations.float().numpy())
    rng = np.random.default_rng(seed)
    out = PoseEvalSet([], [], np.zeros((0, 0)), codes, [], [])
    shape_codes = []
    for entry in entries:
        body = load_character_file(data_dir / entry["file"])
        index = np.arange(body.n_vertices) if n_vertices is None else \
            np.sort(rng.choice(body.n_vertices, n_vertices, replace=False))
        shape_codes.append(fit_character(shape_model, body).code)
        out.names.append(entry["file"])
        out.rest.append(body.vertices[index])
        out.targets.append(pose_character(body, rotations)[:, index])
        out.vertex_index.append(index)
    out.shape_codes = np.stack(shape_codes).astype(np.float32)
    return out


def _distributed():
    """(rank, world size, device), starting the process group when run under ``torchrun``."""
    import os

    import torch
    import torch.distributed as dist

    world = int(os.environ.get("WORLD_SIZE", "1"))
    cuda = torch.cuda.is_available()
    if world > 1 and not dist.is_initialized():
        dist.init_process_group(backend="nccl" if cuda else "gloo")
    rank = dist.get_rank() if world > 1 else 0
    local = int(os.environ.get("LOCAL_RANK", rank))
    device = torch.device(f"cuda:{local}" if cuda else "cpu")
    if cuda:
        torch.cuda.set_device(device)
    return rank, world, device


def train_pose(data: PoseTrainData, prior, shape_model, field_config=None, cfg: PoseTrainConfig = PoseTrainConfig(),
               out=None, eval_set: PoseEvalSet | None = None, progress: bool = True, resume: bool = True,
               start_from=None, start_other_shape: bool = False) -> dict:
    """Train M (with the frozen ``prior`` and ``shape_model`` inside) on pairs made on the fly, or, when
    ``field_config`` is a :class:`zpt_lib.pose.PaperFieldConfig`, the paper's plain MLP on the same
    pairs; resumable from ``out + '.state'`` (written every ``checkpoint_every`` steps). Under ``torchrun`` every process draws its own pairs and
    DistributedDataParallel averages the gradients, so all processes hold the same weights; only
    rank 0 evaluates and writes. The record has the loss curve and PMD against training time.
    ``start_from``: a pose-field checkpoint of the same configuration whose weights training starts
    from (fine-tuning; the optimiser and the learning-rate schedule start afresh); with
    ``start_other_shape`` that field may have been trained on another shape decoder of the same
    configuration (a fine-tuned one): its heads start, ``shape_model`` stays inside."""
    import torch

    from zpt_lib.io import atomic_path
    from zpt_lib.pose import PoseFieldConfig, build_pose_field, is_paper_field, paper_field_loss, pose_field_loss
    from zpt_lib.training import new_record, train_loop

    rank, world, device = _distributed()
    field_config = field_config or PoseFieldConfig(prior=prior.config.to_dict(), shape=shape_model.config.to_dict())
    torch.manual_seed(cfg.seed)  # the same initial weights in every process
    field = build_pose_field(field_config, prior, shape_model)
    if start_from:
        _start_from(field, field_config, start_from, start_other_shape)
    field = field.to(device)
    plain = is_paper_field(field)
    model = field
    if world > 1:
        model = torch.nn.parallel.DistributedDataParallel(field, device_ids=[device.index] if device.type == "cuda" else None)
    params = [p for p in field.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=cfg.lr)
    rng = np.random.default_rng([cfg.seed, rank])
    record = new_record(curve={"step": [], "seconds": [], "pmd": []}, world_size=world,
                        started_from=str(start_from) if start_from else None,
                        started_on_other_shape=bool(start_from and start_other_shape))
    state_path = Path(str(out) + ".state") if out else None
    if resume and state_path and state_path.is_file():
        state = torch.load(state_path, map_location="cpu", weights_only=False)
        if state["field_config"] == field_config.to_dict() and state["train_config"] == asdict(cfg) \
                and state["record"].get("world_size") == world:
            field.load_state_dict(state["model"])
            opt.load_state_dict(state["opt"])
            record = state["record"]
            rng = state["rngs"][rank]
    sampler = PairSampler(data, prior, cfg, rng)

    def loss_at(step):
        batch = {k: v.to(device) for k, v in sampler.sample().items()}
        out_ = model(batch["x"], batch["s"], batch["m"])
        if plain:  # the paper's M: its offsets alone (the bodies' weights and joints are not its targets)
            return paper_field_loss(out_, batch["offsets"])
        return pose_field_loss(out_, batch["offsets"], batch["weights"], batch["joints"], field_config)

    def evaluate(step, seconds):
        if rank == 0 and eval_set is not None and ((step + 1) % cfg.eval_every == 0 or step == cfg.steps - 1):
            import copy

            record["curve"]["step"].append(step + 1)
            record["curve"]["seconds"].append(seconds)
            record["curve"]["pmd"].append(eval_set.pmd(copy.deepcopy(field).cpu().eval()))  # DDP keeps its own copy

    def checkpoint(step):
        rngs = _gather_rngs(sampler.rng, world)  # every process takes part
        if rank == 0:
            with atomic_path(state_path) as tmp:
                torch.save({"model": field.state_dict(), "opt": opt.state_dict(), "record": record, "rngs": rngs,
                            "field_config": field_config.to_dict(), "train_config": asdict(cfg)}, tmp)

    train_loop(opt, cfg, loss_at, record, "pose field", progress and rank == 0, checkpoint if state_path else None,
               evaluate)
    field = field.cpu().eval()
    if out and rank == 0:
        _write_pose_outputs(out, field, data, cfg, record, eval_set)
        if state_path.exists():
            state_path.unlink()
    record["field"] = field
    return record


def _start_from(field, field_config, path, other_shape: bool = False) -> None:
    """Load the weights of the pose field at ``path`` into ``field``; its configuration must match,
    and so must its frozen prior and shape decoder, but for the shape decoder with ``other_shape``
    (``field``'s own is kept: the heads start from a field trained on another decoder's features)."""
    from zpt_lib.pose import load_pose_field

    import torch

    from zpt_lib.errors import ZptError

    start, _ = load_pose_field(path)
    if start.config.to_dict() != field_config.to_dict():
        raise ZptError(f"{path}: a pose field of another configuration (layers, sizes, prior or shape decoder) "
                       "than the one to train; fine-tuning needs the same one")
    theirs, ours = start.state_dict(), field.state_dict()
    frozen = [k for k, p in field.named_parameters() if not p.requires_grad]
    kept = [k for k in frozen if other_shape and k.startswith("shape.")]
    if any(not torch.equal(ours[k], theirs[k]) for k in frozen if k not in kept):
        raise ZptError(f"{path}: its frozen prior or shape decoder is not the one given; fine-tuning needs the same"
                       + ("" if other_shape else " (or say the shape decoder is another one: zpt train pose --other-shape)"))
    field.load_state_dict({**theirs, **{k: ours[k] for k in kept}}, strict=True)


def _gather_rngs(rng, world):
    """Every process's data generator (so a resumed run draws the same pairs as an unbroken one)."""
    if world == 1:
        return [rng]
    import torch.distributed as dist

    rngs = [None] * world
    dist.all_gather_object(rngs, rng)
    return rngs


def _write_pose_outputs(out, field, data, cfg, record, eval_set):
    from zpt_lib.pose import save_pose_field

    out = Path(out)
    metrics = {}
    if record["curve"]["pmd"]:
        metrics = {"held_out_pmd": record["curve"]["pmd"][-1], "do_nothing_pmd": eval_set.do_nothing_pmd(),
                   "eval_bodies": eval_set.names, "eval_poses": int(len(eval_set.pose_codes))}
    info = {"train_config": asdict(cfg), "metrics": metrics, "trained_seconds": record["seconds"],
            "started_from": record.get("started_from"),
            "trained_on": machine_description() + f", {record['world_size']} process(es)",
            "data": {"bodies": data.names, "library_poses": int(len(data.library_codes)), "seed": cfg.seed},
            "learning_curve": record["curve"], "loss_curve": {"steps": record["steps"], "losses": record["losses"]}}
    save_pose_field(out, field, info)
    save_loss_curve(out.with_suffix(".loss.png"), record, title=out.stem)

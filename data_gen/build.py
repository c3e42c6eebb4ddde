"""``python -m data_gen build``: write the bodies, clips and poses of a profile, with a manifest.

Layout of ``--out DIR`` (every array file is ``.npz``):

    manifest.json             seeds, counts, versions, and a content hash of every file
    bodies/{train,test}/body_XXX.npz   T-posed normalised Anny bodies with their GT rig and
                              occupancy samples (points, inside) for the shape module
    stylized/{train,test}/char_XXX.npz stylized characters (same fields; the train pool's labels
                              are for evaluation only, never for training)
    clothed/test/char_XXX.npz clothed humans (test only)
    clips/{train,test}/MOTION_SEED.npz  motion clips (Euler degrees per joint and frame)
    poses/{train,test}.npz    single poses: random limit-aware poses and frames of the clips
    preview.png               the bodies, parts coloured, and a few posed (when pyvista is there)

Training pairs (body x pose -> posed mesh) are made on the fly by later modules, so the files
stay small. The whole folder is built beside ``DIR`` and renamed into place at the end: an
interrupted build leaves the previous one untouched. Re-running gives identical content hashes.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from data_gen import bodies as body_lib
from data_gen import clothed, stylized
from data_gen import poses as pose_lib
from zpt_lib.parts import PART_NAMES

#: Base seeds: training bodies and the held-out *validation* bodies (what training is watched on;
#: never evaluated: ``zpt eval`` draws its characters from the test pools) use disjoint seed ranges.
TRAIN_BODY_SEED, VALIDATION_BODY_SEED = 10_000, 20_000


@dataclass(frozen=True)
class Profile:
    train_bodies: int
    validation_bodies: int
    clips_per_motion_train: int
    clips_per_motion_test: int
    random_poses_train: int
    random_poses_test: int
    occupancy_points: int
    stylized_train: int = 0
    stylized_test: int = 0
    clothed_test: int = 0


PROFILES = {
    "quick": Profile(6, 3, 1, 1, 200, 50, 20_000, stylized_train=12, stylized_test=12, clothed_test=4),
    "full": Profile(40, 10, 8, 2, 5_000, 500, 100_000, stylized_train=300, stylized_test=40, clothed_test=20),
}


def _array_hash(arrays: dict) -> str:
    h = hashlib.sha256()
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(key.encode())
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def _save(path: Path, root: Path, files: dict, **arrays) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)
    files[str(path.relative_to(root))] = _array_hash(arrays)


def character_arrays(body, occupancy_points: int, seed: int) -> dict:
    """What a character file (body, stylized or clothed) holds (see the module docstring)."""
    from zpt_lib.geometry import sample_occupancy

    rng = np.random.default_rng(seed)
    points, inside = sample_occupancy(body.vertices, body.faces, occupancy_points, rng)
    weights = body.skin_weights
    top = np.argsort(-weights, axis=1)[:, :7]  # Anny binds at most 7 bones per vertex
    return {
        "vertices": body.vertices, "faces": body.faces.astype(np.int32), "parts": body.parts.astype(np.int8),
        "weight_index": top.astype(np.int8), "weight_value": np.take_along_axis(weights, top, 1),
        "joints": body.joints, "joint_parents": body.joint_parents.astype(np.int8),
        "occupancy_points": points, "occupancy_inside": inside,
        "transform_scale": np.float64(body.transform.scale), "transform_offset": body.transform.offset,
        "transform_rotation": body.transform.rotation,
        # another skeleton than Anny's (quadrupeds) is named in the file; human files stay as they were
        **({"joint_names": np.array(body.joint_names)} if list(body.joint_names) != pose_lib.JOINT_NAMES else {}),
    }


def load_character_file(path):
    """Read a character file back into a :class:`~zpt_lib.character.Character` with its GT rig."""
    from zpt_lib.character import Character
    from zpt_lib.geometry import Similarity

    with np.load(path) as z:
        n, j = len(z["vertices"]), len(z["joints"])
        weights = np.zeros((n, j), np.float32)
        np.put_along_axis(weights, z["weight_index"].astype(np.int64), z["weight_value"], axis=1)
        return Character(
            z["vertices"], z["faces"], name=Path(path).stem,
            transform=Similarity(float(z["transform_scale"]), z["transform_offset"], z["transform_rotation"]),
            parts=z["parts"].astype(np.int64), skin_weights=weights, joints=z["joints"],
            joint_names=[str(n) for n in z["joint_names"]] if "joint_names" in z else list(pose_lib.JOINT_NAMES),
            joint_parents=z["joint_parents"].astype(np.int64),
            meta={"occupancy_points": z["occupancy_points"], "occupancy_inside": z["occupancy_inside"]})


def load_clip(path) -> "pose_lib.Clip":
    """Read a clip file; a file without Euler angles of shape (frames, 31, 3) is a clear error."""
    try:
        with np.load(path) as z:
            euler, offset = z["euler"], z["root_offset"]
            clip = pose_lib.Clip(str(z["motion"]), int(z["seed"]), euler, offset, float(z["fps"]))
    except (OSError, KeyError, ValueError) as err:
        raise ValueError(f"{path}: not a clip file ({err})") from err
    if euler.ndim != 3 or euler.shape[1:] != (pose_lib.J, 3) or offset.shape != (len(euler), 3):
        raise ValueError(f"{path}: expected euler (frames, {pose_lib.J}, 3) and root_offset (frames, 3), "
                         f"got {euler.shape} and {offset.shape}")
    return clip


def _versions() -> dict:
    import importlib.metadata as md

    out = {}
    for pkg in ("zpt-workbook", "anny", "torch", "numpy", "libigl", "trimesh"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def _start(out, profile: str, spec, profiles: dict):
    """``(spec, out, staging)``: the profile's spec (or the given one) and a fresh staging folder
    beside ``out``, which :func:`_finish` renames into place."""
    if spec is None and profile not in profiles:
        raise ValueError(f"unknown profile {profile!r}: use one of {', '.join(profiles)}")
    out = Path(out)
    staging = out.with_name(out.name + ".building")
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    return spec or profiles[profile], out, staging


def build(out, profile: str = "quick", preview: bool = True, progress: bool = True,
          spec: Profile | None = None) -> dict:
    """Build the dataset of ``profile`` (or of a custom ``spec``) into ``out``; return the manifest."""
    from tqdm.auto import tqdm

    spec, out, staging = _start(out, profile, spec, PROFILES)
    files: dict = {}
    manifest = {"profile": profile, "spec": spec.__dict__, "versions": _versions(),
                "part_names": PART_NAMES, "joint_names": pose_lib.JOINT_NAMES,
                "seeds": {"train_bodies": TRAIN_BODY_SEED, "validation_bodies": VALIDATION_BODY_SEED,
                          "test_clips_from": pose_lib.TEST_SEED_START,
                          "stylized_train": stylized.POOL_SEEDS["train"], "stylized_test": stylized.POOL_SEEDS["test"],
                          "clothed_test": clothed.CLOTHED_SEED},
                "accessory_kinds": {"train": stylized.TRAIN_KINDS,
                                    "test": stylized.TRAIN_KINDS + stylized.TEST_ONLY_KINDS},
                "bodies": {}, "clips": {}, "poses": {}}

    body_lib.anny_model()  # build Anny (and its cache) before anything else
    jobs = [(split, i, base + i) for split, count, base in
            (("train", spec.train_bodies, TRAIN_BODY_SEED), ("validation", spec.validation_bodies, VALIDATION_BODY_SEED))
            for i in range(count)]
    made = {"train": [], "validation": []}
    for split, i, seed in tqdm(jobs, desc="bodies", disable=not progress):
        params = body_lib.sample_body_params(seed)
        body = body_lib.make_body(params, name=f"{split}_body_{i:03d}")
        _save(staging / "bodies" / split / f"body_{i:03d}.npz", staging, files,
              **character_arrays(body, spec.occupancy_points, seed))
        manifest["bodies"].setdefault(split, []).append({"file": f"bodies/{split}/body_{i:03d}.npz",
                                                         "n_vertices": body.n_vertices, **params.to_dict()})
        made[split].append(body)

    _build_characters(staging, spec, files, manifest, progress)

    _write_clips_and_poses(staging, spec, files, manifest, pose_lib, progress)
    if preview:
        _preview(staging / "preview.png", made["train"][:4] + made["validation"][:2])
    return _finish(staging, out, manifest, files)


def _finish(staging: Path, out: Path, manifest: dict, files: dict) -> dict:
    """Write the manifest (with every file's hash) and move the staged folder into place."""
    manifest["files"] = files
    (staging / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True))
    shutil.rmtree(out, ignore_errors=True)
    staging.rename(out)
    return manifest


def _write_clips_and_poses(staging: Path, spec: Profile, files: dict, manifest: dict, pose_lib, progress: bool):
    """Motion clips of every motion of ``pose_lib`` (the human or the quadruped library) and the
    single-pose files: random poses within the limits plus every 5th clip frame."""
    from tqdm.auto import tqdm

    clip_jobs = [(split, motion, seed) for split, per in (("train", spec.clips_per_motion_train),
                                                          ("test", spec.clips_per_motion_test))
                 for motion in pose_lib.MOTIONS for seed in pose_lib.clip_seeds(split, per)]
    clip_frames = {"train": [], "test": []}
    for split, motion, seed in tqdm(clip_jobs, desc="clips", disable=not progress):
        clip = pose_lib.make_clip(motion, seed)
        name = f"clips/{split}/{motion}_{seed}.npz"
        _save(staging / name, staging, files, euler=clip.euler, root_offset=clip.root_offset,
              fps=np.float32(clip.fps), motion=np.str_(motion), seed=np.int64(seed))
        manifest["clips"].setdefault(split, []).append({"file": name, "motion": motion, "seed": seed,
                                                        "frames": clip.n_frames})
        clip_frames[split].append(clip.euler[::5])

    for split, count, seed in (("train", spec.random_poses_train, 1), ("test", spec.random_poses_test, 2)):
        rng = np.random.default_rng([seed, 7])
        random = pose_lib.random_pose(rng, count)
        frames = np.concatenate(clip_frames[split])
        euler = np.concatenate([random, frames]).astype(np.float32)
        source = np.array(["random"] * len(random) + ["clip"] * len(frames))
        _save(staging / "poses" / f"{split}.npz", staging, files, euler=euler, source=source)
        manifest["poses"][split] = {"file": f"poses/{split}.npz", "random": len(random), "clip_frames": len(frames)}


def _build_characters(staging: Path, spec: Profile, files: dict, manifest: dict, progress: bool):
    """The stylized pools (train: rest pose only, test: with unseen accessory kinds) and the
    clothed test pool."""
    from tqdm.auto import tqdm

    jobs = [("stylized", pool, seed) for pool, count in (("train", spec.stylized_train), ("test", spec.stylized_test))
            for seed in stylized.pool_seeds(pool, count)]
    jobs += [("clothed", "test", clothed.CLOTHED_SEED + i) for i in range(spec.clothed_test)]
    counters: dict = {}
    for family, pool, seed in tqdm(jobs, desc="characters", disable=not progress):
        if family == "stylized":
            character = stylized.make_stylized(stylized.sample_recipe(seed, pool))
            extra = {"accessories": character.meta["accessories"], "recipe": character.meta["recipe"]}
        else:
            character = clothed.make_clothed(clothed.sample_clothed_recipe(seed))
            extra = {"garments": character.meta["garments"], "mode": character.meta["mode"],
                     "n_body_vertices": character.meta["n_body_vertices"], "recipe": character.meta["recipe"]}
        i = counters[(family, pool)] = counters.get((family, pool), -1) + 1
        name = f"{family}/{pool}/char_{i:03d}.npz"
        _save(staging / name, staging, files, **character_arrays(character, spec.occupancy_points, seed))
        manifest.setdefault(family, {}).setdefault(pool, []).append(
            {"file": name, "seed": seed, "n_vertices": character.n_vertices, **extra})


#: Quadruped datasets (``--category quadruped``): training animals (cats, dogs, horses, blends) with
#: their GT parts, hippos as test bodies, the unlabelled stylized training pool and the stylized
#: hippo test pool (the paper's Table 3 role), clips and poses of the quadruped motion library.
QUADRUPED_PROFILES = {
    "quick": Profile(6, 3, 1, 1, 200, 50, 20_000, stylized_train=12, stylized_test=6),
    "full": Profile(240, 10, 8, 2, 5_000, 500, 100_000, stylized_train=300, stylized_test=40),
}


def build_quadrupeds(out, profile: str = "quick", progress: bool = True, spec: Profile | None = None,
                     resolution: int = 96) -> dict:
    """Build the quadruped dataset of ``profile`` (or ``spec``) into ``out``, laid out as the human
    one (bodies/, stylized/, clips/, poses/, manifest.json with ``"category": "quadruped"``), so
    the same training code reads it. ``resolution``: the animals' marching-cubes grid."""
    from tqdm.auto import tqdm

    from data_gen import quadruped_poses as qposes
    from data_gen import quadrupeds as quad
    from data_gen import stylized_quadrupeds as squad
    from zpt_lib.parts import QUADRUPED_PART_NAMES

    spec, out, staging = _start(out, profile, spec, QUADRUPED_PROFILES)
    files: dict = {}
    manifest = {"category": "quadruped", "profile": profile, "spec": spec.__dict__, "versions": _versions(),
                "part_names": QUADRUPED_PART_NAMES, "joint_names": qposes.JOINT_NAMES,
                "seeds": {"train_bodies": quad.QUADRUPED_SEEDS["train"], "validation_bodies": quad.QUADRUPED_SEEDS["validation"],
                          "stylized_train": squad.STYLIZED_QUADRUPED_SEEDS["train"],
                          "stylized_test": squad.STYLIZED_QUADRUPED_SEEDS["test"]},
                "accessory_kinds": {"train": squad.TRAIN_KINDS, "test": squad.TRAIN_KINDS + squad.TEST_ONLY_KINDS},
                "bodies": {}, "stylized": {}, "clips": {}, "poses": {}}
    jobs = [("bodies", split, seed) for split, count in (("train", spec.train_bodies), ("validation", spec.validation_bodies))
            for seed in quad.quadruped_pool_seeds(split, count)]
    jobs += [("stylized", pool, seed) for pool, count in (("train", spec.stylized_train), ("test", spec.stylized_test))
             for seed in squad.quadruped_recipe_seeds(pool, count)]
    counters: dict = {}
    for family, split, seed in tqdm(jobs, desc="animals", disable=not progress):
        i = counters[(family, split)] = counters.get((family, split), -1) + 1
        if family == "bodies":
            params = quad.sample_quadruped_params(seed, split)
            animal = quad.make_quadruped(params, name=f"{split}_animal_{i:03d}", resolution=resolution)
            name, extra = f"bodies/{split}/body_{i:03d}.npz", params.to_dict()
        else:
            recipe = squad.sample_quadruped_recipe(seed, split)
            animal = squad.make_stylized_quadruped(recipe, resolution=resolution)
            name, extra = f"stylized/{split}/char_{i:03d}.npz", {"accessories": recipe.accessories,
                                                                   "recipe": recipe.to_dict()}
        _save(staging / name, staging, files, **character_arrays(animal, spec.occupancy_points, seed))
        manifest[family].setdefault(split, []).append({"file": name, "seed": seed, "n_vertices": animal.n_vertices,
                                                       **extra})
    _write_clips_and_poses(staging, spec, files, manifest, qposes, progress)
    return _finish(staging, out, manifest, files)


def _preview(path: Path, bodies) -> None:
    """A picture of some bodies at rest and in a few clip poses (skipped without pyvista)."""
    try:
        from zpt_lib import viz
    except ImportError:
        return
    from zpt_lib.skeleton import pose_character

    items, titles = [], []
    for b in bodies:
        items.append((b.vertices, b.faces, b.parts))
        titles.append(b.name)
    for motion, body in zip(("walk", "jump", "wave", "kick", "sit", "dance"), bodies):
        clip = pose_lib.make_clip(motion, 0)
        f = clip.n_frames // 2
        items.append((pose_character(body, clip.rotations()[f], clip.root_offset[f]), body.faces, body.parts))
        titles.append(motion)
    viz.gallery(items, path, titles=titles, columns=max(1, (len(items) + 1) // 2))


def summary(manifest: dict, out) -> str:
    b, c, p = manifest["bodies"], manifest["clips"], manifest["poses"]
    sty, clo = manifest.get("stylized", {}), manifest.get("clothed", {})
    motions = sorted({e["motion"] for e in c.get("train", [])}, key=[e["motion"] for e in c["train"]].index)
    sizes = sorted({e["n_vertices"] for e in b["train"]})
    category = "" if manifest.get("category", "human") == "human" else f"{manifest['category']}s, "
    lines = [f"dataset ({category}{manifest['profile']} profile) in {out}",
             f"  bodies: {len(b.get('train', []))} train, {len(b.get('validation', []))} validation "
             f"({f'{sizes[0]} vertices each' if len(sizes) == 1 else f'{sizes[0]}-{sizes[-1]} vertices'}, "
             f"{len(manifest['part_names'])} parts)",
             f"  clips:  {len(c.get('train', []))} train, {len(c.get('test', []))} test "
             f"over {len(motions)} motions ({', '.join(motions)})",
             f"  poses:  {p['train']['random'] + p['train']['clip_frames']} train, "
             f"{p['test']['random'] + p['test']['clip_frames']} test",
             f"  stylized characters: {len(sty.get('train', []))} train (rest pose, unlabelled for training), "
             f"{len(sty.get('test', []))} test",
             *([f"  clothed humans: {len(clo.get('test', []))} test"] if clo else []),
             f"  files:  {len(manifest['files'])} data files and manifest.json"]
    return "\n".join(lines)


SHOW_CHOICES = ("bodies", "stylized-train", "stylized-test", "clothed-test", "game-train", "game-validation",
                "game-test", "suited-validation")


def show(data, out, what: str = "bodies") -> str:
    """Render part of a built dataset to the PNG ``out``: ``bodies`` (some at rest and in clip
    poses), or 12 characters of a pool (``stylized-train``, ``stylized-test``, ``clothed-test``; the
    game-like pools, ``game-train``, ``game-validation`` and ``game-test``, and the suited astronaut-like
    ``suited-validation`` are made on the spot)."""
    from zpt_lib import viz

    data = Path(data)
    manifest_path = data / "manifest.json"
    if not manifest_path.is_file():
        raise FileNotFoundError(f"{data}: no manifest.json; build it first with "
                                f"'python -m data_gen build --out {data}'")
    if what not in SHOW_CHOICES:
        raise ValueError(f"what must be one of {', '.join(SHOW_CHOICES)}, got {what!r}")
    manifest = json.loads(manifest_path.read_text())
    if what.startswith(("game-", "suited-")):
        from data_gen import game

        family, pool = what.split("-")
        if family == "game":
            chars = [game.make_game(game.sample_game_recipe(s, pool)) for s in game.pool_seeds(pool, 12)]
        else:
            chars = [game.make_game(game.sample_suited_recipe(s, pool))
                     for s in game.suited_pool_seeds(pool, 12)]
        titles = [", ".join([c.meta["recipe"]["style"] + (" faceted" if c.meta["recipe"]["faceted"] else "")]
                            + [a["kind"] for a in c.meta["recipe"]["accessories"]]) for c in chars]
        viz.gallery([(c.vertices, c.faces, c.parts) for c in chars], out, titles=titles, columns=6)
    elif what == "bodies":
        entries = manifest["bodies"]["train"][:4] + manifest["bodies"].get("validation", [])[:2]
        _preview(Path(out), [load_character_file(data / e["file"]) for e in entries])
    else:
        family, pool = what.split("-")
        entries = manifest.get(family, {}).get(pool, [])[:12]
        if not entries:
            raise ValueError(f"{data}: the dataset has no {family} {pool} characters")
        chars = [load_character_file(data / e["file"]) for e in entries]
        titles = [", ".join(e.get("accessories") or e.get("garments")) for e in entries]
        viz.gallery([(c.vertices, c.faces, c.parts) for c in chars], out, titles=titles,
                    columns=min(6, len(chars)))
    return summary(manifest, data) + f"\n  picture ({what}): {out}"

"""The ``zpt`` command line.

    zpt info FILE                                   what a mesh file holds (vertices, skeleton, clips)
    zpt prepare FILE                                shape code and parts of a character (cached)
    zpt transfer FILE --pose-from SRC -o OUT        pose a character (BVH, glTF clip, .npy pose)
    zpt eval [--profile quick|full]                 the evaluation suites and their report
    zpt train shape|prior|pose                      train a module (see --help of each)

Exit codes: 0 success, 2 bad usage, 3 bad input (a file that cannot be read or used, a skeleton
that cannot be mapped, a pose of the wrong shape), 4 the models are missing. Outputs are written
to a temporary name and renamed into place: a failed run leaves nothing behind.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from zpt_lib.errors import EXIT_BAD_INPUT, EXIT_NO_MODELS, ZptError
from zpt_lib.pipeline import DEFAULT_PARTS, PART_CHOICES  # numpy only at import time
from zpt_lib.ttt import CLIP_KEYS, TTTConfig  # numpy only at import time

TTT_STEPS = TTTConfig.steps
WRITABLE_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb")  # what save_mesh writes


def _error(message, code=EXIT_BAD_INPUT) -> int:
    print(f"zpt: error: {message}", file=sys.stderr)
    return code


def _rest_options_error(args) -> str | None:
    """What is wrong with ``--rest-arms`` or ``--route`` beside the other options, in words (None: nothing)."""
    from zpt_lib.rest import check_told_arms

    if args.route and (args.rest != "estimate" or args.category != "human"):
        return (f"--route lets a human's estimated rest choose the models: it goes with --rest estimate and "
                f"--category human, not --rest {args.rest} --category {args.category}")
    if args.rest_arms is None:
        return None
    if args.rest != "estimate":
        return f"--rest-arms tells how the arms rest instead of reading it: it goes with --rest estimate, not {args.rest}"
    if args.category != "human":
        return f"--rest-arms tells a human's arms; it is not for --category {args.category}"
    try:
        check_told_arms(args.rest_arms)
    except ValueError as err:
        return f"--rest-arms: {err}"
    return None


def _load_input_character(path, up, category="human"):
    from zpt_lib.io import load_character

    if not Path(path).is_file():
        from zpt_lib.character import MeshError

        raise MeshError(f"{path}: no such file")
    character = load_character(path, up=up, category=category)
    chosen = character.meta["up"]
    if chosen["how"] != "given":
        print(f"zpt: {path}: up axis {chosen['axis']} ({chosen['how']}); --up y|z sets it", file=sys.stderr)
        if chosen.get("weak"):
            print(f"zpt: warning: {path}: the shape says little about which axis is up; check the result "
                  "or pass --up", file=sys.stderr)
    return character


def _models(args):
    from zpt_lib.checkpoints import CheckpointError
    from zpt_lib.pipeline import load_models

    try:
        return load_models(args.checkpoints, category=args.category)
    except (CheckpointError, FileNotFoundError) as err:
        raise _NoModels(f"{err} (the shipped checkpoints live in checkpoints/; --checkpoints names another folder)")


class _NoModels(Exception):
    pass


#: where ``zpt prepare`` says a character's parts came from (``Prepared.meta["parts"]``)
PARTS_IN_WORDS = {"decoder": "", "bones": " (the decoder's, narrowed by the fitted skeleton's)",
                  "bones alone": " (the fitted skeleton's: the decoder's disagreed with them on the arms)"}


def _prepare(args) -> int:
    import numpy as np

    from zpt_lib.character import MeshError
    from zpt_lib.parts import CATEGORY_PART_NAMES
    from zpt_lib.pipeline import prepare
    if problem := _rest_options_error(args):
        return _error(problem, 2)
    try:
        character = _load_input_character(args.file, args.up, args.category)
        models = _models(args)
    except MeshError as err:
        return _error(err)
    except _NoModels as err:
        return _error(err, EXIT_NO_MODELS)
    prepared = prepare(character, models, progress=True, rest=args.rest, joints=args.joints, weights=args.weights,
                       no_human_rest="estimate" if args.human else None, rest_arms=args.rest_arms,
                       parts=args.parts, route=args.route)
    part_names = CATEGORY_PART_NAMES[args.category]
    counts = np.bincount(prepared.parts, minlength=len(part_names))
    print(f"{args.file}: {character.n_vertices} vertices, shape code fitted in {prepared.seconds:.1f} s"
          + (" (cached)" if prepared.meta["cached"] else ""))
    print("  parts" + PARTS_IN_WORDS[prepared.meta["parts"]]
          + ": " + ", ".join(f"{part_names[k]} {c}" for k, c in enumerate(counts) if c))
    print("  " + prepared.rest_in_words(models.prior))
    _print_models(prepared)
    print("  joints: " + ("fitted on the surface (zpt_lib.joint_fit)" if prepared.meta["joints"] == "fit"
                          else "as the pose field finds them"))
    print("  skin weights: " + {"carried": "the pose field's, mixed with the fitted body's carried over",
                                "heat": "the pose field's, mixed with bone heat's from the fitted joints"}.get(
                                    prepared.meta["weights"], "the pose field's"))
    if args.parts_out:
        from zpt_lib.io import atomic_path

        with atomic_path(args.parts_out) as tmp:
            with open(tmp, "wb") as fh:
                np.save(fh, prepared.parts)
        print(f"  wrote the part of every vertex (file order) to {args.parts_out}")
    return 0


def _add_rest_option(parser) -> None:
    parser.add_argument("--rest", choices=["estimate", "t-pose", "unpose"], default="estimate",
                        help="how the character rests: estimate (default; a human's upper arms, read off the mesh, "
                             "so that an A-posed character's arms go where the pose puts them), t-pose (as the "
                             "paper assumes) or unpose (the estimated rest undone on the mesh before the shape "
                             "module and the pose field read it; an experiment, see the README)")
    parser.add_argument("--rest-arms", type=float, default=None, metavar="DEGREES",
                        help="how far the character's upper arms hang below horizontal at rest, when you know it "
                             "(0: a T-pose, about 45: an A-pose; humans, --rest estimate): told, not read off the mesh")
    parser.add_argument("--route", action="store_true",
                        help="humans, --rest estimate: where the rest read turns a limb, read the character by the "
                             "rested models (checkpoints/rested/, trained on bodies at drawn rests; an experiment, "
                             "see the README)")
    parser.add_argument("--human", action="store_true",
                        help="read the rest of a mesh that no human body fits (a human in a bulky costume) as any "
                             "other's; without it such a mesh is read as resting in a T-pose")
    parser.add_argument("--joints", choices=["fit", "field"], default="fit",
                        help="where a human's joints come from: fit (default; the pose field's joints fitted again "
                             "on the character's surface, zpt_lib.joint_fit) or field (as the pose field finds them)")
    parser.add_argument("--weights", choices=["field", "carried", "heat"], default="field",
                        help="where a human's skin weights come from: field (default; the pose field's), carried "
                             "(with fitted joints: the pose field's mixed with those of the body fitted to the "
                             "surface) or heat (the pose field's mixed with bone heat's from the fitted joints); "
                             "the last two are experiments, see the README")
    parser.add_argument("--parts", choices=PART_CHOICES, default=DEFAULT_PARTS,
                        help=f"where a human's parts come from: decoder (the shape decoder's), bones (with fitted "
                             f"joints: the part most likely under both the decoder and the fitted skeleton) or auto "
                             f"(the decoder's, unless the fitted skeleton's disagree with them on the arms: "
                             f"then the skeleton's); default {DEFAULT_PARTS}; see the README")


def _pose_codes_from(args, prior):
    """Pose codes (T, latent) from ``--pose-from`` and its frame options."""
    import numpy as np

    from zpt_lib import retarget

    joint_map = retarget.load_joint_map(args.joint_map) if args.joint_map else None
    source = Path(args.pose_from)
    if not source.is_file():
        raise ValueError(f"{source}: no such file")
    suffix = source.suffix.lower()
    if suffix == ".bvh":
        from zpt_lib.bvh import read_bvh

        n = read_bvh(source).n_frames
        frames = range(n) if args.all_frames else [args.frame]
        if not args.all_frames and not 0 <= args.frame < n:
            raise ValueError(f"{source}: frame {args.frame} out of range (the file has {n} frames)")
        return _codes_saying_what_is_missing(prior, retarget.motion_from_bvh(source, frames), joint_map)
    if suffix in (".glb", ".gltf"):
        from zpt_lib.io import read_gltf

        rig = read_gltf(source)
        clip = int(args.clip) if args.clip is not None and args.clip.isdigit() else args.clip
        times = None if args.all_frames else [args.frame / 30.0]
        return _codes_saying_what_is_missing(prior, retarget.motion_from_gltf(rig, clip, times), joint_map)
    if suffix == ".npy":
        from zpt_lib.pipeline import as_pose_codes

        try:
            array = np.load(source, allow_pickle=False)
        except ValueError as err:
            raise ValueError(f"{source}: not a numpy array file ({err})") from err
        try:
            return as_pose_codes(array, prior)
        except ValueError as err:
            raise ValueError(f"{source}: {err}") from err
    raise ValueError(f"{source}: unknown pose source; use a .bvh file, a rigged .glb/.gltf with animations, "
                     "or a .npy array of pose codes or joint rotations")


def _codes_saying_what_is_missing(prior, motion, joint_map):
    from zpt_lib import retarget

    codes, target = retarget.code_from_motion(prior, motion, joint_map=joint_map)
    if target.missing:
        print(f"zpt: note: {motion.path} has no {' or '.join(c.replace('_', ' ') for c in target.missing)}: "
              "that part of the character stays at its rest", file=sys.stderr)
    return codes


class _Stages:
    """Seconds per stage of a command, printed with -v."""

    def __init__(self, verbose: bool):
        import time

        self.verbose, self.clock, self.start = verbose, time.perf_counter, time.perf_counter()
        self.last = self.start

    def done(self, stage: str) -> None:
        now = self.clock()
        if self.verbose:
            print(f"zpt: {stage}: {now - self.last:.2f} s", file=sys.stderr)
        self.last = now

    def total(self) -> None:
        if self.verbose:
            print(f"zpt: total: {self.clock() - self.start:.2f} s", file=sys.stderr)


def _print_models(prepared) -> None:
    """Which models read the character, where its estimated rest chose them or could (``--route``)."""
    if prepared.meta.get("models") == "rested":
        print("  models: the rested ones (checkpoints/rested/), which read a character at its own rest")
    elif prepared.meta.get("routable"):
        print("  models: the shipped ones; --route would read it, resting as it does, with the rested ones "
              "(an experiment, not the default: the README's rest section)")


def _transfer(args) -> int:
    from zpt_lib.bvh import BVHError
    from zpt_lib.character import MeshError
    from zpt_lib.io import save_animated_glb, save_mesh, save_sequence
    from zpt_lib.pipeline import prepare, transfer_clip
    from zpt_lib.retarget import UnmappedJointsError

    out = Path(args.output)
    if not args.all_frames and out.suffix.lower() not in WRITABLE_SUFFIXES:
        return _error(f"{out}: the output of one pose is a mesh file ({', '.join(WRITABLE_SUFFIXES)})", 2)
    if problem := _rest_options_error(args):
        return _error(problem, 2)
    stages = _Stages(args.verbose)
    try:
        character = _load_input_character(args.file, args.up, args.category)
        stages.done("load the character")
        models = _models(args)
        stages.done("load the models")
        codes = _pose_codes_from(args, models.prior)
        stages.done(f"retarget {len(codes)} pose(s)")
    except (MeshError, BVHError, UnmappedJointsError, ValueError, KeyError) as err:
        return _error(err.args[0] if isinstance(err, KeyError) else err)
    except _NoModels as err:
        return _error(err, EXIT_NO_MODELS)
    prepared = prepare(character, models, progress=True, rest=args.rest, joints=args.joints, weights=args.weights,
                       no_human_rest="estimate" if args.human else None, rest_arms=args.rest_arms,
                       parts=args.parts, on_stage=stages.done, route=args.route)
    print("  " + prepared.rest_in_words(models.prior))
    _print_models(prepared)
    once = args.all_frames and len(codes) > 1 and not args.ttt_every_frame
    ttt_config = None if args.ttt_steps is None else TTTConfig.for_category(models.category, steps=args.ttt_steps)
    frames = transfer_clip(prepared, codes, ttt=not args.no_ttt, batch=args.batch, models=models, ttt_config=ttt_config,
                           ttt_once=once)
    stages.done("pose field" + ("" if args.no_ttt else " and test-time training" + (" (once for the clip)" if once else "")))
    if not args.all_frames:
        save_mesh(out, frames[0], character.faces)
        stages.done("write")
        stages.total()
        print(f"wrote {out} ({character.n_vertices} vertices, the input's order)")
        return 0
    try:
        if out.suffix.lower() == ".glb":
            save_animated_glb(out, character.vertices_in_file_frame(), character.faces, frames, fps=30.0)
        else:
            save_sequence(out, frames, character.faces, fmt=args.format)
            save_animated_glb(out / f"{character.name}.glb", character.vertices_in_file_frame(), character.faces,
                              frames, fps=30.0)
    except MeshError as err:
        return _error(err)
    stages.done("write")
    stages.total()
    print(f"wrote {len(frames)} frames to {out}")
    return 0


def _clip_codes(args, prior) -> dict:
    """{clip name: pose codes (T, latent)} of every ``--pose-from`` file (every frame of each clip)."""
    from zpt_lib import retarget

    joint_map = retarget.load_joint_map(args.joint_map) if args.joint_map else None
    clips = {}

    def add(name, source, motion):  # a clip name taken already (two files' "Walk") gets its file's name
        key = name if name not in clips else f"{source.stem}:{name}"
        clips[key] = _codes_saying_what_is_missing(prior, motion, joint_map)

    for source in map(Path, args.pose_from or []):
        if not source.is_file():
            raise ValueError(f"{source}: no such file")
        if source.suffix.lower() == ".bvh":
            add(source.stem, source, retarget.motion_from_bvh(source))
        elif source.suffix.lower() in (".glb", ".gltf"):
            from zpt_lib.io import read_gltf

            rig = read_gltf(source)
            if not rig.clips:
                raise ValueError(f"{source}: the file has no animation clips to put on the rig")
            for clip in [args.clip] if args.clip else list(rig.clips):
                add(clip.split("|")[-1], source, retarget.motion_from_gltf(rig, clip))
        else:
            raise ValueError(f"{source}: a clip for a rig is a .bvh or a rigged .glb/.gltf with animations")
    return clips


def _rig(args) -> int:
    from zpt_lib.bvh import BVHError
    from zpt_lib.character import MeshError
    from zpt_lib.pipeline import prepare, rig
    from zpt_lib.retarget import UnmappedJointsError
    from zpt_lib.rig_export import save_rigged_glb

    out = Path(args.output)
    if out.suffix.lower() != ".glb":
        return _error(f"{out}: a rig is written as a binary glTF; name the output .glb", 2)
    if problem := _rest_options_error(args):
        return _error(problem, 2)
    stages = _Stages(args.verbose)
    try:
        character = _load_input_character(args.file, args.up, args.category)
        models = _models(args)
        clips = _clip_codes(args, models.prior)
        stages.done(f"load the character, the models and {len(clips)} clip(s)")
    except (MeshError, BVHError, UnmappedJointsError, ValueError) as err:
        return _error(err)
    except _NoModels as err:
        return _error(err, EXIT_NO_MODELS)
    prepared = prepare(character, models, progress=True, rest=args.rest, joints=args.joints, weights=args.weights,
                       no_human_rest="estimate" if args.human else None, rest_arms=args.rest_arms,
                       parts=args.parts, on_stage=stages.done, route=args.route)
    print("  " + prepared.rest_in_words(models.prior))
    _print_models(prepared)
    result = rig(prepared, clips, models, names=args.names, ttt=not args.no_ttt, joints_per_vertex=args.joints_per_vertex)
    stages.done("joints, weights" + ("" if args.no_ttt else " (tuned by test-time training)") + " and clips")
    save_rigged_glb(out, result)
    stages.done("write")
    stages.total()
    frames = sum(len(r) for r in result.clips.values())
    print(f"wrote {out}: {character.n_vertices} vertices skinned to {len(result.joints)} joints ({args.names} names, "
          f"up to {args.joints_per_vertex} a vertex)"
          + (f", {len(result.clips)} clip(s), {frames} frames" if result.clips else ", no clips"))
    return 0


def _info(args) -> int:
    from zpt_lib.bvh import BVHError
    from zpt_lib.character import MeshError
    from zpt_lib.io import load_character

    if Path(args.file).suffix.lower() == ".bvh":
        try:
            return _info_bvh(args)
        except (BVHError, ValueError) as err:
            return _error(err)
    try:
        character = load_character(args.file, up=args.up, category=args.category)
    except MeshError as err:
        print(f"zpt: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    t = character.transform
    print(f"{args.file}")
    print(f"  vertices: {character.n_vertices}   faces: {len(character.faces)}")
    print(f"  height in file units: {1.0 / t.scale:.4g}")
    up = character.meta["up"]
    print(f"  up axis: {up['axis']} ({up['how']})" + ("; weak evidence: pass --up to be sure" if up.get("weak") else ""))
    rig = character.meta.get("rig")
    if rig is None:
        print("  skeleton: none (unrigged)")
    else:
        print(f"  skeleton: {rig.n_joints} joints: {', '.join(rig.joint_names[:12])}"
              + (" ..." if rig.n_joints > 12 else ""))
        for name in rig.clips:
            print(f"  clip {name!r}: {rig.clip_duration(name):.2f} s, {len(rig.frame_times(name))} frames at 30 fps")
        if not rig.clips:
            print("  clips: none")
        from zpt_lib.retarget import motion_from_gltf

        if rig.clips:
            return _print_mapping(motion_from_gltf(rig, times=[0.0]), args)
    return 0


def _info_bvh(args) -> int:
    from zpt_lib.bvh import read_bvh
    from zpt_lib.retarget import motion_from_bvh

    bvh = read_bvh(args.file)
    print(f"{args.file}")
    print(f"  skeleton: {len(bvh.names)} joints: {', '.join(bvh.names[:12])}" + (" ..." if len(bvh.names) > 12 else ""))
    print(f"  motion: {bvh.n_frames} frames at {bvh.fps:.0f} fps")
    return _print_mapping(motion_from_bvh(args.file, frames=[0]), args)


def _print_mapping(motion, args) -> int:
    """How the file's skeleton maps onto ours as a pose source; exit 3 when it cannot."""
    from zpt_lib import retarget

    skeleton = retarget.SKELETONS[args.category]
    try:
        joint_map = retarget.load_joint_map(args.joint_map) if args.joint_map else None
        found = retarget.map_source_joints(motion, skeleton, joint_map)
    except (retarget.UnmappedJointsError, ValueError) as err:
        return _error(f"not usable as a pose source: {err}")
    print(f"  as a {args.category} pose source:")
    for line in retarget.describe_mapping(found, motion, skeleton):
        print(f"    {line}")
    return 0


def _eval(args) -> int:
    from zpt_lib.config import REPO_ROOT, profile
    from zpt_lib.evaluate import evaluate, write_report

    _set_threads(args.threads)
    name = profile(args.profile)
    # the full report is the recorded one; a quick run goes beside the other outputs
    # (a run of some suites only, or of other models, goes beside the other outputs too)
    other_models = Path(args.checkpoints).resolve() != _default_checkpoints().resolve()
    variant = ("" if args.rest == "estimate" else f"_{args.rest}") + ("_route" if args.route else "")
    recorded = name == "full" and not args.suites and not other_models and not variant
    out = Path(args.out or (REPO_ROOT / ("benchmarks/results" if recorded else f"out/eval_{name}{variant}")))
    suites = args.suites.split(",") if args.suites else None
    try:
        metrics = evaluate(name, folder=args.checkpoints, log=out / "eval_rows.jsonl", resume=args.resume,
                           suites=suites, rest=args.rest, route=args.route)
    except FileNotFoundError as err:
        return _error(err, EXIT_NO_MODELS)
    except ValueError as err:
        return _error(err, EXIT_BAD_INPUT)
    command = (f"zpt eval --profile {name}" + (f" --suites {args.suites}" if args.suites else "")
               + (f" --checkpoints {args.checkpoints}" if other_models else "")
               + (f" --rest {args.rest}" if args.rest != "estimate" else "") + (" --route" if args.route else "")
               + (" --resume" if args.resume else ""))
    paths = write_report(metrics, out, command=command)
    print(Path(paths["markdown"]).read_text().split("## per character")[0].rstrip())
    print("wrote", ", ".join(str(p) for p in paths.values()))
    return 0


def _train_shape(args) -> int:
    from dataclasses import replace

    from zpt_lib.config import default_data_dir, profile
    from zpt_lib.shape import ShapeConfig
    from zpt_lib.train import REAL_SHAPE_TRAINING, dataset_category, load_shape_data, shape_train_config, train_shape

    _set_threads(args.threads)
    name = profile(args.profile)
    data_dir = args.data or default_data_dir(name)
    category = dataset_category(data_dir)
    cfg = shape_train_config(name, category)
    if args.steps:
        cfg = replace(cfg, steps=args.steps)
    if args.proportion_copies is not None:
        cfg = replace(cfg, proportion_copies=args.proportion_copies)
    if args.game_copies is not None:
        cfg = replace(cfg, game_copies=args.game_copies)
    if args.suited_copies is not None:
        cfg = replace(cfg, suited_copies=args.suited_copies)
    if args.real_characters:
        cfg = replace(cfg, real_characters=REAL_SHAPE_TRAINING)
    if args.rest_copies is not None:
        cfg = replace(cfg, rest_copies=args.rest_copies)
    try:
        data = load_shape_data(data_dir, proportion_copies=cfg.proportion_copies, game_copies=cfg.game_copies,
                               real_characters=cfg.real_characters, rest_copies=cfg.rest_copies,
                               suited_copies=cfg.suited_copies)
    except (FileNotFoundError, ValueError) as err:
        print(f"zpt: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    sizes = {k: v for k, v in (("hidden", args.hidden), ("layers", args.layers)) if v is not None}
    shape_cfg = ShapeConfig(n_parts=len(data.part_names), w_inverse=0.0 if args.no_inverse else 1.0, **sizes)
    out = args.out or f"checkpoints/shape_{category}.pt"
    print(f"training the shape decoder ({category}s) on {int(data.labelled.sum())} labelled bodies and "
          f"{int((~data.labelled).sum())} unlabelled characters (stylized, real) for {cfg.steps} steps")
    record = train_shape(data, shape_cfg, cfg, out=out, start_from=args.start_from)
    print(f"wrote {out} ({record['seconds']:.0f} s): {record['metrics']}")
    return 0


def _train_prior(args) -> int:
    from dataclasses import replace

    from zpt_lib.config import default_data_dir, profile
    from zpt_lib.prior import PriorTrainConfig
    from zpt_lib.train import train_pose_prior

    _set_threads(args.threads)
    name = profile(args.profile)
    data_dir = Path(args.data or default_data_dir(name))
    if args.category == "human" and not (data_dir / "manifest.json").is_file():
        print(f"zpt: error: {data_dir}: no manifest.json; build the data first: "
              f"python -m data_gen build --out {data_dir}", file=sys.stderr)
        return EXIT_BAD_INPUT
    cfg = PriorTrainConfig(steps=600) if name == "quick" else PriorTrainConfig()
    if args.steps:
        cfg = replace(cfg, steps=args.steps)
    out = args.out or f"checkpoints/pose_prior_{args.category}.pt"
    record = train_pose_prior(data_dir, cfg, out=out, profile_name=name, category=args.category)
    print(f"wrote {out} ({record['seconds']:.0f} s): {record['metrics']}")
    return 0


def _train_pose(args) -> int:
    from dataclasses import replace

    from zpt_lib.checkpoints import CheckpointError
    from zpt_lib.config import default_data_dir, profile
    from zpt_lib.prior import load_prior
    from zpt_lib.shape import load_shape
    from zpt_lib.train import (
        QUICK_POSE_TRAIN,
        PoseTrainConfig,
        dataset_category,
        load_pose_data,
        pose_eval_set,
        train_pose,
    )

    _set_threads(args.threads)
    name = profile(args.profile)
    data_dir = Path(args.data or default_data_dir(name))
    category = dataset_category(data_dir)
    shape_path = args.shape or f"checkpoints/shape_{category}.pt"
    paper = args.field == "paper-mlp"
    out = args.out or f"checkpoints/pose_{'paper_mlp_' if paper else ''}{category}.pt"
    try:
        prior, _ = load_prior(args.prior or f"checkpoints/pose_prior_{category}.pt")
        shape_model, _, _ = load_shape(shape_path)
        data = load_pose_data(data_dir, shape_path, prior, profile_name=name, rest_copies=args.rest_copies,
                              game_pairs=not args.no_game_pairs, rest_pairs=not args.no_rest_pairs,
                              fitted_codes=args.fitted_codes)
    except (CheckpointError, FileNotFoundError) as err:
        print(f"zpt: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    cfg = QUICK_POSE_TRAIN if name == "quick" else PoseTrainConfig()
    if args.steps:
        cfg = replace(cfg, steps=args.steps)
    field_config = None
    if paper:  # the same pairs, steps and schedule; the paper's learning rate
        from zpt_lib.pose import PAPER_FIELD_LR, paper_field_config

        field_config, cfg = paper_field_config(prior, shape_model), replace(cfg, lr=PAPER_FIELD_LR)
    # the learning curve: PMD on a few held-out bodies and clip frames (the benchmark uses them all)
    eval_set = pose_eval_set(data_dir, shape_model, prior, n_bodies=3, frame_stride=40, n_vertices=2000)
    print(f"training {'the paper MLP' if paper else 'the'} pose field ({category}s) on {len(data.bodies)} bodies "
          f"and {len(data.library_codes)} library poses (plus prior samples) for {cfg.steps} steps")
    if args.other_shape and not args.start_from:
        print("zpt: error: --other-shape says the --start-from field was trained on another shape decoder; "
              "give --start-from", file=sys.stderr)
        return EXIT_BAD_INPUT
    record = train_pose(data, prior, shape_model, field_config, cfg=cfg, out=out, eval_set=eval_set,
                        start_from=args.start_from, start_other_shape=args.other_shape)
    import torch.distributed as dist

    if dist.is_initialized() and dist.get_rank() != 0:
        return 0  # under torchrun, rank 0 writes and reports
    from zpt_lib.ttt import save_driving_body

    if not paper:  # the paper's field is not tuned here: it needs no driving body
        driving = Path(out).with_name(f"driving_body_{category}.npz")
        save_driving_body(driving, data.bodies[0], data.shape_codes[0])  # the source body of test-time training
    if record["curve"]["pmd"]:
        print(f"wrote {out} ({record['seconds']:.0f} s): held-out PMD {record['curve']['pmd'][-1]:.2f} "
              f"(do nothing: {eval_set.do_nothing_pmd():.2f})")
    return 0


def _positive_int(text: str) -> int:
    """An argparse type: a whole number of at least 1 (a size, a count)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 1, got {text!r}")
    return value


def _set_threads(threads):
    if threads:
        import torch

        torch.set_num_threads(threads)


def _default_checkpoints():
    from zpt_lib.config import REPO_ROOT

    return REPO_ROOT / "checkpoints"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="zpt", description="Zero-shot pose transfer tools.")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="what a mesh file holds: vertices, skeleton, clips")
    info.add_argument("file", help="an OBJ, PLY, STL, OFF, GLB or glTF file")
    info.add_argument("--up", choices=["y", "z"], default=None, help="the file's up axis (default: read off the file)")
    info.add_argument("--category", choices=["human", "quadruped"], default="human",
                      help="map the skeleton as a human's (default) or a four-legged animal's pose source")
    info.add_argument("--joint-map", default=None, help="a JSON file {our joint: their joint} overriding the mapping")
    info.set_defaults(func=_info)

    prep = sub.add_parser("prepare", help="fit a character's shape code and parts (cached; 'transfer' does it too)")
    prep.add_argument("file", help="an OBJ, PLY, STL, OFF, GLB or glTF character")
    prep.add_argument("--up", choices=["y", "z"], default=None, help="the file's up axis (default: read off the file)")
    prep.add_argument("--parts-out", default=None, help="write the part of every vertex to this .npy file")
    prep.add_argument("--checkpoints", default=str(_default_checkpoints()), help="folder of the shipped models")
    prep.add_argument("--category", choices=["human", "quadruped"], default="human",
                      help="the character's kind: a biped (default) or a four-legged animal")
    _add_rest_option(prep)
    prep.set_defaults(func=_prepare)

    tr = sub.add_parser("transfer", help="pose a character like a BVH frame, a glTF animation frame or a .npy pose",
                        description="Pose an unrigged character. One pose: -o a mesh file. --all-frames: -o a "
                                    "folder (one mesh per frame, plus an animated GLB) or an animated .glb.")
    tr.add_argument("file", help="the character: OBJ, PLY, STL, OFF, GLB or glTF")
    tr.add_argument("--pose-from", required=True, help="a .bvh, a rigged .glb/.gltf with animations, or a .npy "
                                                        "of pose codes (32,) / (T, 32) or joint rotations (31, 3, 3)")
    tr.add_argument("--frame", type=int, default=0, help="the frame to take (glTF: at 30 fps; default 0)")
    tr.add_argument("--clip", default=None, help="glTF animation clip, by name or index (default: the first)")
    tr.add_argument("--all-frames", action="store_true", help="every frame of the clip")
    tr.add_argument("-o", "--output", required=True, help="mesh file (one pose) or folder / .glb (--all-frames)")
    tr.add_argument("--format", choices=["obj", "ply"], default="obj", help="per-frame files (--all-frames)")
    tr.add_argument("--no-ttt", action="store_true", help="skip test-time training (faster, rougher)")
    tr.add_argument("--ttt-steps", type=int, default=None,
                    help=f"Adam steps of test-time training per pose (default {TTT_STEPS}; a clip tuned once tunes "
                         f"{CLIP_KEYS} key frames so; the paper: about 20)")
    tr.add_argument("--batch", type=int, default=8, help="frames per test-time training pass")
    tr.add_argument("--ttt-every-frame", action="store_true",
                    help="with --all-frames: test-time training for every frame (the paper's way; about 5 times "
                         "slower) instead of on 12 key frames blended over the clip (PMD 0.99 x the per-frame way's on "
                         "average over six 100-frame validation clips, at most 1.013 x: benchmarks/results/clip_tuning.json)")
    tr.add_argument("--joint-map", default=None,
                    help="a JSON file {our joint: their joint} overriding how --pose-from's skeleton is mapped "
                         "(see zpt info SOURCE)")
    tr.add_argument("-v", "--verbose", action="store_true", help="print the seconds each stage took")
    tr.add_argument("--up", choices=["y", "z"], default=None, help="the character file's up axis (default: read off the file)")
    tr.add_argument("--checkpoints", default=str(_default_checkpoints()), help="folder of the shipped models")
    tr.add_argument("--category", choices=["human", "quadruped"], default="human",
                    help="human (default): poses from human motion; quadruped: a four-legged character posed "
                         "from an animal's clips (the Quaternius animals, the Khronos Fox)")
    _add_rest_option(tr)
    tr.set_defaults(func=_transfer)

    rg = sub.add_parser("rig", help="the character as a skinned glTF (joints, weights), with clips as skeletal animation",
                        description="Rig an unrigged character: joints where the pose field finds them, its skinning "
                                    "weights (tuned by test-time training), 4 (or 8) per vertex, and each --pose-from clip as "
                                    "per-joint rotations. Opens in Blender, Godot, Unity and three.js.")
    rg.add_argument("file", help="the character: OBJ, PLY, STL, OFF, GLB or glTF")
    rg.add_argument("-o", "--output", required=True, help="the rigged .glb to write")
    rg.add_argument("--pose-from", nargs="*", default=[], metavar="CLIP",
                    help="clips to include: .bvh files or rigged .glb/.gltf files (every clip, or --clip)")
    rg.add_argument("--clip", default=None, help="of a glTF --pose-from, only this clip (by name)")
    rg.add_argument("--names", choices=["cmu", "mixamo"], default="cmu",
                    help="bone names: ours (CMU-style, default) or Mixamo's (mixamorig:Hips, ...)")
    rg.add_argument("--no-ttt", action="store_true", help="the pose field's weights as trained (no tuning)")
    rg.add_argument("--joints-per-vertex", type=int, choices=[4, 8], default=4,
                    help="4 (default: glTF's JOINTS_0/WEIGHTS_0, read by every engine) or 8 (adds JOINTS_1/WEIGHTS_1, "
                         "for tools that read it, such as Babylon.js; three.js, Godot and Unity's common importers "
                         "use the first set alone)")
    rg.add_argument("--joint-map", default=None, help="a JSON file {our joint: their joint} for the clips' skeletons")
    rg.add_argument("-v", "--verbose", action="store_true", help="print the seconds each stage took")
    rg.add_argument("--up", choices=["y", "z"], default=None, help="the character file's up axis (default: read off the file)")
    rg.add_argument("--checkpoints", default=str(_default_checkpoints()), help="folder of the shipped models")
    rg.add_argument("--category", choices=["human", "quadruped"], default="human",
                    help="human (default) or quadruped (a four-legged character, animal clips)")
    _add_rest_option(rg)
    rg.set_defaults(func=_rig)

    ev = sub.add_parser("eval", help="run the evaluation suites and write the report (Markdown, JSON, plot)",
                        description="Every method on the same pairs of the suites stylized, clothed, ablation, "
                                    "parts and real (the real characters of examples/realdata), and "
                                    "with the quadruped models hippo, stylized-hippo and real-quadruped.")
    ev.add_argument("--profile", choices=["quick", "full"], default=None,
                    help="quick: a small slice in minutes; full: the whole tables (default: $ZPT_PROFILE, quick in CI)")
    ev.add_argument("--out", default=None, help="report folder (default: benchmarks/results for full, "
                                                  "out/eval_quick for quick)")
    ev.add_argument("--checkpoints", default=str(_default_checkpoints()), help="folder of the shipped models")
    ev.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    ev.add_argument("--suites", default=None,
                    help="comma-separated suites to run, e.g. game,real (default: all; a partial run "
                         "writes to out/eval_<profile>/, not to the recorded report)")
    ev.add_argument("--resume", action="store_true",
                    help="go on from the cases OUT/eval_rows.jsonl holds (each case's rows are written there as it "
                         "ends), when the same code, models and profile wrote them; without it the run starts afresh")
    ev.add_argument("--rest", choices=["estimate", "unpose"], default="estimate",
                    help="how ours reads a human character's rest: estimate (default: poses taken relative to it) "
                         "or unpose (the rest undone on the mesh first; an experiment, see the README); "
                         "a run with unpose writes to out/eval_<profile>_unpose/")
    ev.add_argument("--route", action="store_true",
                    help="let the estimated rest choose the models: a human whose rest turns a limb is read by the "
                         "rested models (checkpoints/rested/: trained on drawn rests; an experiment, see the "
                         "README); writes to out/eval_<profile>_route/")
    ev.set_defaults(func=_eval)

    train = sub.add_parser("train", help="train a module on a dataset built by 'python -m data_gen build'")
    train_sub = train.add_subparsers(dest="module", required=True)
    shape = train_sub.add_parser("shape", help="the shape auto-decoder (occupancy, parts, inverse constraint)")
    shape.add_argument("--data", default=None, help="dataset folder (default: data/<profile>)")
    shape.add_argument("--profile", choices=["quick", "full"], default=None)
    shape.add_argument("--out", default=None,
                       help="checkpoint to write (default: checkpoints/shape_<category of the data>.pt)")
    shape.add_argument("--steps", type=int, default=None, help="training steps (default: the profile's; full: 12000, 6000 for quadrupeds)")
    shape.add_argument("--no-inverse", action="store_true", help="switch the inverse constraint off (ablation)")
    shape.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    shape.add_argument("--proportion-copies", type=int, default=None,
                       help="labelled copies of each body with cartoon proportions (default: the profile's)")
    shape.add_argument("--game-copies", type=int, default=None,
                       help="labelled game-like copies of each body: chibi, blocky, mech, low-poly, weapons "
                            "(data_gen.game; default: the profile's)")
    shape.add_argument("--suited-copies", type=int, default=None,
                       help="labelled suited (astronaut-like) copies of each body: puffed suit, cuffs, collar, "
                            "backpack, big head, blaster (data_gen.game.suited_copy; default: the profile's, 0)")
    shape.add_argument("--real-characters", action="store_true",
                       help="add the developer set's real characters kept for training (zpt_lib.train."
                            "REAL_SHAPE_TRAINING) as unlabelled shape data")
    shape.add_argument("--rest-copies", type=int, default=None,
                       help="labelled copies of each labelled body at a rest drawn from the range real characters "
                            "rest in (data_gen.rests; default: the profile's, 0); 'zpt train pose' then trains on "
                            "them too")
    shape.add_argument("--hidden", type=_positive_int, default=None,
                       help="width of the decoder's hidden layers (default: zpt_lib.shape.ShapeConfig's, 128)")
    shape.add_argument("--layers", type=_positive_int, default=None,
                       help="hidden layers of F, the point embedding (default: zpt_lib.shape.ShapeConfig's, 4)")
    shape.add_argument("--start-from", default=None,
                       help="a shape checkpoint of the same configuration to start from (fine-tuning: its decoder, "
                            "and its codes of the characters it shares with this data; added copies start afresh)")
    shape.set_defaults(func=_train_shape)

    prior = train_sub.add_parser("prior", help="the VPoser-style pose prior (a VAE over joint rotations)")
    prior.add_argument("--data", default=None, help="dataset folder (default: data/<profile>)")
    prior.add_argument("--profile", choices=["quick", "full"], default=None)
    prior.add_argument("--category", choices=["human", "quadruped"], default="human",
                       help="whose poses: humans (the dataset's library and motions) or quadrupeds (generated)")
    prior.add_argument("--out", default=None, help="checkpoint to write (default: checkpoints/pose_prior_<category>.pt)")
    prior.add_argument("--steps", type=int, default=None, help="training steps (default: the profile's)")
    prior.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    prior.set_defaults(func=_train_prior)

    pose = train_sub.add_parser("pose", help="the pose deformation field M([x, s, m]); also under torchrun (DDP)")
    pose.add_argument("--data", default=None, help="dataset folder (default: data/<profile>)")
    pose.add_argument("--profile", choices=["quick", "full"], default=None)
    pose.add_argument("--shape", default=None,
                      help="shape checkpoint (bodies' codes; default: checkpoints/shape_<category of the data>.pt)")
    pose.add_argument("--prior", default=None, help="pose prior checkpoint (default: checkpoints/pose_prior_<category>.pt)")
    pose.add_argument("--out", default=None, help="checkpoint to write (default: checkpoints/pose_<category>.pt, "
                      "or pose_paper_mlp_<category>.pt with --field paper-mlp)")
    pose.add_argument("--field", choices=["ours", "paper-mlp"], default="ours",
                      help="ours (skinning weights, joints and a residual from the shape features) or the paper's "
                           "plain MLP [x, s, m] -> dx, trained on the same pairs for comparison")
    pose.add_argument("--steps", type=int, default=None, help="training steps (default: the profile's)")
    pose.add_argument("--threads", type=int, default=None, help="torch CPU threads per process")
    pose.add_argument("--start-from", default=None,
                      help="a pose-field checkpoint of the same configuration to start from (fine-tuning; the "
                           "optimiser and learning-rate schedule start afresh)")
    pose.add_argument("--other-shape", action="store_true",
                      help="the --start-from field was trained on another shape decoder of the same configuration "
                           "(e.g. the one --shape was fine-tuned from): its heads start, --shape's decoder goes inside")
    pose.add_argument("--rest-copies", type=int, default=0,
                      help="copies of each body at a rest drawn from the range real characters rest in (arms 0-60 "
                           "degrees down, elbows and knees bent; data_gen.rests), codes fitted; the target pose "
                           "stays absolute (default 0: every body rests in its T-pose)")
    pose.add_argument("--no-game-pairs", action="store_true",
                      help="leave out the game-like copies the shape checkpoint was trained on (zpt train shape "
                           "--game-copies): the field trains on the other bodies, through a shape module that knows both")
    pose.add_argument("--no-rest-pairs", action="store_true",
                      help="leave out the drawn-rest copies the shape checkpoint was trained on (zpt train shape "
                           "--rest-copies): the field sees every body at its T-pose, through a shape module that "
                           "knows other rests")
    pose.add_argument("--fitted-codes", action="store_true",
                      help="give every training body the shape code fitted to it as to a new character (what the "
                           "field is handed at test time) instead of the code learnt for it in training")
    pose.set_defaults(func=_train_pose)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ZptError as err:  # bad input found past a command's own checks: its message, no traceback
        return _error(err, err.exit_code)


def skip_compile_imports() -> None:
    """Spare a command-line run torch.compile's machinery, about 0.9 s of a 4 s cold start on 2 cores.

    ``torch.optim`` imports ``torch._dynamo`` on an optimizer's first use only to mark its methods
    "do not compile" (and to place graph breaks around ``Adam.step``). A ``zpt`` process never
    compiles, so this marks those methods as already handled and runs Adam's step as torch's own
    wrapper does (gradients off), minus the graph breaks: the arithmetic is torch's, unchanged.
    Only the ``zpt`` entry point calls it; a Python session that imports the library keeps torch
    as it is. Nothing here is needed for correctness: if torch changes these internals, nothing
    matches and the import simply happens as before."""
    import functools

    import torch
    import torch._compile

    if "torch._dynamo" in sys.modules:
        return
    marker = torch._compile._disable_dynamo(lambda: None).__code__  # the wrapper every marked method shares
    for method in vars(torch.optim.Optimizer).values():
        if getattr(method, "__code__", None) is marker and hasattr(method, "__wrapped__"):
            method.__wrapped__.__dynamo_disable = method.__wrapped__
    adam_step = getattr(torch.optim.Adam.step, "__wrapped__", None)
    if adam_step is None or getattr(torch.optim.Adam.step, "hooked", False):
        return

    @functools.wraps(adam_step)
    def step(self, closure=None):
        with torch.no_grad():  # what torch.optim's wrapper does (differentiable=False, our only use)
            return adam_step(self, closure)

    torch.optim.Adam.step = step


def run() -> None:
    """The ``zpt`` console command: :func:`main` in a process of its own.

    For the commands a user waits on, the process ends as soon as ``main`` returns and the
    output is flushed (``os._exit``): Python's own teardown of a process that imported torch
    and loaded models takes about 0.3 s of a 4 s cold start on 2 cores, and frees nothing the
    operating system would not. Every file the library writes is closed (and moved into place)
    before ``main`` returns; an exception still ends the process the usual way."""
    waited_on = len(sys.argv) > 1 and sys.argv[1] in ("transfer", "prepare", "rig")
    if waited_on:
        skip_compile_imports()
    code = main()
    if not waited_on:
        sys.exit(code)
    import logging

    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code or 0)


if __name__ == "__main__":
    run()

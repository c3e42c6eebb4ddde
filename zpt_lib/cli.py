"""The ``zpt`` command line. ``zpt info FILE`` says what a mesh file holds.

Exit codes: 0 success, 2 bad usage, 3 bad input file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_BAD_INPUT = 3


def _info(args) -> int:
    from zpt_lib.character import MeshError
    from zpt_lib.io import load_character

    try:
        character = load_character(args.file, up=args.up)
    except MeshError as err:
        print(f"zpt: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    t = character.transform
    print(f"{args.file}")
    print(f"  vertices: {character.n_vertices}   faces: {len(character.faces)}")
    print(f"  height in file units: {1.0 / t.scale:.4g}")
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
    return 0


def _train_shape(args) -> int:
    from dataclasses import replace

    from zpt_lib.config import default_data_dir, profile
    from zpt_lib.shape import ShapeConfig
    from zpt_lib.train import (
        QUICK_TRAIN,
        ShapeTrainConfig,
        load_shape_data,
        train_shape,
    )

    _set_threads(args.threads)
    name = profile(args.profile)
    data_dir = args.data or default_data_dir(name)
    cfg = QUICK_TRAIN if name == "quick" else ShapeTrainConfig()
    if args.steps:
        cfg = replace(cfg, steps=args.steps)
    if args.proportion_copies is not None:
        cfg = replace(cfg, proportion_copies=args.proportion_copies)
    try:
        data = load_shape_data(data_dir, proportion_copies=cfg.proportion_copies)
    except FileNotFoundError as err:
        print(f"zpt: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    shape_cfg = ShapeConfig(w_inverse=0.0) if args.no_inverse else ShapeConfig()
    print(f"training the shape decoder on {int(data.labelled.sum())} labelled bodies and "
          f"{int((~data.labelled).sum())} unlabelled stylized characters for {cfg.steps} steps")
    record = train_shape(data, shape_cfg, cfg, out=args.out)
    print(f"wrote {args.out} ({record['seconds']:.0f} s): {record['metrics']}")
    return 0


def _train_prior(args) -> int:
    from dataclasses import replace

    from zpt_lib.config import default_data_dir, profile
    from zpt_lib.prior import PriorTrainConfig
    from zpt_lib.train import train_pose_prior

    _set_threads(args.threads)
    name = profile(args.profile)
    data_dir = Path(args.data or default_data_dir(name))
    if not (data_dir / "manifest.json").is_file():
        print(f"zpt: error: {data_dir}: no manifest.json; build the data first: "
              f"python -m data_gen build --out {data_dir}", file=sys.stderr)
        return EXIT_BAD_INPUT
    cfg = PriorTrainConfig(steps=600) if name == "quick" else PriorTrainConfig()
    if args.steps:
        cfg = replace(cfg, steps=args.steps)
    record = train_pose_prior(data_dir, cfg, out=args.out, profile_name=name)
    print(f"wrote {args.out} ({record['seconds']:.0f} s): {record['metrics']}")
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
        load_pose_data,
        pose_eval_set,
        train_pose,
    )

    _set_threads(args.threads)
    name = profile(args.profile)
    data_dir = Path(args.data or default_data_dir(name))
    try:
        prior, _ = load_prior(args.prior)
        shape_model, _, _ = load_shape(args.shape)
        data = load_pose_data(data_dir, args.shape, prior, profile_name=name)
    except (CheckpointError, FileNotFoundError) as err:
        print(f"zpt: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    cfg = QUICK_POSE_TRAIN if name == "quick" else PoseTrainConfig()
    if args.steps:
        cfg = replace(cfg, steps=args.steps)
    # the learning curve: PMD on a few held-out bodies and clip frames (the benchmark uses them all)
    eval_set = pose_eval_set(data_dir, shape_model, prior, n_bodies=3, frame_stride=40, n_vertices=2000)
    print(f"training the pose field on {len(data.bodies)} bodies and {len(data.library_codes)} library poses "
          f"(plus prior samples) for {cfg.steps} steps")
    record = train_pose(data, prior, shape_model, cfg=cfg, out=args.out, eval_set=eval_set)
    if record["curve"]["pmd"]:
        print(f"wrote {args.out} ({record['seconds']:.0f} s): held-out PMD {record['curve']['pmd'][-1]:.2f} "
              f"(do nothing: {eval_set.do_nothing_pmd():.2f})")
    return 0


def _set_threads(threads):
    if threads:
        import torch

        torch.set_num_threads(threads)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="zpt", description="Zero-shot pose transfer tools.")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="what a mesh file holds: vertices, skeleton, clips")
    info.add_argument("file", help="an OBJ, PLY, STL, OFF, GLB or glTF file")
    info.add_argument("--up", choices=["y", "z"], default="y", help="the file's up axis (default y)")
    info.set_defaults(func=_info)

    train = sub.add_parser("train", help="train a module on a dataset built by 'python -m data_gen build'")
    train_sub = train.add_subparsers(dest="module", required=True)
    shape = train_sub.add_parser("shape", help="the shape auto-decoder (occupancy, parts, inverse constraint)")
    shape.add_argument("--data", default=None, help="dataset folder (default: data/<profile>)")
    shape.add_argument("--profile", choices=["quick", "full"], default=None)
    shape.add_argument("--out", default="checkpoints/shape_human.pt", help="checkpoint to write")
    shape.add_argument("--steps", type=int, default=None, help="training steps (default: the profile's)")
    shape.add_argument("--no-inverse", action="store_true", help="switch the inverse constraint off (ablation)")
    shape.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    shape.add_argument("--proportion-copies", type=int, default=None,
                       help="labelled copies of each body with cartoon proportions (default: the profile's)")
    shape.set_defaults(func=_train_shape)

    prior = train_sub.add_parser("prior", help="the VPoser-style pose prior (a VAE over joint rotations)")
    prior.add_argument("--data", default=None, help="dataset folder (default: data/<profile>)")
    prior.add_argument("--profile", choices=["quick", "full"], default=None)
    prior.add_argument("--out", default="checkpoints/pose_prior_human.pt", help="checkpoint to write")
    prior.add_argument("--steps", type=int, default=None, help="training steps (default: the profile's)")
    prior.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    prior.set_defaults(func=_train_prior)

    pose = train_sub.add_parser("pose", help="the pose deformation field M([x, s, m]); also under torchrun (DDP)")
    pose.add_argument("--data", default=None, help="dataset folder (default: data/<profile>)")
    pose.add_argument("--profile", choices=["quick", "full"], default=None)
    pose.add_argument("--shape", default="checkpoints/shape_human.pt", help="shape checkpoint (bodies' codes)")
    pose.add_argument("--prior", default="checkpoints/pose_prior_human.pt", help="pose prior checkpoint")
    pose.add_argument("--out", default="checkpoints/pose_human.pt", help="checkpoint to write")
    pose.add_argument("--steps", type=int, default=None, help="training steps (default: the profile's)")
    pose.add_argument("--threads", type=int, default=None, help="torch CPU threads per process")
    pose.set_defaults(func=_train_pose)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())

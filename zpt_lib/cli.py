"""The ``zpt`` command line. ``zpt info FILE`` says what a mesh file holds.

Exit codes: 0 success, 2 bad usage, 3 bad input file.
"""

from __future__ import annotations

import argparse
import sys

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
    from zpt_lib.train import QUICK_TRAIN, ShapeTrainConfig, load_shape_data, train_shape

    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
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
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())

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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="zpt", description="Zero-shot pose transfer tools.")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="what a mesh file holds: vertices, skeleton, clips")
    info.add_argument("file", help="an OBJ, PLY, STL, OFF, GLB or glTF file")
    info.add_argument("--up", choices=["y", "z"], default="y", help="the file's up axis (default y)")
    info.set_defaults(func=_info)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())

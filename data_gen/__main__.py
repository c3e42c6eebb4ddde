"""Command line: ``python -m data_gen build --profile quick|full [--category human|quadruped] --out DIR``."""

from __future__ import annotations

import argparse
import sys
import time

from data_gen.build import SHOW_CHOICES


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m data_gen",
                                     description="Build the synthetic data of the ZPT Workbook.")
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="write bodies, motion clips and poses with a manifest")
    b.add_argument("--profile", choices=["quick", "full"], default=None,
                   help="quick (CI, minutes) or full (the shipped checkpoints); default $ZPT_PROFILE")
    b.add_argument("--category", choices=["human", "quadruped"], default="human",
                   help="humans (Anny bodies, stylized and clothed characters) or quadrupeds (procedural animals)")
    b.add_argument("--out", default=None, help="output folder (default: data/<profile>, data/<profile>_quadruped)")
    b.add_argument("--no-preview", action="store_true", help="skip the preview picture")
    s = sub.add_parser("show", help="render a picture of a built dataset (bodies at rest and posed)")
    s.add_argument("--data", required=True, help="a folder written by 'build'")
    s.add_argument("--out", default="out/dataset.png", help="PNG to write (default out/dataset.png)")
    s.add_argument("--what", default="bodies",
                   choices=SHOW_CHOICES,
                   help="what to draw (default: bodies at rest and posed)")
    args = parser.parse_args(argv)
    if args.command == "show":
        from data_gen.build import show

        print(show(args.data, args.out, args.what))
        return 0

    from zpt_lib.config import default_data_dir, profile

    from data_gen.build import build, build_quadrupeds, summary

    name = profile(args.profile)
    start = time.perf_counter()
    if args.category == "quadruped":
        out = args.out or default_data_dir(name).with_name(f"{name}_quadruped")
        manifest = build_quadrupeds(out, name)
    else:
        out = args.out or default_data_dir(name)
        manifest = build(out, name, preview=not args.no_preview)
    print(summary(manifest, out))
    print(f"  took {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Experiment data: the quadruped dataset with another proportion jitter for the labelled animals.

Does a decoder trained on animals whose proportions reach hippo-like girth understand hippos? Builds a
smaller full-resolution dataset (240 labelled animals, 150 stylized) with
``data_gen.quadrupeds.PROPORTION_JITTER["lengths"] = --jitter`` and prints how far the training girth
(torso radius / leg length) now reaches into the hippos'. Then train and measure:

    python benchmarks/quadruped_jitter_data.py --jitter 0.75 --out /tmp/qwide
    zpt train shape --profile full --data /tmp/qwide --out /tmp/qwide_ck/shape_quadruped.pt --steps 6000
    python benchmarks/quadruped_parts.py --checkpoint /tmp/qwide_ck/shape_quadruped.pt --name parts_quadruped_jitter075
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--jitter", type=float, required=True, help="the lengths' log-uniform half-width (shipped: 0.75)")
    parser.add_argument("--out", required=True, help="dataset folder to write")
    args = parser.parse_args()
    import data_gen.quadrupeds as Q
    from data_gen.build import Profile, build_quadrupeds

    Q.PROPORTION_JITTER["lengths"] = args.jitter
    train = [Q.sample_quadruped_params(s, "train") for s in Q.quadruped_pool_seeds("train", 240)]
    hippos = [Q.sample_quadruped_params(s, "test") for s in Q.quadruped_pool_seeds("test", 10)]
    girth = [p.torso_radius / p.leg_length for p in train]
    lightest = min(p.torso_radius / p.leg_length for p in hippos)
    print(f"girth (torso/leg): training animals up to {max(girth):.2f}, hippos from {lightest:.2f}; "
          f"{sum(g > lightest for g in girth)} training animals above the lightest hippo")
    build_quadrupeds(args.out, "full", spec=Profile(240, 10, 1, 1, 500, 50, 100_000, stylized_train=150, stylized_test=10))


if __name__ == "__main__":
    main()

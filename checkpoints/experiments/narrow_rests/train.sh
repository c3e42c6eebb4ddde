#!/bin/bash
# The shipped-width shape decoder trained on drawn rests from the start (session 37) and a pose field on its
# features (session 38); run from the repository root.
set -e
export ANNY_CACHE_DIR=${ANNY_CACHE_DIR:-$PWD/.cache/anny} ZPT_CACHE_DIR=${ZPT_CACHE_DIR:-$PWD/.cache}
D=checkpoints/experiments/narrow_rests
[ -f data/full/manifest.json ] || .venv/bin/python -m data_gen build --profile full --out data/full   # 5 min
# 25 min on 2 cores: the shipped width, from scratch, the shipped data plus a drawn-rest copy of every labelled body
.venv/bin/zpt train shape --profile full --data data/full --game-copies 2 --real-characters --rest-copies 1 \
    --steps 12000 --out $D/shape_human.pt
# 15 min: the pose field on its features, as experiments/game's (2,000 steps); it trains on the decoder's
# drawn-rest copies too (load_pose_data takes every body the decoder was trained on)
.venv/bin/zpt train pose --profile full --data data/full --shape $D/shape_human.pt --out $D/pose_human.pt --steps 2000

#!/bin/bash
# The wide shape decoder candidate (session 37) and a pose field on its features; run from the repository root.
set -e
export ANNY_CACHE_DIR=${ANNY_CACHE_DIR:-$PWD/.cache/anny} ZPT_CACHE_DIR=${ZPT_CACHE_DIR:-$PWD/.cache}
D=checkpoints/experiments/wide
[ -f data/full/manifest.json ] || .venv/bin/python -m data_gen build --profile full --out data/full   # 5 min
# 37 min on 2 cores: twice the shipped width, from scratch, the shipped data plus a drawn-rest copy of every labelled body
.venv/bin/zpt train shape --profile full --data data/full --game-copies 2 --real-characters --rest-copies 1 \
    --hidden 256 --steps 12000 --out $D/shape_human.pt
# 16 min: the pose field on its features, as experiments/game's (2,000 steps)
.venv/bin/zpt train pose --profile full --data data/full --shape $D/shape_human.pt --out $D/pose_human.pt --steps 2000

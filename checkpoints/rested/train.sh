#!/bin/bash
# The rested models (session 38; made as checkpoints/experiments/narrow_rests_t_field): the same decoder (a copy of experiments/narrow_rests/shape_human.pt), and a
# pose field trained on its T-posed bodies alone (--no-rest-pairs); run from the repository root.
set -e
export ANNY_CACHE_DIR=${ANNY_CACHE_DIR:-$PWD/.cache/anny} ZPT_CACHE_DIR=${ZPT_CACHE_DIR:-$PWD/.cache}
D=checkpoints/rested
[ -f data/full/manifest.json ] || .venv/bin/python -m data_gen build --profile full --out data/full   # 5 min
cp checkpoints/experiments/narrow_rests/shape_human.pt checkpoints/experiments/narrow_rests/shape_human.json $D/
# 13 min on 2 cores
.venv/bin/zpt train pose --profile full --data data/full --shape $D/shape_human.pt --no-rest-pairs \
    --out $D/pose_human.pt --steps 2000

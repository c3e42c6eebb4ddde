#!/bin/bash
# Session 40's candidate for #18 (suited, astronaut-like training characters): the shipped shape decoder fine-tuned
# 4,000 steps with one labelled suited copy of each training body beside its game-like copies and the real training
# characters (data_gen.game.suited_copy), and a pose field whose heads start from the shipped field's (--other-shape),
# trained 2,000 steps on the new decoder's features, suited pairs included. Run from the repository root.
set -e
export ANNY_CACHE_DIR=${ANNY_CACHE_DIR:-$PWD/.cache/anny} ZPT_CACHE_DIR=${ZPT_CACHE_DIR:-$PWD/.cache}
D=checkpoints/experiments/suited
[ -f data/full/manifest.json ] || .venv/bin/python -m data_gen build --profile full --out data/full   # 5-7 min
# about 15 min on 2 cores
.venv/bin/zpt train shape --profile full --data data/full --game-copies 2 --suited-copies 1 --real-characters \
    --start-from checkpoints/shape_human.pt --steps 4000 --out $D/shape_human.pt 2>&1 | tee checkpoints/logs/experiment_suited_shape.log
# about 15 min on 2 cores
.venv/bin/zpt train pose --profile full --data data/full --shape $D/shape_human.pt --start-from checkpoints/pose_human.pt \
    --other-shape --steps 2000 --out $D/pose_human.pt 2>&1 | tee checkpoints/logs/experiment_suited_pose.log

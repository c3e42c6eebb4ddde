cd /work/main; while [ ! -f .venv/.installed ]; do sleep 20; done
export ANNY_CACHE_DIR=$PWD/.cache/anny ZPT_CACHE_DIR=$PWD/.cache; D=out/experiments/game_finetune7k
[ -f data/full/manifest.json ] || .venv/bin/python -m data_gen build --profile full --out data/full
[ -f $D/shape_human.pt ] || .venv/bin/zpt train shape --profile full --data data/full --game-copies 2 --real-characters --start-from checkpoints/shape_human.pt --steps 4000 --out $D/shape_human.pt
[ -f $D/pose_human.pt ] || .venv/bin/zpt train pose --profile full --data data/full --shape $D/shape_human.pt --out $D/pose_human.pt --steps 7000
echo PIPELINE DONE

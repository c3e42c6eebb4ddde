"""Exploration behind zpt_lib.ttt.TTTConfig's defaults: step size, tuned heads, sample counts.

5 unseen stylized test characters (every 2nd of the first 10) x 6 held-out clip frames, the shipped
models; PMD / ELS after TTT and seconds per pair (TTT + deformation, 2 threads). Prints a line per
setting; the run behind the defaults is in benchmarks/results/ttt_sweep.txt.

    python benchmarks/ttt_sweep.py
"""
import sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import sys, time, torch, numpy as np
from dataclasses import replace
torch.set_num_threads(2)
from zpt_lib.pipeline import load_models, prepare
from zpt_lib import ttt as T
from zpt_lib.metrics import pmd, els
from zpt_lib.prior import encode
from zpt_lib.train import held_out_clip_poses
from zpt_lib.skeleton import pose_character
from data_gen.poses import euler_to_rotmat
from data_gen import stylized as sty
models=load_models()
fr=held_out_clip_poses(1); pick=np.linspace(0,len(fr)-1,6).round().astype(int)
rot=euler_to_rotmat(fr[pick]).float().numpy(); codes=encode(models.prior,rot)
chars=[sty.make_stylized(sty.sample_recipe(s,"test")) for s in sty.pool_seeds("test",10)[::2]]
preps=[prepare(c,models) for c in chars]; gts=[pose_character(c,rot) for c in chars]
base=[T.deform_with(models.field,p.subject,codes) for p in preps]
print('no TTT   PMD %.3f ELS %.4f'%(np.mean([pmd(b,g) for b,g in zip(base,gts)]), np.mean([els(b,g,c.faces) for b,g,c in zip(base,gts,chars)])))
configs=[dict(lr=1e-3, heads=("R",), volume_pairs=500, edge_faces=500, driving_points=400),
         dict(lr=5e-4, heads=("R",), volume_pairs=500, edge_faces=500, driving_points=400),
         dict(lr=2e-4, heads=("R",), volume_pairs=500, edge_faces=500, driving_points=400),
         dict(lr=1e-3, heads=("W", "R"), volume_pairs=500, edge_faces=500, driving_points=400),
         dict(lr=3e-4, heads=("W", "R"), volume_pairs=500, edge_faces=500, driving_points=400),
         dict(lr=1e-3, heads=("R",), steps=40, volume_pairs=500, edge_faces=500, driving_points=400),
         dict(lr=1e-3, heads=("W", "R"), volume_pairs=300, edge_faces=300, driving_points=300),
         dict(lr=2e-3, heads=("W", "R"), volume_pairs=300, edge_faces=300, driving_points=300),
         dict(lr=2e-3, heads=("R",), volume_pairs=500, edge_faces=500, driving_points=400)]
for kw in configs:
    cfg=replace(T.TTTConfig(),**kw); P=[];E=[]; t=time.perf_counter()
    for p,g,c in zip(preps,gts,chars):
        params,_=T.fine_tune(models.field,p.subject,models.driving_body,codes,cfg)
        a=T.deform_with(models.field,p.subject,codes,params); P.append(pmd(a,g)); E.append(els(a,g,c.faces))
    print(kw,'PMD %.3f ELS %.4f  %.2fs/pair'%(np.mean(P),np.mean(E),(time.perf_counter()-t)/len(chars)/len(codes)))

"""Occupancy speed and agreement: our winding-number occupancy against mesh_to_sdf.

For each mesh (an Anny body, a 20k-face ellipsoid, a real character with several parts from
``examples/realdata``) and 10,000 query points (half uniform in the box, half near the
surface), time ``zpt_lib.geometry.occupancy`` (libigl fast winding numbers) and ``mesh_to_sdf``
(the paper's tool: virtual laser scans, sign by normals) in the same process, and compare both
with exact winding numbers. Target: at least 100x faster, at least 99.5% agreement. Both timings
are the best of several runs (5 of ours, 3 of the peer's).

    python benchmarks/occupancy.py        (needs the [bench] extra: pip install -e ".[bench]")
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # mesh_to_sdf renders with pyrender
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from zpt_lib.config import REALDATA  # noqa: E402
from zpt_lib.geometry import occupancy, sample_near_surface, sample_uniform  # noqa: E402

N_POINTS = 10_000


def meshes():
    import trimesh

    from data_gen.bodies import make_body, sample_body_params

    body = make_body(sample_body_params(0))
    yield "anny_body", body.vertices, body.faces
    sphere = trimesh.creation.icosphere(subdivisions=5)  # 20,480 faces
    yield "ellipsoid_20k", (np.asarray(sphere.vertices) * [0.3, 0.5, 0.2] + [0, 0.5, 0]).astype(np.float32), \
        np.asarray(sphere.faces)
    path = REALDATA / "quaternius" / "Adventurer_male.glb"
    if path.exists():
        from zpt_lib.io import load_character

        c = load_character(path)
        yield "realdata_adventurer_5_parts", c.vertices, c.faces


def queries(v, f, rng):
    lo, hi = v.min(0) - 0.05, v.max(0) + 0.05
    return np.concatenate([sample_uniform(N_POINTS // 2, rng, lo, hi),
                           sample_near_surface(v, f, N_POINTS // 2, rng, sigmas=(0.01, 0.03))])


def timed(fn, repeat=1):
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return out, best


def main():
    import trimesh
    import mesh_to_sdf

    rng = np.random.default_rng(0)
    rows = {}
    for name, v, f in meshes():
        q = queries(v, f, rng)
        exact, t_exact = timed(lambda: occupancy(v, f, q, exact=True))
        ours, t_ours = timed(lambda: occupancy(v, f, q), repeat=5)
        mesh = trimesh.Trimesh(v, f, process=False)
        sdf, t_peer = timed(lambda: mesh_to_sdf.mesh_to_sdf(mesh, q, surface_point_method="scan",
                                                            sign_method="normal"), repeat=3)
        peer = sdf < 0
        rows[name] = {
            "faces": int(len(f)), "points": N_POINTS,
            "seconds_ours": t_ours, "seconds_mesh_to_sdf": t_peer, "seconds_exact_winding": t_exact,
            "speedup_vs_mesh_to_sdf": t_peer / t_ours,
            "agreement_pct": 100 * float((ours == exact).mean()),
            "mesh_to_sdf_agreement_pct": 100 * float((peer == exact).mean()),
        }
    print(f"{'mesh':30s} {'faces':>7s} {'ours s':>8s} {'m2sdf s':>8s} {'speedup':>8s} {'agree %':>8s} {'m2sdf %':>8s}")
    for name, r in rows.items():
        print(f"{name:30s} {r['faces']:7d} {r['seconds_ours']:8.4f} {r['seconds_mesh_to_sdf']:8.2f} "
              f"{r['speedup_vs_mesh_to_sdf']:8.0f} {r['agreement_pct']:8.2f} {r['mesh_to_sdf_agreement_pct']:8.2f}")
    metrics = {"per_mesh": rows,
               "speedup_vs_mesh_to_sdf": min(r["speedup_vs_mesh_to_sdf"] for r in rows.values()),
               "agreement_pct": min(r["agreement_pct"] for r in rows.values()),
               "targets": {"speedup_vs_mesh_to_sdf": ">= 100", "agreement_pct": ">= 99.5"}}
    from _record import record

    print("written", record("occupancy", metrics))


if __name__ == "__main__":
    main()

import numpy as np
import pytest

from zpt_lib import geometry as g


def test_normalise_frame_and_inverse():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(500, 3)) * [2, 5, 1] + [10, -3, 4]
    n, t = g.normalise(v)
    assert np.isclose(n[:, 1].min(), 0, atol=1e-6) and np.isclose(n[:, 1].max(), 1, atol=1e-6)
    assert np.allclose((n.min(0) + n.max(0))[[0, 2]], 0, atol=1e-6)
    assert np.allclose(t.to_file(n), v, atol=1e-4)


def test_normalise_z_up_puts_z_on_y():
    v = np.array([[0, 0, 0], [0, 0, 2.0], [1, 1, 0]])
    n, _ = g.normalise(v, up="z")
    assert np.isclose(n[1, 1], 1.0) and np.isclose(n[0, 1], 0.0)


def test_normalise_rejects_flat_mesh():
    with pytest.raises(ValueError, match="zero height"):
        g.normalise(np.array([[0, 0, 0], [1, 0, 0], [0, 0, 1.0]]))


def test_occupancy_agrees_with_exact_on_watertight(sphere):
    v, f = sphere
    q = np.random.default_rng(1).uniform(-0.8, 0.8, size=(5000, 3))
    fast = g.occupancy(v, f, q)
    exact = g.occupancy(v, f, q, exact=True)
    assert (fast == exact).mean() >= 0.995
    r = np.linalg.norm(q, axis=1)
    far = np.abs(r - 0.5) > 0.02  # away from the faceted surface both must match the analytic sphere
    assert np.array_equal(exact[far], r[far] < 0.5)


def test_occupancy_sensible_with_a_hole(sphere):
    v, f = sphere
    centroids = v[f].mean(axis=1)
    open_f = f[centroids[:, 1] < 0.45]  # cut a cap off the top: an open mesh
    assert len(open_f) < len(f)
    rng = np.random.default_rng(2)
    q = rng.uniform(-0.8, 0.8, size=(5000, 3))
    r = np.linalg.norm(q, axis=1)
    keep = (np.abs(r - 0.5) > 0.05) & (q[:, 1] < 0.3)  # away from the surface and the hole
    inside = g.occupancy(v, open_f, q[keep])
    assert (inside == (r[keep] < 0.5)).mean() > 0.99
    w = g.winding_numbers(v, open_f, np.array([[0, 0, 0.0], [0, 2.0, 0]]))
    assert 0.5 < w[0] < 1.01 and abs(w[1]) < 0.2


def test_occupancy_multi_component(sphere):
    v, f = sphere
    v2 = np.concatenate([v - [0.3, 0, 0], v + [0.3, 0, 0]])  # two overlapping spheres
    f2 = np.concatenate([f, f + len(v)])
    q = np.random.default_rng(3).uniform(-1, 1, size=(4000, 3))
    truth = (np.linalg.norm(q + [0.3, 0, 0], axis=1) < 0.5) | (np.linalg.norm(q - [0.3, 0, 0], axis=1) < 0.5)
    assert (g.occupancy(v2, f2, q) == truth).mean() > 0.98


def test_surface_samples_follow_deformation(sphere):
    v, f = sphere
    rng = np.random.default_rng(4)
    pts, fi, bary = g.sample_surface(v, f, 1000, rng)
    assert np.allclose(np.linalg.norm(pts, axis=1), 0.5, atol=0.01)
    assert np.allclose(bary.sum(1), 1, atol=1e-6) and (bary >= 0).all()
    moved = v * 2 + 1
    assert np.allclose(g.points_on_surface(moved, f, fi, bary), pts * 2 + 1, atol=1e-5)


def test_occupancy_samples_have_both_labels(sphere):
    v, f = sphere
    pts, inside = g.sample_occupancy(v, f, 2000, np.random.default_rng(5))
    assert pts.shape == (2000, 3) and 0.2 < inside.mean() < 0.8


def test_weld_maps_back_to_file_order():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0]], np.float32)
    f = np.array([[0, 1, 2], [3, 4, 2]])
    wv, wf, index = g.weld(v, f)
    assert len(wv) == 4 and np.allclose(wv[index], v)
    assert np.allclose(wv[wf], v[f])

"""PMD, ELS and part accuracy against cases computed by hand."""

import numpy as np
import pytest

from zpt_lib.metrics import els, mesh_edges, part_accuracy, pmd

TRIANGLE = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
FACES = np.array([[0, 1, 2]])


def test_translated_mesh(sphere):
    v, f = sphere
    moved = v + np.array([0.03, 0.0, 0.04])  # 5 cm on a 1 m character
    assert pmd(moved, v) == pytest.approx(5.0, rel=1e-5)
    assert els(moved, v, f) == pytest.approx(1.0)  # a rigid move keeps every edge


def test_uniformly_scaled_mesh(sphere):
    v, f = sphere  # radius 0.5 about the origin
    scaled = 1.1 * v
    assert pmd(scaled, v) == pytest.approx(100 * 0.1 * 0.5, rel=1e-4)  # every vertex moves 10% of 0.5
    assert els(scaled, v, f) == pytest.approx(1 - 0.1, rel=1e-5)  # every edge 10% too long


def test_a_single_stretched_triangle():
    pred = TRIANGLE.copy()
    pred[1] = [2.0, 0, 0]  # vertex 1 moves 1 unit: edge 0-1 doubles, 1-2 goes from sqrt(2) to sqrt(5)
    assert pmd(pred, TRIANGLE) == pytest.approx(100 / 3)
    expected = ((1 - abs(2 - 1)) + 1 + (1 - abs(np.sqrt(5 / 2) - 1))) / 3  # 0.47295
    assert els(pred, TRIANGLE, FACES) == pytest.approx(expected)
    assert expected == pytest.approx(0.47295, abs=1e-5)


def test_shared_edges_count_once_and_degenerate_gt_edges_are_skipped():
    quad = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    assert len(mesh_edges(faces)) == 5  # the diagonal 0-2 is shared
    pred = quad.copy()
    pred[:, 0] *= 2  # x doubles: 0-1 and 2-3 score 0, 1-2 and 0-3 score 1, the diagonal 1 - (sqrt(5/2) - 1)
    assert els(pred, quad, faces) == pytest.approx((0 + 0 + 1 + 1 + (2 - np.sqrt(2.5))) / 5)
    collapsed = np.vstack([TRIANGLE, TRIANGLE[:1]])  # vertex 3 sits on vertex 0: edge 0-3 has no length
    assert els(collapsed, collapsed, np.array([[0, 1, 2], [0, 3, 1]])) == pytest.approx(1.0)


def test_batched_pmd_is_the_mean_over_poses():
    a = np.zeros((2, 3, 3))
    b = a.copy()
    b[1] += [0.0, 0.0, 0.02]  # second pose 2 cm off, the first exact
    assert pmd(b, a) == pytest.approx(1.0)


def test_part_accuracy():
    assert part_accuracy([0, 1, 2, 3], [0, 1, 0, 3]) == pytest.approx(75.0)
    with pytest.raises(ValueError, match="shape"):
        part_accuracy([0, 1], [0, 1, 2])


def test_per_vertex_maps():
    from zpt_lib.metrics import vertex_distances, vertex_edge_scores

    pred = TRIANGLE.copy()
    pred[1] = [2.0, 0, 0]
    d = vertex_distances(pred, TRIANGLE)
    assert np.allclose(d, [0, 100, 0]) and d.mean() == pytest.approx(pmd(pred, TRIANGLE))
    s12 = 1 - (np.sqrt(2.5) - 1)
    # vertex 0: edges 0-1 (0) and 0-2 (1); vertex 1: 0-1 and 1-2; vertex 2: 0-2 and 1-2
    assert np.allclose(vertex_edge_scores(pred, TRIANGLE, FACES), [0.5, s12 / 2, (1 + s12) / 2])


def test_the_els_exercise_check(capsys):
    from zpt_lib.exercises import check_els

    check_els(lambda p, t, f: els(p, t, f))
    assert capsys.readouterr().out.startswith("Correct!")

    def without_abs(p, t, f):  # a stretch and a shrink cancel out
        e = mesh_edges(f)
        lengths = lambda v: np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)  # noqa: E731
        return float((1 - (lengths(p) / lengths(t) - 1)).mean())

    check_els(without_abs)
    assert capsys.readouterr().out.startswith("Not yet")


def test_bootstrap_intervals():
    from zpt_lib.metrics import bootstrap_interval, paired_difference

    rng = np.random.default_rng(3)
    few, many = rng.normal(2.0, 1.0, 8), rng.normal(2.0, 1.0, 400)
    low, high = bootstrap_interval(few)
    assert low < few.mean() < high and bootstrap_interval(few) == (low, high)  # seeded: the same twice
    assert np.ptp(bootstrap_interval(many)) < 0.5 * (high - low)  # more characters, a narrower interval
    base = rng.normal(5.0, 2.0, 12)  # characters that differ a lot; one method 0.1 better on each of them
    d = paired_difference(base - 0.1 + rng.normal(0, 0.01, 12), base)
    assert d["interval"][1] < 0 and d["mean"] == pytest.approx(-0.1, abs=0.02)
    assert bootstrap_interval(base - 0.1)[1] > bootstrap_interval(base)[0]  # unpaired, the two would overlap


def test_a_weighted_interval_is_that_of_the_weighted_mean():
    from zpt_lib.metrics import bootstrap_interval

    assert bootstrap_interval([1.0] * 5 + [10.0], weights=[1] * 5 + [0]) == (1.0, 1.0)  # a weightless character counts not
    values, weights = [1.0, 3.0, 2.0, 4.0], [3, 1, 3, 1]
    low, high = bootstrap_interval(values, weights=weights)
    assert low < np.average(values, weights=weights) < high
    assert low + high < sum(bootstrap_interval(values))  # the heavy characters pull it toward theirs

"""The cofactors of the residuals in bulk against a dense brute force ``I - J N⁻¹ Jᵀ`` on small
blocks, and the redundancy numbers summing to the redundancy (issue 15)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from opencv_scene import opencv_scene

import ba
from ba.adjustment import AdjustOptions
from ba.adjustment.backends.bulk.normal import BulkMarks, mark_jacobian_blocks
from ba.adjustment.run import prepare
from ba.adjustment.solve import solve
from ba.adjustment.statistics.counts import counts
from ba.adjustment.statistics.redundancy import residual_cofactors

DATASETS = Path(__file__).resolve().parents[2] / "datasets"


def _solved(block, options):
    problem, state = prepare(block, options)
    _, backend = solve(problem, state)
    return problem, backend.state


def _dense_cofactors(problem, state):
    """(marks (N, 2, 2) in the block's order, Q_vv's diagonal of every prior (points, centres,
    rotations) as one vector, each mark's point rows of N⁻¹ Jᵀ (N, 2, 3)): I - J N⁻¹ Jᵀ with J
    every whitened observation's row over all unknowns [poses (6n) | points (3P) | extra (m)],
    priors included."""
    bm = BulkMarks.of(problem)
    st = bm.structure
    Jp, Jc, Je = mark_jacobian_blocks(problem, state, bm)
    n, P, m = problem.n_images, problem.n_points, problem.layout.size
    cols = 6 * n + 3 * P + m
    rows = [np.zeros((2, cols)) for _ in range(len(st.image))]
    for k in range(len(st.image)):
        i, j = st.image[k], st.point[k]
        rows[k][:, 6 * i:6 * i + 6] = Jc[k]
        rows[k][:, 6 * n + 3 * j:6 * n + 3 * j + 3] = Jp[k]
        rows[k][:, 6 * n + 3 * P:] = Je[k]
    J = np.concatenate(rows)
    prior_rows = []
    p = problem.priors
    from ba.conventions.frames import rotation_object_from_camera

    R = rotation_object_from_camera(state.M)
    for j, a in zip(*np.nonzero(np.isfinite(p.point_sigma))):
        r = np.zeros(cols)
        r[6 * n + 3 * j + a] = 1.0 / (p.point_sigma[j, a] if p.point_sigma[j, a] > 0 else p.fixed_sigma_m)
        prior_rows.append(r)
    for i, a in zip(*np.nonzero(np.isfinite(p.center_sigma))):
        r = np.zeros(cols)
        r[6 * i + 3:6 * i + 6] = R[i, a] / (p.center_sigma[i, a] if p.center_sigma[i, a] > 0 else p.fixed_sigma_m)
        prior_rows.append(r)
    from ba.conventions.rotation import log_so3, skew

    for i in np.flatnonzero(np.all(np.isfinite(p.rotation_sigma), axis=1)):  # gtsam's PriorFactorPose3, as the solver
        sig = np.where(p.rotation_sigma[i] > 0, p.rotation_sigma[i], p.fixed_sigma_rad)
        e = log_so3(rotation_object_from_camera(p.rotation[i]).T @ R[i])
        Jr = (np.eye(3) + 0.5 * skew(e)) / sig[:, None]
        for a in range(3):
            r = np.zeros(cols)
            r[6 * i:6 * i + 3] = Jr[a]
            prior_rows.append(r)
    Jall = np.concatenate([J, np.array(prior_rows).reshape(-1, cols)])
    N = Jall.T @ Jall
    for b, blk in enumerate(problem.blocks):
        prior = blk.prior(state.extras[b])
        if len(prior.residual):
            span = problem.layout.span(b)
            sl = slice(6 * n + 3 * P + span.start, 6 * n + 3 * P + span.stop)
            N[sl, sl] += prior.jacobian.T @ prior.jacobian
    JQ = Jall @ np.linalg.inv(N)  # the diagonal blocks of J Q Jᵀ only
    two = 2 * len(st.image)
    marks = np.eye(2)[None] - np.einsum("kai,kbi->kab", JQ[:two].reshape(-1, 2, cols), J.reshape(-1, 2, cols))
    # each mark's point rows of Q Jᵀ: its gain on its point
    point_cols = 6 * n + 3 * st.point[:, None] + np.arange(3)[None, :]
    gain = np.take_along_axis(JQ[:two].reshape(-1, 2, cols), point_cols[:, None, :], axis=2)
    out, gain_out = np.empty_like(marks), np.empty_like(gain)
    out[st.order], gain_out[st.order] = marks, gain
    return out, 1.0 - np.einsum("ki,ki->k", JQ[two:], Jall[two:]), gain_out


@pytest.mark.parametrize("kernels", [True, False], ids=["kernels", "numpy"])
@pytest.mark.parametrize("case", ["strasbourg", "camcal self-calibration", "opencv cameras per image",
                                  "opencv camera shared"])
def test_bulk_cofactors_equal_a_dense_brute_force(case, kernels):
    if case == "strasbourg":
        block, options = ba.read_block(DATASETS / "strasbourg"), AdjustOptions(kernels=kernels)
    elif case == "camcal self-calibration":
        # DBAT's calibration block, its fixed control points weighted (σ 1 mm) for the same reason
        block = ba.read_block(DATASETS / "camcal-olympus")
        pts = block.points
        block = block.replace(points=ba.block.Points.build(pts.id, pts.role, pts.coordinates,
                                                           np.where(pts.sigma == 0, 1e-3, pts.sigma), pts.label))
        options = AdjustOptions(kernels=kernels)
    else:
        # six weighted control points make the datum: no stand-in prior of a tiny σ, which would
        # leave the dense inverse itself no better than 1e-8
        block, truth = opencv_scene(n_images=5, n_points=60, shared=case.endswith("shared"))
        pts = block.points
        role = np.where(np.arange(len(pts)) % 10 == 0, "control", "tie")
        sigma = np.where((role == "control")[:, None], 0.01, np.nan) * np.ones((1, 3))
        block = block.replace(points=ba.block.Points.build(pts.id, role, np.where((role == "control")[:, None],
                                                                                 truth.points.coordinates,
                                                                                 pts.coordinates), sigma))
        options = AdjustOptions(kernels=kernels)
    problem, state = _solved(block, options)
    cof = residual_cofactors(problem, state)
    marks, priors, gain = _dense_cofactors(problem, state)
    np.testing.assert_allclose(cof.marks, marks, rtol=0, atol=1e-10)
    # the gains (m per whitened unit) agree to rounding: 1e-9 of the largest
    np.testing.assert_allclose(cof.point_gain, gain, rtol=0, atol=1e-9 * np.abs(gain).max())
    bulk_priors = np.concatenate([c[np.isfinite(c)] for c in (cof.points, cof.centers, cof.rotations)])
    np.testing.assert_allclose(np.sort(bulk_priors), np.sort(priors), rtol=0, atol=1e-10)
    # Σ r_i: every observation, the stand-in priors of held components with them; those count as
    # neither observations nor unknowns, so the sum is the redundancy
    assert cof.total() == pytest.approx(counts(problem).redundancy, abs=1e-8)


def test_a_planted_blunder_has_the_largest_test_value_and_fails_the_tests():
    """A mark of the synthetic scene moved by 25 σ: its w and 2-D test values are the largest
    and above the critical values at α0 = 0.001, its neighbours' are not; the global test of
    the variance factor fails, and passes without the blunder."""
    from ba.adjustment.statistics.counts import mark_residuals
    from ba.adjustment.statistics.reliability import ALPHA0, delta0, global_test, mark_tests

    assert delta0() == pytest.approx(4.13, abs=0.005)
    _, truth = opencv_scene(estimate=())  # the true cameras, held; the marks get their noise here
    obs = truth.observations
    noisy = obs.pixel_px + np.random.default_rng(8).normal(scale=0.5, size=obs.pixel_px.shape)
    observed = truth.replace(observations=type(obs).build(obs.image, obs.point, noisy, 0.5))
    obs = observed.observations
    for planted in (False, True):
        marks = obs.pixel_px.copy()
        if planted:
            marks[100, 0] += 25 * obs.sigma_px[100]
        block = observed.replace(observations=type(obs).build(obs.image, obs.point, marks, obs.sigma_px))
        problem, state = _solved(block, AdjustOptions(datum="minimal"))
        v = mark_residuals(problem, state)
        r = counts(problem).redundancy
        sigma0 = float(np.sqrt(np.sum(v**2) / r))
        tests = mark_tests(residual_cofactors(problem, state), v, obs.sigma_px, sigma0)
        g = global_test(float(np.sum(v**2)), r)
        if not planted:
            # a good block: the global test passes and |w| exceeds its critical value about as
            # often as α0 says (4.8 of 4,800 coordinates expected; well under three times that)
            assert g.passed and np.count_nonzero(np.abs(tests.w) > tests.w_critical) < 3 * ALPHA0 * tests.w.size
            continue
        assert not g.passed
        assert int(np.nanargmax(np.abs(tests.w[:, 0]))) == 100 and abs(tests.w[100, 0]) > tests.w_critical
        assert int(np.nanargmax(tests.t2)) == 100 and tests.t2[100] > tests.t2_critical
        # the minimal detectable blunder: δ0 σ / sqrt(r_i), by hand for the planted coordinate
        assert tests.mdb_px[100, 0] == pytest.approx(delta0() * obs.sigma_px[100] / np.sqrt(tests.redundancy[100, 0]))


def test_data_snooping_removes_the_planted_blunders():
    """Three marks of the synthetic scene moved by 25, 10 and 6 σ: data snooping removes all
    three, largest first, and σ0 comes back to that of the good marks; the rows of the removed
    marks are rejected (no observations) in the result's counts."""
    _, truth = opencv_scene(estimate=())
    obs = truth.observations
    marks = obs.pixel_px + np.random.default_rng(8).normal(scale=0.5, size=obs.pixel_px.shape)
    planted = {100: 25, 700: 10, 1500: 6}
    for k, size in planted.items():
        marks[k, 1] += size * 0.5
    block = truth.replace(observations=type(obs).build(obs.image, obs.point, marks, 0.5))
    plain = ba.adjust(block, AdjustOptions(datum="minimal"))
    snooped = ba.adjust(block, AdjustOptions(datum="minimal", snooping=True))
    removed = snooped.to_dict()["reliability"]["snooping"]["removed"]
    found = [(r["point"], r["image"]) for r in removed if r["removed"]]
    expected = [(f"p{obs.point[k]}", f"img{obs.image[k]}") for k in planted]
    assert found[:3] == expected  # the largest first
    assert len(found) <= 3 + 5  # and few good marks (α0 0.001 of 2,400 marks: about 2.4 expected)
    assert plain.sigma0 > 1.05 and abs(snooped.sigma0 - 1.0) < 3 / np.sqrt(2 * snooped.redundancy)
    assert snooped.redundancy == plain.redundancy - 2 * len(found)

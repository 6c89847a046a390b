"""Fixed points: recover a velocity from its end configuration, fail cleanly, persist the table."""

from __future__ import annotations

import multiprocessing as mp

import numpy as np
import pytest
from conftest import pinned_velocity, random_state

import pinospine as ps
from pinospine.fixed_point_table import FixedPointTable


def start_state(model, phase, rng):
    q, qd = random_state(model, rng, spread=0.35, vscale=1.0)
    if phase == "flight":
        qd[0] = 7.5
        return q, qd, 0.12
    foot = phase.split("_")[0]
    q[1] -= model.feet(q)[foot][1]
    return q, pinned_velocity(model, q, qd, foot), 0.06


@pytest.mark.parametrize("phase", ["flight", "rear_stance", "front_stance"])
def test_recover_velocity(model, phase):
    rng = np.random.default_rng(21)
    q0, qd0, T = start_state(model, phase, rng)
    torques = {"hip_rear": 60.0} if phase == "rear_stance" else None
    q_end = ps.simulate_phase(model, phase, q0, qd0, T, torques).q[-1]
    fp = ps.solve_fixed_point(model, phase, q0, q_end, T, torques=torques, table=False)
    assert fp.converged, fp.reason
    assert fp.residual <= 1e-10 and fp.reason == ""
    assert 1 <= fp.iterations <= 10
    # the recovered velocity really reaches q_end (re-simulated, conditions of the phase)
    reached = ps.simulate_phase(model, phase, q0, fp.qd0, T, torques).q[-1]
    cond = slice(None) if phase == "flight" else slice(2, None)
    np.testing.assert_allclose(reached[cond], q_end[cond], atol=1e-9)
    np.testing.assert_allclose(reached, q_end, atol=1e-9)  # the base follows in stance
    np.testing.assert_allclose(fp.q1, reached, atol=1e-9)
    if phase != "flight":
        foot = phase.split("_")[0]
        np.testing.assert_allclose(model.foot_velocity(q0, fp.qd0, foot), 0.0, atol=1e-12)


def test_unreachable_target_fails_with_reason(model):
    rng = np.random.default_rng(22)
    q0, qd0, _ = start_state(model, "rear_stance", rng)
    q_end = q0.copy()
    q_end[2:] += 2.5  # every angle 2.5 rad away, folded through itself, in 2 s of passive stance
    q_end[:2] += model.feet(q0)["rear"] - model.feet(q_end)["rear"]
    fp = ps.solve_fixed_point(model, "rear_stance", q0, q_end, 2.0, table=False, max_iter=8, continuation=False)
    assert not fp.converged
    assert fp.reason and fp.residual > 1e-10
    assert fp.qd0.shape == (model.n,)


def test_stance_foot_must_stay(model):
    rng = np.random.default_rng(23)
    q0, _, T = start_state(model, "front_stance", rng)
    q_end = q0.copy()
    q_end[0] += 0.1  # base moved but angles unchanged: the front foot would move
    with pytest.raises(ps.PinospineError, match="different ground points"):
        ps.solve_fixed_point(model, "front_stance", q0, q_end, T, table=False)


def test_table_warm_start_and_persistence(tmp_path, model):
    rng = np.random.default_rng(24)
    q0, qd0, T = start_state(model, "flight", rng)
    q_end = ps.simulate_phase(model, "flight", q0, qd0, T).q[-1]
    path = tmp_path / "fp.sqlite"
    table = FixedPointTable(path)
    cold = ps.solve_fixed_point(model, "flight", q0, q_end, T, table=table)
    assert cold.converged and cold.source == "straight-line"
    table.close()
    again = FixedPointTable(path)  # a new process would see the same file
    assert len(again) == 1
    warm = ps.solve_fixed_point(model, "flight", q0, q_end, T, table=again)
    assert warm.converged and warm.source == "table" and warm.iterations == 0
    np.testing.assert_allclose(warm.qd0, cold.qd0, atol=1e-12)


def _writer(path, k):
    table = FixedPointTable(path)
    rng = np.random.default_rng(k)
    for _ in range(25):
        table.add("m", "flight", rng.normal(size=5), rng.normal(size=3))
    table.close()


def test_table_safe_with_two_processes(tmp_path):
    path = tmp_path / "shared.sqlite"
    FixedPointTable(path).close()
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_writer, args=(str(path), k)) for k in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    assert len(FixedPointTable(path)) == 50


def test_bad_fixed_point_input(model):
    q = np.zeros(model.n)
    with pytest.raises(ps.PinospineError, match="q_end"):
        ps.solve_fixed_point(model, "flight", q, q[:-1], 0.1, table=False)
    with pytest.raises(ps.PinospineError, match="duration"):
        ps.solve_fixed_point(model, "flight", q, q, 0.0, table=False)
    with pytest.raises(ps.PinospineError, match="guess"):
        ps.solve_fixed_point(model, "flight", q, q, 0.1, guess=[1.0], table=False)


def test_compiled_table_lookup_matches_numpy():
    """The table's lookup in one compiled call ranks as the numpy reference does (same entries,
    same squared distances to rounding), exact hits first, for banks below and above the size
    where it pre-ranks by |f|^2 - 2 f.x."""
    from pinospine.fixed_point_table import _Bank
    from pinospine.kernel import _loader

    if _loader.load() is None:
        pytest.skip("the compiled extension is not built")
    from pinospine.kernel.compiled import nearest_rows
    rng = np.random.default_rng(7)
    for m in (1, 5, 20, 21, 400, 5000):
        bank = _Bank(21, 7, 5000)
        for _ in range(m):
            bank.append(rng.normal(size=21), rng.normal(size=7))
        for probe in range(6):
            x = bank.F[rng.integers(bank.size)].copy() if probe % 2 == 0 else rng.normal(size=21)
            if probe == 4:
                x += 1e-9
            for k in (1, 3):
                fast, ref = bank.nearest(x, k, ranker=nearest_rows), bank.nearest_numpy(x, k)
                assert [i for _, _, i in fast] == [i for _, _, i in ref], (m, probe, k)
                np.testing.assert_allclose([d for d, _, _ in fast], [d for d, _, _ in ref], rtol=1e-12, atol=1e-28)
                for (_, v1, _), (_, v2, _) in zip(fast, ref, strict=True):
                    np.testing.assert_array_equal(v1, v2)
            if probe == 0:
                assert bank.nearest(x, 1, ranker=nearest_rows)[0][0] == 0.0  # an exact hit is found as one


def test_a_fixed_point_through_the_ground_says_so():
    import warnings

    m = ps.load_model("rigid")
    q0 = np.array([0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0])  # legs straight down, torso 0.2 m up: the feet underground
    q1 = q0.copy()
    q1[0] = 0.5
    with pytest.warns(UserWarning, match="below the ground"):
        fp = ps.solve_fixed_point(m, "flight", q0, q1, 0.1, table=False)
    assert fp.converged
    q0[1] = q1[1] = 2.0  # high above the ground: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert ps.solve_fixed_point(m, "flight", q0, q1, 0.1, table=False).converged

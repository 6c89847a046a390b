"""Compiled shoot/trajectory against the pure-Python reference (tests/reference_rk.py)."""

import pickle
import threading

import kernel_models as models
import kernel_reference as ref
import numpy as np
import pytest

from pinospine.kernel.spec import expand_composites, model_spec

TABLEAUX = {"rk4": ref.rk4_tableau, "dop853": ref.dop853_tableau}
CASES = {
    "bounder7": models.floating_bounder,
    "chain5": lambda: models.fixed_chain(5),
    "stance_tree": models.stance_tree,
}


def initial_state(model, seed=3):
    rng = np.random.default_rng(seed)
    q0, v0, tau = models.random_state(model, rng)
    return 0.3 * q0, v0, tau


def close(got, expect, tol=1e-12):
    scale = max(1.0, float(np.abs(expect).max()))
    assert float(np.abs(np.asarray(got) - expect).max()) <= tol * scale


@pytest.mark.parametrize("tname", sorted(TABLEAUX))
@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("n_steps", [1, 20])
def test_shoot_matches_reference(kernel, case, tname, n_steps):
    model = CASES[case]()
    A, b, c = TABLEAUX[tname]()
    system = kernel.System(model_spec(model), A, b, c)
    q0, v0, tau = initial_state(model)
    for sens in (True, False):
        got = system.shoot(q0, v0, tau, 0.2, n_steps, sens)
        # the kernel integrates expand_composites(model) (right derivatives, same aba)
        expect = ref.shoot(expand_composites(model), q0, v0, tau, 0.2, n_steps, A, b, c, sens)
        assert got[0].shape == (model.nv,) and got[1].shape == (model.nv,)
        close(got[0], expect[0])
        close(got[1], expect[1])
        if sens:
            assert got[2].shape == got[3].shape == (model.nv, model.nv)
            close(got[2], expect[2])
            close(got[3], expect[3])
        else:
            assert got[2] is None and got[3] is None


def test_sensitivities_are_the_derivative_of_the_discrete_map(kernel):
    """Central differences of the compiled map itself (a resolved step size: 40 DOP853 steps)."""
    model = models.floating_bounder()
    A, b, c = ref.dop853_tableau()
    system = kernel.System(model_spec(model), A, b, c)
    q0, v0, tau = initial_state(model)
    _, _, dq, dv = system.shoot(q0, v0, tau, 0.2, 40, True)
    eps = 1e-5
    for k in range(model.nv):
        e = np.zeros(model.nv)
        e[k] = eps
        qp, vp, _, _ = system.shoot(q0, v0 + e, tau, 0.2, 40, False)
        qm, vm, _, _ = system.shoot(q0, v0 - e, tau, 0.2, 40, False)
        np.testing.assert_allclose(dq[:, k], (qp - qm) / (2 * eps), rtol=0,
                                   atol=1e-6 * max(1, np.abs(dq).max()))
        np.testing.assert_allclose(dv[:, k], (vp - vm) / (2 * eps), rtol=0,
                                   atol=1e-6 * max(1, np.abs(dv).max()))


def test_with_and_without_sensitivities_follow_the_same_trajectory(kernel):
    model = models.floating_bounder()
    system = kernel.System(model_spec(model), *ref.rk4_tableau())
    q0, v0, tau = initial_state(model)
    a = system.shoot(q0, v0, tau, 0.3, 37, True)
    b = system.shoot(q0, v0, tau, 0.3, 37, False)
    np.testing.assert_array_equal(a[0], b[0])  # bitwise: aba WORLD == ddq of ABA derivatives
    np.testing.assert_array_equal(a[1], b[1])


@pytest.mark.parametrize("case", sorted(CASES))
def test_trajectory(kernel, case):
    model = CASES[case]()
    A, b, c = ref.dop853_tableau()
    system = kernel.System(model_spec(model), A, b, c)
    q0, v0, tau = initial_state(model)
    t, Q, V = system.trajectory(q0, v0, tau, 0.25, 15)
    assert t.shape == (16,) and Q.shape == V.shape == (16, model.nv)
    assert Q.flags.c_contiguous and V.flags.c_contiguous
    assert t[0] == 0.0 and t[-1] == 0.25
    np.testing.assert_array_equal(Q[0], q0)
    np.testing.assert_array_equal(V[0], v0)
    q1, v1, _, _ = system.shoot(q0, v0, tau, 0.25, 15, False)
    np.testing.assert_array_equal(Q[-1], q1)
    np.testing.assert_array_equal(V[-1], v1)
    tr, Qr, Vr = ref.trajectory(expand_composites(model), q0, v0, tau, 0.25, 15, A, b, c)
    np.testing.assert_array_equal(t, tr)
    close(Q, Qr)
    close(V, Vr)


def test_pickle_round_trip(kernel):
    model = models.fixed_chain(5)
    system = kernel.System(model_spec(model), *ref.rk4_tableau())
    clone = pickle.loads(pickle.dumps(system))
    q0, v0, tau = initial_state(model)
    for x, y in zip(system.shoot(q0, v0, tau, 0.1, 5), clone.shoot(q0, v0, tau, 0.1, 5), strict=False):
        np.testing.assert_array_equal(x, y)


def test_spec_is_copied(kernel):
    model = models.fixed_chain(2)
    spec = model_spec(model)
    system = kernel.System(spec, *ref.rk4_tableau())
    spec["joints"][0]["inertia"]["mass"] = 123.0
    clone = pickle.loads(pickle.dumps(system))
    assert clone.model_info()["masses"][0] == model.inertias[1].mass


def test_threads_share_nothing(kernel):
    model = models.floating_bounder()
    A, b, c = ref.rk4_tableau()
    q0, v0, tau = initial_state(model)
    expect = kernel.System(model_spec(model), A, b, c).shoot(q0, v0, tau, 0.2, 50)
    shared = kernel.System(model_spec(model), A, b, c)  # one System used by all threads
    results = []

    def work():
        own = kernel.System(model_spec(model), A, b, c)
        for _ in range(5):
            results.append(own.shoot(q0, v0, tau, 0.2, 50))
            results.append(shared.shoot(q0, v0, tau, 0.2, 50))

    threads = [threading.Thread(target=work) for _ in range(3)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(results) == 30
    for r in results:
        for x, y in zip(r, expect, strict=False):
            np.testing.assert_array_equal(x, y)


def test_input_validation(kernel):
    model = models.fixed_chain(3)
    A, b, c = ref.rk4_tableau()
    system = kernel.System(model_spec(model), A, b, c)
    z = np.zeros(3)
    with pytest.raises(ValueError, match="q0"):
        system.shoot(np.zeros(2), z, z, 0.1, 3)
    with pytest.raises(ValueError, match="tau"):
        system.shoot(z, z, np.zeros(4), 0.1, 3)
    with pytest.raises(ValueError, match="n_steps"):
        system.shoot(z, z, z, 0.1, 0)
    with pytest.raises(ValueError, match="finite"):
        system.shoot(z, z, z, float("nan"), 3)
    with pytest.raises(ValueError, match="lower triangular"):
        kernel.System(model_spec(model), A.T, b, c)
    with pytest.raises(ValueError, match="s x s"):
        kernel.System(model_spec(model), A[:3, :3], b, c)
    # integer / list inputs are converted
    q1, _, _, _ = system.shoot(np.zeros(3, dtype=np.int64), z, z, 0.1, 3)
    assert q1.dtype == np.float64


def test_shoot_into_matches_shoot(kernel):
    model = models.floating_bounder()
    system = kernel.System(model_spec(model), *ref.dop853_tableau())
    q0, v0, tau = initial_state(model)
    n = model.nv
    q1, v1, dq, dv = system.shoot(q0, v0, tau, 0.2, 12, True)
    out = np.full((2 * n, n + 1), np.nan)
    assert system.shoot_into(q0, v0, tau, 0.2, 12, True, out) is out
    np.testing.assert_array_equal(out[:n, 0], q1)
    np.testing.assert_array_equal(out[n:, 0], v1)
    np.testing.assert_array_equal(out[:n, 1:], dq)
    np.testing.assert_array_equal(out[n:, 1:], dv)
    flat = np.zeros(2 * n)
    system.shoot_into(q0, v0, tau, 0.2, 12, False, flat)
    np.testing.assert_array_equal(flat, np.concatenate([q1, v1]))
    with pytest.raises(ValueError, match="shape"):
        system.shoot_into(q0, v0, tau, 0.2, 12, True, flat)
    with pytest.raises(TypeError):
        system.shoot_into(q0, v0, tau, 0.2, 12, False, np.zeros(2 * n, dtype=np.float32))
    with pytest.raises(TypeError):
        system.shoot_into(q0, v0, tau, 0.2, 12, True, np.zeros((n + 1, 2 * n)).T)  # not C order

"""model_spec round trip: the C++-rebuilt model is the Python model."""

import json

import kernel_models as models
import kernel_reference as ref
import numpy as np
import pinocchio as pin
import pytest

from pinospine.kernel.spec import expand_composites, model_spec, spec_digest

MODELS = {
    "bounder7": models.floating_bounder,
    "chain5": lambda: models.fixed_chain(5),
    "stance_tree": models.stance_tree,
}


def composite_with_offsets() -> pin.Model:
    """Floating root as a composite whose sub-joints have non-identity placements."""
    jc = pin.JointModelComposite()
    jc.addJoint(pin.JointModelPX(), pin.SE3(pin.utils.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.1, 0, 0])))
    jc.addJoint(pin.JointModelPZ(), pin.SE3(np.eye(3), np.array([0, 0.05, 0.2])))
    jc.addJoint(pin.JointModelRY())
    m = pin.Model()
    j = m.addJoint(0, jc, pin.SE3(pin.utils.rpyToMatrix(0, 0.4, 0), np.array([0.3, 0, 1])), "root")
    m.appendBodyToJoint(j, pin.Inertia(7.0, np.array([0.01, 0.02, 0.03]),
                                       np.array([[0.3, 0.01, 0], [0.01, 0.4, 0.02], [0, 0.02, 0.5]])),
                        pin.SE3.Identity())
    k = m.addJoint(j, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([0, 0, -0.2])), "yaw")
    m.appendBodyToJoint(k, pin.Inertia.Random(), pin.SE3.Random())
    m.gravity = pin.Motion(np.array([0.5, -1.0, -9.0]), np.zeros(3))
    return m


MODELS["composite_offsets"] = composite_with_offsets


@pytest.fixture(params=sorted(MODELS))
def model(request):
    return MODELS[request.param]()


def test_spec_is_plain_json(model):
    for expand in (False, True):
        spec = model_spec(model, expand=expand)
        again = json.loads(json.dumps(spec))
        assert again == spec
        assert spec_digest(again) == spec_digest(spec)
    assert [j["name"] for j in model_spec(model, expand=False)["joints"]] == list(model.names)[1:]


@pytest.mark.parametrize("expand", [False, True])
def test_rebuilt_structure_is_identical(kernel, model, expand):
    """expand=False: the rebuilt model is the model; expand=True: it is expand_composites(model)."""
    A, b, c = ref.rk4_tableau()
    info = kernel.System(model_spec(model, expand=expand), A, b, c).model_info()
    if expand:
        model = expand_composites(model)
    assert info["nq"] == model.nq and info["nv"] == model.nv
    assert info["names"] == list(model.names)
    assert info["parents"] == list(model.parents)
    assert info["shortnames"][1:] == [model.joints[i].shortname() for i in range(1, model.njoints)]
    assert info["idx_q"][1:] == [model.joints[i].idx_q for i in range(1, model.njoints)]
    np.testing.assert_array_equal(info["gravity"], model.gravity.vector)
    np.testing.assert_array_equal(info["armature"], model.armature)
    for i in range(1, model.njoints):
        Y = model.inertias[i]
        assert info["masses"][i - 1] == Y.mass
        np.testing.assert_array_equal(info["levers"][i - 1], Y.lever)  # bitwise
        np.testing.assert_array_equal(info["inertias"][i - 1], Y.inertia)
        np.testing.assert_array_equal(info["placements"][i - 1], model.jointPlacements[i].homogeneous)


@pytest.mark.parametrize("expand", [False, True])
def test_rebuilt_dynamics_match(kernel, model, expand):
    """aba, crba, computeABADerivatives of the rebuilt model == the Python model's, to 1e-13.
    With expand=True the reference is expand_composites(model), whose aba equals the model's."""
    A, b, c = ref.rk4_tableau()
    system = kernel.System(model_spec(model, expand=expand), A, b, c)
    if expand:
        expanded = expand_composites(model)
        rng = np.random.default_rng(5)
        d0, d1 = model.createData(), expanded.createData()
        for _ in range(10):
            q, v, tau = models.random_state(model, rng, scale=2.0)
            a0 = pin.aba(model, d0, q, v, tau)
            np.testing.assert_allclose(pin.aba(expanded, d1, q, v, tau), a0, rtol=0,
                                       atol=1e-13 * max(1, np.abs(a0).max()))
        model = expanded
    data = model.createData()
    rng = np.random.default_rng(42)
    for _ in range(25):
        q, v, tau = models.random_state(model, rng, scale=2.0)
        for world in (False, True):
            conv = pin.Convention.WORLD if world else pin.Convention.LOCAL
            expect = pin.aba(model, data, q, v, tau, conv)
            np.testing.assert_allclose(system.aba(q, v, tau, world=world), expect, rtol=0,
                                       atol=1e-13 * max(1, np.abs(expect).max()))
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(system.crba(q), M, rtol=0, atol=1e-13)
        ddq_dq, ddq_dv, Minv = (np.array(x) for x in pin.computeABADerivatives(model, data, q, v, tau))
        Minv = np.triu(Minv) + np.triu(Minv, 1).T
        got = system.aba_derivatives(q, v, tau)
        for g, e in zip(got, (data.ddq, ddq_dq, ddq_dv, Minv), strict=False):
            np.testing.assert_allclose(g, e, rtol=0, atol=1e-13 * max(1, np.abs(e).max()))


@pytest.mark.parametrize("joint", [pin.JointModelFreeFlyer(), pin.JointModelPlanar(),
                                   pin.JointModelRUBY(), pin.JointModelSpherical()])
def test_non_euclidean_models_are_rejected(joint):
    m = pin.Model()
    j = m.addJoint(0, joint, pin.SE3.Identity(), "j")
    m.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(ValueError, match="nq|not supported"):
        model_spec(m)


def test_unsupported_euclidean_joint_type_is_rejected():
    m = pin.Model()
    m.addJoint(0, pin.JointModelTranslation(), pin.SE3.Identity(), "t")  # nq == nv == 3
    with pytest.raises(ValueError, match="not supported"):
        model_spec(m)


def test_non_depth_first_order_is_rejected(kernel):
    m = pin.Model()
    for parent, name in ((0, "a"), (0, "b"), (1, "a_child")):  # a's subtree is not contiguous
        j = m.addJoint(parent, pin.JointModelRY(), pin.SE3.Random(), name)
        m.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    A, b, c = ref.rk4_tableau()
    with pytest.raises(ValueError, match="depth-first"):
        kernel.System(model_spec(m), A, b, c)


def test_bad_specs_raise_value_error(kernel):
    A, b, c = ref.rk4_tableau()
    good = model_spec(models.fixed_chain(2))
    bad = json.loads(json.dumps(good))
    bad["joints"][1]["parent"] = 5
    with pytest.raises(ValueError, match="parent"):
        kernel.System(bad, A, b, c)
    bad = json.loads(json.dumps(good))
    bad["joints"][0]["type"] = "Helical"
    with pytest.raises(ValueError, match="unsupported joint type"):
        kernel.System(bad, A, b, c)
    bad = json.loads(json.dumps(good))
    del bad["joints"][0]["inertia"]
    with pytest.raises(ValueError, match="inertia"):
        kernel.System(bad, A, b, c)
    bad = dict(good, format=99)
    with pytest.raises(ValueError, match="format"):
        kernel.System(bad, A, b, c)


def _fd_aba(model, q, v, tau, eps=1e-6):
    data = model.createData()
    n = model.nv
    Fq, Fv = np.zeros((n, n)), np.zeros((n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = eps
        Fq[:, k] = (pin.aba(model, data, q + e, v, tau) - pin.aba(model, data, q - e, v, tau)) / (2 * eps)
        Fv[:, k] = (pin.aba(model, data, q, v + e, tau) - pin.aba(model, data, q, v - e, tau)) / (2 * eps)
    return Fq, Fv


def test_kernel_derivatives_match_finite_differences(kernel, model):
    """The default (expanded) spec gives right ABA derivatives, composite root or not."""
    system = kernel.System(model_spec(model), *ref.rk4_tableau())
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, v, tau = models.random_state(model, rng)
        _, dq, dv, _ = system.aba_derivatives(q, v, tau)
        Fq, Fv = _fd_aba(model, q, v, tau)
        assert np.abs(dq - Fq).max() <= 1e-6 * max(1, np.abs(Fq).max())
        assert np.abs(dv - Fv).max() <= 1e-6 * max(1, np.abs(Fv).max())


def test_pin_composite_derivative_bug_is_still_there():
    """Canary: pin 4.1.0's computeABADerivatives is wrong for a JointModelComposite root. If this
    fails after a pin upgrade, the bug is fixed and expand_composites may become optional."""
    model = models.floating_bounder()
    q, v, tau = models.random_state(model, np.random.default_rng(0))
    data = model.createData()  # the returned arrays are views into data
    dq, dv, _ = pin.computeABADerivatives(model, data, q, v, tau)
    Fq, Fv = _fd_aba(model, q, v, tau)
    assert np.abs(np.array(dv) - Fv).max() > 1e-3

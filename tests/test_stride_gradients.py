"""Exact gradients of a whole stride (``evaluate_gait(..., gradients=True)``) against central
differences of ``evaluate_gait`` itself: the cost of transport, SM, the work measures and their
pieces, and every constraint check, at a feasible study gait of each model (the `default`
variant's at 7.5 m/s) and at a perturbed built-in seed."""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest

import pinospine as ps
from pinospine import stride
from pinospine.decision import decision_size
from pinospine.energetics import ankle_power, impulse_powers
from pinospine.formulation import formulation as make_formulation
from pinospine.torque_mapping import model_for

ROOT = Path(__file__).resolve().parents[1]
# |dl| of the solved closure is a kink at zero: its gradient is exactly zero on the solved
# manifold, its differences are the closure's rounding
KINKED = {"midflight_closure@1a1b"}


def _values(g) -> dict[str, float]:
    out = {"cost_of_transport": g.cost_of_transport, "selection_objective": g.selection_objective,
           "actuator_work": g.metrics["actuator_work"], "kinetic_energy_work": g.metrics["kinetic_energy_work"],
           "joint_work": g.metrics["joint_work"], "absolute_power_work": g.metrics["absolute_power_work"],
           "absolute_power_ankle_work": g.metrics["absolute_power_ankle_work"]}
    keys = [f"{c.name}@{c.where}" for c in g.constraint_values]
    dup = {k for k in keys if keys.count(k) > 1}
    for c, k in zip(g.constraint_values, keys, strict=True):
        out[f"{k}/{c.side}" if k in dup else k] = c.value
    for label, t in g.transitions.items():
        out[f"kinetic_energy_change:{label}"] = t.kinetic_energy_change
        powers = impulse_powers(model_for(ps.load_model(g.model), g.formulation), t)
        for i, j in enumerate(g.joints):
            out[f"work:{label}:{j}"] = t.work_by_joint[j]
            out[f"power:{label}:{j}"] = float(powers[i])
        if t.foot is not None:
            out[f"contact_work:{label}"] = t.work_by_joint["foot_force"] + t.work_by_joint["ankle"]
            out[f"foot_work:{label}"] = t.work_by_joint["foot_force"]
            out[f"power:{label}:ankle"] = ankle_power(model_for(ps.load_model(g.model), g.formulation), t)
    for lab in ("2", "4"):
        p = g.phases[lab]
        out[f"kinetic_energy_change:{lab}"] = g.metrics["stance_kinetic_energy_change"][lab]
        out[f"stance_work:{lab}"] = g.metrics["actuator_work_parts"][lab]
        del p
    return out


def _study_gaits(kind: str):
    """The `default` study variant's feasible gaits of ``kind`` at 7.5 m/s, in file order."""
    path = ROOT / "docs" / "study" / "default.jsonl.gz"
    with gzip.open(path, "rt") as f:
        for line in f:
            r = json.loads(line)
            if r["model"] == kind and r["feasible"] and r["stage"] == "optimisation" and r["speed"] == 7.5:
                yield r["speed"], r["stride_frequency"], np.asarray(json.loads(r["gait"])["decision"], dtype=float)


def _check(model, speed, sf, x, form, samples_per_step, monkeypatch, closure="solve"):
    monkeypatch.setattr(stride, "CLOSURE_SOLVED", 1e-14)  # the closure solved far below the differences' step

    def ev(v, gradients=False):
        return ps.evaluate_gait(model, speed, sf, v, table=False, samples_per_step=samples_per_step,
                                formulation=form, gradients=gradients, closure=closure)

    g = ev(x, True)
    assert g.complete and g.gradients is not None
    plain = ev(x)  # the same evaluation, without the gradients
    assert plain.gradients is None and plain.cost_of_transport == g.cost_of_transport
    x0 = np.asarray(g.decision, dtype=float)
    names = ps.decision_names(model, with_torques=len(x0) > decision_size(model, timing=form.timing),
                              timing=form.timing)
    steps = np.array([1e-4 if n.startswith("torque") else 1e-6 if n in ("timing.T2", "timing.T4") else 1e-5
                      for n in names])
    base = _values(g)
    assert set(base) <= set(g.gradients), sorted(set(base) - set(g.gradients))
    fd = {k: np.zeros(len(x0)) for k in base}
    # what the central difference cannot resolve: the evaluation's own noise (its solves'
    # tolerances, ~1e-12 of a value) over the step, or a kink inside the step; both show in the
    # second difference |f(x+e) + f(x-e) - 2 f(x)| / (2 e), a smooth function's being f'' e / 2
    slack = {k: np.zeros(len(x0)) for k in base}
    from pinospine.decision import torque_limit

    # a stance torque at its bound (an optimum's often is) cannot be differenced both ways: its
    # column is left out (the seeded cases check the torque columns)
    skip = [j for j, n in enumerate(names)
            if n.startswith("torque") and abs(x0[j]) > torque_limit(model) - 2 * steps[j]]
    for j in range(len(x0)):
        if j in skip:
            continue
        e = np.zeros(len(x0))
        e[j] = steps[j]
        up, down = _values(ev(x0 + e)), _values(ev(x0 - e))
        for k in base:
            fd[k][j] = (up[k] - down[k]) / (2 * steps[j])
            slack[k][j] = abs(up[k] + down[k] - 2.0 * base[k]) / (2 * steps[j])
    worst, rel = [], []
    for k in base:
        if k in KINKED:
            continue
        scale = max(float(np.abs(fd[k]).max()), 1e-3)
        err = np.abs(g.gradients[k] - fd[k])
        err[skip] = 0.0
        rel.append(float(err.max()) / scale)
        # (the second difference estimates a kink's share of the difference from curved pieces:
        # a few per cent of slack on it)
        worst.append((float((np.maximum(err - 1.05 * slack[k], 0.0)).max()) / scale, k))
    worst.sort(reverse=True)
    print(f"{model.kind} x{samples_per_step}: {len(worst)} outputs, largest relative difference {max(rel):.1e}, "
          f"median {np.median(rel):.1e}; beyond the difference's resolution {worst[0][0]:.1e} ({worst[0][1]})")
    assert np.median(rel) < 1e-7
    bad = [w for w in worst if w[0] > 1e-6]
    assert not bad, bad[:5]
    return g


# (the netted absolute power, the default for a few hours, in the slow run only: the default suite
# stays under ten minutes, and its gradient's joint terms are the ankle-actuated measure's too)
@pytest.mark.parametrize("cost", ["actuator_work", pytest.param("absolute_power", marks=pytest.mark.slow),
                                  "absolute_power_ankle"])
@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_gradients_match_central_differences_at_a_feasible_study_gait(kind, cost, monkeypatch):
    model = ps.load_model(kind)
    # the default formulation (the study's `default` variant), and with the absolute power as the cost
    form = make_formulation(None, cost=cost)
    # an optimum sits on kinks (work terms at zero, active bounds): a feasible gait next to one,
    # the angles moved by ~1e-4-1e-3 rad (the first of a fixed series of moves, over the study's
    # gaits at 7.5 m/s in file order, that stays feasible), else the first optimum itself
    na = model.n - 2

    def moves():
        for speed, sf, x in _study_gaits(kind):
            for size in (1e-3, 3e-4, 1e-4):
                for seed in range(5):
                    yield speed, sf, x + np.concatenate([np.random.default_rng(seed).normal(size=5 * na) * size,
                                                         np.zeros(len(x) - 5 * na)])
        # (optima whose impulses sit on their bounds move out of them at any of these: the first
        # optimum itself, its kinks left to the second differences)
        yield next(_study_gaits(kind))

    found = next(((sp, f, v) for sp, f, v in moves()
                  if ps.evaluate_gait(model, sp, f, v, table=False, samples_per_step=1, formulation=form).feasible),
                 None)
    assert found is not None, "no feasible gait next to the study's"
    speed, sf, moved = found
    g = _check(model, speed, sf, moved, form, 1, monkeypatch)
    assert g.feasible, [v.name for v in g.violations]
    # (the absolute power's reversal branch is exercised: an impulse that reverses a joint's rate)
    from pinospine.energetics import joint_columns
    reversals = []
    for lab, t in g.transitions.items():
        cols = joint_columns(model, t.foot)
        before, after = cols.T @ t.qd_before, cols.T @ t.qd_after
        reversals += [(lab, j) for i, j in enumerate(model.joints)
                      if abs(t.impulses.joints[j]) > 1e-3 and before[i] * after[i] < 0]
    assert reversals
    if cost == "absolute_power_ankle":  # and the ankle's: an ankle impulse that reverses the lower leg's rate
        from pinospine.energetics import ankle_column
        turns = [lab for lab, t in g.transitions.items() if t.foot is not None and abs(t.impulses.ankle) > 1e-3
                 and (ankle_column(model, t.foot) @ t.qd_before) * (ankle_column(model, t.foot) @ t.qd_after) < 0]
        assert turns


def test_gradients_match_central_differences_with_denser_samples_and_mean_speed_timing(monkeypatch):
    model = ps.load_model("articulated")
    form = make_formulation(None, timing="mean_speed", cost="kinetic_energy")
    x = np.concatenate([ps.default_seed(model, 7.5, 3.0, timing="mean_speed"), [-50.0, -40.0]])
    rng = np.random.default_rng(2)
    x[:5 * (model.n - 2)] += rng.normal(size=5 * (model.n - 2)) * 0.02
    _check(model, 7.5, 3.0, x, form, 2, monkeypatch)


@pytest.mark.parametrize("case", ["dissertation_mapping+force_limit+joint_work", "constraint_closure+no_torques"])
def test_gradients_match_central_differences_under_the_other_options(case, monkeypatch):
    """The formulation options and evaluation modes the gradients branch on: the dissertation's
    torque mapping (stance torques on the torso too), the impulse bound as a check, the joints'
    work as the cost; the closure as a constraint (the apex pitch fixed), a decision without the
    stance torques."""
    if case.startswith("dissertation"):
        model = ps.load_model("rigid")
        form = make_formulation(None, torque_mapping="dissertation", force_limit=50.0, cost="joint_work")
        x = np.concatenate([ps.default_seed(model, 7.5, 1.5), [-50.0, -40.0]])
        speed, sf, closure = 7.5, 1.5, "solve"
    else:
        model = ps.load_model("articulated")
        form = make_formulation(None)
        x = ps.default_seed(model, 7.5, 3.0)
        speed, sf, closure = 7.5, 3.0, "constraint"
    rng = np.random.default_rng(3)
    x[:5 * (model.n - 2)] += rng.normal(size=5 * (model.n - 2)) * 0.02
    g = _check(model, speed, sf, x, form, 1, monkeypatch, closure=closure)
    assert ("impulse_magnitude@1b2" in g.gradients) == (form.force_limit is not None)


def test_an_open_closure_is_differentiated_with_the_pitch_held(monkeypatch):
    """A complete stride whose solved closure stayed open (its iterations ran out): delta is held
    where the solve left it, so the closure check's gradient is how x moves the mismatch."""
    m = ps.load_model("rigid")
    x = np.concatenate([ps.default_seed(m, 7.5, 1.5), [-50.0, -40.0]])
    x[0] += 0.05
    monkeypatch.setattr(stride, "CLOSURE_ITERATIONS", 0)
    g = ps.evaluate_gait(m, 7.5, 1.5, x, table=False, samples_per_step=1, gradients=True)
    assert g.complete and any(v.name == "midflight_closure" for v in g.violations)
    e = np.zeros(len(x))
    e[3] = 1e-5

    def closure(v):
        h = ps.evaluate_gait(m, 7.5, 1.5, v, table=False, samples_per_step=1)
        return next(c.value for c in h.constraint_values if c.name == "midflight_closure")

    fd = (closure(x + e) - closure(x - e)) / 2e-5
    assert g.gradients["midflight_closure@1a1b"][3] == pytest.approx(fd, rel=1e-5)


def test_stride_gradients_checks_its_arguments():
    m = ps.load_model("rigid")
    g = ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False, samples_per_step=1)
    with pytest.raises(ps.PinospineError, match="closure"):
        ps.stride_gradients(m, g, closure="constrain")
    with pytest.raises(ValueError, match="model: a articulated model"):
        ps.stride_gradients(ps.load_model("articulated"), g)


def test_gradients_of_a_stride_that_does_not_complete_are_none_and_bad_values_refused():
    m = ps.load_model("rigid")
    x = ps.default_seed(m, 7.5, 1.5)
    x[5 * (m.n - 2)] = 40.0  # the front foot planted 40 m ahead: no stride
    g = ps.evaluate_gait(m, 7.5, 1.5, x, table=False, gradients=True)
    assert not g.complete and g.gradients is None
    with pytest.raises(ps.PinospineError, match="gradients must be True or False"):
        ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False, gradients="yes")
    assert math.isfinite(ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False).cost_of_transport)

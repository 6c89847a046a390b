"""Derivatives of the stride's geometry (issue 17's stride gradients, geometry level;
docs/numerics.md, "Derivatives of the geometry").

:func:`pinospine.geometry.stride_geometry` places the five waypoints and times the five phases
from the waypoint angles, the front foot plant and (free timing) ``T2, T4, v_extended`` by a
chain of scalar formulas over each waypoint body's centre of mass and feet relative to its base
point. :func:`geometry_derivatives` differentiates that chain: the body offsets' derivatives by
the angles are Pinocchio's centre-of-mass Jacobian (``jacobianCenterOfMass``) and the feet's
frame Jacobians, and every formula of ``stride_geometry`` is differentiated where it is written
(the same names below). The ``max(t1b, 0)`` of the apex height and the square root of the rise
time are smooth wherever the stride is complete (``t1b > 0``, a positive rise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .coordinates import FEET
from .cycle import WAYPOINTS
from .derivative_workspace import workspace
from .models import GRAVITY

_LWA = pin.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True, eq=False)
class GeometryDerivatives:
    """Derivatives of a stride's geometry by its inputs ``u``: each waypoint's ``n - 2``
    angles in waypoint order (``1b, 2, 3, 4, 1a``), the front foot plant, then with free timing
    ``T2, T4, v_extended`` (names in :attr:`inputs`).

    Attributes
    ----------
    configs : dict
        Waypoint label -> ``(n, len(u))`` derivative of its thesis configuration.
    durations, phase_speeds : dict
        Phase label -> ``(len(u),)`` derivative of its duration (s) and mean forward speed (m/s).
    apex_height, foot_rear : (len(u),) ndarray
    inputs : tuple of str
    """

    configs: dict[str, np.ndarray]
    durations: dict[str, np.ndarray]
    phase_speeds: dict[str, np.ndarray]
    apex_height: np.ndarray
    foot_rear: np.ndarray
    inputs: tuple[str, ...]


def body_offset_jacobians(model, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray],
                                                                 dict[str, np.ndarray]]:
    """Centre of mass and feet ``[x, z]`` relative to the base point at ``angles`` and their
    derivatives by the angles: ``(c, dc (2, n-2), f, df {foot: (2, n-2)})`` (in one C++ call with
    the model's compiled calls, ``ModelCalls.body_offsets``; the Pinocchio calls below are its
    reference)."""
    calls = getattr(model, "_calls", None)
    if calls is not None:
        try:
            c, dc, f2, df4 = calls.body_offsets(angles)
        except (TypeError, ValueError):  # not an array, another length, a non-finite angle: the Python path's
            pass
        else:
            return c, dc, {"rear": f2[0], "front": f2[1]}, {"rear": df4[:2], "front": df4[2:]}
    mdl, data = model.pin_model, workspace(model).data
    q = np.concatenate([[0.0, 0.0], angles])
    qp = model.cmap.P @ q
    P = model.cmap.P
    Jc = pin.jacobianCenterOfMass(mdl, data, qp)  # also the centre of mass (data.com[0])
    c = data.com[0][[0, 2]].copy()
    dc = (Jc @ P)[[0, 2], 2:]
    pin.computeJointJacobians(mdl, data, qp)
    pin.updateFramePlacements(mdl, data)
    f, df = {}, {}
    for foot in FEET:
        fid = model.foot_frame[foot]
        f[foot] = data.oMf[fid].translation[[0, 2]].copy()
        df[foot] = (pin.getFrameJacobian(mdl, data, fid, _LWA) @ P)[[0, 2], 2:]
    return c, dc, f, df


def geometry_derivatives(model, speed: float, stride_frequency: float, angles: dict[str, np.ndarray],
                         foot_front: float, timing: tuple[float, float, float] | None = None, *,
                         width: int | None = None) -> GeometryDerivatives:
    """The derivatives of :func:`pinospine.geometry.stride_geometry` at the same arguments (a
    complete stride: positive free-fall time ``t1b`` and rise).

    Parameters
    ----------
    model : QuadrupedModel
    speed, stride_frequency : float
        m/s and 1/s.
    angles : dict
        Waypoint label -> its thesis angles (rad).
    foot_front : float
        m.
    timing : (T2, T4, v_extended), optional
        Free timing (s, s, m/s); None: the mean-speed rule.
    width : int, optional
        The number of columns of every derivative, at least ``len(u)`` (default): the columns
        beyond ``u`` are zero (for a caller that carries further directions, as the stride
        gradients carry the apex pitch correction).

    Returns
    -------
    GeometryDerivatives
    """
    na = model.n - 2
    free = timing is not None
    nu = 5 * na + 1 + (3 if free else 0)
    if width is not None and (not isinstance(width, int) or width < nu):
        raise ValueError(f"width must be an int >= {nu} (the number of inputs), got {width!r}")
    cols = nu if width is None else width
    col = {w: slice(i * na, (i + 1) * na) for i, w in enumerate(WAYPOINTS)}
    i_ff = 5 * na
    g = GRAVITY
    sl = speed / stride_frequency
    # each waypoint body's offsets (c: centre of mass, f: feet) and their derivatives by its own
    # angles, (2, na) blocks; a quantity's derivative by u is a (nu,) row, nonzero in the blocks
    # of the waypoints it reads (built block by block: the stride's gradients call this per stride)
    c, dc, f, df = {}, {}, {}, {}
    for w in WAYPOINTS:
        c[w], dc[w], f[w], df[w] = body_offset_jacobians(model, np.asarray(angles[w], dtype=float))
    v = speed if not free else timing[2]
    dv = np.zeros(cols)
    if free:
        dv[i_ff + 3] = 1.0
    ff = foot_front
    f2, f3 = f["2"]["front"], f["3"]["front"]
    com2 = (ff - f2[0] + c["2"][0], -f2[1] + c["2"][1])
    dcom2_x, dcom2_z = np.zeros(cols), np.zeros(cols)
    dcom2_x[i_ff] = 1.0
    dcom2_x[col["2"]] = dc["2"][0] - df["2"]["front"][0]
    dcom2_z[col["2"]] = dc["2"][1] - df["2"]["front"][1]
    com3_x = ff - f3[0] + c["3"][0]
    dcom3_x = np.zeros(cols)
    dcom3_x[i_ff] = 1.0
    dcom3_x[col["3"]] = dc["3"][0] - df["3"]["front"][0]
    t1b = com2[0] / v
    dt1b = (dcom2_x - t1b * dv) / v
    dh = dcom2_z + g * t1b * dt1b
    h = com2[1] + 0.5 * g * t1b ** 2
    # the rise of the gathered flight's end (1a) and its time
    z1a = c["1a"][1] - f["1a"]["rear"][1]
    drise = dh.copy()
    drise[col["1a"]] -= dc["1a"][1] - df["1a"]["rear"][1]
    rise = h - z1a
    t1a = math.sqrt(2.0 * rise / g)
    dt1a = drise / (g * t1a)
    com1a_x, dcom1a_x = sl - v * t1a, -dv * t1a - v * dt1a
    dfoot_rear = dcom1a_x.copy()
    dfoot_rear[col["1a"]] -= dc["1a"][0] - df["1a"]["rear"][0]
    foot_rear = com1a_x - (c["1a"][0] - f["1a"]["rear"][0])
    com4_x = foot_rear - f["4"]["rear"][0] + c["4"][0]
    dcom4_x = dfoot_rear.copy()
    dcom4_x[col["4"]] += dc["4"][0] - df["4"]["rear"][0]
    if not free:
        t = {"2": (com3_x - com2[0]) / v, "3": (com4_x - com3_x) / v, "4": (com1a_x - com4_x) / v}
        dd = {"1b": dt1b, "2": (dcom3_x - dcom2_x - t["2"] * dv) / v, "3": (dcom4_x - dcom3_x - t["3"] * dv) / v,
              "4": (dcom1a_x - dcom4_x - t["4"] * dv) / v, "1a": dt1a}
        durations = {"1b": t1b, **t, "1a": t1a}
    else:
        t2, t4 = timing[0], timing[1]
        dt2, dt4 = np.zeros(cols), np.zeros(cols)
        dt2[i_ff + 1] = 1.0
        dt4[i_ff + 2] = 1.0
        durations = {"1b": t1b, "2": t2, "3": 1.0 / stride_frequency - t1b - t2 - t4 - t1a, "4": t4, "1a": t1a}
        dd = {"1b": dt1b, "2": dt2, "3": -dt1b - dt2 - dt4 - dt1a, "4": dt4, "1a": dt1a}
    # each waypoint's base point (x, z rows) and angles (the identity on its own block): the base
    # of 1b under the apex, of 2 and 3 behind the front foot, of 4 and 1a behind the rear foot
    configs = {w: _config_template(model.n, cols, w, col[w]) for w in WAYPOINTS}
    cf = configs["1b"]
    cf[0, col["1b"]] = -dc["1b"][0]
    cf[1] = dh
    cf[1, col["1b"]] -= dc["1b"][1]
    for w in ("2", "3"):
        cf = configs[w]
        cf[0, i_ff] = 1.0
        cf[0, col[w]] = -df[w]["front"][0]
        cf[1, col[w]] = -df[w]["front"][1]
    for w in ("4", "1a"):
        cf = configs[w]
        cf[0] = dfoot_rear
        cf[0, col[w]] -= df[w]["rear"][0]
        cf[1, col[w]] = -df[w]["rear"][1]

    def speed_d(dist, ddist, label):
        tt = durations[label]
        return (ddist - dist / tt * dd[label]) / tt

    speeds = {"1b": dv.copy(), "2": speed_d(com3_x - com2[0], dcom3_x - dcom2_x, "2"),
              "3": speed_d(com4_x - com3_x, dcom4_x - dcom3_x, "3"),
              "4": speed_d(com1a_x - com4_x, dcom1a_x - dcom4_x, "4"), "1a": dv.copy()}
    names = _input_names(model.coordinates, free)
    return GeometryDerivatives(configs, dd, speeds, dh, dfoot_rear, names)


_TEMPLATES: dict[tuple, np.ndarray] = {}


def _config_template(n: int, nu: int, w: str, block: slice) -> np.ndarray:
    """A fresh ``(n, nu)`` waypoint configuration derivative with its angles' identity block
    filled and the base rows zero (a copy of one built once per shape)."""
    key = (n, nu, w)
    t = _TEMPLATES.get(key)
    if t is None:
        t = _TEMPLATES[key] = np.zeros((n, nu))
        t[2:, block] = np.eye(n - 2)
    return t.copy()


_NAMES: dict[tuple, tuple[str, ...]] = {}


def _input_names(coordinates: tuple[str, ...], free: bool) -> tuple[str, ...]:
    out = _NAMES.get((coordinates, free))
    if out is None:
        names = [f"{w}:{q}" for w in WAYPOINTS for q in coordinates[2:]] + ["foot_front"]
        if free:
            names += ["T2", "T4", "v_extended"]
        out = _NAMES[(coordinates, free)] = tuple(names)
    return out


__all__ = ["GeometryDerivatives", "body_offset_jacobians", "geometry_derivatives"]

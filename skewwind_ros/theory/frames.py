"""Coordinate systems and transformation matrices (Costa et al., sec. 2; eqs. 1-10, 28-33, 37, 79-91).

Conventions (all angles in radians, all arrays with leading batch axes and the physical axes last):

* ``T_<to><from>`` maps a vector's components in frame ``<from>`` to frame ``<to>``: ``v_Ls = T_LsGw @ v_Gw``.
  Its rows are the ``<to>`` axes expressed in ``<from>``; its columns are the ``<from>`` axes in ``<to>``.
* ``Gs`` global structural (X, Y, Z up), georeferenced by the azimuth of X (:func:`T_EnuGs`); ``Enu``
  east-north-up (ROS REP-103), the frame of anemometer samples and topics; ``Gw`` global mean wind (X_u along
  U, Y_v horizontal, Z_w = X_u x Y_v); ``Ls`` element (x along the element start -> end, y horizontal =
  Z x x normalised, z = x x y "up-ish");
  ``Lw`` the *mean local wind frame*: X along U, Y in the element's xy-plane, Z = X x Y with z.Z > 0 (eq. 33
  applied to the mean wind); ``Lsd`` the displaced (dynamic) element frame Ls~~ (eq. 28); ``Lnw`` the local
  mean normal-wind frame (D, A, L) of eqs. 85-91.
* 6-DOF order (x, y, z, rx, ry, rz); a 6x6 transformation is the block form of eq. 4 (:func:`block6`).
"""

from __future__ import annotations

import numpy as np

from skewwind_ros.theory._checks import as_float, rotation

__all__ = [
    "R_X",
    "R_Y",
    "R_Z",
    "T_GwGs",
    "T_EnuGs",
    "T_EnuGw",
    "T_LsGw",
    "T_LsLw",
    "T_LsLw_partials",
    "T_LwGw",
    "T_LsdLs",
    "T_LsdLs_of",
    "T_LsLnw",
    "block6",
    "element_frames",
    "girder_frames",
    "mean_angles",
    "wind_angles",
    "wind_angles_xyz",
    "lnw_from_wind",
    "lnw_frame",
    "lnw_scalars",
    "wind_vector_Ls",
    "THETA_MAX",
    "BETA_MARGIN_2D",
]

#: Largest |theta| (rad) accepted by the linearised 3D expressions (1/cos(theta), tan(theta) terms;
#: eqs. 41-64).
#: Beyond it the yaw angle is ill-conditioned (undefined at exactly +-90 deg) and a ValueError is raised.
THETA_MAX = np.deg2rad(89.0)
#: Default margin (rad) around beta = +-90 deg inside which the 2D (Lnw) projection computed from
#: (beta, theta)
#: raises a ValueError: the paper's 2D linearisation assumes sgn(cos beta~) = sgn(cos beta) (sec. 4.2.2).
BETA_MARGIN_2D = np.deg2rad(1.0)


def _rot(axis: int, gamma) -> np.ndarray:
    g = as_float("gamma", gamma)
    c, s = np.cos(g), np.sin(g)
    R = np.zeros(g.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[..., axis, axis] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def R_X(gamma) -> np.ndarray:
    """Elemental rotation about X by ``gamma`` (rad), right-hand rule (eq. 7); ``gamma.shape + (3, 3)``."""
    return _rot(0, gamma)


def R_Y(gamma) -> np.ndarray:
    """Elemental rotation about Y by ``gamma`` (rad), right-hand rule (eq. 8); ``gamma.shape + (3, 3)``."""
    return _rot(1, gamma)


def R_Z(gamma) -> np.ndarray:
    """Elemental rotation about Z by ``gamma`` (rad), right-hand rule (eq. 9); ``gamma.shape + (3, 3)``."""
    return _rot(2, gamma)


def _dR(axis: int, gamma: np.ndarray) -> np.ndarray:
    """d R_axis(gamma) / d gamma."""
    c, s = np.cos(gamma), np.sin(gamma)
    D = np.zeros(gamma.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    D[..., i, i] = -s
    D[..., j, j] = -s
    D[..., i, j] = -c
    D[..., j, i] = c
    return D


def T_GwGs(beta_G, theta_G) -> np.ndarray:
    """Gs -> Gw transformation from the global mean yaw and inclination (eq. 10): ``v_Gw = T_GwGs @ v_Gs``.

    ``T_GwGs = (R_Z(pi/2 + beta_G) R_Y(-theta_G))^T``, written out::

        [[-cos(tG) sin(bG),  cos(tG) cos(bG),  sin(tG)],
         [-cos(bG),         -sin(bG),          0     ],
         [ sin(tG) sin(bG), -sin(tG) cos(bG),  cos(tG)]]

    beta_G = theta_G = 0 is wind blowing along +Y; beta_G > 0 turns X_u towards -X; theta_G > 0 points X_u
    upwards. (The meteorological direction <-> beta_G conventions live in
    :mod:`skewwind_ros.wind.directions`.)

    Parameters
    ----------
    beta_G : array_like
        Global mean yaw [rad], any real value (periodic).
    theta_G : array_like
        Global mean inclination [rad], in ]-pi/2, pi/2[; broadcast with ``beta_G`` to shape (...).

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Rows are X_u, Y_v, Z_w in Gs.

    Raises
    ------
    ValueError
        Non-finite angles, or ``|theta_G| >= pi/2`` (eq. 10 is singular there: the yaw is undefined).
    """
    b = as_float("beta_G", beta_G)
    t = as_float("theta_G", theta_G)
    b, t = np.broadcast_arrays(b, t)
    if np.any(np.abs(t) >= 0.5 * np.pi):
        raise ValueError(f"theta_G must lie in ]-pi/2, pi/2[ (eq. 10 singularity), got {t!r}")
    cb, sb, ct, st = np.cos(b), np.sin(b), np.cos(t), np.sin(t)
    T = np.empty(b.shape + (3, 3))
    T[..., 0, 0] = -ct * sb
    T[..., 0, 1] = ct * cb
    T[..., 0, 2] = st
    T[..., 1, 0] = -cb
    T[..., 1, 1] = -sb
    T[..., 1, 2] = 0.0
    T[..., 2, 0] = st * sb
    T[..., 2, 1] = -st * cb
    T[..., 2, 2] = ct
    return T


def T_EnuGs(azimuth_X) -> np.ndarray:
    """Gs -> ENU (ROS REP-103: x East, y North, z Up), ``v_Enu = T_EnuGs @ v_Gs``, ``(..., 3, 3)``.

    The georeference of Gs: its Z axis points up and its X axis has the compass azimuth ``azimuth_X``
    (clockwise from north) [rad]; Gs is right-handed, so Y = Z x X has the azimuth ``azimuth_X - pi/2``. The
    columns are the Gs axes in ENU: X = (sin a, cos a, 0), Y = (-cos a, sin a, 0), Z = (0, 0, 1).
    """
    a = as_float("azimuth_X", azimuth_X)
    s, c = np.sin(a), np.cos(a)
    T = np.zeros(a.shape + (3, 3))
    T[..., 0, 0] = s
    T[..., 0, 1] = -c
    T[..., 1, 0] = c
    T[..., 1, 1] = s
    T[..., 2, 2] = 1.0
    return T


def T_EnuGw(beta_G, theta_G, azimuth_X) -> np.ndarray:
    """Gw -> ENU, ``T_EnuGs T_GsGw`` (eqs. 5, 6, 10), shape (..., 3, 3); angles [rad] as in :func:`T_GwGs`
    and :func:`T_EnuGs` (``azimuth_X`` a scalar)."""
    return T_EnuGs(azimuth_X) @ np.swapaxes(T_GwGs(beta_G, theta_G), -1, -2)


def T_LsLw(beta, theta) -> np.ndarray:
    """Lw -> Ls for a wind of yaw ``beta`` and inclination ``theta`` (eq. 37, with eq. 33's choice of Y).

    ``T_LsLw = (R_Y(theta) R_Z(-beta - pi/2))^T = R_Z(pi/2 + beta) R_Y(-theta)``. Its first column is the wind
    direction in Ls, ``(-sin b cos t, cos b cos t, sin t)``; its second column lies in the element xy-plane.
    Used with the instantaneous angles (eqs. 37, 54) or the mean ones (the paper's implicit ``T_LsGw(beta,
    theta)`` in eqs. 46-48; exact for Gw when Y_v is in the element xy-plane, see :func:`T_LwGw`). Shape
    ``(..., 3, 3)``.
    """
    b = as_float("beta", beta)
    t = as_float("theta", theta)
    b, t = np.broadcast_arrays(b, t)
    return R_Z(np.pi / 2 + b) @ R_Y(-t)


def T_LsLw_partials(beta, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``T_LsLw`` and its analytic partials ``dT/dbeta``, ``dT/dtheta`` (the dT terms of eqs. 47-48).

    Returns three ``(..., 3, 3)`` arrays.
    """
    b = as_float("beta", beta)
    t = as_float("theta", theta)
    b, t = np.broadcast_arrays(b, t)
    Rz, Ry = R_Z(np.pi / 2 + b), R_Y(-t)
    return Rz @ Ry, _dR(2, np.pi / 2 + b) @ Ry, -(Rz @ _dR(1, -t))


def T_LsGw(T_LsGs, T_GwGs_) -> np.ndarray:
    """Gw -> Ls by chaining (eqs. 5-6): ``T_LsGw = T_LsGs T_GsGw = T_LsGs T_GwGs^T``, (..., 3, 3)."""
    A = as_float("T_LsGs", T_LsGs, shape_tail=(3, 3))
    G = as_float("T_GwGs", T_GwGs_, shape_tail=(3, 3))
    return A @ np.swapaxes(G, -1, -2)


def block6(T) -> np.ndarray:
    """The 6x6 block-diagonal form of a 3x3 transformation (eq. 4): ``diag(T, T)``. Shape ``(..., 6, 6)``."""
    T = as_float("T", T, shape_tail=(3, 3))
    out = np.zeros(T.shape[:-2] + (6, 6))
    out[..., :3, :3] = T
    out[..., 3:, 3:] = T
    return out


def element_frames(start, end, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Element frames Ls from node coordinates: ``T_LsGs`` with rows x, y, z in Gs.

    The rule (shared with the structure model): x along the element chord start -> end; y = normalise(up x x),
    i.e. horizontal when ``up`` is global Z; z = x x y ("up-ish", perpendicular to x in the vertical plane
    through x). Works for straight, horizontally curved (one chord per element) and sloped girders.

    Parameters
    ----------
    start, end : (..., 3) node coordinates in Gs (m).
    up : (3,) or (..., 3) reference "up" vector in Gs (default global Z).

    Raises
    ------
    ValueError
        zero-length element, or an element (nearly) parallel to ``up`` (its y axis is then undefined;
        pass another ``up`` for vertical members).
    """
    p0 = as_float("start", start, shape_tail=(3,))
    p1 = as_float("end", end, shape_tail=(3,))
    upv = as_float("up", up, shape_tail=(3,))
    d = p1 - p0
    n = np.linalg.norm(d, axis=-1)
    if np.any(n <= 0):
        i = np.argwhere(np.atleast_1d(n) <= 0)[0]
        raise ValueError(f"start/end: zero-length element at index {tuple(int(k) for k in i)}")
    x = d / n[..., None]
    y = np.cross(upv, x)
    ny = np.linalg.norm(y, axis=-1)
    nup = np.linalg.norm(upv, axis=-1)
    if np.any(ny <= 1e-9 * nup):
        i = np.argwhere(np.atleast_1d(ny <= 1e-9 * nup))[0]
        raise ValueError(f"up: element at index {tuple(int(k) for k in i)} is parallel to up={upv.tolist()}; "
                         "its y axis is undefined (give another 'up' for vertical members)")
    y = y / ny[..., None]
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-2)


def girder_frames(nodes, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Frames of the N-1 elements of a polyline girder with ``nodes`` (N, 3) in Gs: ``(N-1, 3, 3)`` T_LsGs."""
    P = as_float("nodes", nodes, shape_tail=(3,))
    if P.ndim != 2 or P.shape[0] < 2:
        raise ValueError(f"nodes: expected shape (N>=2, 3), got {P.shape}")
    return element_frames(P[:-1], P[1:], up)


def wind_angles(U_Ls) -> tuple[np.ndarray, np.ndarray]:
    """Yaw and inclination of a wind vector given in Ls (the missing eqs. 11-21; eqs. 30-31 for Ls~~).

    ``beta = atan2(-U_x, U_y)`` in ]-pi, pi] (angle between y and the xy-projection, positive when U_x < 0);
    ``theta = atan2(U_z, hypot(U_x, U_y))`` in [-pi/2, pi/2] (= arcsin(U_z/|U|), positive along z).

    Raises ``ValueError`` when the xy-projection vanishes (theta = +-90 deg: beta undefined).
    """
    V = as_float("U_Ls", U_Ls, shape_tail=(3,))
    return wind_angles_xyz(V[..., 0], V[..., 1], V[..., 2])


def wind_angles_xyz(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`wind_angles` of the components ``x, y, z`` (same shapes, finite, in Ls) given separately (no
    input conversion: for inner loops that hold the components already); same results and error."""
    h = np.hypot(x, y)
    # |(x, y)| <= 1e-12 |z| (then also 1e-12 |U|, to 1e-24; a zero vector too): the yaw is undefined
    if (h <= 1e-12 * np.abs(z)).any():
        raise ValueError("U_Ls: wind (anti)parallel to the element z axis (theta = +-90 deg): yaw undefined")
    beta = np.arctan2(-x, y)
    if np.ndim(beta):
        beta[beta <= -np.pi] = np.pi
    elif beta <= -np.pi:
        beta = np.float64(np.pi)
    return beta, np.arctan2(z, h)


def mean_angles(T_LsGw_) -> tuple[np.ndarray, np.ndarray]:
    """Local mean yaw ``beta`` and inclination ``theta`` (rad) of each element (the missing eqs. 11-21).

    With ``U_Ls = T_LsGw [U, 0, 0]^T`` (the first column of T_LsGw times U): beta is the angle between the
    local y axis and the xy-projection of X_u, in ]-pi, pi], positive when the x-projection of X_u points
    against x; theta is the angle between the xy-plane and X_u, in ]-pi/2, pi/2[, positive along z (sec. 2
    definitions).

    Parameters
    ----------
    T_LsGw : (..., 3, 3) proper orthonormal.

    Returns
    -------
    beta, theta : (...) arrays (rad).
    """
    T = rotation("T_LsGw", T_LsGw_)
    return wind_angles(T[..., :, 0])


def T_LwGw(T_LsGw_) -> np.ndarray:
    """Gw -> Lw (mean local wind frame): the "roll" about X_u between Y_v and the element xy-plane.

    ``T_LwGw = T_LsLw(beta, theta)^T T_LsGw``. It is the identity when Y_v lies in the element xy-plane (every
    horizontal element: straight or curved girders with z = Z). The paper's linearised 3D matrices (eqs. 42,
    51, 57, 62) implicitly assume this (their T_GwLw~ tends to I). For a sloped element it is not: the
    matrices hold in Lw and are rotated to Gw by this matrix (see
    :func:`skewwind_ros.theory.element_matrices_3d`). (..., 3,
    3).
    """
    T = rotation("T_LsGw", T_LsGw_)
    b, t = wind_angles(T[..., :, 0])
    return np.swapaxes(T_LsLw(b, t), -1, -2) @ T


def T_LsdLs(delta_r, linearised: bool = False) -> np.ndarray:
    """Ls -> Ls~~ (displaced element) for small rotations ``delta_r = [rx, ry, rz]`` (rad, in Ls).

    ``(R_X(rx) R_Y(ry) R_Z(rz))^T`` (eq. 28) or its linearisation ``I - [delta_r]x`` (eq. 29). (..., 3, 3).
    """
    r = as_float("delta_r", delta_r, shape_tail=(3,))
    return T_LsdLs_of(r, linearised)


#: T_LsdLs (row-major entries (i, j)) as ``w[a] w[b] w[c] + w[d] w[e]`` of the vector
#: ``w = [1, 0, cx, cy, cz, sx, sy, sz, -cz, -sx, -sy, -sz]`` (c_, s_ the cosines and sines of the rotation
#: components): the closed form of ``(R_X R_Y R_Z)^T`` (eqs. 7-9, 28) with
#: ``R = [[cy cz, -cy sz, sy], [sx sy cz + cx sz, cx cz - sx sy sz, -sx cy],
#: [sx sz - cx sy cz, sx cz + cx sy sz, cx cy]]``; rows a, b, c, d, e of the table, columns (i, j)
_TSD_EXACT = np.array([(3, 5, 2, 3, 5, 2, 6, 9, 2),
                       (4, 6, 6, 11, 6, 6, 0, 3, 3),
                       (0, 4, 8, 0, 11, 7, 0, 0, 0),
                       (1, 2, 5, 1, 2, 5, 1, 1, 1),
                       (1, 7, 7, 1, 4, 4, 1, 1, 1)])
#: the same for the linearisation ``I - [r]x`` (eq. 29) with ``w = [1, 0, rx, ry, rz, -rx, -ry, -rz]``
_TSD_LINEAR = np.array([(0, 4, 6, 7, 0, 2, 3, 5, 0), (0,) * 9, (0,) * 9, (1,) * 9, (1,) * 9])


def T_LsdLs_of(r: np.ndarray, linearised: bool = False) -> np.ndarray:
    """:func:`T_LsdLs` of rotations ``r`` (..., 3) known to be finite floats (no input conversion: for inner
    loops), (..., 3, 3), a view of component-major work arrays.

    Vectorised over the nine entries: the cosines and sines of all components in two calls, every entry
    ``w[a] w[b] w[c] + w[d] w[e]`` of one gathered array (``_TSD_EXACT``), products in the order of the
    closed form (``(sx sy) cz + cx sz``), so each entry is the closed form's to the bit.
    """
    lead = r.shape[:-1]
    rT = r.reshape(-1, 3).T  # (3, N)
    if linearised:
        w = np.empty((8, rT.shape[1]))
        w[2:5] = rT
        np.negative(rT, out=w[5:8])
        idx = _TSD_LINEAR
    else:
        w = np.empty((12, rT.shape[1]))
        np.cos(rT, out=w[2:5])
        np.sin(rT, out=w[5:8])
        np.negative(w[4:8], out=w[8:12])
        idx = _TSD_EXACT
    w[0] = 1.0
    w[1] = 0.0
    G = w.take(idx, axis=0)  # (5, 9, N)
    T = G[0] * G[1]
    T *= G[2]
    G[3] *= G[4]
    T += G[3]
    return T.T.reshape(lead + (3, 3))


def wind_vector_Ls(beta, theta, U=1.0) -> np.ndarray:
    """Mean wind vector in Ls (m/s), ``U (-sin b cos t, cos b cos t, sin t)``, shape (..., 3)."""
    b = as_float("beta", beta)
    t = as_float("theta", theta)
    u = as_float("U", U)
    b, t, u = np.broadcast_arrays(b, t, u)
    return u[..., None] * np.stack([-np.sin(b) * np.cos(t), np.cos(b) * np.cos(t), np.sin(t)], axis=-1)


def T_LsLnw(theta_yz, S) -> np.ndarray:
    """Lnw -> Ls (eqs. 89-91): ``(R_Y(theta_yz) R_Z(-S pi/2))^T``, (..., 3, 3).

    Its columns are D, A = -S x and L = D x A in Ls.
    """
    t = as_float("theta_yz", theta_yz)
    s = as_float("S", S)
    if np.any(np.abs(s) != 1):
        raise ValueError("S: must be +1 or -1 (sgn(cos beta)); beta = +-90 deg has no normal-wind frame")
    t, s = np.broadcast_arrays(t, s)
    return R_Z(s * np.pi / 2) @ R_Y(-t)


def lnw_from_wind(U_Ls) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Normal-wind projection of a wind vector given in Ls (eqs. 79-91).

    Returns ``U_yz = hypot(U_y, U_z)`` (m/s, eq. 79/81), ``theta_yz = atan2(U_z, |U_y|)`` (rad, =
    arcsin(U_z/U_yz), eq. 80/82), ``S = sgn(U_y) = sgn(cos beta)`` (eq. 88; U_y = 0 is taken as S = +1: the
    drag direction D is then +-z and the result is the limit from beta -> +-90 deg inside, documented in
    docs/theory.md) and ``T_LsLnw`` (..., 3, 3). A vanishing projection U_yz = 0 (wind along x) gives
    theta_yz = 0 and the frame of S = +1; the forces, proportional to U_yz^2, are then zero.
    """
    V = as_float("U_Ls", U_Ls, shape_tail=(3,))
    Uy, Uz = V[..., 1], V[..., 2]
    U_yz = np.hypot(Uy, Uz)
    S = np.where(Uy < 0, -1.0, 1.0)
    theta_yz = np.arctan2(Uz, np.abs(Uy))
    return U_yz, theta_yz, S, T_LsLnw(theta_yz, S)


def lnw_frame(beta, theta, *, beta_margin: float = BETA_MARGIN_2D):
    """Mean normal-wind projection from the mean angles (eqs. 79-80, 85-89), for the linearised 2D approach.

    Returns ``(U_yz / U, theta_yz, S, T_LsLnw)``. Raises ``ValueError`` when ``| |beta| - pi/2 | <
    beta_margin`` (default 1 deg): the paper's 2D linearisation assumes the sign S = sgn(cos beta) never flips
    (sec. 4.2.2, 4.3.2), and at beta = +-90 deg the normal-wind frame is undefined. Pass ``beta_margin=0`` to
    allow all but the exact singularity (then the result is still finite but the linearisation is not valid
    there).
    """
    uyz, theta_yz, S = lnw_scalars(beta, theta, beta_margin=beta_margin)
    return uyz, theta_yz, S, T_LsLnw(theta_yz, S)


def lnw_scalars(beta, theta, *, beta_margin: float = BETA_MARGIN_2D):
    """``(U_yz / U, theta_yz, S)`` from the mean angles, with the checks of :func:`lnw_frame` (no matrix)."""
    b = as_float("beta", beta)
    t = as_float("theta", theta)
    b, t = np.broadcast_arrays(b, t)
    near = np.abs(np.abs(np.mod(b + np.pi, 2 * np.pi) - np.pi) - np.pi / 2)
    lim = max(float(beta_margin), 1e-12)
    if np.any(near < lim):
        i = tuple(int(k) for k in np.argwhere(np.atleast_1d(near < lim))[0])
        raise ValueError(
            f"beta: {np.rad2deg(np.atleast_1d(b)[i]):.6g} deg at index {i} is within "
            f"{np.rad2deg(lim):.3g} deg of +-90 deg; the 2D (normal-wind) linearisation is undefined there "
            "(sgn(cos beta) flips; sec. 4.2.2). Use the 3D approach or the non-linear 2D forces.")
    cb, ct, st = np.cos(b), np.cos(t), np.sin(t)
    Uy = cb * ct
    return np.hypot(Uy, st), np.arctan2(st, np.abs(Uy)), np.where(Uy < 0, -1.0, 1.0)

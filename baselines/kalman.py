"""One linear Kalman filter for the bundled trackers, batched over tracks, and the two box models on it.

SORT (Bewley et al. 2016) and ByteTrack (Zhang et al. 2022) both track boxes with a constant-velocity
Kalman filter; they differ only in the state parametrisation and the noise matrices, which the two model
classes below build exactly as their references do:

- :class:`SortBoxModel`: state ``(cx, cy, s, r, vcx, vcy, vs)`` with ``s`` the area and ``r`` the aspect
  ratio w/h (constant), the noise of ``KalmanBoxTracker`` in abewley/sort's ``sort.py`` on top of filterpy's
  identity defaults;
- :class:`ByteTrackBoxModel`: state ``(cx, cy, a, h, vcx, vcy, va, vh)`` with ``a = w / h``, the noise of
  ByteTrack's ``kalman_filter.py`` (from deep_sort): standard deviations proportional to the box height
  with weights 1/20 (position) and 1/160 (velocity).

The update uses the Joseph form ``P = (I - KH) P (I - KH)^T + K R K^T`` (filterpy's, which SORT uses);
ByteTrack's ``P - K S K^T`` is the same matrix in exact arithmetic.
"""
from __future__ import annotations

import numpy as np


def predict(mean: np.ndarray, cov: np.ndarray, F: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Prediction for ``(N, d)`` means and ``(N, d, d)`` covariances; ``Q`` is ``(d, d)`` or ``(N, d, d)``."""
    return mean @ F.T, F @ cov @ F.T + Q


def predict_constant_velocity(mean: np.ndarray, cov: np.ndarray, q_diagonal: np.ndarray, pos: slice, vel: slice
                              ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`predict` for ``F = I`` plus ones at ``(pos[k], vel[k])`` (both box models' constant velocity)
    and a diagonal ``Q`` given by its diagonal (``(d,)`` or ``(N, d)``).

    Every entry of ``F x`` and ``F P F^T`` is then the sum of at most two entries of the input (products with
    1.0 are exact, those with 0.0 add nothing), so the sums are formed directly here, and ``Q`` is added to
    the diagonal only: the same values (finite inputs) without three stacked matrix products per call.
    """
    mean = mean.copy()
    mean[:, pos] += mean[:, vel]
    fp = cov.copy()
    fp[:, pos, :] += cov[:, vel, :]  # F P
    fpf = fp.copy()
    fpf[:, :, pos] += fp[:, :, vel]  # (F P) F^T
    d = cov.shape[-1]
    fpf.reshape(-1, d * d)[:, :: d + 1] += q_diagonal  # + Q
    return mean, fpf


def update(mean: np.ndarray, cov: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Correction with measurements ``z`` ``(N, m)``; ``R`` is ``(m, m)`` or ``(N, m, m)``."""
    PHt = cov @ H.T  # (N, d, m)
    S = H @ PHt + R  # (N, m, m)
    K = np.linalg.solve(S, PHt.transpose(0, 2, 1)).transpose(0, 2, 1)  # P H^T S^-1 (S symmetric)
    innovation = z - mean @ H.T
    mean = mean + np.einsum("nij,nj->ni", K, innovation)
    I_KH = np.eye(cov.shape[-1]) - K @ H
    cov = I_KH @ cov @ I_KH.transpose(0, 2, 1) + K @ R @ K.transpose(0, 2, 1)
    return mean, cov


def update_observed_prefix(mean: np.ndarray, cov: np.ndarray, z: np.ndarray, R: np.ndarray | None,
                           r_diagonal: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`update` for ``H = eye(m, d)`` (both box models: the first ``m`` state entries are measured).

    The products with ``H`` only pick entries (each sum has one term times 1.0, the others times 0.0), so they
    are taken as slices here: the same values, without four stacked matrix products per call. When ``R`` is
    diagonal it may be given as its diagonal ``r_diagonal`` (``(m,)`` or ``(N, m)``; ``R`` None): it is then
    added to the diagonal of S only, and ``K @ R`` scales K's columns, again one term per entry.
    """
    m, d = z.shape[1], cov.shape[-1]
    PHt = cov[:, :, :m]  # cov @ H.T
    if r_diagonal is None:
        S = PHt[:, :m, :] + R  # H @ PHt + R
    else:
        S = PHt[:, :m, :].copy()
        S.reshape(-1, m * m)[:, :: m + 1] += r_diagonal
    K = _solve(S, PHt.transpose(0, 2, 1)).transpose(0, 2, 1)
    innovation = z - mean[:, :m]  # z - mean @ H.T
    mean = mean + np.einsum("nij,nj->ni", K, innovation)
    KH = np.zeros((cov.shape[0], d, d))
    KH[:, :, :m] = K  # K @ H
    I_KH = _eye(d) - KH
    KR = K @ R if r_diagonal is None else K * r_diagonal[..., None, :]
    cov = I_KH @ cov @ I_KH.transpose(0, 2, 1) + KR @ K.transpose(0, 2, 1)
    return mean, cov


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.linalg.solve`` of stacked float64 systems through the LAPACK gufunc it calls, without its Python-side
    checks and error-state context (~5 us a call, 2 % of a ByteTrack frame at MOT15 density): the same routine,
    so the same bits. S = P[:m, :m] + R is positive definite (R > 0) for finite states, the case the checks are for
    never arises; a NaN state gives NaN gains either way. Falls back to ``np.linalg.solve`` where NumPy lacks the
    gufunc."""
    if _GESV is None:
        return np.linalg.solve(a, b)
    return _GESV(a, b, signature="dd->d")


try:
    from numpy.linalg import _umath_linalg

    _GESV = _umath_linalg.solve
except (ImportError, AttributeError):  # pragma: no cover - NumPy without the private module
    _GESV = None

_EYES: dict[int, np.ndarray] = {}


def _eye(d: int) -> np.ndarray:
    if d not in _EYES:
        _EYES[d] = np.eye(d)
        _EYES[d].flags.writeable = False
    return _EYES[d]


class SortBoxModel:
    """SORT's filter: constant velocity on centre and area, constant aspect ratio (``sort.py``)."""

    dim_x, dim_z = 7, 4

    def __init__(self) -> None:
        F = np.eye(7)
        F[0, 4] = F[1, 5] = F[2, 6] = 1.0
        self.F = F
        self.H = np.eye(4, 7)
        self.R = np.diag([1.0, 1.0, 10.0, 10.0])  # filterpy R = I, then R[2:, 2:] *= 10
        self._r_diagonal = np.diagonal(self.R).copy()
        self.P0 = np.diag([10.0, 10.0, 10.0, 10.0, 1e4, 1e4, 1e4])  # P = I; P[4:, 4:] *= 1000; P *= 10
        self.Q = np.diag([1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 1e-4])  # Q = I; Q[-1, -1] *= 0.01; Q[4:, 4:] *= 0.01
        self._q_diagonal = np.diagonal(self.Q).copy()

    @staticmethod
    def to_z(xywh: np.ndarray) -> np.ndarray:
        """``(N, 4) x y w h`` -> ``(N, 4) cx cy s r`` (``convert_bbox_to_z``)."""
        x, y, w, h = np.asarray(xywh, dtype=np.float64).reshape(-1, 4).T
        return np.column_stack([x + w / 2.0, y + h / 2.0, w * h, w / h])

    @staticmethod
    def to_xywh(state: np.ndarray) -> np.ndarray:
        """``(N, >=4)`` states -> ``(N, 4) x y w h`` (``convert_x_to_bbox``); non-positive areas give NaN."""
        state = np.asarray(state, dtype=np.float64).reshape(-1, state.shape[-1])
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.sqrt(state[:, 2] * state[:, 3])
            h = state[:, 2] / w
        return np.column_stack([state[:, 0] - w / 2.0, state[:, 1] - h / 2.0, w, h])

    def initiate(self, xywh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = self.to_z(xywh)
        mean = np.zeros((z.shape[0], 7))
        mean[:, :4] = z
        return mean, np.broadcast_to(self.P0, (z.shape[0], 7, 7)).copy()

    def predict(self, mean: np.ndarray, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mean = mean.copy()
        mean[mean[:, 6] + mean[:, 2] <= 0, 6] = 0.0  # the reference stops a shrinking area at zero
        return predict_constant_velocity(mean, cov, self._q_diagonal, slice(0, 3), slice(4, 7))

    def update(self, mean: np.ndarray, cov: np.ndarray, xywh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.update_z(mean, cov, self.to_z(xywh))

    @staticmethod
    def z_rows(boxes: list[list[float]]) -> np.ndarray:
        """:meth:`to_z` of ``x y w h ...`` rows given as Python lists (same operations, so the same values)."""
        return np.array([[b[0] + b[2] / 2.0, b[1] + b[3] / 2.0, b[2] * b[3], b[2] / b[3]] for b in boxes],
                        dtype=np.float64).reshape(-1, 4)

    def update_z(self, mean: np.ndarray, cov: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`update` with the measurements already as ``(N, 4) cx cy s r``."""
        return update_observed_prefix(mean, cov, z, None, self._r_diagonal)


class ByteTrackBoxModel:
    """ByteTrack's filter: constant velocity on (cx, cy, a, h), height-proportional noise (``kalman_filter.py``)."""

    dim_x, dim_z = 8, 4
    std_weight_position = 1.0 / 20
    std_weight_velocity = 1.0 / 160
    _p, _v = std_weight_position, std_weight_velocity
    _PREDICT_WEIGHTS = np.array([_p, _p, 0.0, _p, _v, _v, 0.0, _v])  # made once: an array per call cost ~1 us
    _UPDATE_WEIGHTS = np.array([_p, _p, 0.0, _p])
    del _p, _v

    def __init__(self) -> None:
        F = np.eye(8)
        for i in range(4):
            F[i, 4 + i] = 1.0
        self.F = F
        self.H = np.eye(4, 8)

    @staticmethod
    def to_z(xywh: np.ndarray) -> np.ndarray:
        """``(N, 4) x y w h`` -> ``(N, 4) cx cy a h`` (``tlwh_to_xyah``)."""
        x, y, w, h = np.asarray(xywh, dtype=np.float64).reshape(-1, 4).T
        return np.column_stack([x + w / 2.0, y + h / 2.0, w / h, h])

    @staticmethod
    def to_xywh(state: np.ndarray) -> np.ndarray:
        """``(N, >=4)`` states -> ``(N, 4) x y w h`` (``STrack.tlwh``)."""
        state = np.asarray(state, dtype=np.float64).reshape(-1, state.shape[-1])
        w = state[:, 2] * state[:, 3]
        h = state[:, 3]
        return np.column_stack([state[:, 0] - w / 2.0, state[:, 1] - h / 2.0, w, h])

    def _diag(self, std: np.ndarray) -> np.ndarray:
        """``(N, d)`` standard deviations -> ``(N, d, d)`` diagonal covariances."""
        return self._diag_of(np.square(std))

    @staticmethod
    def _diag_of(variances: np.ndarray) -> np.ndarray:
        n, d = variances.shape
        out = np.zeros((n, d * d))
        out[:, :: d + 1] = variances
        return out.reshape(n, d, d)

    def _scaled_std(self, h: np.ndarray, weights: np.ndarray, constants: dict[int, float]) -> np.ndarray:
        """Columns ``weight * h`` (``weight`` times each height, as ``std_weight_position * h`` computes it) with
        the constant columns set: the noise standard deviations of ``kalman_filter.py`` in one product."""
        std = h[:, None] * weights
        for col, value in constants.items():
            std[:, col] = value
        return std

    def initiate(self, xywh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = self.to_z(xywh)
        h = z[:, 3]
        mean = np.zeros((z.shape[0], 8))
        mean[:, :4] = z
        p, v, ones = self.std_weight_position * h, self.std_weight_velocity * h, np.ones_like(h)
        std = np.column_stack([2 * p, 2 * p, 1e-2 * ones, 2 * p, 10 * v, 10 * v, 1e-5 * ones, 10 * v])
        return mean, self._diag(std)

    def predict(self, mean: np.ndarray, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # std: p h, p h, 1e-2, p h, v h, v h, 1e-5, v h
        q = np.square(self._scaled_std(mean[:, 3], self._PREDICT_WEIGHTS, {2: 1e-2, 6: 1e-5}))
        return predict_constant_velocity(mean, cov, q, slice(0, 4), slice(4, 8))

    def update(self, mean: np.ndarray, cov: np.ndarray, xywh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.update_z(mean, cov, self.to_z(xywh))

    def update_z(self, mean: np.ndarray, cov: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`update` with the measurements already as ``(N, 4) cx cy a h``."""
        # measurement noise scales with the predicted height (``project``)
        variances = np.square(self._scaled_std(mean[:, 3], self._UPDATE_WEIGHTS, {2: 1e-1}))
        return update_observed_prefix(mean, cov, z, None, variances)

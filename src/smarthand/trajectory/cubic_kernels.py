"""Compiled evaluation of a cubic fingertip trajectory (`smarthand.trajectory.cubic`), in plain Python.

This file is not imported as a module: `smarthand.trajectory.cubic` copies its text into a generated module in
the on-disk cache (`smarthand._cache`) and compiles `cubic_evaluate` there with ``numba.njit(cache=True)``. It
performs NumPy's operations of eqs. 1-3 one element at a time, in the same order, so its values are NumPy's bit
for bit.
"""


def cubic_evaluate(A, t0, tf, boundary, t, p, v, a):  # pragma: no cover - compiled
    """Position, velocity and acceleration of the cubic at times `t` (eqs. 1-3), as `CubicTrajectory.evaluate`.

    Parameters
    ----------
    A : ndarray, shape (4, d)
        Coefficients of :math:`(t - t_0)^k`.
    t0, tf : float
        Time span [s]; times are clipped to it, and the rates are zero outside it.
    boundary : ndarray, shape (4, d) or (0, d)
        :math:`[p_0, v_0, p_f, v_f]`, returned exactly at ``t0`` and ``tf``; empty for none.
    t : ndarray, shape (m,)
        Times [s].
    p, v, a : ndarray, shape (m, d)
        Filled with the position [m], velocity [m/s] and acceleration [m/s^2].
    """
    d = A.shape[1]
    for i in range(t.shape[0]):
        ti = t[i]
        c = ti  # np.clip: NaN stays NaN
        if ti < t0:
            c = t0
        elif ti > tf:
            c = tf
        tc = c - t0
        w = 1.0 if (ti >= t0 and ti <= tf) else 0.0
        for j in range(d):
            p[i, j] = A[0, j] + tc * (A[1, j] + tc * (A[2, j] + tc * A[3, j]))
            v[i, j] = (A[1, j] + tc * (2 * A[2, j] + 3 * A[3, j] * tc)) * w
            a[i, j] = (2 * A[2, j] + 6 * A[3, j] * tc) * w
        if boundary.shape[0] == 4:
            for end in range(2):
                if ti == (t0 if end == 0 else tf):
                    for j in range(d):
                        p[i, j] = boundary[2 * end, j]
                        v[i, j] = boundary[2 * end + 1, j]

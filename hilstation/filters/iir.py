"""Linear recursive (IIR) filters as scipy.signal computes them, without importing scipy.signal (pure).

scipy.signal's import costs about a second of CPU (it brings scipy.stats with it), and every process that
runs the simulated board or the filter chain paid it before its first sample: `hilstation capture --port sim://`,
`hilstation sim`, a probe, a push. What those need of it is small: lfilter, and the three designs here. Each is
scipy's own algorithm, step for step in the same order, so the results are scipy's to the last bit (tests/test_iir.py
holds them equal): lfilter is the direct form II transposed of scipy's _lfilter.c.in, compiled by
numba (its import is a third of scipy.signal's; the kernel is cached on disk, hilstation/jit.py); butter_lowpass,
lfilter_zi and lfiltic are the formulas of scipy.signal's butter, lfilter_zi and lfiltic in numpy.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import cast

import numpy as np
import numpy.typing as npt

from hilstation.jit import load_numba

F64 = npt.NDArray[np.float64]
Kernel = Callable[[F64, F64, F64, F64], tuple[F64, F64]]


def _df2t_columns(b: F64, a: F64, x: F64, zi: F64) -> tuple[F64, F64]:
    """y = B(z)/A(z) x down each column of x (N, C), from state zi (order, C); b and a of one length (order + 1),
    a[0] = 1. Direct form II transposed, in lfilter's order of operations: (y (N, C), final state (order, C))."""
    n, columns = x.shape
    order = b.shape[0] - 1
    y = np.empty((n, columns))
    z = zi.copy()
    for j in range(columns):
        for k in range(n):
            xk = x[k, j]
            yk = z[0, j] + b[0] * xk
            for i in range(order - 1):
                z[i, j] = z[i + 1, j] + xk * b[i + 1] - yk * a[i + 1]
            z[order - 1, j] = xk * b[order] - yk * a[order]
            y[k, j] = yk
    return y, z


def _df2t_interpreted(b: F64, a: F64, x: F64, zi: F64) -> tuple[F64, F64]:
    """_df2t_columns in Python floats, the same operations in the same order (the same bits): for the short
    blocks of a process that would spend longer loading the compiler than filtering."""
    n, columns = x.shape
    order = b.shape[0] - 1
    bl, al = b.tolist(), a.tolist()
    b0 = bl[0]
    y = np.empty((n, columns))
    z = zi.copy()
    for j, (xs, state) in enumerate(zip(x.T.tolist(), z.T.tolist(), strict=True)):
        ys = [0.0] * n
        for k, xk in enumerate(xs):
            yk = state[0] + b0 * xk
            for i in range(order - 1):
                state[i] = state[i + 1] + xk * bl[i + 1] - yk * al[i + 1]
            state[order - 1] = xk * bl[order] - yk * al[order]
            ys[k] = yk
        y[:, j] = ys
        z[:, j] = state
    return y, z


@functools.cache
def _kernel() -> Kernel:
    numba = load_numba()  # on first use: the module's docstring says why not at import
    return cast(Kernel, numba.njit(cache=True, nogil=True)(_df2t_columns))


# numba's import and its first kernel cost a process about 0.6 s of CPU; interpreted, a step (one sample of one
# column through one order) costs 0.1-1 us. So until the kernel is loaded, calls of at most INTERPRETED_CALL_STEPS
# steps run interpreted, up to INTERPRETED_BUDGET_STEPS in all (a few tenths of a second): a short process (a
# probe, a push, a minute's capture from a board at max speed) never loads numba, a long one loads it once the
# interpreter has cost it about what the load does. A board that follows a clock must not stall on the load
# mid-stream: it defers it (defer_kernel_load), and its own thread loads the kernel when kernel_due() says so,
# half-way through the budget, while its calls go on interpreted (sim/device.py).
INTERPRETED_CALL_STEPS = 4096
INTERPRETED_BUDGET_STEPS = 1_000_000
_budget = {"steps": INTERPRETED_BUDGET_STEPS}  # what this process may still run interpreted
_deferred = {"load": False}  # a caller loads the kernel itself: short calls stay interpreted past the budget


def defer_kernel_load() -> None:
    """From now on this process's short calls run interpreted until someone calls compile_kernel(), however many
    they are: the caller promises to load the kernel itself (off its clock's thread) once kernel_due()."""
    _deferred["load"] = True


def kernel_due() -> bool:
    """The interpreted calls have run half their budget and the kernel is not loaded yet."""
    return _budget["steps"] <= INTERPRETED_BUDGET_STEPS // 2 and not _loaded()


def _loaded() -> bool:
    return _kernel.cache_info().currsize > 0


def _run(b: F64, a: F64, x: F64, zi: F64) -> tuple[F64, F64]:
    steps = x.shape[0] * x.shape[1] * (b.shape[0] - 1)
    if not _loaded() and steps <= INTERPRETED_CALL_STEPS and (steps <= _budget["steps"] or _deferred["load"]):
        _budget["steps"] -= steps
        return _df2t_interpreted(b, a, x, zi)
    return _kernel()(b, a, x, zi)


def _normalized(b: npt.ArrayLike, a: npt.ArrayLike) -> tuple[F64, F64]:
    """b and a padded with zeros to one length and divided by a[0] (as lfilter does when a[0] is not 1)."""
    bb = np.atleast_1d(np.asarray(b, dtype=np.float64))
    aa = np.atleast_1d(np.asarray(a, dtype=np.float64))
    if aa.ndim != 1 or bb.ndim != 1 or aa.shape[0] < 1 or bb.shape[0] < 1:
        raise ValueError("b and a must be non-empty 1-D coefficient sequences")
    if aa[0] == 0.0:
        raise ValueError("a[0] must not be zero")
    n = max(aa.shape[0], bb.shape[0])
    bb = np.concatenate((bb, np.zeros(n - bb.shape[0])))
    aa = np.concatenate((aa, np.zeros(n - aa.shape[0])))
    if aa[0] != 1.0:
        bb = bb / aa[0]
        aa = aa / aa[0]
    return bb, aa


def lfilter(b: npt.ArrayLike, a: npt.ArrayLike, x: npt.ArrayLike, zi: npt.ArrayLike) -> tuple[F64, F64]:
    """scipy.signal.lfilter(b, a, x, axis=0, zi=zi) for x of shape (N,) or (N, C) float64 and zi of shape
    (order,) or (order, C): (y of x's shape, final state of zi's shape). A filter of order 0 is a gain."""
    bb, aa = _normalized(b, a)
    order = bb.shape[0] - 1
    xs = np.asarray(x, dtype=np.float64)
    one_d = xs.ndim == 1
    x2 = np.ascontiguousarray(xs.reshape(-1, 1) if one_d else xs)
    columns = x2.shape[1]
    if order == 0:
        return (bb[0] * xs).astype(np.float64), np.zeros(np.shape(zi))
    z2 = np.ascontiguousarray(np.asarray(zi, dtype=np.float64).reshape(order, columns))
    y, zf = _run(bb, aa, x2, z2)
    return (y[:, 0] if one_d else y), (zf[:, 0] if one_d else zf)


def lfilter_zi(b: Sequence[float] | F64, a: Sequence[float] | F64) -> F64:
    """scipy.signal.lfilter_zi: the state (order,) in which the filter sits at rest on a unit input (its
    steady-state step response). scipy's formula: zi solves (I - A^T) zi = b[1:] - a[1:] b[0], A the companion
    matrix of a."""
    aa = np.atleast_1d(np.asarray(a, dtype=np.float64))
    while aa.shape[0] > 1 and aa[0] == 0.0:
        aa = aa[1:]
    bb, aa = _normalized(b, aa)  # padded, then divided: the same values as scipy's divided, then padded
    n = aa.shape[0]
    companion = np.zeros((n - 1, n - 1))
    companion[0, :] = -aa[1:] / (1.0 * aa[0:1])  # scipy.linalg.companion
    companion[np.arange(1, n - 1), np.arange(0, n - 2)] = 1
    i_minus_a = np.eye(n - 1) - companion.T
    return np.asarray(np.linalg.solve(i_minus_a, bb[1:] - aa[1:] * bb[0]), dtype=np.float64)


def lfiltic_outputs(a: Sequence[float], y_past: Sequence[float]) -> F64:
    """scipy.signal.lfiltic([1.0], a, y_past): the state (order,) of the all-pole filter 1/A(z) whose last
    outputs were y_past (newest first), with no past input. zi[m] = -sum(a[m+1:] y_past[:N-m]) / a[0]."""
    aa = np.asarray(a, dtype=np.float64)
    n = aa.shape[0] - 1
    y = np.asarray(y_past, dtype=np.float64)
    y = np.concatenate((y, np.zeros(max(n - y.shape[0], 0))))
    zi = np.zeros(n)
    for m in range(n):
        zi[m] -= np.sum(aa[m + 1 :] * y[: n - m], axis=0)
    if aa[0] != 1.0:
        zi /= aa[0]
    return zi


def butter_lowpass(order: int, cutoff_hz: float, fs_hz: float) -> tuple[F64, F64]:
    """scipy.signal.butter(order, cutoff_hz, btype="low", fs=fs_hz): the digital Butterworth low-pass's
    numerator and denominator (order + 1,), a[0] = 1. scipy's path: the analog prototype's poles, pre-warped
    to the cutoff, through the bilinear transform (all zeros at Nyquist), then the polynomials."""
    if order < 1 or int(order) != order:
        raise ValueError(f"order must be a positive integer, got {order}")
    wn = np.asarray(cutoff_hz, dtype=np.float64) / (fs_hz / 2)
    if not 0.0 < float(wn) < 1.0:
        raise ValueError(f"the cutoff must be in (0, fs/2): {cutoff_hz} Hz at {fs_hz} Hz")
    # buttap: the prototype's poles, the middle one exactly real
    m = np.arange(-order + 1, order, 2, dtype=np.float64)
    p = -np.exp(1j * np.pi * m / (2 * order))
    # pre-warp (iirfilter works at fs = 2), then lp2lp_zpk
    fs = 2.0
    wo = float(2 * fs * np.tan(np.pi * wn / fs))
    p_lp = wo * p
    k_lp = 1.0 * wo**order
    # bilinear_zpk: zeros at infinity go to Nyquist
    fs2 = 2.0 * fs
    p_z = (fs2 + p_lp) / (fs2 - p_lp)
    z_z = -np.ones(order)
    k_z = k_lp * np.real(1.0 / np.prod(fs2 - p_lp))  # over the product of (fs2 - zero): none, so 1
    # zpk2tf
    return np.asarray(k_z * _poly(z_z), dtype=np.float64), _poly(p_z)


def _poly(roots: npt.NDArray[np.float64] | npt.NDArray[np.complex128]) -> F64:
    """The monic polynomial with these roots (scipy.signal's poly: a convolution per root, and the real part
    where the roots are in conjugate pairs, as a Butterworth filter's are)."""
    coeffs = np.ones((1,), dtype=roots.dtype)
    one = np.ones_like(roots[0])
    for root in roots:
        coeffs = np.convolve(coeffs, np.stack((one, -root)), mode="full")
    if np.iscomplexobj(coeffs):
        as_complex = np.asarray(roots, dtype=np.complex128)
        if not np.all(np.sort(np.imag(as_complex)) == np.sort(np.imag(np.conj(as_complex)))):
            raise ValueError("the roots are not in conjugate pairs: the polynomial is not real")
        coeffs = np.asarray(np.real(coeffs), dtype=np.float64).copy()
    return np.asarray(coeffs, dtype=np.float64)


def compile_kernel() -> None:
    """Compile (or load from the disk cache) the kernel now, e.g. before forking workers or starting a clock."""
    _kernel()(np.array([1.0, 0.5]), np.array([1.0, 0.25]), np.zeros((1, 1)), np.zeros((1, 1)))

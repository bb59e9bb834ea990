# shortcut: scipy's Bernstein polynomial through the derivatives at both ends, as a power basis
# sheet: ex05_hermite_and_blends
# base: instructor
# replace: def hermite_coefficients(
# target: hermite_coefficients
# expect: uses scipy.interpolate.BPoly.from_derivatives
from scipy.interpolate import BPoly, PPoly


def hermite_coefficients(q0, qd0, q1, qd1, h):
    q0, qd0, q1, qd1 = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (q0, qd0, q1, qd1))
    out = [PPoly.from_bernstein_basis(BPoly.from_derivatives([0.0, h], [[a, b], [c, d]])).c[:, 0]
           for a, b, c, d in zip(q0, qd0, q1, qd1)]
    out = np.array(out).T
    return out[:, 0] if np.ndim(q0) == 0 or out.shape[1] == 1 else out

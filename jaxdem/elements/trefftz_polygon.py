"""A hybrid-Trefftz polygon on the FHEM's constant-per-edge frame: every deformation mode
is carried by elasticity itself, with no stabilisation parameter.

**Interior field.** Inside the cell the displacement is a combination of exact
solutions of Navier's equations, the Kolosov–Muskhelishvili polynomials (plane
strain, ``mu = 1``, ``z = x + i y``, ``kappa = 3 - 4 nu``):

    2 u = kappa phi(z) - z conj(phi'(z)) - conj(psi(z)),
    s_xx + s_yy = 4 Re phi',   s_yy - s_xx + 2 i s_xy = 2 (conj(z) phi'' + psi'),

with ``phi, psi`` in ``{z^k, i z^k}``, ``k = 1 .. p``, less the rigid rotation
``phi = i z`` (translations are ``k = 0``): ``4 p - 1`` modes ``u = N c``, complete to
degree ``p``. ``p = 3 n`` for ``n`` boundary elements per edge, so there are at
least as many modes (``12 n - 1``) as the frame has deformation modes (``12 n - 3``).
The polynomial space does not depend on the origin, the scale or the orientation of
the coordinates, so neither does the cell: local coordinates are centred at the
centroid and scaled by the cell's radius ``h`` only to keep ``H`` well conditioned
(unscaled, its condition number reaches 1e8-1e16 on small clipped cells).

**Traction frame** (``docs/theory.md``, "FHEM cells"). Each boundary element ``s`` carries the
node displacement ``d_s``, read as the element's mean displacement, and a uniform
traction ``lambda_s``. The frame tractions are self-equilibrated,
``lambda = P beta``, with ``P`` an orthonormal basis of the ``12 n - 3`` piecewise
constant traction fields of zero resultant force and moment. The cell's
equations:

- the interior traction ``T c`` equals ``lambda`` weakly, on every mode:
  ``H c = B^T lambda``, ``H = int_Gamma N^T T ds`` (symmetric, PD: twice the
  strain energy of the modes), ``B = [int_s N ds]``;
- the interior displacement's edge means equal ``d`` weakly, against every
  equilibrated frame traction: ``P^T (B c - Lambda d) = 0``, ``Lambda = diag(L_s)``;
- the nodal forces are ``f = Lambda lambda``.

Hence the nodal-force stiffness

    K = Lambda P F^-1 P^T Lambda,   F = P^T B H^-1 B^T P,

symmetric PSD with exactly the three rigid modes in its null space (``P^T Lambda``
annihilates them). It passes the patch test exactly: a uniform strain is a mode,
its traction ``sigma n`` is constant on each straight edge and equilibrated, so it
solves both equations. (A displacement frame, ``K = G^T H^-1 G``, fails it: the
cubic modes couple to uniform strain through the piecewise-constant frame.)

**Uniform body force** ``b``: a particular solution ``u_p = -(k-1)/(2(k+1)) (b_x x^2,
b_y y^2)`` joins the modes. With ``lambda = lambda_b + P beta`` (``lambda_b`` any frame
traction in equilibrium with ``b``; the answer does not depend on it) the cell's
nodal forces become ``K d + f_0``, and ``-f_0`` is the nodal load of the body force.
It has the resultant and moment of ``b |Omega|``. Eigenstrain needs no interior
field: for a uniform ``eps*`` the Eshelby forces ``sigma* n`` of
:mod:`jaxdem.models.fhem` are exact on a cell that passes the patch test.

**Interior stress** (eq. 7's role): :func:`trefftz_interior_stress` recovers ``c``
from a cell's nodal displacements and evaluates the modes' stresses anywhere.

The material enters only through ``kappa``: the stresses of the modes do not
depend on it and the displacements are linear in it, so the parts
``H = H0 + kappa H1``, ``B = B0 + kappa B1`` are computed once per cell shape in
NumPy (exact Gauss quadrature on the straight edges) and ``K`` follows in JAX,
differentiable in ``E`` and ``nu``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxdem.elements.bem_hexagon import polygon_centroid
from jaxdem.elements.kelvin import effective_poisson
from jaxdem.errors import InvalidParameterError
from jaxdem.geometry.rigid import rigid_body_modes


def mode_list(degree: int) -> list[tuple[str, int, complex]]:
    """The Kolosov–Muskhelishvili modes ``(potential, k, coefficient)`` complete to ``degree``,
    without the rigid modes."""
    if int(degree) != degree or degree < 1:
        raise InvalidParameterError(f"the Trefftz degree must be a positive integer, got {degree}")
    modes = [("phi", 1, 1.0), ("psi", 1, 1.0), ("psi", 1, 1j)]
    for k in range(2, int(degree) + 1):
        modes += [("phi", k, 1.0), ("phi", k, 1j), ("psi", k, 1.0), ("psi", k, 1j)]
    return modes


def mode_fields(modes, x):
    """Displacement parts and stresses of the modes at the points ``x`` ``(q, 2)``.

    Returns ``U0, U1`` ``(q, 2, M)`` with ``u = U0 + kappa U1`` (``mu = 1``) and
    ``S`` ``(q, 3, M)``: ``(s_xx, s_yy, s_xy)``, which do not depend on ``kappa``.
    """
    z = x[:, 0] + 1j * x[:, 1]
    zc = np.conj(z)
    u0, u1, s = [], [], []
    for kind, k, coef in modes:
        if kind == "phi":
            phi, d1 = coef * z**k, coef * k * z ** (k - 1)
            d2 = coef * k * (k - 1) * z ** (k - 2) if k >= 2 else 0.0 * z
            w0, w1 = -0.5 * z * np.conj(d1), 0.5 * phi
            total, diff = 4.0 * np.real(d1), 2.0 * zc * d2
        else:
            w0, w1 = -0.5 * np.conj(coef * z**k), 0.0 * z
            total, diff = 0.0 * np.real(z), 2.0 * coef * k * z ** (k - 1)
        u0.append(np.stack([np.real(w0), np.imag(w0)], axis=1))
        u1.append(np.stack([np.real(w1), np.imag(w1)], axis=1))
        s.append(np.stack([0.5 * (total - np.real(diff)), 0.5 * (total + np.real(diff)), 0.5 * np.imag(diff)], axis=1))
    return np.stack(u0, axis=-1), np.stack(u1, axis=-1), np.stack(s, axis=-1)


def _traction(S, normals):
    """``(q, 2, M)`` tractions ``sigma n`` of the stresses ``S`` ``(q, 3, M)``."""
    nx, ny = normals[:, 0, None], normals[:, 1, None]
    return np.stack([S[:, 0] * nx + S[:, 2] * ny, S[:, 2] * nx + S[:, 1] * ny], axis=1)


def _particular(x):
    """Body-force particular solution per unit ``(b_x, b_y)``: ``q`` ``(p, 2, 2)`` with
    ``u_p = (k - 1)/(k + 1) q``, and stresses ``Sa, Sb`` ``(p, 3, 2)`` with
    ``sigma_p = Sa + (3 - k)/(k + 1) Sb`` (module docstring)."""
    zero = np.zeros(len(x))
    q = np.stack([np.stack([-0.5 * x[:, 0] ** 2, zero], 1), np.stack([zero, -0.5 * x[:, 1] ** 2], 1)], axis=-1)
    Sa = np.stack([np.stack([-x[:, 0], zero, zero], 1), np.stack([zero, -x[:, 1], zero], 1)], axis=-1)
    Sb = np.stack([np.stack([zero, -x[:, 0], zero], 1), np.stack([-x[:, 1], zero, zero], 1)], axis=-1)
    return q, Sa, Sb


def trefftz_parts(boundary, degree: int | None = None, quadrature: int | None = None,
                  origin=None, scale=None) -> dict[str, np.ndarray]:
    """Material-free parts of the Trefftz cell whose ``boundary`` is in units of ``a`` (NumPy).

    **Arguments** (all but `boundary` are numerical choices the cell does not depend on,
    beyond round-off; ``tests/test_trefftz_polygon.py`` measures it):

    - `degree`: completeness of the modes (default and least: ``3 n``, or more where the
      cell has many edges, so that its ``4 degree - 1`` deformation modes are at least its
      ``2 n s - 3`` nodal ones: ``s = 8`` edges need degree 4 at ``n = 1``; with fewer the
      flexibility is singular).
    - `quadrature`: Gauss points per boundary element (default ``degree + 1``, exact).
    - `origin`, `scale`: of the local coordinates (default the centroid and the largest
      centroid-vertex distance).
    """
    n = boundary.n
    least = max(3 * n, -(-(len(boundary.lengths) - 1) // 2))  # 4 degree - 1 >= 2 (n s) - 3
    degree = least if degree is None else int(degree)
    if degree < least:
        raise InvalidParameterError(f"the Trefftz degree must be at least {least} for {n} elements per edge on "
                                    f"{len(boundary.lengths) // n} edges")
    quadrature = degree + 1 if quadrature is None else int(quadrature)
    if quadrature < degree:  # H's integrand has degree 2 degree - 1
        raise InvalidParameterError(f"{quadrature} Gauss points do not integrate degree-{degree} modes exactly")
    origin = polygon_centroid(boundary.vertices) if origin is None else np.asarray(origin, dtype=np.float64)
    h = float(np.max(np.linalg.norm(boundary.vertices - origin, axis=1))) if scale is None else float(scale)
    nodes = (boundary.nodes - origin) / h
    lengths = boundary.lengths / h
    g, w = np.polynomial.legendre.leggauss(quadrature)
    s = len(lengths)
    pts = nodes[:, None] + 0.5 * lengths[:, None, None] * g[None, :, None] * boundary.tangents[:, None]
    wts = (0.5 * lengths[:, None] * w[None]).ravel()
    pts = pts.reshape(-1, 2)
    normals = np.repeat(boundary.normals, quadrature, axis=0)
    modes = mode_list(degree)
    U0, U1, S = mode_fields(modes, pts)
    T = _traction(S, normals)

    def edge_mean(F):  # int_s F ds, stacked (2 s, ...)
        return np.sum((wts[:, None, None] * F).reshape(s, quadrature, 2, -1), axis=1).reshape(2 * s, -1)

    def gamma(U, F):  # int_Gamma U^T F ds
        return np.einsum("q,qim,qin->mn", wts, U, F)

    q, Sa, Sb = _particular(pts)
    Ta, Tb = _traction(Sa, normals), _traction(Sb, normals)
    Lam = np.repeat(lengths, 2)
    R = rigid_body_modes(nodes)
    # equilibrated frame tractions: the null space of the rigid work R^T Lambda
    P = np.linalg.svd((R * Lam[:, None]).T)[2][3:].T
    area = boundary.area / h**2
    c = (polygon_centroid(boundary.vertices) - origin) / h
    work = area * np.array([[1.0, 0.0], [0.0, 1.0], [-c[1], c[0]]])  # of a unit b on the rigid modes
    Fb = -R @ np.linalg.solve(R.T @ R, work)  # nodal forces of a lambda_b in equilibrium with b, (2 s, 2)
    return {
        "H0": gamma(U0, T), "H1": gamma(U1, T), "B0": edge_mean(U0), "B1": edge_mean(U1), "P": P, "Lam": Lam,
        "len_a": np.repeat(boundary.lengths, 2), "h": np.asarray(h), "origin": origin,
        "Bq": edge_mean(q), "Ga0": gamma(U0, Ta), "Ga1": gamma(U1, Ta), "Gb0": gamma(U0, Tb), "Gb1": gamma(U1, Tb),
        "Fb": Fb,
    }


def _kappa(nu, plane):
    return 3.0 - 4.0 * effective_poisson(nu, plane)


def _flexibility(parts, kappa):
    """``H``, ``B`` and ``F = P^T B H^-1 B^T P`` (pure JAX)."""
    H = parts["H0"] + kappa * parts["H1"]
    H = 0.5 * (H + H.T)
    B = parts["B0"] + kappa * parts["B1"]
    X = jax.scipy.linalg.solve_triangular(jnp.linalg.cholesky(H), B.T @ parts["P"], lower=True)
    return H, B, X.T @ X


def trefftz_force_stiffness(parts, nu, plane: str = "strain"):
    """Nodal-force stiffness ``K = Lambda P F^-1 P^T Lambda`` (``mu = 1``, dimensionless)."""
    _, _, F = _flexibility(parts, _kappa(nu, plane))
    Y = jax.scipy.linalg.solve_triangular(jnp.linalg.cholesky(F), (parts["Lam"][:, None] * parts["P"]).T, lower=True)
    return Y.T @ Y


def trefftz_stiffness_from_parts(parts, E, nu, a, plane: str = "strain"):
    """Traction stiffness ``(mu / a) K / L_s`` from :func:`trefftz_parts` (pure JAX)."""
    mu = E / (2.0 * (1.0 + nu))
    return (mu / a) * trefftz_force_stiffness(parts, nu, plane) / parts["len_a"][:, None]


def _body_state(parts, kappa):
    """``H``, ``B``, ``F``, ``g = int N^T t_p`` and the frame traction ``lambda_b + P beta_b``
    (as ``lambda_b``, ``beta_b``) of the cell with fixed nodes, per unit body force, in
    local units (module docstring)."""
    H, B, F = _flexibility(parts, kappa)
    s_, r_ = (kappa - 1.0) / (kappa + 1.0), (3.0 - kappa) / (kappa + 1.0)
    g = parts["Ga0"] + kappa * parts["Ga1"] + r_ * (parts["Gb0"] + kappa * parts["Gb1"])  # int N^T t_p
    lam_b = parts["Fb"] / parts["Lam"][:, None]
    rhs = s_ * parts["Bq"] + B @ jnp.linalg.solve(H, B.T @ lam_b - g)
    beta_b = -jnp.linalg.solve(F, parts["P"].T @ rhs)
    return H, B, F, g, lam_b, beta_b


def trefftz_body_tractions(parts, nu, plane: str = "strain"):
    """``T`` ``(2 s, 2)``: nodal tractions ``a T b`` of a uniform body force ``b`` (module docstring)."""
    _, _, _, _, lam_b, beta_b = _body_state(parts, _kappa(nu, plane))
    # -f0 = -Lambda lambda, per unit b in local units; in units of a it is h^2 times that
    return -parts["h"] * (lam_b + parts["P"] @ beta_b)


def trefftz_interior_stress(boundary, xi, u, E, nu, a, plane: str = "strain", body=None, parts=None):
    """In-plane stress ``(s_xx, s_yy, s_xy)`` at the points ``xi`` ``(q, 2)`` (cell coordinates,
    units of ``a``) of a Trefftz cell, from its node displacements ``u`` ``(2 s,)`` (user
    units) and an optional uniform ``body`` force ``(2,)`` per volume: the interior field
    ``N c + u_p`` of the module docstring, the role of the BEM's eq. (7). Returns ``(q, 3)``.
    ``parts`` (from :func:`trefftz_parts`) may be passed to reuse them."""
    parts = trefftz_parts(boundary) if parts is None else parts
    origin, h = np.asarray(parts["origin"]), float(parts["h"])
    kappa = _kappa(nu, plane)
    mu = E / (2.0 * (1.0 + nu))
    H, B, F, g, lam_b, beta_b = _body_state(parts, kappa)
    d = jnp.asarray(u) / (a * h)  # local units
    lam = parts["P"] @ jnp.linalg.solve(F, parts["P"].T @ (parts["Lam"] * d))
    rhs = B.T @ lam
    pts = (np.atleast_2d(np.asarray(xi, dtype=np.float64)) - origin) / h
    _, _, S = mode_fields(mode_list((parts["H0"].shape[0] + 1) // 4), pts)
    sigma = jnp.einsum("qim,m->qi", S, jnp.linalg.solve(H, rhs))
    if body is not None:
        b = jnp.asarray(body) * a * h / mu  # per volume, in units of mu / (a h)
        lam_body = (lam_b + parts["P"] @ beta_b) @ b
        c_body = jnp.linalg.solve(H, B.T @ lam_body - g @ b)
        _, Sa, Sb = _particular(pts)
        sigma = sigma + jnp.einsum("qim,m->qi", S, c_body) + (Sa + (3.0 - kappa) / (kappa + 1.0) * Sb) @ b
    return mu * sigma

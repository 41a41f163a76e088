"""The kinematic derivative terms of the compiled step, from Lie brackets (Eq. 9, App. A).

The columns of Pinocchio's ``data.J`` are the world twists S_j = (v_j, ω_j) of the joints. Along
a joint curve θ(λ), dS_j/dλ = ad(V_{<j}) S_j with V_{<j} = Σ_{i<j} S_i θ'_i, so the twist
V = Σ S_j θ'_j of the tip body and its λ-derivatives follow in one pass over the chain, and
r' = v + ω × r, r'' = v' + ω' × r + ω × r', r''' = v'' + ω'' × r + 2ω' × r' + ω × r''. They are
checked against Pinocchio (``getFrameClassicalAcceleration``,
``getPointClassicAccelerationDerivatives``, ``getFrameJacobianTimeVariation``) and finite
differences in tests/compiled/test_compiled.py.
"""

from __future__ import annotations

from .layout import P_O_POINTS, entry, jit

__all__ = ["curve_terms", "jacobian_terms", "point_kinematics"]


@jit
def _ad6(a0, a1, a2, a3, a4, a5, b0, b1, b2, b3, b4, b5):
    """The bracket ad(a) b of twists (v, ω), six scalars: (ω_a × v_b + v_a × ω_b, ω_a × ω_b)."""
    return (
        a4 * b2 - a5 * b1 + a1 * b5 - a2 * b4,
        a5 * b0 - a3 * b2 + a2 * b3 - a0 * b5,
        a3 * b1 - a4 * b0 + a0 * b4 - a1 * b3,
        a4 * b5 - a5 * b4,
        a5 * b3 - a3 * b5,
        a3 * b4 - a4 * b3,
    )


@jit
def _cross3(w0, w1, w2, r0, r1, r2):
    """The cross product w × r, as three scalars."""
    return w1 * r2 - w2 * r1, w2 * r0 - w0 * r2, w0 * r1 - w1 * r0


@jit
def point_kinematics(ip, fp, S, H, pts, jac):
    """The points r_i = H p_i and their stacked Jacobians J_i[:, j] = v_j + ω_j × r_i (Eq. 8).

    ``pts``: (K, 3) out; ``jac``: (3K, nv) out, J' (row 3i + a: axis a of point i).
    """
    op = ip[P_O_POINTS]
    for i in range(pts.shape[0]):
        for a in range(3):
            pts[i, a] = (
                fp[op + 3 * i] * H[a, 0] + fp[op + 3 * i + 1] * H[a, 1]
                + fp[op + 3 * i + 2] * H[a, 2] + H[a, 3]
            )  # fmt: skip
        r0, r1, r2 = pts[i, 0], pts[i, 1], pts[i, 2]
        for j in range(S.shape[1]):
            jac[3 * i, j] = S[0, j] + (S[4, j] * r2 - S[5, j] * r1)
            jac[3 * i + 1, j] = S[1, j] + (S[5, j] * r0 - S[3, j] * r2)
            jac[3 * i + 2, j] = S[2, j] + (S[3, j] * r1 - S[4, j] * r0)


@jit
def _twist_derivatives(S, t1, t2, t3, order):
    """V, V', V'' (6 scalars each) of the tip body along θ' = t1, θ'' = t2, θ''' = t3."""
    v0 = v1 = v2 = v3 = v4 = v5 = 0.0  # V = Σ S_j θ'_j (so far: V_{<j})
    d0 = d1 = d2 = d3 = d4 = d5 = 0.0  # its first λ-derivative
    e0 = e1 = e2 = e3 = e4 = e5 = 0.0  # its second
    for j in range(S.shape[1]):
        s0, s1, s2, s3, s4, s5 = S[0, j], S[1, j], S[2, j], S[3, j], S[4, j], S[5, j]
        a1, a2, a3 = t1[j], t2[j], t3[j]
        if order >= 2:  # dS_j/dλ = ad(V_{<j}) S_j
            p0, p1, p2, p3, p4, p5 = _ad6(v0, v1, v2, v3, v4, v5, s0, s1, s2, s3, s4, s5)
            if order >= 3:  # d²S_j/dλ² = ad(V'_{<j}) S_j + ad(V_{<j}) S_j'
                g0, g1, g2, g3, g4, g5 = _ad6(d0, d1, d2, d3, d4, d5, s0, s1, s2, s3, s4, s5)
                h0, h1, h2, h3, h4, h5 = _ad6(v0, v1, v2, v3, v4, v5, p0, p1, p2, p3, p4, p5)
                g0, g1, g2, g3, g4, g5 = g0 + h0, g1 + h1, g2 + h2, g3 + h3, g4 + h4, g5 + h5
                e0 += g0 * a1 + 2.0 * p0 * a2 + s0 * a3
                e1 += g1 * a1 + 2.0 * p1 * a2 + s1 * a3
                e2 += g2 * a1 + 2.0 * p2 * a2 + s2 * a3
                e3 += g3 * a1 + 2.0 * p3 * a2 + s3 * a3
                e4 += g4 * a1 + 2.0 * p4 * a2 + s4 * a3
                e5 += g5 * a1 + 2.0 * p5 * a2 + s5 * a3
            d0 += p0 * a1 + s0 * a2
            d1 += p1 * a1 + s1 * a2
            d2 += p2 * a1 + s2 * a2
            d3 += p3 * a1 + s3 * a2
            d4 += p4 * a1 + s4 * a2
            d5 += p5 * a1 + s5 * a2
        v0 += s0 * a1
        v1 += s1 * a1
        v2 += s2 * a1
        v3 += s3 * a1
        v4 += s4 * a1
        v5 += s5 * a1
    return (v0, v1, v2, v3, v4, v5), (d0, d1, d2, d3, d4, d5), (e0, e1, e2, e3, e4, e5)


@jit
def curve_rows(S, r, t1, t2, t3, order, out):
    """:func:`curve_terms` into rows: d^k r_i/dλ^k in out[(k - 1) K + i] (Eq. 9)."""
    k_points = r.shape[0]
    (v0, v1, v2, v3, v4, v5), (d0, d1, d2, d3, d4, d5), (e0, e1, e2, e3, e4, e5) = (
        _twist_derivatives(S, t1, t2, t3, order)
    )
    for i in range(k_points):
        r0, r1, r2 = r[i, 0], r[i, 1], r[i, 2]
        c0, c1, c2 = _cross3(v3, v4, v5, r0, r1, r2)
        x0, x1, x2 = v0 + c0, v1 + c1, v2 + c2  # first derivative of the point
        out[i, 0], out[i, 1], out[i, 2] = x0, x1, x2
        if order >= 2:  # second: v' + ω' × r + ω × (first)
            c0, c1, c2 = _cross3(d3, d4, d5, r0, r1, r2)
            y0, y1, y2 = d0 + c0, d1 + c1, d2 + c2
            c0, c1, c2 = _cross3(v3, v4, v5, x0, x1, x2)
            y0, y1, y2 = y0 + c0, y1 + c1, y2 + c2
            out[k_points + i, 0], out[k_points + i, 1], out[k_points + i, 2] = y0, y1, y2
            if order >= 3:  # third: v'' + ω'' × r + 2 ω' × (first) + ω × (second)
                c0, c1, c2 = _cross3(e3, e4, e5, r0, r1, r2)
                z0, z1, z2 = e0 + c0, e1 + c1, e2 + c2
                c0, c1, c2 = _cross3(d3, d4, d5, x0, x1, x2)
                z0, z1, z2 = z0 + 2.0 * c0, z1 + 2.0 * c1, z2 + 2.0 * c2
                c0, c1, c2 = _cross3(v3, v4, v5, y0, y1, y2)
                row = 2 * k_points + i
                out[row, 0], out[row, 1], out[row, 2] = z0 + c0, z1 + c1, z2 + c2


@entry
def curve_terms(S, r, t1, t2, t3, order, out, scratch=None):
    """d^k r_i/dλ^k, k = 1..order (<= 3), along θ' = t1, θ'' = t2, θ''' = t3: out (order, K, 3).

    ``S``: (6, nv) world twists of the joints (Pinocchio's ``data.J``); ``r``: (K, 3) points on
    the last body. With the top derivative zero this is Φ_{order-1} of Eq. 9. (``scratch`` is
    not used; kept for the signature.)
    """
    curve_rows(S, r, t1, t2, t3, order, out.reshape((out.shape[0] * r.shape[0], 3)))


@jit
def _jacobian_column(out, j, s, p, g, r, curve1, curve2, order):
    """Column j of J'^(1) (and J'^(2)) from S_j = s, dS_j/dλ = p, d²S_j/dλ² = g (6-tuples)."""
    rows3 = 3 * r.shape[0]
    for i in range(r.shape[0]):
        c0, c1, c2 = _cross3(p[3], p[4], p[5], r[i, 0], r[i, 1], r[i, 2])
        x0, x1, x2 = p[0] + c0, p[1] + c1, p[2] + c2
        c0, c1, c2 = _cross3(s[3], s[4], s[5], curve1[i, 0], curve1[i, 1], curve1[i, 2])
        out[3 * i, j], out[3 * i + 1, j] = x0 + c0, x1 + c1
        out[3 * i + 2, j] = x2 + c2
        if order >= 2:
            c0, c1, c2 = _cross3(g[3], g[4], g[5], r[i, 0], r[i, 1], r[i, 2])
            y0, y1, y2 = g[0] + c0, g[1] + c1, g[2] + c2
            c0, c1, c2 = _cross3(p[3], p[4], p[5], curve1[i, 0], curve1[i, 1], curve1[i, 2])
            y0, y1, y2 = y0 + 2.0 * c0, y1 + 2.0 * c1, y2 + 2.0 * c2
            c0, c1, c2 = _cross3(s[3], s[4], s[5], curve2[i, 0], curve2[i, 1], curve2[i, 2])
            out[rows3 + 3 * i, j], out[rows3 + 3 * i + 1, j] = y0 + c0, y1 + c1
            out[rows3 + 3 * i + 2, j] = y2 + c2


@jit
def jacobian_rows(S, r, t1, t2, curve1, curve2, order, out):
    """:func:`jacobian_terms` into rows: J'^(d) in out[(d - 1) 3K : d 3K]."""
    v0 = v1 = v2 = v3 = v4 = v5 = 0.0
    d0 = d1 = d2 = d3 = d4 = d5 = 0.0
    for j in range(S.shape[1]):
        s0, s1, s2, s3, s4, s5 = S[0, j], S[1, j], S[2, j], S[3, j], S[4, j], S[5, j]
        p = _ad6(v0, v1, v2, v3, v4, v5, s0, s1, s2, s3, s4, s5)
        g = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if order >= 2:
            g0, g1, g2, g3, g4, g5 = _ad6(d0, d1, d2, d3, d4, d5, s0, s1, s2, s3, s4, s5)
            p0, p1, p2, p3, p4, p5 = p
            h0, h1, h2, h3, h4, h5 = _ad6(v0, v1, v2, v3, v4, v5, p0, p1, p2, p3, p4, p5)
            g = (g0 + h0, g1 + h1, g2 + h2, g3 + h3, g4 + h4, g5 + h5)
        _jacobian_column(out, j, (s0, s1, s2, s3, s4, s5), p, g, r, curve1, curve2, order)
        a1, a2 = t1[j], t2[j]
        d0 += p[0] * a1 + s0 * a2
        d1 += p[1] * a1 + s1 * a2
        d2 += p[2] * a1 + s2 * a2
        d3 += p[3] * a1 + s3 * a2
        d4 += p[4] * a1 + s4 * a2
        d5 += p[5] * a1 + s5 * a2
        v0 += s0 * a1
        v1 += s1 * a1
        v2 += s2 * a1
        v3 += s3 * a1
        v4 += s4 * a1
        v5 += s5 * a1


@entry
def jacobian_terms(S, r, t1, t2, curve1, curve2, order, out, scratch=None):
    """λ-derivatives of the point Jacobians along θ' = t1 (, θ'' = t2): out (order, 3K, nv).

    out[0] = dJ'/dλ (J'^(1)), out[1] = d²J'/dλ² (J'^(2), with ``order`` 2); J' stacks the K
    point Jacobians. ``curve1``, ``curve2``: (K, 3) the first and second λ-derivatives of the
    points along the curve. (``scratch`` is not used; kept for the signature.)
    """
    rows = out.shape[0] * out.shape[1]
    jacobian_rows(S, r, t1, t2, curve1, curve2, order, out.reshape((rows, out.shape[2])))

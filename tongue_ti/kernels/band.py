"""Banded Cholesky preconditioner for the implicit step (Taichi functions, serial per simulation).

The mesh numbers its nodes column by column (13 per column), so every element couples DOFs at
most ``hb`` = 29 apart: the tissue, floor and contact parts of the system matrix
A = a_m M + a_kt K_t + … fit in a band of half-width ``hb`` exactly.  The muscles add rank-one
couplings g gᵀ along each macro-fibre, which stay in the band when the fibre's nodes span
fewer than hb DOFs (GGp, GGa and VERT run along columns).
Fibres that do not fit (in the default layout HG's, STY's long, SL and IL: 4) enter instead as
a low-rank term, P = L Lᵀ + Ũ Ũᵀ with ũ = √(dT/dl)·g, applied exactly by Sherman–Morrison–
Woodbury, so P is the whole Jacobian when the factor is fresh.
The factor L (A_band = L Lᵀ) is stored by rows, ``chol[b, i, d] = L[i, i − d]`` for
d = 0 … hb, and by columns after it, ``chol[b, i, hb + 1 + d] = L[i + d, i]``.  Factorisation costs about n·hb²/2 ≈ 0.19 M multiply-adds, a solve 2·n·hb ≈ 26 k —
less than one matrix-free operator application — and PCG with a fresh factor converges in one
or two iterations (the matrix-free operator stays exact; the factor only preconditions, so a
factor kept over several steps costs iterations, not accuracy).

DOF i is node i // 2, component i % 2 (interleaved, see the README).  Fixed DOFs carry an identity
row.  Every function sees only its arguments.
"""
import numpy as np
import taichi as ti

from .layout import LIN_COS, LIN_KV, LIN_Q, LIN_SIN, SF_K0, SF_K1, SF_NONZERO, SF_SCRATCH


def band_half_width(quads) -> int:
    """Largest DOF distance coupled by one element, i.e. the half-bandwidth of the stiffness."""
    q = np.asarray(quads, dtype=np.int64)
    return int((2 * q.max(axis=1) + 1 - 2 * q.min(axis=1)).max())


@ti.func
def band_add(chol: ti.template(), b, I, J, val):
    """A[I, J] += val for I ≥ J (the caller keeps I − J within the band)."""
    chol[b, I, I - J] = chol[b, I, I - J] + val


@ti.func
def band_add_block(chol: ti.template(), b, ni, nj, m00, m01, m10, m11, fi0, fi1, fj0, fj1):
    """Add the 2×2 block M (rows of node ni, columns of node nj) to the lower band, masked by
    the free flags; for ni == nj only its lower triangle (M symmetric)."""
    hb = chol.shape[2] // 2 - 1
    if ni > nj:
        if 2 * ni + 1 - 2 * nj <= hb:
            band_add(chol, b, 2 * ni, 2 * nj, m00 * fi0 * fj0)
            band_add(chol, b, 2 * ni, 2 * nj + 1, m01 * fi0 * fj1)
            band_add(chol, b, 2 * ni + 1, 2 * nj, m10 * fi1 * fj0)
            band_add(chol, b, 2 * ni + 1, 2 * nj + 1, m11 * fi1 * fj1)
    elif ni == nj:
        band_add(chol, b, 2 * ni, 2 * ni, m00 * fi0 * fi0)
        band_add(chol, b, 2 * ni + 1, 2 * ni, m10 * fi1 * fi0)
        band_add(chol, b, 2 * ni + 1, 2 * ni + 1, m11 * fi1 * fi1)


@ti.func
def band_clear(chol: ti.template(), b):
    for i in range(chol.shape[1]):
        for d in range(chol.shape[2] // 2):
            chol[b, i, d] = 0.0


@ti.func
def band_add_tissue(chol: ti.template(), quads: ti.template(), khat: ti.template(),
                    E: ti.template(), lin: ti.template(), free: ti.template(), b, scale):
    """A += scale·K_t with K_t = Σ_e R_e (E_e K̂_e) R_eᵀ + E_e k_v q qᵀ (as add_stiffness_action)."""
    for e in range(quads.shape[0]):
        c = lin[b, e, LIN_COS]
        s = lin[b, e, LIN_SIN]
        w = scale * E[b, e]
        kv = scale * lin[b, e, LIN_KV]
        for i in range(4):  # runtime loops: 16 unrolled copies of band_add_block made
            ni = quads[e, i]  # this the largest part of the fused kernel's code
            for j in range(4):
                nj = quads[e, j]
                if ni >= nj:
                    k00 = khat[e, 2 * i, 2 * j]
                    k01 = khat[e, 2 * i, 2 * j + 1]
                    k10 = khat[e, 2 * i + 1, 2 * j]
                    k11 = khat[e, 2 * i + 1, 2 * j + 1]
                    # R K̂_ij Rᵀ with R = [[c, −s], [s, c]]
                    a00 = c * k00 - s * k10
                    a01 = c * k01 - s * k11
                    a10 = s * k00 + c * k10
                    a11 = s * k01 + c * k11
                    qi0 = lin[b, e, LIN_Q + 2 * i]
                    qi1 = lin[b, e, LIN_Q + 2 * i + 1]
                    qj0 = lin[b, e, LIN_Q + 2 * j]
                    qj1 = lin[b, e, LIN_Q + 2 * j + 1]
                    band_add_block(chol, b, ni, nj,
                                   w * (a00 * c - a01 * s) + kv * qi0 * qj0,
                                   w * (a00 * s + a01 * c) + kv * qi0 * qj1,
                                   w * (a10 * c - a11 * s) + kv * qi1 * qj0,
                                   w * (a10 * s + a11 * c) + kv * qi1 * qj1,
                                   free[ni, 0], free[ni, 1], free[nj, 0], free[nj, 1])


@ti.func
def band_factor(chol: ti.template(), free: ti.template(), b) -> ti.i32:
    """In place: the assembled lower band of A becomes its Cholesky factor L.  Fixed DOFs get
    an identity row first.  Returns 1, or 0 when a pivot is not positive (A not SPD).
    Four partial sums break the floating-point dependency chain of the inner products.
    Afterwards the columns of L are copied to chol[b, i, hb+1+d] = L[i+d, i], so that the
    backward substitution reads memory in order."""
    n = chol.shape[1]
    hb = chol.shape[2] // 2 - 1
    ok = 1
    for i in range(n):
        if free[i // 2, i % 2] == 0.0:
            chol[b, i, 0] = 1.0
    for i in range(n):
        j0 = ti.max(0, i - hb)
        for j in range(j0, i + 1):
            # Σ_k L[i, k] L[j, k], k = j0 … j−1
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            s3 = 0.0
            k = j0
            while k + 3 < j:
                s0 += chol[b, i, i - k] * chol[b, j, j - k]
                s1 += chol[b, i, i - k - 1] * chol[b, j, j - k - 1]
                s2 += chol[b, i, i - k - 2] * chol[b, j, j - k - 2]
                s3 += chol[b, i, i - k - 3] * chol[b, j, j - k - 3]
                k += 4
            while k < j:
                s0 += chol[b, i, i - k] * chol[b, j, j - k]
                k += 1
            s = chol[b, i, i - j] - ((s0 + s1) + (s2 + s3))
            if j == i:
                if s <= 0.0:
                    ok = 0
                    s = 1.0
                chol[b, i, 0] = ti.sqrt(s)
            else:
                chol[b, i, i - j] = s / chol[b, j, 0]
    for i in range(n):
        for d in range(hb + 1):
            val = 0.0
            if i + d < n:
                val = chol[b, i + d, d]
            chol[b, i, hb + 1 + d] = val
    return ok


@ti.func
def band_solve(chol: ti.template(), z: ti.template(), zrow, r: ti.template(), rrow, b):
    """z[b, zrow] = (L Lᵀ)⁻¹ r[b, rrow] (forward then backward substitution) on flat
    (B, rows, n) vectors; z and r may be the same array."""
    n = chol.shape[1]
    hb = chol.shape[2] // 2 - 1
    for i in range(n):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        k = ti.max(0, i - hb)
        while k + 3 < i:
            s0 += chol[b, i, i - k] * z[b, zrow, k]
            s1 += chol[b, i, i - k - 1] * z[b, zrow, k + 1]
            s2 += chol[b, i, i - k - 2] * z[b, zrow, k + 2]
            s3 += chol[b, i, i - k - 3] * z[b, zrow, k + 3]
            k += 4
        while k < i:
            s0 += chol[b, i, i - k] * z[b, zrow, k]
            k += 1
        z[b, zrow, i] = (r[b, rrow, i] - ((s0 + s1) + (s2 + s3))) / chol[b, i, 0]
    for ii in range(n):
        i = n - 1 - ii
        kend = ti.min(n, i + hb + 1)
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        k = i + 1
        c0 = hb + 1 - i  # chol[b, i, c0 + k] = L[k, i]
        while k + 3 < kend:
            s0 += chol[b, i, c0 + k] * z[b, zrow, k]
            s1 += chol[b, i, c0 + k + 1] * z[b, zrow, k + 1]
            s2 += chol[b, i, c0 + k + 2] * z[b, zrow, k + 2]
            s3 += chol[b, i, c0 + k + 3] * z[b, zrow, k + 3]
            k += 4
        while k < kend:
            s0 += chol[b, i, c0 + k] * z[b, zrow, k]
            k += 1
        z[b, zrow, i] = (z[b, zrow, i] - ((s0 + s1) + (s2 + s3))) / chol[b, i, 0]


@ti.func
def dense_cholesky(S: ti.template(), b):
    """In place lower Cholesky factor of the small SPD matrix S[b] (m×m)."""
    m = S.shape[1]
    for i in range(m):
        for j in range(i + 1):
            s = S[b, i, j]
            for k in range(j):
                s -= S[b, i, k] * S[b, j, k]
            if j == i:
                S[b, i, i] = ti.sqrt(ti.max(s, 1.0e-300))
            else:
                S[b, i, j] = s / S[b, j, j]


@ti.func
def woodbury_mark(ut: ti.template(), wb: ti.template(), sfac: ti.template(), b):
    """First half of the Woodbury set-up: sfac[b, i, m + SF_NONZERO] = 1 marks a non-zero
    column ũ_i (the others are skipped when applying) and sfac[b, i, m + SF_K0], [.., m + SF_K1]
    hold the range [k0, k1) of its non-zero entries (a fibre touches a few dozen of the 442 DOFs); ũ_i is
    copied to wb[b, i] for the band solve in place (zero columns give wb[b, i] = 0)."""
    m = ut.shape[1]
    n = ut.shape[2]
    for i in range(m):
        k0 = n
        k1 = 0
        for k in range(n):
            if ut[b, i, k] != 0.0:
                k0 = ti.min(k0, k)
                k1 = k + 1
        sfac[b, i, m + SF_NONZERO] = 0.0
        if k1 > k0:
            sfac[b, i, m + SF_NONZERO] = 1.0
        sfac[b, i, m + SF_K0] = ti.cast(k0, ti.f64)
        sfac[b, i, m + SF_K1] = ti.cast(k1, ti.f64)
        for k in range(wb.shape[2]):
            wb[b, i, k] = ut[b, i, k]


@ti.func
def woodbury_finish(ut: ti.template(), wb: ti.template(), sfac: ti.template(), b):
    """Second half, once wb[b, i] = (L Lᵀ)⁻¹ ũ_i: sfac[b] = chol(I + Ũᵀ (L Lᵀ)⁻¹ Ũ)."""
    m = ut.shape[1]
    for i in range(m):
        for j in range(i + 1):
            acc = 0.0
            if sfac[b, i, m + SF_NONZERO] != 0.0 and sfac[b, j, m + SF_NONZERO] != 0.0:
                for k in range(ti.cast(sfac[b, i, m + SF_K0], ti.i32),
                           ti.cast(sfac[b, i, m + SF_K1], ti.i32)):
                    acc += ut[b, i, k] * wb[b, j, k]
            sfac[b, i, j] = acc
        sfac[b, i, i] = sfac[b, i, i] + 1.0
    dense_cholesky(sfac, b)


@ti.func
def band_precondition(chol: ti.template(), ut: ti.template(), wb: ti.template(),
                      sfac: ti.template(), b, setup):
    """wb[b, m] ← P⁻¹ wb[b, m] with P = L Lᵀ + Ũ Ũᵀ (Ũ's columns ``ut[b, i]``, flat (B, m, n):
    the long fibres' √k·g and the wide segments' √h·ν terms).  With ``setup`` (the first
    application after a factorisation) it first sets up the low-rank part,
    wb[b, i] = (L Lᵀ)⁻¹ ũ_i and sfac[b] = chol(I + Ũᵀ (L Lᵀ)⁻¹ Ũ): all the band solves share
    one call site, which keeps the fused kernel smaller."""
    m = ut.shape[1]
    r0 = m
    if setup != 0:
        woodbury_mark(ut, wb, sfac, b)
        r0 = 0
    for row in range(r0, m + 1):
        solve = 1
        if row < m:
            if sfac[b, row, m + SF_NONZERO] == 0.0:
                solve = 0
        if solve != 0:
            band_solve(chol, wb, row, wb, row, b)
    if setup != 0:
        woodbury_finish(ut, wb, sfac, b)
    woodbury_apply(ut, wb, sfac, wb, m, b)


@ti.func
def woodbury_apply(ut: ti.template(), wb: ti.template(), sfac: ti.template(), z: ti.template(),
                   zrow, b):
    """z ← z − W (I + ŨᵀW)⁻¹ Ũᵀ z with W = (L Lᵀ)⁻¹ Ũ: turns z = (L Lᵀ)⁻¹ r into P⁻¹ r
    (Sherman–Morrison–Woodbury).  ``sfac[b, i, m + SF_SCRATCH]`` is scratch for the small solve; Ũᵀz runs
    over each column's non-zero range only."""
    m = ut.shape[1]
    n = ut.shape[2]
    for i in range(m):
        acc = 0.0
        if sfac[b, i, m + SF_NONZERO] != 0.0:
            for k in range(ti.cast(sfac[b, i, m + SF_K0], ti.i32),
                           ti.cast(sfac[b, i, m + SF_K1], ti.i32)):
                acc += ut[b, i, k] * z[b, zrow, k]
        sfac[b, i, m + SF_SCRATCH] = acc
    for i in range(m):  # forward
        s = sfac[b, i, m + SF_SCRATCH]
        for k in range(i):
            s -= sfac[b, i, k] * sfac[b, k, m + SF_SCRATCH]
        sfac[b, i, m + SF_SCRATCH] = s / sfac[b, i, i]
    for ii in range(m):  # backward
        i = m - 1 - ii
        s = sfac[b, i, m + SF_SCRATCH]
        for k in range(i + 1, m):
            s -= sfac[b, k, i] * sfac[b, k, m + SF_SCRATCH]
        sfac[b, i, m + SF_SCRATCH] = s / sfac[b, i, i]
    for i in range(m):
        y = sfac[b, i, m + SF_SCRATCH]
        if sfac[b, i, m + SF_NONZERO] != 0.0:
            for k in range(n):
                z[b, zrow, k] = z[b, zrow, k] - wb[b, i, k] * y

"""Cook's membrane: the selective-reduced Q4 does not lock at ν = 0.49, the fully integrated one
does.  The fully integrated element is also checked against scikit-fem's Q4 (code we did not
write), and the converged answer comes from Richardson extrapolation of fine meshes."""
import numpy as np
import pytest

from conftest import structured_quads
from tongue_ti.model import fem

CORNERS = [[0.0, 0.0], [48.0, 44.0], [48.0, 60.0], [0.0, 44.0]]


def cook_problem(n):
    nodes, quads, nid = structured_quads(n, n, corners=CORNERS)
    fixed = [nid(0, j) for j in range(n + 1)]
    f = np.zeros((len(nodes), 2))
    for j in range(n + 1):  # unit total shear, consistent nodal loads on the right edge
        f[nid(n, j), 1] = (0.5 if j in (0, n) else 1.0) / n
    return nodes, quads, fixed, f, nid(n, n)


def tip(n, nu, integration, solver="taichi"):
    nodes, quads, fixed, f, c = cook_problem(n)
    E_pa = 1.0e6  # 1 N/mm²
    if solver == "taichi":
        u = fem.static_solve(nodes, quads, E_pa, nu, 1.0, fixed, f, tol=1e-12,
                             integration=integration)
    else:
        u = fem.reference_static_solve(nodes, quads, E_pa, nu, 1.0, fixed, f, integration)
    return u[c, 1]


def converged(nu):
    v16, v32, v64 = (tip(n, nu, "selective", solver="numpy") for n in (16, 32, 64))
    ratio = (v32 - v16) / (v64 - v32)
    assert 1.5 < ratio < 5.0  # asymptotic range
    return v64 + (v64 - v32) / (ratio - 1.0)


@pytest.fixture(scope="module")
def reference_049():
    return converged(0.49)


def test_taichi_static_solve_matches_direct_solve():
    for integration in ("selective", "full"):
        a = tip(8, 0.49, integration)
        b = tip(8, 0.49, integration, solver="numpy")
        assert abs(a - b) < 1e-8 * abs(b)


def test_full_integration_q4_matches_scikit_fem():
    skfem = pytest.importorskip("skfem")
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    n, nu = 8, 0.49
    nodes, quads, fixed, f, c = cook_problem(n)
    basis = skfem.Basis(skfem.MeshQuad(nodes.T.copy(), quads.T.copy()),
                        skfem.ElementVector(skfem.ElementQuad1()), intorder=2)
    K = skfem.asm(linear_elasticity(*lame_parameters(1.0, nu)), basis)
    dofs = np.concatenate([[2 * i, 2 * i + 1] for i in fixed])
    u = skfem.solve(*skfem.condense(K, f.reshape(-1), D=dofs))
    assert abs(u[2 * c + 1] - tip(n, nu, "full")) < 1e-8 * abs(u[2 * c + 1])


def test_selective_element_does_not_lock_at_nu_049(reference_049):
    sel = tip(16, 0.49, "selective")
    full = tip(16, 0.49, "full")
    err_sel = abs(sel - reference_049) / reference_049
    err_full = abs(full - reference_049) / reference_049
    print(f"Cook nu=0.49 16x16: converged {reference_049:.3f}, selective {sel:.3f} "
          f"({100 * err_sel:.1f} %), full {full:.3f} ({100 * err_full:.1f} %)")
    assert err_sel < 0.04
    assert err_full > 0.15  # the locking element is far off: the test can tell them apart
    assert err_full > 4 * err_sel


def test_both_elements_agree_when_compressible():
    # at ν = 0.25 nothing locks volumetrically: the two integrations are within 1 % at 16×16
    sel, full = tip(16, 0.25, "selective"), tip(16, 0.25, "full")
    assert abs(sel - full) / sel < 0.01

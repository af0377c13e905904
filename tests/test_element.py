"""The Q4 element: NumPy reference against textbook facts, Taichi kernels against the reference."""
import numpy as np
import pytest

from conftest import structured_quads
from tongue_ti.model import fem
from tongue_ti.kernels import fe
from tongue_ti.kernels.problem import prepare_mesh

NU = 0.49
E_PA = 12250.0
T_MM = 10.0


def distorted_element():
    return np.array([[0.0, 0.0], [2.1, 0.3], [2.4, 1.9], [-0.2, 1.5]])


@pytest.mark.parametrize("integration", ["selective", "full"])
def test_stiffness_symmetric_with_three_rigid_modes(integration):
    K = fem.element_stiffness(distorted_element(), E_PA, NU, T_MM, integration)
    assert np.allclose(K, K.T, atol=1e-14 * np.abs(K).max())
    eig = np.linalg.eigvalsh(K)
    # exactly three zero eigenvalues (two translations, one rotation); no hourglass mode
    assert np.sum(np.abs(eig) < 1e-10 * eig.max()) == 3
    assert eig[3] > 1e-6 * eig.max()


def test_rigid_modes_in_kernel_of_stiffness():
    X = distorted_element()
    K = fem.element_stiffness(X, E_PA, NU, T_MM)
    rot = np.stack([-X[:, 1], X[:, 0]], axis=1).reshape(8)
    for mode in (np.tile([1.0, 0.0], 4), np.tile([0.0, 1.0], 4), rot):
        assert np.abs(K @ mode).max() < 1e-12 * np.abs(K).max()


def test_uniform_stress_under_affine_displacement():
    X = distorted_element()
    A = np.array([[0.01, 0.004], [-0.002, -0.006]])
    u = X @ A.T
    for integration in ("selective", "full"):
        s = fem.element_stress(X, u, E_PA, NU, integration)
        assert np.allclose(s, s[0], rtol=1e-12, atol=1e-12)
    eps = np.array([A[0, 0], A[1, 1], A[0, 1] + A[1, 0]])
    lam, mu = fem.lame_parameters(E_PA, NU)
    expected = [lam * (eps[0] + eps[1]) + 2 * mu * eps[0], lam * (eps[0] + eps[1]) + 2 * mu * eps[1],
                mu * eps[2]]
    assert np.allclose(s[0], expected, rtol=1e-12)


@pytest.mark.parametrize("formulation", ["linear", "corotational"])
def test_force_is_finite_difference_gradient_of_energy(formulation):
    rng = np.random.default_rng(1)
    X = distorted_element()
    theta = 0.7
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    x = X @ R.T + rng.normal(0, 0.15, X.shape) + [3.0, -1.0]
    f = fem.element_force(X, x, E_PA, NU, T_MM, formulation)
    h = 1e-6
    fd = np.zeros_like(x)
    for i in range(4):
        for k in range(2):
            xp, xm = x.copy(), x.copy()
            xp[i, k] += h
            xm[i, k] -= h
            fd[i, k] = (fem.element_energy(X, xp, E_PA, NU, T_MM, formulation)
                        - fem.element_energy(X, xm, E_PA, NU, T_MM, formulation)) / (2 * h)
    assert np.allclose(f, fd, rtol=1e-6, atol=1e-9 * np.abs(f).max())


def _mesh_arrays(integration="selective"):
    nodes, quads, _ = structured_quads(3, 2, corners=[[0, 0], [30, 2], [28, 20], [-2, 18]],
                                       jitter=0.25, seed=3)
    return nodes, quads, prepare_mesh(nodes, quads, NU, T_MM, integration=integration)


@pytest.mark.parametrize("integration", ["selective", "full"])
def test_kernel_element_matrices_match_numpy(integration):
    nodes, quads, mesh = _mesh_arrays(integration)
    for e, q in enumerate(quads):
        ref = fem.element_stiffness(nodes[q], 1.0, NU, T_MM, integration)
        b = mesh.grad0[e, :4].reshape(8)
        K = mesh.khat[e] + mesh.grad0[e, 4, 0] * np.outer(b, b)  # shear part + volumetric
        assert np.allclose(K, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
        dets = [fem.shape_gradients(nodes[q], xi, eta)[1] for xi, eta in fem.GAUSS_2X2]
        assert np.allclose(mesh.detj_gauss[e], dets, rtol=1e-12)
        assert np.allclose(mesh.grad0[e, :4], fem.shape_gradients(nodes[q], 0, 0)[0], rtol=1e-12)


@pytest.mark.parametrize("formulation", ["linear", "corotational"])
def test_kernel_internal_force_matches_numpy(formulation):
    nodes, quads, mesh = _mesh_arrays()
    rng = np.random.default_rng(7)
    theta = 0.4
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    x = (nodes @ R.T + rng.normal(0, 0.5, nodes.shape))[None].copy()
    E = rng.uniform(12e3, 100e3, (1, len(quads)))
    lin = np.zeros((1, len(quads), 11))
    out = np.zeros((1, 1, len(nodes), 2))
    fe.internal_force(x, mesh.X, mesh.quads, mesh.khat, mesh.grad0, E, lin,
                      int(formulation == "corotational"), out)
    ref = np.zeros_like(nodes)
    for e, q in enumerate(quads):
        ref[q] += fem.element_force(nodes[q], x[0, q], E[0, e], NU, T_MM, formulation)
    assert np.allclose(out[0, 0], ref, rtol=1e-11, atol=1e-11 * np.abs(ref).max())
    # the tangent action is the warped shear stiffness R K Rᵀ plus k_v q qᵀ, q = ∂(det F)/∂x
    p = rng.normal(size=(1, 1, len(nodes), 2))
    act = np.zeros_like(p)
    fe.stiffness_action(p, mesh.quads, mesh.khat, E, lin, act)
    ref_act = np.zeros_like(nodes)
    for e, q in enumerate(quads):
        c, s = lin[0, e, :2]
        Rb = np.kron(np.eye(4), np.array([[c, -s], [s, c]]))
        K_shear, kv, g = fem.element_parts(nodes[q], E[0, e], NU, T_MM)
        if formulation == "linear":
            qv = g.reshape(8)
        else:
            F = x[0, q].T @ g
            qv = (g @ np.array([[F[1, 1], -F[1, 0]], [-F[0, 1], F[0, 0]]]).T).reshape(8)
        Ke = Rb @ K_shear @ Rb.T + kv * np.outer(qv, qv)
        ref_act[q] += (Ke @ p[0, 0, q].reshape(8)).reshape(4, 2)
    assert np.allclose(act[0, 0], ref_act, rtol=1e-11, atol=1e-11 * np.abs(ref_act).max())


def _kernel_force(mesh, x, formulation, E=E_PA):
    n_el = mesh.n_elements
    Eb = np.full((1, n_el), E)
    lin = np.zeros((1, n_el, 11))
    out = np.zeros((1, 1, mesh.n_nodes, 2))
    fe.internal_force(x[None].copy(), mesh.X, mesh.quads, mesh.khat, mesh.grad0, Eb, lin,
                      int(formulation == "corotational"), out)
    return out[0, 0]


def test_rigid_motion_gives_zero_force_corotational():
    nodes, quads, mesh = _mesh_arrays()
    scale = np.abs(mesh.khat).max() * E_PA  # N/mm: a 1 mm strain-like error gives ~scale N
    translated = nodes + [4.0, -2.5]
    assert np.abs(_kernel_force(mesh, translated, "corotational")).max() < 1e-12 * scale
    assert np.abs(_kernel_force(mesh, translated, "linear")).max() < 1e-12 * scale
    for theta in (0.3, 1.2, 2.5):
        R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        rotated = (nodes - nodes.mean(0)) @ R.T + nodes.mean(0) + [1.0, 2.0]
        f_co = np.abs(_kernel_force(mesh, rotated, "corotational")).max()
        f_lin = np.abs(_kernel_force(mesh, rotated, "linear")).max()
        assert f_co < 1e-10 * scale
        assert f_lin > 1e-2 * scale  # the strict small-strain element cannot rotate freely


def test_patch_test_zero_interior_force_and_uniform_stress():
    nodes, quads, node_id = structured_quads(4, 4, corners=[[0, 0], [20, 1], [22, 18], [1, 20]],
                                             jitter=0.3, seed=5)
    mesh = prepare_mesh(nodes, quads, NU, T_MM)
    A = np.array([[0.02, 0.01], [0.005, -0.015]])
    interior = [node_id(i, j) for i in range(1, 4) for j in range(1, 4)]
    scale = np.abs(mesh.khat).max() * E_PA
    for formulation in ("linear", "corotational"):
        f = _kernel_force(mesh, nodes + nodes @ A.T, formulation)
        assert np.abs(f[interior]).max() < 1e-12 * scale * np.abs(A).max() * 20
    # solve with the boundary loaded by the patch's own nodal forces: stress is uniform
    u_aff = nodes @ A.T
    f_bnd = _kernel_force(mesh, nodes + u_aff, "linear")
    f_bnd[interior] = 0.0
    u = fem.static_solve(nodes, quads, E_PA, NU, T_MM, [0], f_bnd - 0.0, tol=1e-12)
    stresses = np.array([fem.element_stress(nodes[q], u[q], E_PA, NU) for q in quads])
    expected = fem.element_stress(nodes[quads[0]], u_aff[quads[0]], E_PA, NU)[0]
    assert np.allclose(stresses.reshape(-1, 3), expected, rtol=1e-6, atol=1e-8 * np.abs(expected).max())

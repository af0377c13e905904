"""The Taichi types of the kernels' arguments: ndarray annotations, the argpack of each group
of arrays (:data:`~tongue_ti.kernels.layout.PACK_MEMBERS`) and the operator's coefficients."""
import taichi as ti

from .layout import INT_MEMBERS, PACK_MEMBERS

NDF = ti.types.ndarray(dtype=ti.f64)
NDI = ti.types.ndarray(dtype=ti.i32)

# the implicit step's operator a·(M, K_t, K_floor, K_muscle, C_muscle, K_contact, C_contact),
# indexed by layout.A_*
Coef = ti.types.vector(7, ti.f64)


def _pack_type(group):
    return ti.types.argpack(**{name: ti.i32 if name == "n_contact" else
                               NDI if name in INT_MEMBERS else NDF
                               for name in PACK_MEMBERS[group]})


Mesh, Muscles, Contact, Control, State, Records, Precond = (_pack_type(g) for g in PACK_MEMBERS)
PACK_TYPES = dict(zip(PACK_MEMBERS, (Mesh, Muscles, Contact, Control, State, Records, Precond)))

"""Small radiosity scenes and matrices the radiosity and hard-case tests share."""
import numpy as np
import trimesh

CAM = {"position": [0, 0, 5], "look_at": [0, 0, 0]}


def plates(*objs, mats=None):
    """A scene of ``objs`` with one diffuse material ``m`` (or ``mats``)."""
    return {"camera": CAM, "materials": mats or {"m": {"kd": 0.5}}, "objects": list(objs)}


def quad(name, transforms, size=(1, 1)):
    return {"name": name, "type": "quad", "material": "m", "size": list(size), "transforms": transforms}


def object_ff(pt, F, a, b):
    """Area-weighted form factor from object a to object b."""
    ia, ib = pt.object == a, pt.object == b
    return (pt.area[ia, None] * F[np.ix_(ia, ib)]).sum() / pt.area[ia].sum()


def closed_reciprocal_F(n, seed=0):
    """Closed, reciprocal F with unequal areas: F_ij = K_ij / A_i, A_i = sum_j K_ij."""
    rng = np.random.default_rng(seed)
    K = rng.random((n, n)) ** 4
    K = K + K.T
    np.fill_diagonal(K, 0.0)
    A = K.sum(axis=1)
    return K / A[:, None], A


def mesh(name, m, material, inward=False):
    return {"name": name, "type": "mesh", "material": material, "vertices": m.vertices.tolist(),
            "faces": (m.faces[:, ::-1] if inward else m.faces).tolist()}


def gap_room(gap=1e-4):
    """A 6.9 m room with a lamp housing and, ``gap`` below it, the lamp's one-sided panel."""
    room = trimesh.creation.box(extents=(6.9, 6.9, 2.7))
    room.apply_translation((0, 0, 1.35))
    housing = trimesh.creation.box(extents=(0.6, 0.6, 0.1))
    housing.apply_translation((0.5, 0.3, 2.65))
    panel = {"name": "panel", "type": "quad", "material": "lamp", "size": [0.6, 0.6],
             "transforms": [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0.5, 0.3, 2.6 - gap]}]}
    return {"camera": {"position": [0, 0, 1.5], "look_at": [1, 0, 1.5]},
            "materials": {"wall": {"kd": 0.7}, "lamp": {"kd": 0.0, "emission": 5.0}, "metal": {"kd": 0.5}},
            "objects": [mesh("room", room, "wall", True), mesh("housing", housing, "metal"), panel]}


def room_with_cube(z, rho=0.9, L=0.3):
    """A closed 4 × 4 × 3 room (a ρ, L furnace) with a unit cube whose bottom is at height z."""
    room = trimesh.creation.box(extents=(4, 4, 3))
    room.apply_translation((0, 0, 1.5))
    cube = trimesh.creation.box(extents=(1, 1, 1))
    cube.apply_translation((0.3, -0.2, z + 0.5))
    return {"camera": {"position": [0, 0, 2], "look_at": [1, 0, 1]},
            "materials": {"w": {"kd": rho, "emission": L}},
            "objects": [mesh("room", room, "w", True), mesh("cube", cube, "w")]}

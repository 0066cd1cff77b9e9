"""Small radiosity scenes and matrices the radiosity and hard-case tests share."""
import numpy as np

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

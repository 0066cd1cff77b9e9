"""The integrator's stages (raytrace.render.stages) one at a time, on one ray against a lit quad,
against hand computations: the surface at the hit, its emitted light, its direct Phong light, the
mirror ray it pushes, and the background behind a miss."""
import numpy as np
import pytest
import warp as wp

from raytrace.accel.accel import Accel
from raytrace.accel.intersect import Bvh, closest_hit
from raytrace.accel.mesh import Mesh
from raytrace.render.device_scene import lights_table, materials_table, texture_table
from raytrace.render.integrator import Effects
from raytrace.render.sampling import PixelSample
from raytrace.render.shading import Lights, Materials
from raytrace.render.stages import RAY_REFLECTION, RayStack, RenderSettings, make_stages
from raytrace.render.texture_sampling import TextureTable
from raytrace.scene.loading import load_scene

KA, KD, KS, KR, N, IA, I, E = 0.2, np.array([0.6, 0.5, 0.4]), 0.3, 0.5, 8.0, 0.25, 7.0, 0.05
LIGHT = np.array([0.7, -0.4, 2.5])
BACKGROUND = np.array([0.1, 0.2, 0.3])
EFFECTS = Effects(shadows=True, reflection=True, refraction=True, smooth=False, supersampling=False)

SCENE = {"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
         "ambient": IA, "background": BACKGROUND.tolist(),
         "materials": {"m": {"ka": KA, "kd": KD.tolist(), "ks": KS, "shininess": N, "kr": KR, "emission": E}},
         "lights": [{"type": "point", "position": LIGHT.tolist(), "intensity": I}],
         "objects": [{"type": "quad", "size": [4, 4], "material": "m"}]}


def _kernel():
    s = make_stages(EFFECTS)

    def probe(bvh: Bvh, mesh: Mesh, mats: Materials, tex: TextureTable, lights: Lights, st: RenderSettings,
              stack: RayStack, o: wp.vec3, d: wp.vec3, out: wp.array(dtype=wp.vec3), n_out: wp.array(dtype=wp.int32)):
        h = closest_hit(bvh, o, d, 1.0e6)
        n_out[0] = h.tri
        if h.tri < 0:
            out[0] = s.miss(st, d)
            return
        ps = PixelSample()
        ps.count = 1
        surf = s.surface_at(mesh, mats, tex, o, d, h, wp.vec2(0.0))
        out[0] = surf.p
        out[1] = surf.ng
        out[2] = surf.ns
        local = s.emitted(mesh, mats, st, surf, h)
        out[3] = local
        local, rays = s.direct(bvh, mesh, mats, lights, st, ps, surf, h, -d, local)
        out[4] = local
        n_out[1] = rays
        n_out[2] = s.push_secondary(bvh, mesh, mats, st, stack, 0, 0, surf, h, d, wp.vec3(1.0), 0)
        out[5] = stack.origin[0, 0]
        out[6] = stack.direction[0, 0]
        out[7] = stack.weight[0, 0]
        n_out[3] = stack.kind[0, 0]

    return wp.kernel(probe, name="stage_probe", module="unique")


@pytest.fixture(scope="module")
def probe():
    scene = load_scene(SCENE)
    accel = Accel(scene, "cpu")
    d = "cpu"
    st = RenderSettings()
    st.spp, st.max_depth, st.cutoff, st.seed = 1, 1, 1e-3, 0
    st.ambient = wp.vec3(IA, IA, IA)
    st.background = wp.vec3(*BACKGROUND.astype(np.float32))
    st.environment = wp.zeros((1, 1), dtype=wp.vec3, device=d)
    st.offset_scale, st.exposure_scale, st.gather, st.gather_near = accel.extent, 1.0, 0, 0.0
    stack = RayStack()
    for k, dt in (("origin", wp.vec3), ("direction", wp.vec3), ("weight", wp.vec3), ("depth", wp.int32), ("kind", wp.int32),
                  ("cone", wp.vec2)):
        setattr(stack, k, wp.zeros((1, 2), dtype=dt, device=d))
    args = [accel.bvh, accel.mesh, materials_table(scene, d), texture_table(scene.textures, d),
            lights_table(scene, accel.center, d, [True]), st, stack]
    kernel = _kernel()

    def run(o, direction):
        out = wp.zeros(8, dtype=wp.vec3, device=d)
        n = wp.zeros(4, dtype=wp.int32, device=d)
        dn = np.asarray(direction, float) / np.linalg.norm(direction)
        wp.launch(kernel, dim=1, inputs=[*args, wp.vec3(*accel.to_local(o)), wp.vec3(*dn.astype(np.float32)), out, n],
                  device=d)
        return out.numpy().astype(np.float64), n.numpy(), accel.center, dn
    return run


def test_surface_emitted_direct_and_mirror_ray_by_hand(probe):
    out, n, center, d = probe([0.3, 0.2, 3.0], [0.1, -0.05, -1.0])
    assert n[0] >= 0
    p = out[0] + center
    t = (0.0 - 3.0) / d[2]
    np.testing.assert_allclose(p, np.array([0.3, 0.2, 3.0]) + t * d, atol=1e-6)
    np.testing.assert_allclose(out[1], [0, 0, 1], atol=1e-7)     # the normal faces the ray
    np.testing.assert_allclose(out[2], out[1])                   # flat shading: ns = ng
    np.testing.assert_allclose(out[3], E + KA * IA, rtol=1e-6)   # emission + ambient
    # Phong from the inverse-square point light: I/r² (k_d n·l + k_s (r·v)^n)/π, unshadowed
    to = LIGHT - p
    r2 = to @ to
    l = to / np.sqrt(r2)
    nrm = np.array([0.0, 0.0, 1.0])
    refl = 2 * (nrm @ l) * nrm - l
    phong = I / r2 * (KD * (nrm @ l) + KS * max(refl @ -d, 0.0) ** N) / np.pi
    np.testing.assert_allclose(out[4], E + KA * IA + phong, rtol=2e-5)
    assert n[1] == 1                                             # one shadow ray
    # the mirror ray: pushed with weight k_r, mirrored about the normal, off the surface on its side
    assert n[2] == 1 and n[3] == RAY_REFLECTION
    np.testing.assert_allclose(out[6], d - 2 * (d @ nrm) * nrm, atol=1e-6)
    np.testing.assert_allclose(out[7], KR, rtol=1e-7)
    assert out[5][2] > out[0][2]


def test_miss_is_the_background(probe):
    out, n, _, _ = probe([0.3, 0.2, 3.0], [0.0, 0.0, 1.0])
    assert n[0] == -1
    np.testing.assert_allclose(out[0], BACKGROUND, rtol=1e-6)

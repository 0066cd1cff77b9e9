"""The CUDA path compiles: every kernel module, translated to CUDA and compiled to PTX by the
NVRTC that Warp ships, with no GPU needed. (This machine has none, so the CUDA kernels have not
run here; this at least catches code that only the CUDA build sees, such as the ``__CUDA_ARCH__``
branches of the native snippets in ``raytrace/accel/work_queue.py``.)"""
import tempfile

import pytest
import warp as wp

from raytrace.accel.accel import init_warp

ARCH = 80  # sm_80 (A100); any architecture NVRTC knows would do


def _modules():
    import radiosity.ff_kernels
    import raytrace.accel.bvh_build_kernels as bvh_build_kernels
    import raytrace.accel.query_kernels as query_kernels
    from raytrace.render.integrator import Effects, make_render_kernel
    every_effect = Effects(**{k: True for k in Effects.__dataclass_fields__})
    yield "query_kernels", query_kernels
    yield "bvh_build_kernels", bvh_build_kernels
    yield "ff_kernels", radiosity.ff_kernels
    yield "render kernel, every effect", make_render_kernel(every_effect).module


@pytest.mark.parametrize("name", [n for n, _ in _modules()])
def test_kernels_compile_for_cuda(name):
    init_warp()
    if not hasattr(wp, "compile_aot_module"):
        pytest.skip("this Warp cannot compile ahead of time")
    module = dict(_modules())[name]
    with tempfile.TemporaryDirectory() as d:
        out = wp.compile_aot_module(module, arch=ARCH, module_dir=d, use_ptx=True)
        assert out and all(p.stat().st_size > 0 for p in out)

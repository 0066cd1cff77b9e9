"""Rendering: camera rays, lights, materials, the Whitted integrator, the effect planner and film.

The package is also what ``raytrace.render(scene, ...)`` calls: the name stands both for this
layer and for its entry point, :func:`raytrace.render.host.render`, so ``raytrace.render`` is a
module that can be called like that function.
"""
import inspect
import sys
import types

from raytrace.render.host import RenderResult, render as _render_function


class _CallablePackage(types.ModuleType):
    def __call__(self, scene, **settings) -> RenderResult:
        return _render_function(scene, **settings)


sys.modules[__name__].__class__ = _CallablePackage
__signature__ = inspect.signature(_render_function)
__all__ = ["RenderResult"]

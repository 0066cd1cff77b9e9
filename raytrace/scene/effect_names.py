"""The names of the effects a scene may switch in its ``[effects]`` table (planned by
:mod:`raytrace.render.effects`)."""

#: effects the render kernel is specialised to, each on or off
KERNEL_EFFECTS = ("shadows", "reflection", "refraction", "smooth", "gouraud", "supersampling", "baked",
                  "area_lights", "environment", "textures", "bump", "glass_contact", "final_gather",
                  "backface_culling", "vertex_colors", "shadows_through_glass")
#: every effect: the kernel's, and the radiosity pass that runs before the render
EFFECTS = KERNEL_EFFECTS + ("radiosity",)

"""Seeded procedural objects of the paper's 23 categories: no OpenGL, no files.

- :mod:`~nope_pl.render.procedural.shapes`: primitive geometry (boxes, cylinders, tubes, ...).
- :mod:`~nope_pl.render.procedural.textures`: procedural surface colours and patterns.
- :mod:`~nope_pl.render.procedural.assembly`: parts placed into one object, with materials.
- :mod:`~nope_pl.render.procedural.meshes`: normalisation (+z up, centred, unit diagonal).
- :mod:`~nope_pl.render.procedural.refine`: mesh refinement for smooth shading.
- :mod:`~nope_pl.render.procedural.categories`: one generator per category, seeded.

The rest of :mod:`nope_pl.render` turns such meshes (or mesh files) into images and datasets.
"""

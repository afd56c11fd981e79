"""Input and output that knows no model: result folders (:mod:`jaxdem.io.output`), VTK
files for ParaView (:mod:`jaxdem.io.vtk`), figures (:mod:`jaxdem.io.plotting`) and JAX's
persistent compilation cache for the command-line tools (:mod:`jaxdem.io.compile_cache`).
Submodules are imported where they are used: matplotlib and meshio are slow to import."""

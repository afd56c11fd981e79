"""Matplotlib figures of SPFC and FHEM results (host side, non-interactive backend).

:func:`force_chain` draws the disks and, on every contact, a segment whose width
is proportional to ``|N|``: compression blue, tension red (tension positive).
:func:`fhem_deformed` draws the FHEM cells displaced (magnified) and coloured by
a stress component.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection, PolyCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402


def force_chain(scene, solution, path: str | Path, title: str | None = None, max_width: float = 4.0) -> Path:
    """Write a force-chain PNG of ``solution`` on ``scene`` to ``path``."""
    topo, packing = scene.topology, scene.packing
    active = topo.mask
    N = np.asarray(solution.contact_force)[active, 0]
    i, j = topo.i[active], topo.j[active]
    start = packing.x[i]
    end = np.where((j < topo.n_disks)[:, None], packing.x[np.minimum(j, topo.n_disks - 1)], topo.point[active])
    scale = max(np.abs(N).max(), 1e-300)
    fig, ax = plt.subplots(figsize=(7, 7 * max(0.4, min(2.0, _aspect(packing)))))
    ax.add_collection(PatchCollection([Circle(c, r) for c, r in zip(packing.x, packing.r)],
                                      facecolor="0.93", edgecolor="0.6", linewidth=0.3))
    ax.add_collection(LineCollection(np.stack([start, end], axis=1), linewidths=max_width * np.abs(N) / scale,
                                     colors=np.where(N[:, None] < 0, [[0.1, 0.3, 0.8, 1.0]], [[0.85, 0.1, 0.1, 1.0]])))
    for wall in scene.walls:
        p, m = np.asarray(wall.point), np.asarray(wall.normal)
        t = np.array([-m[1], m[0]])
        span = 0.5 * abs(np.ptp(packing.x, axis=0) @ t) + 3 * packing.r.max()
        ax.plot(*np.stack([p - span * t, p + span * t]).T, color="k", linewidth=2)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_title(title or f"{scene.title}\nforce chains: width ~ |N|, blue compression, red tension", fontsize=10)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def _aspect(packing) -> float:
    xmin, ymin, xmax, ymax = packing.bounds()
    return (ymax - ymin) / max(xmax - xmin, 1e-300)


def fhem_deformed(mesh, U, stress, path, component: int = 0, magnify: float | None = None) -> Path:
    """Write a PNG of the FHEM ``mesh`` deformed by the nodal ``U`` ``(nodes, 2)`` and coloured
    by ``stress[:, component]`` (``0, 1, 2`` = ``s_xx, s_yy, s_xy``; one value per cell).

    Cell vertices move with the mean of the two boundary nodes beside them. ``magnify``
    defaults to 10 % of the mesh size over the largest displacement.
    """
    U = np.asarray(U)
    if magnify is None:
        magnify = 0.1 * max(mesh.width, mesh.height) / max(np.abs(U).max(), 1e-300)
    polygons = [x + magnify * u for x, u in zip(mesh.vertices(), mesh.vertex_displacements(U))]
    fig, ax = plt.subplots(figsize=(7, 7 * max(0.3, min(2.0, mesh.height / mesh.width))))
    collection = PolyCollection(polygons, array=np.asarray(stress)[:, component], cmap="viridis",
                                edgecolors="k", linewidths=0.3)
    ax.add_collection(collection)
    fig.colorbar(collection, ax=ax, label=["stress xx", "stress yy", "stress xy"][component])
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_title(f"FHEM deformed mesh (displacements x {magnify:.3g})", fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path

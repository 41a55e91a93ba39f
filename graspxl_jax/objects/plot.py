"""Pictures of prepared assets: convex pieces and graspable points (needs matplotlib)."""

from __future__ import annotations

import pathlib

import numpy as np
from scipy.spatial import ConvexHull

from graspxl_jax.objects.asset import ObjectAsset


def plot_assets(assets: list[ObjectAsset], path: str | pathlib.Path, columns: int = 3) -> None:
    """Save a PNG grid: each asset's pieces as translucent hulls, points green/red.

    Args:
      assets: assets to draw, one panel each.
      path: output ``.png``.
      columns: panels per row.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    rows = -(-len(assets) // columns)
    fig = plt.figure(figsize=(4 * columns, 4 * rows))
    colours = plt.get_cmap("tab10")
    for k, asset in enumerate(assets):
        ax = fig.add_subplot(rows, columns, k + 1, projection="3d")
        for i, piece in enumerate(asset.pieces):
            triangles = piece[ConvexHull(piece).simplices]
            ax.add_collection3d(
                Poly3DCollection(
                    triangles, facecolor=colours(i % 10), edgecolor="k", linewidth=0.2, alpha=0.18
                )
            )
        g = asset.point_graspable
        ax.scatter(*asset.points[g].T, s=6, c="tab:green", label="graspable")
        ax.scatter(*asset.points[~g].T, s=6, c="tab:red", label="not graspable")
        everything = np.concatenate(asset.pieces)
        centre, half = everything.mean(axis=0), np.ptp(everything, axis=0).max() / 2
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
            setter(c - half, c + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_axis_off()
        fid = asset.meta.get("fidelity")
        ax.set_title(
            f"{asset.name}: {asset.n_pieces} pieces, <= {asset.max_hull_vertices} verts\n"
            f"{asset.mass * 1000:.0f} g, IoU {fid:.2f}"
            if fid is not None
            else asset.name,
            fontsize=9,
        )
    fig.legend(*fig.axes[0].get_legend_handles_labels(), loc="lower center", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

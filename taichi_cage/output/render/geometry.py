"""Open3D tensor geometry of the renders: line sets, triangle meshes, spheres.

Geometry is handed to Open3D as tensor geometry (``open3d.t.geometry``). With the legacy
geometry classes, a frame on the lavapipe Vulkan backend sometimes ran for seconds to minutes
of CPU in a shader (Open3D 0.20, Mesa 22.3); the tensor path has not shown that.
"""

from __future__ import annotations

import numpy as np

from .backend import import_open3d


def line_set(points: np.ndarray, lines: np.ndarray):
    o3d = import_open3d()
    ls = o3d.t.geometry.LineSet()
    ls.point.positions = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32))
    ls.line.indices = o3d.core.Tensor(np.ascontiguousarray(lines, dtype=np.int32))
    return ls


def mesh(vertices: np.ndarray, triangles: np.ndarray):
    """Triangle mesh with vertex normals; its colour comes from the material."""
    o3d = import_open3d()
    m = o3d.t.geometry.TriangleMesh()
    m.vertex.positions = o3d.core.Tensor(np.ascontiguousarray(vertices, dtype=np.float32))
    m.triangle.indices = o3d.core.Tensor(np.ascontiguousarray(triangles, dtype=np.int32))
    m.compute_vertex_normals()
    # white vertex colours: without them the unlit material comes out at half brightness
    m.vertex.colors = o3d.core.Tensor(np.ones((len(vertices), 3), dtype=np.float32))
    return m


def spheres(centres: np.ndarray, radius: float):
    tmpl = import_open3d().geometry.TriangleMesh.create_sphere(radius=radius, resolution=8)
    v = np.asarray(tmpl.vertices)
    t = np.asarray(tmpl.triangles)
    k = len(centres)
    verts = (centres[:, None, :] + v[None, :, :]).reshape(-1, 3)
    tris = (t[None, :, :] + (np.arange(k) * len(v))[:, None, None]).reshape(-1, 3)
    return mesh(verts, tris)

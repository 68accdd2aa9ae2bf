"""A smooth, finer visual surface ("skin") for the cloth flex, re-shaped from the nodes before each frame.

The skin is a thin two-sided shell: a triangle mesh of ``(s (n - 1) + 1)**2`` samples per face of a
natural cubic spline through the ``n x n`` node grid (``s`` sub-cells per flex cell), offset by half the
shell thickness along the smooth surface normal on either side and closed by a rim along the border. It
carries texture coordinates over the cloth's grid, so a woven pattern follows the fabric through folds.

Invariant: the skin is visual only. Its geom lives in its own static body placed after the flex at the
end of the worldbody (no existing body, geom or equality id moves), has ``contype = conaffinity = 0``
and zero mass, and is re-shaped by writing ``model.mesh_vert``/``model.mesh_normal``, which no physics
computation reads for a geom that cannot collide (only ``mj_ray`` would, against the mesh's stale
compile-time bounding volumes). Nothing here writes ``mjData`` or runs any part of the simulation step.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

SKIN_NAME = "cloth_skin"
"""Name of the skin's mesh, texture, material, body and geom."""
SKIN_GROUP = 3
"""Geom group of the skin: hidden by MuJoCo's default visual options, shown by the world renderer."""


@dataclass(frozen=True)
class SkinSpec:
    """Resolution, thickness and fabric pattern of the skin."""

    subdivisions: int = 4
    """Sub-cells per flex cell along each grid axis."""
    half_thickness: float = 0.0015
    """Half the thickness of the visual shell (m)."""
    texture_size: int = 512
    """Side of the square fabric texture (texels); it spans the whole cloth once."""
    checks: int = 12
    """Gingham checks (one dark and one light stripe each) across the cloth."""

    def samples_per_side(self, nodes_per_side: int) -> int:
        return self.subdivisions * (nodes_per_side - 1) + 1


# ----------------------------------------------------------------------------- interpolation
def spline_matrices(nodes_per_side: int, subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """Natural cubic spline through ``nodes_per_side`` values, sampled ``subdivisions`` times per interval.

    Returns (values, slopes), both (m, nodes_per_side) with m = subdivisions (nodes_per_side - 1) + 1:
    ``values @ y`` samples the spline through the node values y, ``slopes @ y`` its derivative with
    respect to the node index. Every ``subdivisions``-th row of ``values`` is a unit row, so the spline
    passes exactly through the nodes.
    """
    n = nodes_per_side
    # Second derivatives c of the spline through y (unit spacing): c[0] = c[-1] = 0 and
    # c[i-1] + 4 c[i] + c[i+1] = 6 (y[i-1] - 2 y[i] + y[i+1]) inside, so c = curvature @ y.
    system = np.eye(n)
    rhs = np.zeros((n, n))
    for i in range(1, n - 1):
        system[i, i - 1 : i + 2] = (1.0, 4.0, 1.0)
        rhs[i, i - 1 : i + 2] = (6.0, -12.0, 6.0)
    curvature = np.linalg.solve(system, rhs)
    s = np.arange(subdivisions * (n - 1) + 1) / subdivisions
    seg = np.minimum(s.astype(int), n - 2)
    t = (s - seg)[:, None]
    left, right = np.eye(n)[seg], np.eye(n)[seg + 1]
    c_left, c_right = curvature[seg], curvature[seg + 1]
    values = (1 - t) * left + t * right + ((1 - t) ** 3 - (1 - t)) / 6 * c_left + (t**3 - t) / 6 * c_right
    slopes = right - left + (1 - 3 * (1 - t) ** 2) / 6 * c_left + (3 * t**2 - 1) / 6 * c_right
    return values, slopes


def smooth_surface(
    nodes: np.ndarray, values: np.ndarray, slopes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Tensor-product spline surface through the node grid ``nodes`` (n, n, 3).

    Returns (points, normals), both (m, m, 3); normals are unit vectors along d/du x d/dv, u the first
    grid axis.
    """
    n = nodes.shape[0]
    # rows[a, j] interpolates along the first axis; a batched product then interpolates along the second
    rows = (values @ nodes.reshape(n, -1)).reshape(-1, n, 3)
    rows_along_u = (slopes @ nodes.reshape(n, -1)).reshape(-1, n, 3)
    points = values @ rows
    along_u = values @ rows_along_u
    along_v = slopes @ rows
    normals = np.cross(along_u, along_v)
    normals /= np.maximum(np.linalg.norm(normals, axis=-1, keepdims=True), 1e-12)
    return points, normals


def shell(points: np.ndarray, normals: np.ndarray, half_thickness: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and normals of the two faces of the shell, front face first, each (2 m m, 3)."""
    p, nrm = points.reshape(-1, 3), normals.reshape(-1, 3)
    vertices = np.concatenate([p + half_thickness * nrm, p - half_thickness * nrm])
    return vertices, np.concatenate([nrm, -nrm])


# ----------------------------------------------------------------------------- topology
def _border(m: int) -> np.ndarray:
    """Sample indices around the border of an m x m grid, counter-clockwise seen along +normal."""
    grid = np.arange(m * m).reshape(m, m)
    return np.concatenate([grid[:-1, 0], grid[-1, :-1], grid[:0:-1, -1], grid[0, :0:-1]])


def shell_faces(m: int) -> np.ndarray:
    """Triangles of the shell over an m x m sample grid, wound counter-clockwise seen from outside."""
    grid = np.arange(m * m).reshape(m, m)
    a, b = grid[:-1, :-1].ravel(), grid[1:, :-1].ravel()
    c, d = grid[1:, 1:].ravel(), grid[:-1, 1:].ravel()
    front = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    back = front[:, ::-1] + m * m
    ring = _border(m)
    nxt = np.roll(ring, -1)
    # rim quads between the front and back copies of consecutive border samples, facing outwards
    back_ring, back_nxt = ring + m * m, nxt + m * m
    rim = np.concatenate([np.stack([ring, back_ring, nxt], 1), np.stack([nxt, back_ring, back_nxt], 1)])
    return np.concatenate([front, back, rim])


def shell_texcoords(m: int) -> np.ndarray:
    """Texture coordinates (2 m m, 2): the cloth's grid fractions (u, v), the same on both faces."""
    u = np.linspace(0.0, 1.0, m)
    uv = np.stack(np.meshgrid(u, u, indexing="ij"), -1).reshape(-1, 2)
    return np.concatenate([uv, uv])


def _numbers(array: np.ndarray) -> str:
    return " ".join(f"{x:.6g}" for x in np.asarray(array).ravel())


def skin_mesh_xml(spec: SkinSpec, nodes_per_side: int, spacing: float) -> str:
    """The skin's ``<mesh>`` asset, shaped as the flat cloth grid centred on the origin of its geom."""
    n = nodes_per_side
    side = np.linspace(-(n - 1) / 2, (n - 1) / 2, n) * spacing
    flat = np.stack([*np.meshgrid(side, side, indexing="ij"), np.zeros((n, n))], -1)
    m = spec.samples_per_side(n)
    points, normals = smooth_surface(flat, *spline_matrices(n, spec.subdivisions))
    vertices, vertex_normals = shell(points, normals, spec.half_thickness)
    return (
        f'<mesh name="{SKIN_NAME}" inertia="shell" vertex="{_numbers(vertices)}" '
        f'normal="{_numbers(vertex_normals)}" texcoord="{_numbers(shell_texcoords(m))}" '
        f'face="{_numbers(shell_faces(m))}"/>'
    )


# ----------------------------------------------------------------------------- fabric
def gingham_texture(spec: SkinSpec) -> np.ndarray:
    """A blue cotton gingham with a fine plain weave, (size, size, 3) uint8; deterministic.

    Blue warp and weft stripes cross white ones: white where neither, mid blue where one, deep blue where
    both are blue. Each thread is two texels wide with a slightly random brightness, and a plain-weave
    modulation makes alternate crossings slightly darker.
    """
    size = spec.texture_size
    rng = np.random.default_rng(0)
    x = np.arange(size) / size
    stripe = ((x * spec.checks) % 1.0 < 0.5).astype(int)
    blue_stripes = stripe[:, None] + stripe[None, :]  # 0: white, 1: one blue stripe, 2: both
    palette = np.array([[0.9, 0.89, 0.86], [0.45, 0.57, 0.84], [0.14, 0.27, 0.66]])
    colour = palette[blue_stripes]
    thread = 2  # texels per thread
    threads = -(-size // thread)
    warp = np.repeat(1.0 + 0.05 * rng.standard_normal(threads), thread)[:size, None]
    weft = np.repeat(1.0 + 0.05 * rng.standard_normal(threads), thread)[None, :size]
    index = np.arange(size) // thread
    weave = np.where((index[:, None] + index[None, :]) % 2 == 0, 1.0, 0.92)
    shade = (0.5 * (warp + weft) * weave)[..., None]
    return np.clip(255 * colour * shade, 0, 255).astype(np.uint8)


# ----------------------------------------------------------------------------- runtime
class ClothSkin:
    """Re-shapes the skin mesh of a compiled model from the current positions of the flex's nodes.

    Invariant: only ``model.mesh_vert``, ``model.mesh_normal`` (this mesh's rows) and ``model.tex_data``
    (the skin texture) are ever written; ``data`` is only read.
    """

    def __init__(self, model: mujoco.MjModel, spec: SkinSpec, flex_name: str) -> None:
        self.spec = spec
        self.mesh_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MESH, SKIN_NAME)
        self.geom_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, SKIN_NAME)
        self.texture_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXTURE, SKIN_NAME)
        flex = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_FLEX, flex_name)
        if min(self.mesh_id, self.geom_id, self.texture_id, flex) < 0:
            raise ValueError(f"model has no complete {SKIN_NAME!r} skin for flex {flex_name!r}")
        self.flex_group = int(model.flex_group[flex])
        start, count = model.flex_vertadr[flex], model.flex_vertnum[flex]
        n = int(round(np.sqrt(count)))
        m = spec.samples_per_side(n)
        if n * n != count or model.mesh_vertnum[self.mesh_id] != 2 * m * m:
            raise ValueError(f"the {SKIN_NAME!r} mesh does not fit a square flex of {count} nodes and {spec}")
        if model.mesh_normalnum[self.mesh_id] != 2 * m * m:
            raise ValueError(f"the {SKIN_NAME!r} mesh must have one normal per vertex")
        self.node_body = model.flex_vertbodyid[start : start + count].reshape(n, n)
        """Body of each node, laid out as the flex grid (flexcomp order)."""
        self._values, self._slopes = spline_matrices(n, spec.subdivisions)
        vert = model.mesh_vertadr[self.mesh_id]
        normal = model.mesh_normaladr[self.mesh_id]
        self._vert_rows = slice(vert, vert + 2 * m * m)
        self._normal_rows = slice(normal, normal + 2 * m * m)

    @classmethod
    def find(cls, model: mujoco.MjModel, spec: SkinSpec, flex_name: str) -> ClothSkin | None:
        """The skin of ``flex_name`` if the model has one, else None."""
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MESH, SKIN_NAME) < 0:
            return None
        return cls(model, spec, flex_name)

    def world_vertices(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Shell vertices and unit normals in world coordinates, each (2 m m, 3), for the current nodes."""
        points, normals = smooth_surface(data.xpos[self.node_body], self._values, self._slopes)
        return shell(points, normals, self.spec.half_thickness)

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Write the shell for ``data``'s node positions into the mesh, in the skin geom's frame.

        MuJoCo re-centres and re-orients a mesh when compiling it; the geom's pose (``geom_xpos``,
        ``geom_xmat``, valid after any ``mj_forward``/``mj_step``) maps the mesh frame to the world.
        """
        vertices, normals = self.world_vertices(data)
        rotation = data.geom_xmat[self.geom_id].reshape(3, 3)
        model.mesh_vert[self._vert_rows] = (vertices - data.geom_xpos[self.geom_id]) @ rotation
        model.mesh_normal[self._normal_rows] = normals @ rotation

    def install_texture(self, model: mujoco.MjModel) -> None:
        """Fill the skin's texture with the fabric pattern (its size must be ``spec.texture_size``)."""
        t = self.texture_id
        height, width, channels = model.tex_height[t], model.tex_width[t], model.tex_nchannel[t]
        size = self.spec.texture_size
        if (height, width, channels) != (size, size, 3):
            raise ValueError(f"the {SKIN_NAME!r} texture must be {size} x {size} RGB")
        start = model.tex_adr[t]
        model.tex_data[start : start + size * size * 3] = gingham_texture(self.spec).ravel()

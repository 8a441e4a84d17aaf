"""What the viewer draws: the arm, its translucent ghost, the tool-tip trail and the camera.

Node layout in Meshcat (one group per shown run, e.g. per controller)::

    /meshcat/rbfnn                 shifted so that the arms' bounding box is centred on the
                                   point the camera orbits (the floor grid moves with it)
    /meshcat/rbfnn/<name>          one run, offset sideways when several are shown
        arm/<geometry>             the measured configuration: the URDF's visual meshes
        ghost/<geometry>           the desired configuration: collision geometry (light STL
                                   meshes where the URDF has them), translucent green
        trail                      the tool tip's recent path
        label                      the run's name, when several are shown
    /meshcat/rbfnn/floor           the floor the clearance check uses (grey), where the arm
                                   has one; Meshcat's own grid is hidden then

The arm is loaded through Pinocchio's Meshcat visualiser (STL, DAE with their materials and
textures, OBJ, primitives); the ghost is built here because a DAE file's own materials cannot
be made translucent.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ParameterError, RbfnnError
from .packages import require_viewer
from .server import ViewerWarning

try:
    import meshcat.geometry as mg
    from meshcat.path import Path as MPath
except ImportError:
    require_viewer()  # a missing 'viz' extra is one line naming it
    raise

__all__ = [
    "ArmGeometry",
    "Camera",
    "frame_camera",
    "grid_offsets",
    "ROOT",
    "GHOST_COLOR",
    "TRAIL_COLOR",
    "PATH_COLOR",
    "tool_frame_id",
    "floor_height",
    "draw_floor",
    "draw_surroundings",
    "near_object",
    "NEAR_COLOR",
]

ROOT = "rbfnn"
GHOST_COLOR = 0x33DD55  # green: it must stand out against the blue sky
GHOST_OPACITY = 0.4
TRAIL_COLOR = 0xFF3311
#: The tool path a tool-path reference asks for (drawn beside the trail): dark blue.
PATH_COLOR = 0x1133AA
FOV_DEG = 75.0  # the Meshcat viewer's default vertical field of view
ASPECT = 4.0 / 3.0  # framing assumes a window at least this wide


def tool_frame_id(model: pin.Model, name: str | None = None) -> int:
    """The tool-tip frame: ``name``, or the frame farthest from the last joint's axis origin.

    Ties go to the frame defined last (``tool0`` after ``ee_link`` on a UR arm).

    Raises
    ------
    rbfnn.errors.ParameterError
        No frame of that name.
    """
    if name is not None:
        if not model.existFrame(name):
            names = [f.name for f in model.frames]
            raise ParameterError(
                f"The 'tool_frame' parameter of the viewer must name a frame of the model. "
                f"Got {name!r} instead; frames: {names}."
            )
        return model.getFrameId(name)
    last = model.njoints - 1
    best, best_d = 0, -1.0
    for i, f in enumerate(model.frames):
        if f.parentJoint != last:
            continue
        d = float(np.linalg.norm(f.placement.translation))
        if d >= best_d - 1e-12:
            best, best_d = i, d
    return best


def _unique_names(geom: pin.GeometryModel) -> list[str]:
    """Meshcat node names for the geometry objects ('/' would split a path)."""
    out = []
    for i, g in enumerate(geom.geometryObjects):
        out.append(f"{i:02d}_" + "".join(c if c.isalnum() or c in "-_." else "_" for c in g.name))
    return out


class ArmGeometry:
    """A robot's geometry and kinematics, prepared for drawing.

    Parameters
    ----------
    robot : rbfnn.Robot
    tool_frame : str, optional
        The frame whose origin leaves the trail; default :func:`tool_frame_id`.

    Attributes
    ----------
    visual, ghost : pinocchio.GeometryModel
        What the arm and the ghost are drawn with (the ghost uses the collision model when the
        URDF has one).
    tool : int
        Frame id of the tool tip.
    """

    def __init__(self, robot, tool_frame: str | None = None) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = self.model.createData()  # never the simulator's data
        self.visual = robot.geometry("visual")
        ghost = None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # missing meshes were reported for the visuals
                coll = robot.geometry("collision")
            if coll.ngeoms:
                ghost = coll
        except RbfnnError:
            ghost = None
        self.ghost = ghost if ghost is not None else self.visual
        self.vdata = pin.GeometryData(self.visual)
        self.gdata = pin.GeometryData(self.ghost)
        self.visual_names = _unique_names(self.visual)
        self.ghost_names = _unique_names(self.ghost)
        self.tool = tool_frame_id(self.model, tool_frame)
        if self.visual.ngeoms == 0:
            warnings.warn(
                f"{robot.name}: the URDF has no visual geometry; the viewer shows only the "
                "tool trail and the ghost.",
                ViewerWarning,
                stacklevel=2,
            )
        self._corners = _local_bounds(self.visual)  # only the visual geometry is framed
        # Mesh scales, read once: through Pinocchio's wrappers they are slow to read per frame.
        self._scales = {
            ghost: [np.array(g.meshScale, dtype=float)[None, :] for g in geom.geometryObjects]
            for ghost, geom in ((False, self.visual), (True, self.ghost))
        }

    # ------------------------------------------------------------------ kinematics
    def placements(self, q: np.ndarray, ghost: bool = False) -> list[pin.SE3]:
        """World placements of the arm's (or the ghost's) geometry objects at ``q`` (nq,)."""
        geom, gdata = (self.ghost, self.gdata) if ghost else (self.visual, self.vdata)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, geom, gdata)
        return list(gdata.oMg)

    def tool_position(self, q: np.ndarray) -> np.ndarray:
        """Tool-tip position at ``q``, shape (3,), m."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.tool).translation.copy()

    def tool_path(self, Q: np.ndarray) -> np.ndarray:
        """Tool-tip positions for configurations ``Q`` (N, nq): shape (N, 3), m."""
        return np.array([self.tool_position(q) for q in Q]).reshape(-1, 3)

    def bounds(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box holding the visual geometry over configurations ``Q`` (N, nq), m."""
        corners = self._corners
        pts = []
        for q in np.atleast_2d(Q):
            for k, M in enumerate(self.placements(q)):
                pts.append(corners[k] @ M.rotation.T + M.translation)
            pts.append(self.tool_position(q)[None, :])
        if not pts:
            return np.zeros(3), np.zeros(3)
        allp = np.vstack(pts)
        return allp.min(axis=0), allp.max(axis=0)

    # ------------------------------------------------------------------ drawing
    def load(self, vis, name: str) -> None:
        """Create the arm and ghost objects of run ``name`` under ``vis`` (a meshcat Visualizer)."""
        from pinocchio.visualize import MeshcatVisualizer

        base = f"{ROOT}/{name}"
        loader = MeshcatVisualizer(self.model, visual_model=self.visual, collision_model=None)
        loader.viewer = vis
        loader.viewerVisualGroupName = f"{base}/arm"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for gobj, node in zip(self.visual.geometryObjects, self.visual_names, strict=True):
                # Pinocchio names the node after the geometry; load under our (safe) name.
                renamed = gobj.copy()
                renamed.name = node
                loader.loadViewerGeometryObject(renamed, pin.GeometryType.VISUAL)
        for w in caught:
            warnings.warn(f"{self.robot.name}: {w.message}", ViewerWarning, stacklevel=2)
        material = mg.MeshPhongMaterial(
            color=GHOST_COLOR, opacity=GHOST_OPACITY, transparent=True, depthWrite=False
        )
        for gobj, node in zip(self.ghost.geometryObjects, self.ghost_names, strict=True):
            geometry = ghost_geometry(gobj, loader)
            if geometry is not None:
                vis[f"{base}/ghost/{node}"].set_object(geometry, material)

    def transforms(self, q: np.ndarray, ghost: bool = False) -> list[np.ndarray]:
        """4x4 transforms (with mesh scale) of each geometry node at ``q``."""
        out = []
        for scale, M in zip(self._scales[ghost], self.placements(q, ghost), strict=True):
            T = M.homogeneous.copy()
            T[:3, :3] *= scale
            out.append(T)
        return out

    def node_paths(self, name: str, ghost: bool = False) -> list[str]:
        part, names = ("ghost", self.ghost_names) if ghost else ("arm", self.visual_names)
        return [f"/meshcat/{ROOT}/{name}/{part}/{n}" for n in names]


def _local_bounds(geom: pin.GeometryModel) -> list[np.ndarray]:
    """Per geometry object: the 8 corners (8, 3) of its bounding box in its joint's frame, m."""
    signs = np.array([[sx, sy, sz] for sx in (0, 1) for sy in (0, 1) for sz in (0, 1)])
    out = []
    for g in geom.geometryObjects:
        scale = np.asarray(g.meshScale, dtype=float)
        try:
            g.geometry.computeLocalAABB()
            box = g.geometry.aabb_local
            lo, hi = np.asarray(box.min_, float) * scale, np.asarray(box.max_, float) * scale
            lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
            if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
                raise ValueError
        except (AttributeError, RuntimeError, ValueError):
            lo, hi = np.full(3, -0.05), np.full(3, 0.05)
        local = lo + signs * (hi - lo)
        R, p = g.placement.rotation, g.placement.translation
        out.append(local @ R.T + p)
    return out


class MeshFileGeometry(mg.Geometry):
    """A mesh file (STL, DAE, OBJ) as geometry only, so that the material is ours.

    meshcat-python's own mesh geometries use a message type the viewer reports as deprecated.
    """

    def __init__(self, path: str, fmt: str) -> None:
        super().__init__()
        self.fmt = fmt
        if fmt == "stl":
            import umsgpack
            from meshcat.geometry import threejs_type

            raw = np.fromfile(path, dtype=np.uint8)
            self.data = umsgpack.Ext(threejs_type(np.uint8)[1], raw.tobytes())
        else:
            with open(path, encoding="utf-8", errors="replace") as fh:
                self.data = fh.read()

    def lower(self, object_data):
        return {
            "type": "_meshfile_geometry",
            "uuid": self.uuid,
            "format": self.fmt,
            "data": self.data,
        }


def ghost_geometry(gobj: pin.GeometryObject, loader) -> mg.Geometry | None:
    """A meshcat geometry for one ghost object: its mesh file, or its primitive shape."""
    path = gobj.meshPath or ""
    suffix = path.rsplit(".", 1)[-1].lower() if "." in path else ""
    if suffix in ("stl", "dae", "obj"):
        try:
            return MeshFileGeometry(path, suffix)
        except OSError:
            return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return loader.loadPrimitive(gobj)


# ---------------------------------------------------------------------- floor
#: The floor's colour: a mid grey, unlike the sky and the arms.
FLOOR_COLOR = 0x8A8F99


def floor_height(robot, floor: float | str | None = "auto") -> float | None:
    """The floor's height in the base frame, m, as the clearance check takes it
    (:func:`rbfnn.trajectories.clearance.default_floor` for ``"auto"``; None: no floor, or an
    arm whose collision geometry cannot be built)."""
    if floor is None or (isinstance(floor, str) and floor != "auto"):
        return None
    if not isinstance(floor, str):
        return float(floor)
    if robot.no_floor:
        return None
    from rbfnn.robots.collision_cache import clearance_model
    from rbfnn.trajectories.clearance import default_floor

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            geom, _ = clearance_model(robot)
        return default_floor(robot, geom)
    except RbfnnError:
        return None


def draw_floor(vis, lo: np.ndarray, hi: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray]:
    """A grey slab whose top is the floor at height ``z`` (m), centred under the box ``[lo,
    hi]`` and 1.5 times its larger horizontal side across; Meshcat's grid is hidden. Returns
    the box extended down to the floor, for the camera."""
    lo, hi = np.asarray(lo, float).copy(), np.asarray(hi, float).copy()
    size = np.maximum(hi - lo, 0.2)
    centre = 0.5 * (lo + hi)
    extent = 1.5 * max(size[0], size[1])
    thick = 0.01
    import meshcat.transformations as tf

    vis[f"{ROOT}/floor"].set_object(mg.Box([extent, extent, thick]),
                                    mg.MeshLambertMaterial(color=FLOOR_COLOR))  # fmt: skip
    vis[f"{ROOT}/floor"].set_transform(tf.translation_matrix([centre[0], centre[1],
                                                              z - thick / 2]))  # fmt: skip
    vis["/Grid"].set_property("visible", False)
    lo[2] = min(lo[2], z)
    return lo, hi


#: The surroundings' colour: a translucent slate, unlike the floor and the arms.
SURROUNDINGS_COLOR = 0x556677


def draw_surroundings(vis, obstacles) -> None:
    """The boxes and spheres of a cell (:func:`rbfnn.trajectories.surroundings.load_surroundings`),
    translucent, where the clearance check puts them."""
    material = mg.MeshLambertMaterial(color=SURROUNDINGS_COLOR, opacity=0.5, transparent=True)
    for k, ob in enumerate(obstacles):
        doc = ob.to_dict()
        shape = mg.Box(doc["size"]) if doc["kind"] == "box" else mg.Sphere(doc["radius"])
        path = f"{ROOT}/surroundings/{k}"
        vis[path].set_object(shape, material)
        vis[path].set_transform(np.asarray(ob.placement.homogeneous))


#: A shape closer than its clearance: red, over the arm.
NEAR_COLOR = 0xFF1A1A


def near_object(shape) -> tuple[mg.TriangularMeshGeometry, mg.MeshLambertMaterial] | None:
    """The red, translucent hull of one of the clearance check's shapes (a coal geometry in its
    own frame), or None for a shape without a bound (a plane)."""
    from scipy.spatial import ConvexHull

    from rbfnn.robots.collision import mesh_points, primitive_points

    P = mesh_points(shape)
    P = primitive_points(shape) if P is None else P
    if len(P) < 4:
        return None
    hull = ConvexHull(P)
    material = mg.MeshLambertMaterial(color=NEAR_COLOR, opacity=0.6, transparent=True)
    return mg.TriangularMeshGeometry(hull.points, hull.simplices), material


# ---------------------------------------------------------------------- camera
@dataclass
class Camera:
    """Where the camera looks from, relative to the point it orbits (the scene's centre).

    Attributes
    ----------
    center : numpy.ndarray, shape (3,)
        World point (m) moved to the orbit centre by shifting the scene.
    position : numpy.ndarray, shape (3,)
        Camera position relative to that point, world axes (z up), m.
    """

    center: np.ndarray
    position: np.ndarray

    def apply(self, vis) -> None:
        """Shift the scene (and the floor grid and axes) and place the camera."""
        import meshcat.transformations as tf

        shift = tf.translation_matrix(-self.center)
        vis[ROOT].set_transform(shift)
        vis["/Grid"].set_transform(shift)
        vis["/Axes"].set_transform(shift)
        x, y, z = (float(v) for v in self.position)
        # The camera lives in Meshcat's y-up frame: (x, y, z) world is (x, z, -y) there.
        vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])


def view_direction(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit camera direction (from the scene towards the camera) and the horizontal side axis.

    A planar arm (one horizontal extent under a quarter of the other) is seen face on, from a
    little above and to the side; any other arm from a three-quarter view.
    """
    ext = np.maximum(hi - lo, 1e-9)
    if ext[1] < 0.25 * ext[0]:  # moves in the x-z plane: look along y
        az = math.radians(-90 + 15)
        el = math.radians(15)
    elif ext[0] < 0.25 * ext[1]:  # the y-z plane: look along x
        az = math.radians(15)
        el = math.radians(15)
    else:
        az, el = math.radians(35), math.radians(25)
    d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    side = np.array([-math.sin(az), math.cos(az), 0.0])
    return d, side


def grid_offsets(
    n: int, lo: np.ndarray, hi: np.ndarray, side: np.ndarray, label: float = 0.0
) -> list[np.ndarray]:
    """Where to put ``n`` copies of the box ``[lo, hi]`` (m) so that a camera shows them large.

    The copies stand in a grid that faces the camera: columns along ``side`` (the view's
    horizontal axis), rows one above the other, the last on the floor. The number of columns is
    the one that lets a :data:`ASPECT` view show the copies largest: six arms as wide as they
    are tall make two rows of three, not a strip of six.

    Parameters
    ----------
    n : int
    lo, hi : numpy.ndarray, shape (3,)
        The box of one copy, m.
    side : numpy.ndarray, shape (3,)
        The view's horizontal axis (unit).
    label : float
        Height of a label above each copy, m.

    Returns
    -------
    list of numpy.ndarray, shape (3,)
        One offset per copy, row by row; the columns are centred on the origin.
    """
    width = 1.25 * max(float(np.abs(hi - lo) @ np.abs(side)), 0.1)
    height = 1.15 * (max(float(hi[2] - lo[2]), 0.1) + 1.2 * label)
    best = (-1.0, 1, n)
    for cols in range(1, n + 1):
        rows = -(-n // cols)
        scale = min(ASPECT / (cols * width), 1.0 / (rows * height))
        if scale > best[0] * (1 + 1e-9):
            best = (scale, cols, rows)
    _, cols, rows = best
    up = np.array([0.0, 0.0, 1.0])
    return [
        (i % cols - (cols - 1) / 2) * width * side + (rows - 1 - i // cols) * height * up
        for i in range(n)
    ]


def frame_camera(
    lo: np.ndarray, hi: np.ndarray, direction: np.ndarray | None = None, margin: float = 1.1
) -> Camera:
    """A camera that fits the box ``[lo, hi]`` (m) in the view.

    Parameters
    ----------
    lo, hi : numpy.ndarray, shape (3,)
        The box, world coordinates, m.
    direction : numpy.ndarray, shape (3,), optional
        From the box towards the camera; default :func:`view_direction`.
    margin : float
        Extra room around the box (1.1: 10 %).
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if direction is None:
        d, _ = view_direction(lo, hi)
    else:
        d = np.asarray(direction, float) / np.linalg.norm(direction)
    center = 0.5 * (lo + hi)
    half = np.maximum(0.5 * (hi - lo), 0.05)
    up = np.cross(d, np.cross(np.array([0.0, 0.0, 1.0]), d))
    up /= np.linalg.norm(up)
    right = np.cross(up, d)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = corners * half
    tv = math.tan(math.radians(FOV_DEG) / 2)
    th = tv * ASPECT
    # Each corner, at depth f towards the camera, fits if the camera stands at least
    # f + |up| / tan(vfov/2) (and the same across) away from the centre.
    f = corners @ d
    need = np.maximum(np.abs(corners @ up) / tv, np.abs(corners @ right) / th)
    dist = float(np.max(f + margin * need))
    return Camera(center=center, position=dist * d)


# ---------------------------------------------------------------------- trail and labels
def trail_object(points: np.ndarray, color: int = TRAIL_COLOR) -> mg.Line:
    """A polyline through ``points`` (N, 3), m."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32).T)
    return mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=color))


class _PlaneGeometry(mg.Geometry):
    def __init__(self, width: float, height: float) -> None:
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data):
        return {
            "uuid": self.uuid,
            "type": "PlaneGeometry",
            "width": self.width,
            "height": self.height,
        }


def label_object(text: str, size: float) -> mg.Mesh:
    """A square of side ``size`` (m) showing ``text``, drawn in the viewer's canvas font."""
    texture = mg.GenericTexture(
        {"type": "_text", "text": text, "font_size": 64, "font_face": "sans-serif"}
    )
    material = mg.MeshBasicMaterial(map=texture, transparent=True, side=2)
    return mg.Mesh(_PlaneGeometry(size, size), material)


def label_transform(position: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """A transform that puts a label plane at ``position`` facing ``direction``."""
    d = np.asarray(direction, float)
    zax = d / np.linalg.norm(d)
    xax = np.cross(np.array([0.0, 0.0, 1.0]), zax)
    if np.linalg.norm(xax) < 1e-9:
        xax = np.array([1.0, 0.0, 0.0])
    xax /= np.linalg.norm(xax)
    yax = np.cross(zax, xax)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = xax, yax, zax, position
    return T


def node(name: str, *parts: str) -> MPath:
    """The meshcat path of a node of run ``name``."""
    return MPath(("meshcat", ROOT, name, *parts))


def check_names(names: Sequence[str]) -> list[str]:
    """Run names usable as Meshcat nodes (``/`` replaced), unique."""
    out: list[str] = []
    for n in names:
        safe = "".join(c if c not in "/ " else "_" for c in str(n)) or "run"
        while safe in out:
            safe += "_"
        out.append(safe)
    return out

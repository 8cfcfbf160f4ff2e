"""The 3D replay of a run: one self-contained HTML page (``replay.html``) drawn by MeshCat in the browser.

The robot is drawn from its URDF's visuals through Pinocchio's MeshCat visualizer
(:class:`pinocchio.visualize.MeshcatVisualizer`): meshes where the URDF names them and they are found
(STL, DAE, OBJ; ``package://`` resolved as the robot loader does, :mod:`uar_pin.robot.meshes`),
primitives (box, cylinder, sphere) as the URDF gives them, and

* for a mesh that is not found: a box with the link's inertia (the uniform box of the same mass and
  principal moments, at the link's centre of mass, along its principal axes), with a warning -- or a
  2 cm sphere when the link has no mass;
* for rotors that the robot file gives only as poses (no URDF frame, so no URDF visual): a disc per
  rotor at its pose, normal to its thrust axis, blue for spin +1 and red for -1 (the paper's URDF's
  colours), of radius :data:`DISC_FILL` times the smallest distance between two rotor centres across
  the hub's plane (so that discs never overlap), 5 mm thick.

The run is sampled at ``fps`` frames per second of simulated time (default 25, at most ``max_frames``
frames: a longer run is sampled more sparsely) and handed to MeshCat's animation support
(:class:`meshcat.animation.Animation`), so the page has MeshCat's own controls (Open Controls ->
Animations: play, pause, reset, the time scrubber, the time scale). The camera follows the hub (it
orbits, pans and zooms with the mouse as usual), framing the robot; the flown path of the hub is a
line, and a mission (:mod:`uar_pin.scenario.mission`) adds the bottle (where it stands, carried by the
payload frame from the grasp to the release, then on the floor where it was let go) and the drop area
(a disc on the floor, z = 0).

No meshcat-server runs: the MeshCat scene commands that Pinocchio and the animation issue are
recorded by a window object of our own (:class:`CommandRecorder`), packed with MessagePack (floats in
single precision: 0.1 um at 2 m) and written, base64-encoded, into one HTML page with the viewer's
JavaScript from the ``meshcat`` wheel (``meshcat/viewer/dist/main.min.js``, three.js inside). The page
needs no network, no server and nothing installed: it opens from ``file://``. It exposes
``window.uarReplay`` (``ready``, ``duration`` in s, ``seek(t)``, ``viewer``) for scripted use -- the
browser test drives it.

Frames and units: world frame z up (MeshCat's too), metres, seconds of simulated time.
"""

from __future__ import annotations

import base64
import html
import math
import sys
import time
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.errors import UarError
from ..core.files import write_atomic
from ..robot.meshes import resolve_mesh

__all__ = ["ReplayError", "ReplayScene", "ReplayInfo", "CommandRecorder", "visual_model", "display_model",
           "mission_scene", "replay_html", "write_replay", "write_run_replay", "sample_frames", "REPLAY_CHOICES",
           "replay_kinds", "DEFAULT_FPS", "MAX_FRAMES", "DISC_FILL"]

DEFAULT_FPS = 25.0          # frames per second of simulated time
MAX_FRAMES = 1500           # at most this many frames (a 60 s run at 25 fps); longer runs are sampled sparser
PATH_POINTS = 5000          # vertices of a path line (the run's samples, thinned)
DISC_FILL = 0.45            # rotor disc radius / smallest rotor-centre spacing across the hub's plane
DISC_THICKNESS = 0.005      # m
MARKER_RADIUS = 0.02        # m, a massless link whose mesh is missing
MIN_BOX = 0.005             # m, the thinnest side of an inertia box (a rod's box stays visible)
BOTTLE_RADIUS = 0.033       # m, a 0.33 l bottle (the scene's prop, not a robot fact)
BOTTLE_HEIGHT = 0.12        # m
CAMERA_DISTANCE = 4.0       # camera distance / the robot's radius (its visuals' bounding sphere about the hub)
CAMERA_DIRECTION = (1.0, -1.3, 0.8)   # from the hub towards the camera, world axes (normalised)
SPIN_COLOURS = {1: (0.12, 0.35, 0.85, 1.0), -1: (0.85, 0.18, 0.15, 1.0)}   # rgba, as urdf/uar.urdf's blue, red

_VIEWER_JS = ("viewer", "dist", "main.min.js")
REPLAY_CHOICES = ("html", "gif", "both", "none")   # `--replay`: the page, the GIF of uar_pin.scenario.figures, ...


class ReplayError(UarError):
    """A run that cannot be replayed (no frames, a configuration of the wrong size); one line."""


@dataclass(frozen=True)
class ReplayScene:
    """What is drawn beside the robot (world axes, m).

    Attributes
    ----------
    paths : tuple of (name, ndarray (n, 3), rgb int)
        Lines: the flown path of the hub, the end effector's ...
    bottle : ndarray (frames, 3) or None
        The bottle's centre at each frame (a mission).
    drop_center : (x, y) or None
        The drop area's centre on the floor, m; ``drop_radius`` its radius, m.
    """

    paths: tuple = ()
    bottle: np.ndarray | None = None
    drop_center: tuple | None = None
    drop_radius: float = 0.0


@dataclass(frozen=True)
class ReplayInfo:
    """What :func:`write_replay` wrote: the file, its size (bytes), the frames, their rate (1/s), the run's
    duration (s), the time it took (s) and the warnings (one line each: missing meshes, unsupported
    geometry)."""

    path: Path
    size: int
    frames: int
    fps: float
    duration: float
    seconds: float
    warnings: tuple = field(default=())


class CommandRecorder:
    """A MeshCat window that records the scene commands instead of sending them to a server.

    ``meshcat.Visualizer(window=CommandRecorder())`` accepts every call Pinocchio's visualizer makes
    (``set_object``, ``set_transform``, ``set_property``, ``delete``, ``set_animation``); each command is
    lowered (:meth:`send`) into ``commands``, the messages a meshcat-server would forward to the browser,
    in order.
    """

    def __init__(self):
        self.commands: list[dict] = []

    def send(self, command) -> None:
        """Record ``command`` (a meshcat command object, or a scene element such as Pinocchio's DAE mesh)."""
        self.commands.append(command.lower())

    def get_image(self, *args):      # Pinocchio checks that a window can capture; this one never renders
        raise ReplayError("the replay's recorder draws nothing itself: open replay.html in a browser")


def _equivalent_box(inertial: ET.Element | None):
    """``(size (3,), xyz (3,), rpy (3,))`` of the uniform box with ``inertial``'s mass and principal moments,
    along its principal axes, or None for no mass."""
    import pinocchio as pin

    if inertial is None or inertial.find("mass") is None:
        return None
    m = float(inertial.find("mass").get("value", "0"))
    el = inertial.find("inertia")
    if m <= 0.0 or el is None:
        return None
    g = {k: float(el.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                        [g["ixz"], g["iyz"], g["izz"]]])
    origin = inertial.find("origin")
    xyz = np.fromstring(origin.get("xyz", "0 0 0"), sep=" ") if origin is not None else np.zeros(3)
    rpy = np.fromstring(origin.get("rpy", "0 0 0"), sep=" ") if origin is not None else np.zeros(3)
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1.0
    # I_x = m (b^2 + c^2) / 12 ...  ->  a^2 = 6 (I_y + I_z - I_x) / m
    total = moments.sum()
    size = np.sqrt(np.maximum(6.0 * (total - 2.0 * moments) / m, MIN_BOX ** 2))
    rotation = pin.rpy.rpyToMatrix(*rpy) @ axes
    return size, xyz, pin.rpy.matrixToRpy(rotation)


def _visual_urdf(robot) -> tuple[str, list[str]]:
    """The robot's URDF with every visual mesh resolved (:func:`uar_pin.robot.meshes.resolve_mesh`) to an
    absolute path, and each mesh that is found nowhere replaced by the link's inertia box (module
    docstring); also the warnings, one line per replaced mesh."""
    root = ET.fromstring(robot.urdf_text)
    urdf_path = robot.spec.urdf             # a robot file's URDF; the paper's robot read from a URDF file: that file
    if urdf_path is None and Path(robot.urdf_source).is_file():
        urdf_path = Path(robot.urdf_source)
    notes = []
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            geometry = visual.find("geometry")
            mesh = geometry.find("mesh") if geometry is not None else None
            if mesh is None or not mesh.get("filename"):
                continue
            name = mesh.get("filename")
            found = next((p for p in resolve_mesh(name, urdf_path) if p.is_file()), None)
            if found is not None:
                mesh.set("filename", str(found.resolve()))
                continue
            box = _equivalent_box(link.find("inertial"))
            geometry.remove(mesh)
            origin = visual.find("origin")
            if origin is None:
                origin = ET.SubElement(visual, "origin")
            if box is None:
                ET.SubElement(geometry, "sphere", radius=repr(MARKER_RADIUS))
                drawn = f"a {100 * MARKER_RADIUS:g} cm sphere (the link has no mass)"
            else:
                size, xyz, rpy = box
                ET.SubElement(geometry, "box", size=" ".join(repr(float(s)) for s in size))
                origin.set("xyz", " ".join(repr(float(x)) for x in xyz))
                origin.set("rpy", " ".join(repr(float(x)) for x in rpy))
                drawn = "its inertia box (" + " x ".join(f"{100 * s:.1f}" for s in size) + " cm)"
            notes.append(f"{robot.urdf_source}: <link name=\"{link.get('name')}\"><visual>: mesh {name!r} not "
                         f"found: the replay draws {drawn}")
    return ET.tostring(root, encoding="unicode"), notes


def _rotor_discs(robot, geom_model) -> None:
    """Add a disc per rotor (module docstring) to ``geom_model`` when the robot file gives the rotors as poses."""
    import coal
    import pinocchio as pin

    if robot.spec.rotor_poses is None:
        return
    geo = robot.rotors.geometry
    model = robot.model
    hub = model.frames[robot.body_frame_id]
    p = geo.positions
    spacing = [np.linalg.norm((p[i] - p[j])[:2]) for i in range(len(p)) for j in range(i)]
    spacing = [s for s in spacing if s > 1e-3]          # coaxial pairs share a disc's footprint
    radius = DISC_FILL * min(spacing) if spacing else 0.5 * float(np.max(geo.arm_lengths, initial=0.1))
    for name, position, axis, spin in zip(robot.rotors.names, geo.positions, geo.axes, geo.spin):
        R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), np.asarray(axis, float)).toRotationMatrix()
        placement = hub.placement * pin.SE3(R, np.asarray(position, float))
        disc = pin.GeometryObject(f"rotor_disc_{name}", hub.parentJoint, robot.body_frame_id, placement,
                                  coal.Cylinder(radius, DISC_THICKNESS))
        disc.meshColor = np.array(SPIN_COLOURS[1 if spin > 0 else -1])
        geom_model.addGeometryObject(disc)


def display_model(robot):
    """``(model, to_q)``: the Pinocchio model the replay draws and the map from the run's configurations (the
    Euler root's ``[x, y, z, psi, theta, phi, joints]``, :attr:`RolloutResult.q`) to that model's."""
    import pinocchio as pin

    if robot.root == "euler":
        return robot.model, lambda q: q
    def to_q(q):                                    # free-flyer: [x, y, z, qx, qy, qz, qw, joints]
        R = pin.rpy.rpyToMatrix(q[5], q[4], q[3])   # ZYX: R = Rz(psi) Ry(theta) Rx(phi)
        return np.concatenate([q[:3], pin.Quaternion(R).coeffs(), q[6:]])
    return robot.model, to_q


def visual_model(robot):
    """``(pinocchio.GeometryModel, warnings)``: the visuals of ``robot`` (module docstring) on ``robot.model``."""
    import pinocchio as pin

    text, notes = _visual_urdf(robot)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        geom = pin.buildGeomFromUrdfString(robot.model, text, pin.GeometryType.VISUAL)
    notes += [f"{robot.urdf_source}: {w.message}" for w in caught]
    _rotor_discs(robot, geom)
    return geom, notes


def sample_frames(t: np.ndarray, fps: float = DEFAULT_FPS, max_frames: int = MAX_FRAMES) -> tuple[np.ndarray, float]:
    """``(indices, fps)``: the samples of the times ``t`` (s, increasing) nearest to a grid of ``fps`` frames per
    second from ``t[0]`` to ``t[-1]``, at most ``max_frames`` (the rate lowered to fit)."""
    t = np.asarray(t, float)
    if t.ndim != 1 or len(t) == 0:
        raise ReplayError(f"t: shape {t.shape}: expected the run's times (n,), n >= 1")
    if not (math.isfinite(fps) and fps > 0) or max_frames < 2:
        raise ReplayError(f"fps = {fps!r}, max_frames = {max_frames!r}: expected fps > 0 and max_frames >= 2")
    span = float(t[-1] - t[0])
    n = min(max_frames, int(math.floor(span * fps + 1e-9)) + 1)
    if n > 1 and (n - 1) / span < fps:
        fps = (n - 1) / span
    grid = t[0] + np.arange(n) / fps
    k = np.clip(np.searchsorted(t, grid), 1, len(t) - 1) if len(t) > 1 else np.zeros(n, int)
    if len(t) > 1:
        k = np.where(np.abs(t[k - 1] - grid) <= np.abs(t[k] - grid), k - 1, k)
    return np.unique(k), fps


def mission_scene(scn, t: np.ndarray, q: np.ndarray, ee: np.ndarray, picks: np.ndarray) -> ReplayScene:
    """The mission's props (module docstring) at the frames ``picks`` (indices into ``t``): the hub's and the end
    effector's paths, the bottle (its stand, carried from ``scn.grasp_time`` to ``scn.release_time``, then on the
    floor below where it was let go) and the drop area."""
    m = scn.mission
    stand = np.asarray(m["bottle"], float)
    k_release = min(int(np.searchsorted(t, scn.release_time)), len(t) - 1)
    floor = np.array([ee[k_release, 0], ee[k_release, 1], 0.5 * BOTTLE_HEIGHT])
    tp = t[picks]
    bottle = np.where((tp < scn.grasp_time)[:, None], stand,
                      np.where((tp < scn.release_time)[:, None], ee[picks], floor))
    return ReplayScene(paths=(("hub path", q[:, :3], 0x1f77b4), ("end effector path", ee, 0xff7f0e)),
                       bottle=bottle, drop_center=tuple(m["drop_center"]), drop_radius=float(m["drop_radius"]))


class _AnimationFrame:
    """One frame of a :class:`meshcat.animation.Animation`, as meshcat's ``Animation.at_frame`` gives it, for what
    Pinocchio's ``display()`` calls (``viewer[name].set_transform(T)``): a transform becomes a position and a
    quaternion key of the node's clip. The rotation is read as Pinocchio reads it (its columns normalised first,
    so that a mesh's scale, set once on the node, does not enter), several times faster than meshcat's
    ``quaternion_from_matrix``."""

    __slots__ = ("animation", "path", "frame")

    def __init__(self, animation, path, frame: float):
        self.animation, self.path, self.frame = animation, path, frame

    def __getitem__(self, name: str) -> "_AnimationFrame":
        return _AnimationFrame(self.animation, self.path.append(name), self.frame)

    def _clip(self):
        import meshcat.animation

        clips = self.animation.clips
        if self.path not in clips:
            clips[self.path] = meshcat.animation.AnimationClip(fps=self.animation.default_framerate)
        return clips[self.path]

    def set_transform(self, matrix) -> None:
        from pinocchio import Quaternion

        R = matrix[:3, :3]
        clip = self._clip()
        clip.set_property(self.frame, "position", "vector3", matrix[:3, 3].tolist())
        clip.set_property(self.frame, "quaternion", "quaternion",
                          Quaternion(R / np.sqrt(np.einsum("ij,ij->j", R, R))).coeffs().tolist())   # x, y, z, w

    def set_property(self, prop: str, jstype: str, value) -> None:
        self._clip().set_property(self.frame, prop, jstype, value)


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _robot_radius(robot, geom, data, gdata) -> float:
    """The radius of the robot's visuals about the hub at the neutral pose, m (their placements' spread plus
    each primitive's size)."""
    import pinocchio as pin

    q0 = robot.neutral()
    pin.forwardKinematics(robot.model, data, q0)
    pin.updateFramePlacements(robot.model, data)
    pin.updateGeometryPlacements(robot.model, data, geom, gdata)
    hub = data.oMf[robot.body_frame_id].translation
    radius = 0.1
    for obj, oMg in zip(geom.geometryObjects, gdata.oMg):
        g = obj.geometry
        size = 0.0
        for attr in ("radius", "halfLength"):
            size = max(size, float(getattr(g, attr, 0.0)))
        if hasattr(g, "halfSide"):
            size = max(size, float(np.linalg.norm(g.halfSide)))
        radius = max(radius, float(np.linalg.norm(oMg.translation - hub)) + size)
    return radius


def _scene_commands(vis, scene: ReplayScene) -> None:
    """Draw ``scene``'s static props into ``vis`` (paths, drop area, bottle)."""
    import meshcat.geometry as mg

    for k, (name, points, colour) in enumerate(scene.paths):
        pts = np.asarray(points, np.float32)
        step = max(1, -(-len(pts) // PATH_POINTS))
        pts = np.vstack([pts[::step], pts[-1:]])           # a vertex at least every 1/PATH_POINTS of the run
        if len(pts) >= 2:
            vis[f"scene/path{k}"].set_object(mg.Line(mg.PointsGeometry(pts.T.copy()),
                                                     mg.LineBasicMaterial(color=colour, linewidth=2)))
    z_up = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)   # three.js y -> z
    if scene.drop_center is not None:
        node = vis["scene/drop_area"]
        node.set_object(mg.Cylinder(0.004, scene.drop_radius),
                        mg.MeshLambertMaterial(color=0xd62728, opacity=0.45, transparent=True))
        node.set_transform(_translation([*scene.drop_center, 0.002]) @ z_up)
    if scene.bottle is not None:
        node = vis["scene/bottle"]
        node.set_object(mg.Cylinder(BOTTLE_HEIGHT, BOTTLE_RADIUS), mg.MeshLambertMaterial(color=0x2ca02c))
        node.set_transform(_translation(scene.bottle[0]) @ z_up)


def _pack(commands: list[dict]) -> list[str]:
    """Each command as base64 of its MessagePack bytes, as meshcat-server would forward it, but floats in single
    precision; meshcat's typed arrays (``umsgpack.Ext``) become the same MessagePack extension types."""
    import msgpack
    import umsgpack

    def ext(obj):
        if isinstance(obj, umsgpack.Ext):
            return msgpack.ExtType(obj.type, obj.data)
        if isinstance(obj, np.generic):
            return obj.item()
        raise TypeError(f"cannot pack {type(obj).__name__} into a MeshCat command")

    return [base64.b64encode(msgpack.packb(c, use_single_float=True, default=ext)).decode("ascii") for c in commands]


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="uar-pin (uar_pin.scenario.replay3d)">
<title>{title}</title>
<style>
  html, body {{ margin: 0; height: 100%; overflow: hidden; font: 13px system-ui, sans-serif; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #uar-caption {{ position: absolute; left: 8px; top: 8px; padding: 6px 9px; background: rgba(255,255,255,0.82);
                 border-radius: 4px; max-width: 60vw; pointer-events: none; }}
  #uar-caption b {{ font-size: 14px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="uar-caption"><b>{title}</b><br><span id="uar-time">t = 0.00 s</span> of {duration:.2f} s
 &middot; {frames} frames at {fps:.3g} fps<br>drag: orbit &middot; right-drag: pan &middot; wheel: zoom &middot;
 Controls &rarr; Animations: play / pause / time{legend}</div>
<script>
{viewer_js}
</script>
<script>
(function () {{
  "use strict";
  var commands = {commands};
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  function bytes(text) {{
    var raw = atob(text), out = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
    return out;
  }}
  for (var k = 0; k < commands.length; k++) viewer.handle_command_bytearray(bytes(commands[k]));
  viewer.gui.open();
  if (viewer.gui.__folders && viewer.gui.__folders.Scene) viewer.gui.__folders.Scene.close();
  // The camera follows the hub: MeshCat's scene is z-up under a root turned to three.js's y-up axes, and its
  // camera sits in three.js's axes (its parents' turns cancel), as do the orbit controls' target and the offset.
  var THREE = MeshCat.THREE;
  var hub = viewer.scene_tree.find(["meshcat", "scene", "hub"]).object;
  var offset = new THREE.Vector3({offset[0]!r}, {offset[1]!r}, {offset[2]!r});
  var last = null, here = new THREE.Vector3();
  function follow() {{
    hub.updateMatrixWorld(true);
    hub.getWorldPosition(here);
    if (last === null) {{
      viewer.controls.target.copy(here);
      viewer.camera.position.copy(here).add(offset);
      last = new THREE.Vector3();
    }} else {{
      var moved = here.clone().sub(last);
      viewer.controls.target.add(moved);
      viewer.camera.position.add(moved);
    }}
    last.copy(here);
    viewer.controls.update();
    viewer.set_dirty();
  }}
  follow();
  var label = document.getElementById("uar-time");
  function tick() {{
    follow();
    label.textContent = "t = " + viewer.animator.time.toFixed(2) + " s";
    requestAnimationFrame(tick);
  }}
  tick();
  window.uarReplay = {{
    ready: true, viewer: viewer, duration: {duration!r},
    seek: function (t) {{
      viewer.animator.pause();
      viewer.animator.seek(t);
      viewer.animator.display_progress(t);
      follow();
      viewer.render();
    }}
  }};
}})();
</script>
</body>
</html>
"""


def _viewer_js() -> str:
    """The MeshCat viewer's JavaScript, as the ``meshcat`` wheel ships it (three.js, msgpack, dat.GUI inside)."""
    import meshcat

    path = Path(meshcat.viewer_assets_path()).joinpath(*_VIEWER_JS[1:])
    text = path.read_text(encoding="utf-8")
    if "</script" in text.lower():       # would end the inline <script> early
        text = text.replace("</script", "<\\/script").replace("</SCRIPT", "<\\/SCRIPT")
    return text


def replay_html(robot, t, q, scene: ReplayScene | None = None, title: str = "", fps: float = DEFAULT_FPS,
                max_frames: int = MAX_FRAMES, picks: np.ndarray | None = None) -> tuple[str, dict]:
    """The replay page of a run, and its facts (``frames``, ``fps``, ``duration`` s, ``warnings``).

    Parameters
    ----------
    robot : Robot
        The robot flown (its URDF's visuals are drawn, :func:`visual_model`).
    t : ndarray (n,)
        Times of the run, s.
    q : ndarray (n, 6 + joints)
        Configurations on the Euler root (``RolloutResult.q``), m and rad.
    scene : ReplayScene, optional
        Props beside the robot (default: the hub's path); its ``bottle`` has one row per frame (``picks``).
    fps, max_frames :
        Sampling of the animation (:func:`sample_frames`); ignored when ``picks`` is given.
    picks : ndarray of int, optional
        The samples of ``t`` to animate, with ``fps`` their rate (as :func:`sample_frames` returns them).
    """
    with warnings.catch_warnings():     # meshcat imports its server's zmq event loop, deprecated by pyzmq
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        import meshcat.animation
        from pinocchio.visualize import MeshcatVisualizer

    t = np.asarray(t, float)
    q = np.asarray(q, float)
    nq = 6 + robot.joints.count
    if q.ndim != 2 or q.shape != (len(t), nq) or not np.all(np.isfinite(q)):
        raise ReplayError(f"q: shape {q.shape}: expected finite configurations ({len(t)}, {nq}) on the Euler root, "
                          "one per time of t")
    if picks is None:
        picks, fps = sample_frames(t, fps, max_frames)
    if scene is None:
        scene = ReplayScene(paths=(("hub path", q[:, :3], 0x1f77b4),))
    model, to_q = display_model(robot)
    geom, notes = visual_model(robot)
    recorder = CommandRecorder()
    vis = meshcat.Visualizer(window=recorder)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        viz = MeshcatVisualizer(model, None, geom)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName="robot")
    notes += [f"{robot.urdf_source}: {w.message}" for w in caught if "get_image" not in str(w.message)]
    vis["/Background"].set_property("top_color", [0.97, 0.97, 0.98])
    vis["/Background"].set_property("bottom_color", [0.72, 0.76, 0.82])
    _scene_commands(vis, scene)
    data = model.createData()
    radius = _robot_radius(robot, geom, data, geom.createData())
    direction = np.asarray(CAMERA_DIRECTION, float)
    offset = CAMERA_DISTANCE * radius * direction / np.linalg.norm(direction)
    viz.display(to_q(q[picks[0]]))
    vis["scene/hub"].set_transform(_translation(q[picks[0], :3]))      # an empty node the camera follows

    anim = meshcat.animation.Animation(default_framerate=fps)
    for k, i in enumerate(picks):
        frame = _AnimationFrame(anim, vis.path, float((t[i] - t[picks[0]]) * fps))
        viz.viewer = frame                       # Pinocchio's display() writes the placements into the frame
        viz.display(to_q(q[i]))
        frame["scene/hub"].set_transform(_translation(q[i, :3]))
        if scene.bottle is not None:
            frame["scene/bottle"].set_property("position", "vector3", [float(x) for x in scene.bottle[k]])
    viz.viewer = vis
    vis.set_animation(anim, play=True, repetitions=1)
    duration = float(t[picks[-1]] - t[picks[0]])
    legend = ""
    if scene.paths:
        legend = "<br>" + " &middot; ".join(f'<span style="color:#{c:06x}">&#9644;</span> {html.escape(n)}'
                                            for n, _, c in scene.paths)
        if scene.bottle is not None:
            legend += ' &middot; <span style="color:#2ca02c">&#9679;</span> bottle'
        if scene.drop_center is not None:
            legend += ' &middot; <span style="color:#d62728">&#9679;</span> drop area'
    three = [float(offset[0]), float(offset[2]), float(-offset[1])]          # world (x, y, z) -> three.js (x, z, -y)
    commands = "[\n" + ",\n".join(f'"{c}"' for c in _pack(recorder.commands)) + "]"
    page = _PAGE.format(title=html.escape(title or "uar-pin replay"), duration=duration, offset=three,
                        frames=len(picks), fps=fps, legend=legend, viewer_js=_viewer_js(), commands=commands)
    return page, {"frames": len(picks), "fps": fps, "duration": duration, "warnings": tuple(notes)}


def write_replay(path, robot, t, q, scene: ReplayScene | None = None, title: str = "", fps: float = DEFAULT_FPS,
                 max_frames: int = MAX_FRAMES, picks=None, warn=None) -> ReplayInfo:
    """Write the replay page of a run (:func:`replay_html`) to ``path``, whole or not at all.

    ``warn`` receives each warning line (default: printed to stderr as ``uar: warning: ...``).
    """
    start = time.perf_counter()
    page, facts = replay_html(robot, t, q, scene, title, fps, max_frames, picks)
    path = write_atomic(path, page)
    for note in facts["warnings"]:
        (warn or (lambda s: print(f"uar: warning: {s}", file=sys.stderr)))(note)
    return ReplayInfo(path=Path(path), size=path.stat().st_size, frames=facts["frames"], fps=facts["fps"],
                      duration=facts["duration"], seconds=time.perf_counter() - start, warnings=facts["warnings"])


def replay_kinds(replay: str) -> set:
    """The replays ``--replay`` asks for: ``"html"`` -> {"html"}, ``"both"`` -> {"html", "gif"}, ``"none"`` -> {}."""
    if replay not in REPLAY_CHOICES:
        raise ReplayError(f"replay = {replay!r}: expected one of {', '.join(REPLAY_CHOICES)}")
    return {"html", "gif"} if replay == "both" else set() if replay == "none" else {replay}


def write_run_replay(path, result, robot, scn=None, ee=None, title: str = "", fps: float = DEFAULT_FPS,
                     max_frames: int = MAX_FRAMES, warn=None) -> ReplayInfo:
    """The replay of a closed-loop run (``result``: ``.t``, ``.q``): the hub's path and, for a mission scenario
    (``scn.mission``, with ``ee`` the end effector's path (n, 3), m), its bottle and drop area."""
    picks, fps = sample_frames(result.t, fps, max_frames)
    if scn is not None and scn.mission is not None and ee is not None:
        scene = mission_scene(scn, result.t, result.q, ee, picks)
    else:
        scene = ReplayScene(paths=(("hub path", result.q[:, :3], 0x1f77b4),))
    return write_replay(path, robot, result.t, result.q, scene, title, fps, max_frames, picks=picks, warn=warn)

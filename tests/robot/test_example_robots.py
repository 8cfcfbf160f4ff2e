"""The example robots under ``urdf/``: four URDFs and their robot files, checked as files.

Each URDF parses with two readers (yourdfpy, Pinocchio on a free-flyer root)
to the same total mass and passes this project's URDF checks; each robot file
is TOML with exactly the documented keys and names only frames and joints its
URDF has; each rotor layout makes the controlled wrench [F, tau_x, tau_y,
tau_z] (rank 4) and holds the robot at hover, with its arm at q = 0, below
thrust_max / 1.5 on every rotor. These read the files directly (tomllib,
Pinocchio): they check the files, not the loader.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from uar_pin.robot.model import validate_urdf
from uar_pin.robot.params import check_inertia
from uar_pin.robot.rotors import MIXER_ROWS, RotorGeometry, wrench_matrix

from conftest import REPO

EXAMPLES = ("quad_arm1", "x8_arm3", "hex_tilt_arm2", "cad_arm")
# what each example is meant to be: rotors, arm joints, total mass (kg)
EXPECTED = {"quad_arm1": (4, 1, 1.5), "x8_arm3": (8, 3, 5.0), "hex_tilt_arm2": (6, 2, 3.36), "cad_arm": (4, 2, 1.95)}
BASE_CHANNELS = ("x", "y", "z", "yaw", "pitch", "roll")

# the robot-file format: every table's keys (one rotor source: frames, prefix or pose)
ROBOT_KEYS = {"urdf", "hub", "end_effector", "payload_frame", "gravity"}
ROTOR_KEYS = {"spin", "thrust_min", "thrust_max", "drag_to_thrust", "motor_time_constant", "thrust_coefficient"}
ROTOR_SOURCES = {"frames", "prefix", "pose"}
POSE_KEYS = {"position", "axis"}
ARM_KEYS = {"joints", "names", "limit_stiffness", "limit_damping"}
OVERRIDE_KEYS = {"lower", "upper", "effort", "velocity"}
PER_ROTOR = ("thrust_min", "thrust_max", "drag_to_thrust", "motor_time_constant", "thrust_coefficient")


class Example:
    """One example robot: its robot file (parsed), URDF text and Pinocchio model on a free-flyer root."""

    def __init__(self, name: str):
        self.name = name
        self.toml_path = REPO / "urdf" / f"{name}.toml"
        with self.toml_path.open("rb") as fh:
            self.file = tomllib.load(fh)
        self.urdf_path = (self.toml_path.parent / self.file["robot"]["urdf"]).resolve()
        self.text = self.urdf_path.read_text()
        self.model = pin.buildModelFromXML(self.text, pin.JointModelFreeFlyer())

    @property
    def rotors(self) -> dict:
        return self.file["rotors"]

    def frame_names(self) -> list[str]:
        """The URDF's links, as Pinocchio's body frames."""
        return [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]

    def rotor_frames(self) -> list[str] | None:
        """The rotor frames the file names (a list, or the prefix's matches in name order); None for poses."""
        if "frames" in self.rotors:
            return list(self.rotors["frames"])
        if "prefix" in self.rotors:
            return sorted(n for n in self.frame_names() if n.startswith(self.rotors["prefix"]))
        return None

    def per_rotor(self, key: str) -> np.ndarray:
        """A per-rotor value (one for all, or a list) as an (n,) array."""
        value = self.rotors[key]
        n = len(self.rotors["spin"])
        return np.full(n, float(value)) if np.isscalar(value) else np.asarray(value, dtype=float)

    def geometry(self) -> RotorGeometry:
        """Rotor positions (m) and unit thrust axes in the hub's frame at q = 0, from frames or poses."""
        spin = np.asarray(self.rotors["spin"], dtype=float)
        frames = self.rotor_frames()
        if frames is None:
            poses = self.rotors["pose"]
            axes = np.array([p["axis"] for p in poses], dtype=float)
            return RotorGeometry(positions=np.array([p["position"] for p in poses], dtype=float),
                                 axes=axes / np.linalg.norm(axes, axis=1, keepdims=True), spin=spin)
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, pin.neutral(self.model))
        oMb = data.oMf[self.model.getFrameId(self.file["robot"]["hub"])]
        placements = [oMb.actInv(data.oMf[self.model.getFrameId(n)]) for n in frames]
        return RotorGeometry(positions=np.array([M.translation for M in placements]),
                             axes=np.array([M.rotation[:, 2] for M in placements]), spin=spin)

    def wrench(self) -> np.ndarray:
        """6 x n: thrusts (N) -> body wrench at the hub's origin (one drag-to-thrust ratio for every rotor)."""
        c = self.rotors["drag_to_thrust"]
        assert np.isscalar(c), f"{self.name}: wrench_matrix takes one drag-to-thrust ratio"
        return wrench_matrix(self.geometry(), float(c))

    def hover(self) -> tuple[np.ndarray, float, np.ndarray]:
        """Hover thrusts (N), the weight (N) and the CoM (m, hub frame) at q = 0, level.

        The rotors must give the force ``m g e_z`` and the torque ``c x m g e_z``
        about the hub's origin (cancelling gravity at the CoM ``c``); the
        least-norm thrusts that do (``lstsq``; exact: the residual is checked).
        """
        data = self.model.createData()
        q0 = pin.neutral(self.model)
        com = pin.centerOfMass(self.model, data, q0)   # world = hub frame at q = 0 (identity root)
        weight = pin.computeTotalMass(self.model) * float(self.file["robot"]["gravity"])
        need = np.concatenate([[0.0, 0.0, weight], np.cross(com, [0.0, 0.0, weight])])
        W = self.wrench()
        f, *_ = np.linalg.lstsq(W, need, rcond=None)
        np.testing.assert_allclose(W @ f, need, rtol=0, atol=1e-9 * weight, err_msg=f"{self.name}: no hover")
        return f, weight, com


@pytest.fixture(scope="module", params=EXAMPLES)
def ex(request) -> Example:
    return Example(request.param)


def _movable_chain(ex: Example) -> list[str]:
    """The URDF's non-fixed joints from the hub outwards (asserting they form one chain)."""
    model = ex.model
    joints = [model.names[j] for j in range(2, model.njoints)]   # 0: universe, 1: the free flyer
    for j in range(2, model.njoints):
        assert model.parents[j] == j - 1, f"{ex.name}: joint {model.names[j]!r} is not on one chain from the hub"
    return joints


def test_both_parsers_read_the_same_robot(ex):
    """yourdfpy and Pinocchio agree on the links and the total mass; this project's URDF checks pass."""
    summary = validate_urdf(ex.text, ex.urdf_path.name, require_uar=False)
    urdf = yourdfpy.URDF.load(str(ex.urdf_path), build_scene_graph=True, load_meshes=False)
    links = {link.name: link for link in urdf.robot.links}
    mass = sum(link.inertial.mass for link in links.values() if link.inertial is not None)
    n_rotors, n_joints, expected_mass = EXPECTED[ex.name]
    assert mass == pytest.approx(pin.computeTotalMass(ex.model), rel=1e-12)
    assert mass == pytest.approx(expected_mass, rel=1e-12)
    assert sum(summary.link_masses.values()) == pytest.approx(mass, rel=1e-12)
    assert summary.root_link == ex.file["robot"]["hub"] == urdf.base_link
    assert set(links) == set(ex.frame_names())
    assert ex.model.nq == 7 + n_joints and ex.model.nv == 6 + n_joints


def test_inertias_and_limits_are_physical(ex):
    """Every mass > 0 with a positive-definite inertia obeying the triangle inequality; every joint fully limited."""
    urdf = yourdfpy.URDF.load(str(ex.urdf_path), build_scene_graph=False, load_meshes=False)
    for link in urdf.robot.links:
        if link.inertial is None:
            continue
        assert link.inertial.mass > 0.0, link.name
        moments = np.linalg.eigvalsh(link.inertial.inertia)
        assert check_inertia(moments) is None, f"{ex.name} {link.name}: principal moments {moments}"
    for joint in urdf.robot.joints:
        if joint.type == "fixed":
            continue
        assert joint.type == "revolute", joint.name
        lim = joint.limit
        assert lim is not None and lim.lower < 0.0 < lim.upper <= math.pi, joint.name
        assert lim.effort > 0.0 and lim.velocity > 0.0, joint.name


def test_cad_style_urdf_is_cad_style():
    """Root not base_link, every inertia in a rotated frame, absent package:// meshes, no rotor frames."""
    ex = Example("cad_arm")
    urdf = yourdfpy.URDF.load(str(ex.urdf_path), build_scene_graph=False, load_meshes=False)
    assert urdf.base_link != "base_link"
    inertials = [link.inertial for link in urdf.robot.links if link.inertial is not None]
    assert len(inertials) == 4
    for inertial in inertials:
        assert not np.allclose(inertial.origin[:3, :3], np.eye(3)), "expected an inertia in a rotated frame"
    meshes = [g.geometry.mesh.filename for link in urdf.robot.links for g in link.visuals + link.collisions]
    assert meshes and all(m.startswith("package://my_uav_description/meshes/") and m.endswith(".STL")
                          for m in meshes)
    assert not (REPO / "urdf" / "meshes").exists() and not (REPO / "my_uav_description").exists()
    assert not any("rotor" in n.lower() or "prop" in n.lower() for n in ex.frame_names())
    assert "pose" in ex.rotors


def test_robot_file_has_exactly_the_documented_keys(ex):
    f = ex.file
    assert set(f) == {"robot", "rotors", "arm"}
    assert set(f["robot"]) == ROBOT_KEYS
    sources = set(f["rotors"]) & ROTOR_SOURCES
    assert len(sources) == 1, f"{ex.name}: rotor sources {sources}: expected one of {ROTOR_SOURCES}"
    assert set(f["rotors"]) == ROTOR_KEYS | sources
    if "pose" in f["rotors"]:
        for pose in f["rotors"]["pose"]:
            assert set(pose) == POSE_KEYS
            assert len(pose["position"]) == len(pose["axis"]) == 3
    assert ARM_KEYS <= set(f["arm"]) <= ARM_KEYS | {"override", "tuning", "mission"}
    for joint, table in f["arm"].get("override", {}).items():
        assert joint in f["arm"]["joints"] and set(table) <= OVERRIDE_KEYS, joint
    assert isinstance(f["robot"]["urdf"], str) and f["robot"]["gravity"] == 9.81
    # one value for every rotor or one per rotor
    n = len(f["rotors"]["spin"])
    for key in PER_ROTOR:
        assert ex.per_rotor(key).shape == (n,), key
    assert len(f["arm"]["names"]) == len(f["arm"]["joints"])


def test_every_name_in_the_robot_file_is_in_the_urdf(ex):
    """Hub, tool and payload frames, rotor frames and arm joints exist; the arm is every movable joint, in order."""
    frames = set(ex.frame_names())
    robot = ex.file["robot"]
    for key in ("hub", "end_effector", "payload_frame"):
        assert robot[key] in frames, f"{ex.name}: {key} = {robot[key]!r} is not a frame of {ex.urdf_path.name}"
    rotor_frames = ex.rotor_frames()
    n_rotors, n_joints, _ = EXPECTED[ex.name]
    if rotor_frames is not None:
        assert set(rotor_frames) <= frames and len(set(rotor_frames)) == len(rotor_frames) == n_rotors
        if "prefix" in ex.rotors:   # no joint frame shares the prefix (a prefix names links only)
            assert not [f.name for f in ex.model.frames
                        if f.name.startswith(ex.rotors["prefix"]) and f.type != pin.FrameType.BODY]
    else:
        assert len(ex.rotors["pose"]) == n_rotors
    assert len(ex.rotors["spin"]) == n_rotors
    assert ex.file["arm"]["joints"] == _movable_chain(ex)
    assert len(ex.file["arm"]["joints"]) == n_joints
    names = ex.file["arm"]["names"]
    assert len(set(names)) == len(names) and not set(names) & set(BASE_CHANNELS)
    # the payload frame is on the arm: carried by its last joint
    fid = ex.model.getFrameId(robot["payload_frame"])
    assert ex.model.frames[fid].parentJoint == ex.model.njoints - 1


def test_rotor_layout_makes_the_controlled_wrench(ex):
    """[F, tau_x, tau_y, tau_z] has rank 4 (wrench_matrix); half the spins each way for the flat layouts."""
    geo = ex.geometry()
    W = ex.wrench()
    assert np.linalg.matrix_rank(W[list(MIXER_ROWS)], tol=1e-9) == 4
    np.testing.assert_allclose(np.linalg.norm(geo.axes, axis=1), 1.0, rtol=0, atol=1e-12)
    assert sorted(set(geo.spin)) == [-1.0, 1.0] and geo.spin.sum() == 0
    # no two rotors at one place (coaxial rotors share an axis, not a position)
    d = np.linalg.norm(geo.positions[:, None] - geo.positions[None], axis=2)
    assert d[~np.eye(len(d), dtype=bool)].min() > 0.1


def test_hover_thrust_within_the_limits(ex):
    """Hover (arm at q = 0) below thrust_max / 1.5 on every rotor; thrust-to-weight about 2."""
    f, weight, _ = ex.hover()
    assert np.all(f >= ex.per_rotor("thrust_min"))
    assert np.all(f < ex.per_rotor("thrust_max") / 1.5), f"{ex.name}: hover {f} N"
    lift = ex.geometry().axes[:, 2] @ ex.per_rotor("thrust_max")
    assert 1.8 < lift / weight < 2.3, f"{ex.name}: thrust-to-weight {lift / weight:.2f}"


def test_tilted_hexarotor():
    """+-20 deg alternately about the radial arm: lateral thrusts cancel, hover needs weight / (6 cos 20 deg).

    The six tilted rotors also make the full 6-D wrench (the layout is fully
    actuated), and each one's yaw lever l sin 20 deg adds to its drag moment.
    """
    ex = Example("hex_tilt_arm2")
    geo = ex.geometry()
    tilt = np.radians(20.0)
    np.testing.assert_allclose(geo.axes[:, 2], np.cos(tilt), rtol=0, atol=1e-12)
    azimuth = np.arctan2(geo.positions[:, 1], geo.positions[:, 0])
    tangent = np.stack([-np.sin(azimuth), np.cos(azimuth), np.zeros(6)], axis=1)
    radial = np.stack([np.cos(azimuth), np.sin(azimuth), np.zeros(6)], axis=1)
    np.testing.assert_allclose(np.sum(geo.axes * radial, axis=1), 0.0, rtol=0, atol=1e-12)   # tilt about the arm
    np.testing.assert_allclose(np.sum(geo.axes * tangent, axis=1), -np.sin(tilt) * np.array([1, -1] * 3),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(geo.axes.sum(axis=0)[:2], 0.0, rtol=0, atol=1e-12)
    f, weight, _ = ex.hover()
    np.testing.assert_allclose(f, weight / (6 * np.cos(tilt)), rtol=1e-9, atol=0)
    W = ex.wrench()
    assert np.linalg.matrix_rank(W, tol=1e-9) == 6
    yaw = W[5]   # N m of yaw per newton: the tilt's lever and the drag moment have one sign on each rotor
    lever = np.cross(geo.positions, geo.axes)[:, 2]
    assert np.all(np.sign(lever) == geo.spin) and np.all(np.abs(yaw) > np.abs(lever))


@pytest.mark.parametrize("name", [n for n in EXAMPLES if n != "cad_arm"])   # cad_arm's props are in its meshes
def test_props_do_not_touch(name):
    """Rotor discs (the largest cylinder drawn on each rotor frame) clear each other by 2 cm, coaxial ones by 10 cm.

    Conservative for the tilted rotors: a disc's horizontal reach is taken as its full radius.
    """
    ex = Example(name)
    frames = ex.rotor_frames()
    urdf = yourdfpy.URDF.load(str(ex.urdf_path), build_scene_graph=False, load_meshes=False)
    links = {link.name: link for link in urdf.robot.links}
    radius = [max(v.geometry.cylinder.radius for v in links[n].visuals if v.geometry.cylinder is not None)
              for n in frames]
    geo = ex.geometry()
    for i in range(len(frames)):
        for j in range(i + 1, len(frames)):
            apart = np.linalg.norm(geo.positions[i, :2] - geo.positions[j, :2])
            above = abs(geo.positions[i, 2] - geo.positions[j, 2])
            assert apart > radius[i] + radius[j] + 0.02 or (apart < 1e-9 and above > 0.1), (
                f"{name}: {frames[i]} and {frames[j]} are {apart:.3f} m apart, {above:.3f} m one above the other")

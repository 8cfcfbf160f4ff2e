"""The 3D replay page (uar_pin.scenario.replay3d): what it draws, that its animation is the run, that it is one file.

The page in a real browser: tests/scenario/test_replay_browser.py.
"""

from __future__ import annotations

import base64
import re
import xml.etree.ElementTree as ET

import msgpack
import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from conftest import REPO, assert_rel
from uar_pin.scenario.replay3d import (DISC_FILL, ReplayError, ReplayScene, _equivalent_box, mission_scene,
                                       replay_html, sample_frames, visual_model, write_replay)

ERRORS: dict[str, float] = {}
F32 = 2e-7   # relative: the page stores floats in single precision (2^-23 ~ 1.2e-7)


@pytest.fixture(scope="module")
def paper():
    return uar_pin.load_robot()


@pytest.fixture(scope="module")
def cad():
    return uar_pin.load_robot(robot_file=REPO / "urdf" / "cad_arm.toml")


def _commands(page: str) -> list[dict]:
    """The MeshCat commands a page hands to the viewer, decoded."""
    block = re.search(r"var commands = \[(.*?)\];", page, re.S).group(1)
    return [msgpack.unpackb(base64.b64decode(s), strict_map_key=False, ext_hook=lambda code, data: (code, data))
            for s in re.findall(r'"([A-Za-z0-9+/=]+)"', block)]


def _run(robot, rng, seconds=2.0, dt=0.01):
    """A seeded random motion on the Euler root: hub moving and turning, every joint within its limits."""
    t = np.arange(0.0, seconds + dt / 2, dt)
    n, nj = len(t), robot.joints.count
    q = np.zeros((n, 6 + nj))
    a = rng.uniform(0.2, 1.0, 6 + nj)
    w = rng.uniform(0.5, 3.0, 6 + nj)
    q[:, :6] = a[:6] * np.sin(w[:6] * t[:, None])
    q[:, 2] += 1.0
    mid, half = (robot.joints.lower + robot.joints.upper) / 2, (robot.joints.upper - robot.joints.lower) / 2
    q[:, 6:] = mid + 0.8 * half * np.sin(w[6:] * t[:, None])
    return t, q


def test_the_visuals_are_the_urdfs(paper):
    """One geometry per URDF <visual> of the paper's robot, primitives as the URDF gives them; nothing to warn."""
    geom, notes = visual_model(paper)
    visuals = ET.fromstring(paper.urdf_text).findall("link/visual")
    assert geom.ngeoms == len(visuals) and not notes
    kinds = sorted(type(g.geometry).__name__ for g in geom.geometryObjects)
    assert kinds == sorted({"box": "Box", "cylinder": "Cylinder", "sphere": "Sphere"}[v.find("geometry")[0].tag]
                           for v in visuals)


def test_missing_meshes_become_inertia_boxes_with_a_warning_and_pose_rotors_discs(cad):
    """cad_arm: its four package:// meshes are not shipped -> four boxes, each named in a warning; its rotors are
    poses in the robot file -> one disc per rotor, coloured by spin, that do not overlap."""
    geom, notes = visual_model(cad)
    assert len(notes) == 4 and all("not found: the replay draws its inertia box" in n for n in notes)
    assert all(re.search(r"mesh 'package://my_uav_description/meshes/\w+\.STL'", n) for n in notes)
    boxes = [g for g in geom.geometryObjects if type(g.geometry).__name__ == "Box"]
    discs = [g for g in geom.geometryObjects if g.name.startswith("rotor_disc_")]
    assert len(boxes) == 4 and len(discs) == cad.rotors.count
    data = cad.model.createData()
    gdata = geom.createData()
    pin.forwardKinematics(cad.model, data, cad.neutral())
    pin.updateGeometryPlacements(cad.model, data, geom, gdata)
    hub = data.oMf[cad.body_frame_id]
    centres = np.array([hub.actInv(gdata.oMg[geom.getGeometryId(d.name)]).translation for d in discs])
    assert_rel(centres, cad.rotors.geometry.positions, 1e-12, "disc centres vs the robot file's poses")
    radius = discs[0].geometry.radius
    gaps = [np.linalg.norm(centres[i] - centres[j]) for i in range(len(discs)) for j in range(i)]
    assert 2 * radius <= min(gaps) and radius == pytest.approx(DISC_FILL * min(gaps))
    spins = [tuple(d.meshColor) for d in discs]
    assert spins[0] == spins[2] != spins[1] == spins[3]          # cad_arm.toml: spin = [1, -1, 1, -1]


def test_the_inertia_box_has_the_links_inertia(rng):
    """The box drawn for a missing mesh is the uniform box with the link's mass and inertia (seeded random boxes,
    turned by random rpy, relative 1e-12)."""
    worst = 0.0
    for _ in range(50):
        m, dims = float(rng.uniform(0.05, 3.0)), rng.uniform(0.006, 0.5, 3)
        rpy = rng.uniform(-np.pi, np.pi, 3)
        R = pin.rpy.rpyToMatrix(*rpy)
        I_box = m / 12 * np.diag([dims[1] ** 2 + dims[2] ** 2, dims[0] ** 2 + dims[2] ** 2, dims[0] ** 2 + dims[1] ** 2])
        I = (R @ I_box @ R.T).tolist()
        el = ET.fromstring(f'<inertial><origin xyz="0.1 0.2 0.3" rpy="0 0 0"/><mass value="{m!r}"/><inertia '
                           f'ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" iyy="{I[1][1]!r}" iyz="{I[1][2]!r}" '
                           f'izz="{I[2][2]!r}"/></inertial>')
        size, xyz, rpy_out = _equivalent_box(el)
        R_out = pin.rpy.rpyToMatrix(*rpy_out)
        I_out = R_out @ (m / 12 * np.diag([size[1] ** 2 + size[2] ** 2, size[0] ** 2 + size[2] ** 2,
                                           size[0] ** 2 + size[1] ** 2])) @ R_out.T
        worst = max(worst, assert_rel(I_out, I, 1e-12, "inertia box"))
        assert np.allclose(xyz, [0.1, 0.2, 0.3]) and sorted(size) == pytest.approx(sorted(dims), rel=1e-9)
    ERRORS["replay: inertia box vs link inertia"] = worst
    assert _equivalent_box(ET.fromstring('<inertial><mass value="0"/></inertial>')) is None


def test_a_mesh_that_is_there_is_drawn_from_its_file(tmp_path, paper):
    """A URDF naming an STL as package://PKG/... (the URDF inside PKG/urdf/) is drawn from that file, resolved as
    the robot loader resolves it."""
    pkg = tmp_path / "mypkg"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "urdf").mkdir()
    (pkg / "meshes" / "hub.stl").write_text(
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\nvertex 0 0.1 0\nendloop\nendfacet\n"
        "endsolid t\n")
    text = paper.urdf_text.replace('<geometry><box size="0.2 0.2 0.08"/></geometry>',
                                   '<geometry><mesh filename="package://mypkg/meshes/hub.stl"/></geometry>', 1)
    assert text != paper.urdf_text
    urdf = pkg / "urdf" / "robot.urdf"
    urdf.write_text(text)
    robot = uar_pin.load_robot(urdf_path=urdf)
    geom, notes = visual_model(robot)
    assert not notes
    meshes = [g for g in geom.geometryObjects if g.meshPath.lower().endswith(".stl")]
    assert [g.meshPath for g in meshes] == [str((pkg / "meshes" / "hub.stl").resolve())]
    page, _ = replay_html(robot, *_run(robot, np.random.default_rng(1), 0.2))
    objects = [c for c in _commands(page) if c["type"] == "set_object" and "/robot/visuals/" in c["path"]]
    meshfiles = [c["object"]["geometries"][0] for c in objects if c["object"]["geometries"][0]["type"] == "_meshfile"]
    assert len(meshfiles) == 1 and meshfiles[0]["format"] == "stl" and b"vertex 0.1 0 0" in meshfiles[0]["data"][1]


def test_sampling_is_the_frame_rate_capped():
    t = np.arange(0.0, 50.0 + 5e-4, 1e-3)
    k, fps = sample_frames(t, 25.0, 1500)
    assert fps == 25.0 and len(k) == 1251 and np.allclose(t[k], np.arange(1251) / 25.0, atol=5e-4)
    k, fps = sample_frames(t, 25.0, 101)
    assert len(k) == 101 and fps == pytest.approx(2.0) and t[k[-1]] == pytest.approx(50.0)
    k, fps = sample_frames(np.array([0.0]), 25.0)
    assert list(k) == [0]
    with pytest.raises(ReplayError, match="fps"):
        sample_frames(t, 0.0)


@pytest.mark.parametrize("name", ["uar", "quad_arm1", "x8_arm3"])
def test_the_animation_is_the_run(name, rng):
    """Every visual's keyframes are Pinocchio's placements of it at the sampled configurations (float32), at the
    sampled times; the camera's anchor follows the hub. The paper's robot and two example robots."""
    robot = uar_pin.load_robot() if name == "uar" else uar_pin.load_robot(robot_file=REPO / "urdf" / f"{name}.toml")
    t, q = _run(robot, rng)
    page, facts = replay_html(robot, t, q, fps=20.0)
    k, fps = sample_frames(t, 20.0)
    assert facts["frames"] == len(k) and facts["fps"] == fps
    commands = _commands(page)
    anim = [c for c in commands if c["type"] == "set_animation"]
    assert len(anim) == 1
    tracks = {a["path"]: {tr["name"]: tr for tr in a["clip"]["tracks"]} for a in anim[0]["animations"]}
    geom, _ = visual_model(robot)
    data, gdata = robot.model.createData(), geom.createData()
    worst = 0.0
    for obj in geom.geometryObjects:
        tr = tracks[f"/meshcat/robot/visuals/{obj.name}"]
        times = np.array([key["time"] for key in tr[".position"]["keys"]]) / anim[0]["animations"][0]["clip"]["fps"]
        assert_rel(times, t[k] - t[0], 1e-6, "key times")
        pos = np.array([key["value"] for key in tr[".position"]["keys"]])
        quat = np.array([key["value"] for key in tr[".quaternion"]["keys"]])
        for j, i in enumerate(k[::7]):
            pin.forwardKinematics(robot.model, data, q[i])
            pin.updateGeometryPlacements(robot.model, data, geom, gdata)
            M = gdata.oMg[geom.getGeometryId(obj.name)]
            worst = max(worst, assert_rel(pos[7 * j], M.translation, F32 * 10, f"{obj.name} position"))
            Rq = pin.Quaternion(*np.roll(quat[7 * j], 1)).normalized().toRotationMatrix()   # stored x, y, z, w
            worst = max(worst, assert_rel(Rq, M.rotation, F32 * 10, f"{obj.name} rotation"))
    hub = np.array([key["value"] for key in tracks["/meshcat/scene/hub"][".position"]["keys"]])
    assert_rel(hub, q[k, :3], F32 * 10, "camera anchor")
    ERRORS[f"replay {name}: keyframes vs pinocchio placements"] = worst


def test_mission_props():
    """The bottle stands, is carried by the payload frame from the grasp to the release, then lies below where it
    was let go; the drop area is the mission's."""
    class Scn:
        mission = {"bottle": [2.0, 0.0, 0.8], "drop_center": [2.0, 2.0], "drop_radius": 0.3}
        grasp_time, release_time = 1.0, 2.0

    t = np.linspace(0.0, 3.0, 301)
    q = np.zeros((301, 8))
    ee = np.c_[t, 2 * t, 1 + t]
    picks, _ = sample_frames(t, 10.0)
    scene = mission_scene(Scn, t, q, ee, picks)
    tp = t[picks]
    assert np.allclose(scene.bottle[tp < 1.0], [2.0, 0.0, 0.8])
    held = (tp >= 1.0) & (tp < 2.0)
    assert np.allclose(scene.bottle[held], ee[picks][held])
    assert np.allclose(scene.bottle[tp >= 2.0][:, :2], ee[200, :2]) and np.all(scene.bottle[tp >= 2.0][:, 2] < 0.1)
    assert scene.drop_center == (2.0, 2.0) and scene.drop_radius == 0.3


def test_the_page_is_one_file_that_needs_nothing_else(tmp_path, paper, rng):
    """No script, style, image or frame from elsewhere (no src/href at all, no http/https/file URL in an attribute);
    the viewer's JavaScript is inside; written whole (no temporary file left)."""
    t, q = _run(paper, rng, 1.0)
    info = write_replay(tmp_path / "replay.html", paper, t, q, ReplayScene(paths=(("hub", q[:, :3], 0x0000ff),)),
                        title="a <test> & more")
    page = info.path.read_text()
    assert info.size == len(page.encode()) and list(tmp_path.iterdir()) == [info.path]
    assert not re.search(r"""\s(src|href)\s*=""", page, re.I)
    assert "<title>a &lt;test&gt; &amp; more</title>" in page
    assert "MeshCat.Viewer" in page and "window.uarReplay" in page and len(page) > 500_000


def test_bad_configurations_are_one_line(paper):
    t = np.linspace(0, 1, 11)
    with pytest.raises(ReplayError, match=r"q: shape \(11, 7\): expected finite configurations \(11, 8\)"):
        replay_html(paper, t, np.zeros((11, 7)))
    q = np.zeros((11, 8))
    q[3, 0] = np.nan
    with pytest.raises(ReplayError, match="expected finite"):
        replay_html(paper, t, q)


def test_the_free_flyer_root_draws_the_same_flight(rng):
    """The run's Euler configurations shown on a free-flyer robot (quaternion root): the same keyframes as on the
    Euler root (single precision)."""
    euler, ff = uar_pin.load_robot(), uar_pin.load_robot(root="freeflyer")
    t, q = _run(euler, rng, 1.0)

    def keys(robot):
        anim = next(c for c in _commands(replay_html(robot, t, q)[0]) if c["type"] == "set_animation")
        return {(a["path"], tr["name"]): np.array([k["value"] for k in tr["keys"]])
                for a in anim["animations"] for tr in a["clip"]["tracks"]}

    a, b = keys(euler), keys(ff)
    assert a.keys() == b.keys() and len(a) > 20
    for (path, name), pa in a.items():
        pb = b[path, name]
        if name == ".quaternion":        # q and -q are one rotation
            assert np.all(np.abs(np.abs(np.sum(pa * pb, axis=1)) - 1.0) < 1e-6), path
        else:
            assert_rel(pb, pa, F32 * 10, f"{path} {name}")


def test_the_command_line_offers_the_replays_there_are():
    from uar_pin import cli
    from uar_pin.scenario.replay3d import REPLAY_CHOICES, replay_kinds

    assert cli._REPLAYS == REPLAY_CHOICES
    assert [sorted(replay_kinds(r)) for r in REPLAY_CHOICES] == [["html"], ["gif"], ["gif", "html"], []]
    with pytest.raises(ReplayError, match="replay = 'mp4': expected one of html, gif, both, none"):
        replay_kinds("mp4")

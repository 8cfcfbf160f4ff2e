"""Meshes a URDF references: which of them are missing (``uar model --check`` warns; dynamics do not need them).

Resolution rules (the ones a ROS-free user's folder layout allows):

* ``package://PKG/path``: ``DIR/PKG/path`` for ``DIR`` the URDF's folder or any of its parents, or ``DIR/path``
  where ``DIR`` is such a folder named ``PKG`` (the URDF inside its package, e.g. ``PKG/urdf/robot.urdf``);
* ``file:///abs/path`` and absolute paths: as they are;
* any other path: relative to the URDF's folder.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

__all__ = ["mesh_references", "resolve_mesh", "missing_meshes"]


def mesh_references(text: str) -> list[tuple[str, str]]:
    """``(filename, where)`` of every ``<mesh filename="...">`` of URDF ``text``; ``where`` names its link and
    element, e.g. ``<link name="arm"><visual>``. Text that is not XML has none (the URDF check reports it)."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return []
    out = []
    for link in root.findall("link"):
        for kind in ("visual", "collision"):
            for el in link.findall(kind):
                for mesh in el.iter("mesh"):
                    name = mesh.get("filename")
                    if name:
                        out.append((name, f'<link name="{link.get("name")}"><{kind}>'))
    return out


def resolve_mesh(filename: str, urdf_path: str | Path | None) -> list[Path]:
    """The paths where ``filename`` may be, in the order they are tried (module docstring).

    ``urdf_path``: the URDF's file (None: a URDF without a file; relative paths are then taken from the
    working directory).
    """
    folder = Path(urdf_path).resolve().parent if urdf_path is not None else Path.cwd()
    dirs = [folder, *folder.parents]
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        return [d / pkg / rest for d in dirs] + [d / rest for d in dirs if d.name == pkg]
    if filename.startswith("file://"):
        return [Path(filename[len("file://"):])]
    path = Path(filename)
    return [path if path.is_absolute() else folder / path]


def missing_meshes(text: str, urdf_path: str | Path | None) -> list[tuple[str, str]]:
    """``(filename, where)`` of every mesh of URDF ``text`` found at none of its candidate paths."""
    return [(name, where) for name, where in mesh_references(text)
            if not any(p.is_file() for p in resolve_mesh(name, urdf_path))]

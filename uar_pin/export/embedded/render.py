"""The one renderer of the embedded library's templates (package data, ``templates/*.in``).

The hand-written C and Make of the library are template files shipped inside the package
(``uar_pin/export/embedded/templates/``: ``uar_ctrl.h.in``, ``uar_ctrl.c.in``, ``Makefile.in``), found with
:mod:`importlib.resources` -- never through a repository path -- and filled by :func:`render`. A placeholder
is ``@NAME@`` (upper case, digits, ``_``); a placeholder alone on its line takes a value of several lines,
each indented as the placeholder is (``@CASE_RULE@``: the statements of
:meth:`uar_pin.control.schedule.LoopSchedule.case_index_c`).
"""

from __future__ import annotations

import re
from importlib import resources

__all__ = ["TEMPLATES", "template_text", "render"]

TEMPLATES = ("uar_ctrl.h.in", "uar_ctrl.c.in", "Makefile.in")   # the files of templates/, by output file + ".in"
_PLACEHOLDER = re.compile(r"@([A-Z0-9_]+)@")
# one pass: a placeholder alone on its line (indent, name), or anywhere (name)
_FILL = re.compile(r"^(?P<indent>[ \t]*)@(?P<alone>[A-Z0-9_]+)@[ \t]*$|@(?P<inline>[A-Z0-9_]+)@", re.MULTILINE)


def template_text(name: str) -> str:
    """The text of the template ``name`` (one of :data:`TEMPLATES`), read from the package's data.

    Raises
    ------
    ValueError
        ``name`` is not one of :data:`TEMPLATES`.
    """
    if name not in TEMPLATES:
        raise ValueError(f"template = {name!r}: expected one of {TEMPLATES}")
    return resources.files(__package__).joinpath("templates", name).read_text(encoding="utf-8")


def render(name: str, values: dict) -> str:
    """The template ``name`` with every ``@NAME@`` replaced by ``str(values[NAME])``.

    Parameters
    ----------
    name : str
        One of :data:`TEMPLATES`.
    values : dict
        Placeholder name -> value; names the template does not use are ignored (one dict serves every
        template of the library).

    Returns
    -------
    str
        The filled text. A placeholder alone on its line is replaced line by line, each line of the value
        indented as the placeholder was; others are replaced in place.

    Raises
    ------
    ValueError
        A placeholder of the template has no value.
    """
    text = template_text(name)
    missing = sorted(set(_PLACEHOLDER.findall(text)) - set(values))
    if missing:
        raise ValueError(f"{name}: placeholders without a value: {missing}")

    def fill(m: re.Match) -> str:
        if m.group("inline"):
            return str(values[m.group("inline")])
        indent = m.group("indent")
        return "\n".join(indent + line if line else line for line in str(values[m.group("alone")]).split("\n"))

    return _FILL.sub(fill, text)

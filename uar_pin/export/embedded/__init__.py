"""The embedded controller library (``uar codegen --embedded``); see :mod:`.library`."""

from .library import *  # noqa: F401,F403
from .library import __all__  # noqa: F401

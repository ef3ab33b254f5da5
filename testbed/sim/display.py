"""Whether pybullet's GUI can open a window here, checked before it tries (no pybullet import).

On Linux pybullet's GUI is an X11 window; when the X server cannot be reached pybullet ends the
whole process from C ("cannot connect to X server"), with no exception to catch, so a run's
folder would stay marked ``running``. :func:`require_display` refuses first, with one line.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

from hybridslam.errors import ConfigError

__all__ = ["require_display"]


def require_display(key: str = "sim.gui") -> None:
    """Refuse to open pybullet's GUI where it cannot open a window (see the module docstring):
    on Linux ``DISPLAY`` must be set and, where libX11 is found, ``XOpenDisplay`` must succeed.
    Other systems are not checked. Raises :class:`ConfigError` naming ``key`` and what is
    missing."""
    if not sys.platform.startswith("linux"):
        return
    display = os.environ.get("DISPLAY", "")
    if not display:
        wayland = (" (WAYLAND_DISPLAY is set, but pybullet's GUI is an X11 window: it needs "
                   "XWayland's DISPLAY)" if os.environ.get("WAYLAND_DISPLAY") else "")
        raise ConfigError(f"{key}=true opens a window, but there is no display: DISPLAY is not "
                          f"set{wayland}; run without {key}=true, or under xvfb-run")
    name = ctypes.util.find_library("X11")
    if name is None:
        return  # cannot probe; let pybullet try
    try:
        xlib = ctypes.CDLL(name)
        xlib.XOpenDisplay.restype = ctypes.c_void_p
        xlib.XOpenDisplay.argtypes = [ctypes.c_char_p]
        xlib.XCloseDisplay.argtypes = [ctypes.c_void_p]
    except (OSError, AttributeError):
        return
    handle = xlib.XOpenDisplay(display.encode())
    if not handle:
        raise ConfigError(f"{key}=true opens a window, but the X server of DISPLAY={display!r} "
                          f"cannot be reached; run without {key}=true, or under xvfb-run")
    xlib.XCloseDisplay(handle)

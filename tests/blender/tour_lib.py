"""What the viewport tours (viewport_tour.py, viewport_checks_tour.py, viewport_edit_tour.py) share, inside a
Blender window under Xvfb: screenshots, the largest 3D view, redraws, the process's RSS and the viewport's
live states."""

import subprocess

import bpy


def screenshot(path):
    """The whole X root window as a PNG at ``path`` (ImageMagick's ``import``); returns the path."""
    subprocess.run(["import", "-window", "root", path], check=False)
    return path


def view3d():
    """(area, window region, space) of the largest 3D view."""
    area = max((a for a in bpy.context.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height)
    region = next(r for r in area.regions if r.type == "WINDOW")
    return area, region, area.spaces.active


def redraw():
    """Tag every area and draw the window once."""
    for a in bpy.context.screen.areas:
        a.tag_redraw()
    bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)


def rss_mb():
    """This process's resident memory in MB (/proc/self/status)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return None


def states():
    """The live Rendered-viewport states of the add-on."""
    from stbvh_render import viewport
    return list(viewport._STATES)

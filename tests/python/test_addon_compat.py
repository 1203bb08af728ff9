"""Only ``stbvh_render/compat.py`` may branch on the Blender version (issue 18 item 4).

Pure Python (no Blender): every module of the add-on is parsed with ``ast``; the test fails if a module
other than compat.py reads ``bpy.app.version`` or touches one of the attributes that differ between
Blender 3.4 and 4.x/5.x (by attribute access, ``hasattr`` or ``getattr``), or names an engine id that
differs between versions.
"""

import ast
import pathlib

ADDON = pathlib.Path(__file__).resolve().parents[2] / "addon" / "stbvh_render"

#: Attributes that exist in some of the supported Blender versions only (see compat.py's docstrings).
VERSIONED_ATTRIBUTES = {
    "calc_normals_split", "use_auto_smooth", "auto_smooth_angle", "calc_loop_triangles",
    "motion_blur_position", "color_attributes", "render_color_index", "vertex_colors",
    "has_custom_normals", "texspace_location", "texspace_size", "focus_subtarget", "spread",
    "exposure", "normalize", "factor_mode", "error_set", "is_muted",
}
#: ``corner_normals`` is both Blender's 4.1 mesh attribute and the add-on's own MeshArrays field; only
#: the probes (hasattr/getattr) and ``<mesh>.corner_normals.foreach_get`` are Blender's.
PROBE_ONLY = {"corner_normals", "visible_camera", "use_motion_blur"}
VERSIONED_STRINGS = {"BLENDER_EEVEE_NEXT"}


def _modules():
    for path in sorted(ADDON.rglob("*.py")):
        if path.name != "compat.py":
            yield path


def _is_compat(value):
    """``compat.<name>``: a call of compat's own function of that name."""
    return isinstance(value, ast.Name) and value.id == "compat"


def _offences(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    out = []
    for node in ast.walk(tree):
        where = "%s:%d" % (path.relative_to(ADDON), getattr(node, "lineno", 0))
        if isinstance(node, ast.Attribute):
            if node.attr == "version" and isinstance(node.value, ast.Attribute) and node.value.attr == "app":
                out.append("%s reads bpy.app.version" % where)
            elif node.attr in VERSIONED_ATTRIBUTES and not _is_compat(node.value):
                out.append("%s uses .%s" % (where, node.attr))
            elif node.attr == "foreach_get" and isinstance(node.value, ast.Attribute) \
                    and node.value.attr == "corner_normals":
                out.append("%s reads Blender's .corner_normals" % where)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in ("hasattr", "getattr") and len(node.args) >= 2 \
                and isinstance(node.args[1], ast.Constant) and isinstance(node.args[1].value, str):
            name = node.args[1].value
            if name in VERSIONED_ATTRIBUTES or name in PROBE_ONLY:
                out.append("%s probes %s(..., %r)" % (where, node.func.id, name))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in VERSIONED_STRINGS:
            out.append("%s names %r" % (where, node.value))
    return out


def test_only_compat_branches_on_the_blender_version():
    offences = [o for path in _modules() for o in _offences(path)]
    assert not offences, "version differences outside compat.py:\n  " + "\n  ".join(offences)


def test_the_check_finds_a_probe(tmp_path):
    """The scan itself can fail: a probe and a version read written to a file are both found."""
    bad = tmp_path / "bad.py"
    bad.write_text("import bpy\nif bpy.app.version >= (4, 1, 0) or hasattr(me, 'calc_normals_split'):\n"
                   "    me.use_auto_smooth = True\n")
    global ADDON
    saved, ADDON = ADDON, tmp_path
    try:
        found = _offences(bad)
    finally:
        ADDON = saved
    assert len(found) == 3, found


def test_compat_has_one_function_per_difference():
    """compat.py defines the functions the add-on's call sites and the viewport need."""
    tree = ast.parse((ADDON / "compat.py").read_text())
    names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    want = {"corner_normals", "set_auto_smooth", "light_exposure", "light_normalize", "light_spread",
            "principled_input_name", "color_node_mode", "mix_factor_mode", "eevee_engine_id",
            "init_render_engine", "write_combined_rect", "shutter_position"}
    assert want <= names, sorted(want - names)
    imports = [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level > 0]
    assert not imports, "compat.py imports the add-on"

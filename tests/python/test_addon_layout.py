"""The add-on's module graph (issue 18 item 5): no import circle, and no module importing "upward".

Pure Python (no Blender): every module of addon/stbvh_render is parsed with ``ast`` and its imports of the
add-on's own modules, at module level or inside functions, are resolved to module names. The test fails on
any circle between modules, on ``sync``/``motion`` (and the low-level ``compat``, ``errors``, ``native``)
importing the engine, the UI or registration, and on a module of the old flat layout coming back.
"""

import ast
import pathlib

ADDON = pathlib.Path(__file__).resolve().parents[2] / "addon" / "stbvh_render"

#: What each layer must never import (prefixes of module names relative to the package).
UPWARD = {
    "sync": ("engine", "ui", "operators", "properties", "dump", "__init__", "native"),
    "motion": ("engine", "ui", "operators", "properties", "dump", "__init__", "native"),
    "compat": ("",),  # imports nothing of the add-on
    "errors": ("",),
    "native": ("engine", "ui", "operators", "properties", "dump", "__init__", "sync", "motion"),
}
#: The flat modules the split replaced.
FLAT = {"export", "material", "texture_nodes", "hair", "motion", "transform_fit", "ui", "builtin_panels"}


def module_name(path, root=ADDON):
    """'sync.mesh' for addon/stbvh_render/sync/mesh.py, 'sync' for sync/__init__.py, '__init__' for the
    package's own __init__."""
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def modules(root=ADDON):
    """{module name: path} of every .py file of the add-on (the bundled ``stbvh`` and ``pydeps`` copies
    excluded)."""
    return {module_name(p, root): p for p in sorted(root.rglob("*.py"))
            if not {"stbvh", "pydeps"} & set(p.relative_to(root).parts[:-1]) and "__pycache__" not in p.parts}


def imports(name, path, known):
    """The add-on modules that module ``name`` (file ``path``) imports."""
    is_package = path.name == "__init__.py"
    pkg = name.split(".") if is_package and name != "__init__" else name.split(".")[:-1]
    if name == "__init__":
        pkg = []
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if not isinstance(node, ast.ImportFrom) or node.level == 0:
            continue
        base = pkg[:len(pkg) - (node.level - 1)] if node.level > 1 else list(pkg)
        assert node.level - 1 <= len(pkg), "%s: relative import beyond the package" % path
        target = base + (node.module.split(".") if node.module else [])
        for alias in node.names:
            full = ".".join(target + [alias.name])
            if full == "stbvh":
                continue  # the native package bundled into the add-on zip (addon/install_module.py)
            if full in known:
                out.add(full)  # from . import mesh -> the module
            elif ".".join(target) in known:
                out.add(".".join(target))  # from .mesh import MeshArrays -> the module
            elif not target:
                out.add("__init__")  # from . import <a name of the package's __init__>
            else:
                raise AssertionError("%s imports %s, which is no module of the add-on" % (path, full))
    out.discard(name)
    return out


def graph(root=ADDON):
    mods = modules(root)
    return {name: imports(name, path, mods) for name, path in mods.items()}


def cycles(g):
    """Every strongly connected component of more than one module, or a module importing itself (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def upward(g):
    bad = []
    for name, deps in sorted(g.items()):
        layer = name.split(".")[0]
        for forbidden in UPWARD.get(layer, ()):
            for d in sorted(deps):
                if forbidden == "" or d == forbidden or d.startswith(forbidden + "."):
                    bad.append("%s imports %s" % (name, d))
    return sorted(set(bad))


def test_no_import_circle():
    found = cycles(graph())
    assert not found, "import circles between the add-on's modules: %s" % found


def test_no_upward_import():
    bad = upward(graph())
    assert not bad, "modules importing upward:\n  " + "\n  ".join(bad)


def test_the_layout_is_cycles_shaped():
    """sync/, motion/ and ui/ packages, compat and a glue-only engine; none of the flat modules left."""
    mods = set(modules())
    for want in ("compat", "engine", "sync", "sync.objects", "sync.mesh", "sync.hair", "sync.light", "sync.world",
                 "sync.material", "sync.texture_nodes", "sync.camera", "motion", "motion.times", "motion.plan",
                 "motion.tracks", "motion.auto", "motion.sampler", "ui", "ui.panels", "ui.builtin_panels"):
        assert want in mods, want
    assert not (FLAT - {"motion", "ui"}) & mods
    engine = graph()["engine"]
    assert not any(d.startswith(("ui", "motion")) for d in engine), engine


def test_the_checks_can_fail(tmp_path):
    """A circle (a -> b -> a, through a lazy import) and an upward import (sync -> engine) are found."""
    (tmp_path / "sync").mkdir()
    (tmp_path / "__init__.py").write_text("")
    (tmp_path / "engine.py").write_text("from .sync import a\n")
    (tmp_path / "sync" / "__init__.py").write_text("")
    (tmp_path / "sync" / "a.py").write_text("from . import b\n")
    (tmp_path / "sync" / "b.py").write_text("def f():\n    from .a import x\n    from .. import engine\n")
    g = graph(tmp_path)
    assert cycles(g) == [["engine", "sync.a", "sync.b"]]
    assert upward(g) == ["sync.b imports engine"]

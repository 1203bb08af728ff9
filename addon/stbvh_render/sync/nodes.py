"""Node-tree helpers shared by the material, world, light and texture-node sync: the node linked into a
socket (reroutes and muted links followed), a socket's value, a tree's active output node.

Imported by ``material``, ``texture_nodes``, ``world`` and ``light``; it imports none of them, which keeps
material and texture-node translation free of an import circle.
"""

from .. import compat


GREY = (0.8, 0.8, 0.8)


def linked_node(sock):
    """The node feeding a socket, through reroutes (None if unlinked or muted links only)."""
    if sock is None or not sock.is_linked:
        return None
    link = sock.links[0]
    if compat.link_is_muted(link):
        return None
    node = link.from_node
    while node is not None and node.type == "REROUTE" and node.inputs[0].is_linked:
        node = node.inputs[0].links[0].from_node
    return node


def socket_value(sock):
    v = sock.default_value
    try:
        return tuple(float(x) for x in v)[:3]
    except TypeError:
        return float(v)


def output_node(tree, output_type):
    """The active output node of a tree for Cycles-like engines (ALL or CYCLES target)."""
    outs = [n for n in tree.nodes if n.type == output_type]
    for n in outs:
        if getattr(n, "is_active_output", False) and getattr(n, "target", "ALL") in ("ALL", "CYCLES"):
            return n
    return outs[0] if outs else None

"""Motion: sample times (``times``), step plans (``plan``), Auto's step choice (``auto``, with
``transform_fit`` for interpolated instance transforms), the per-object tracks (``tracks``) and the
sampler that evaluates the depsgraph over the shutter (``sampler``).

Imports ``sync.mesh`` and ``sync.hair`` (what a track records) and never ``engine`` or ``ui``. This
package's ``__init__`` imports nothing.
"""

"""Path-traced rendering of an ``stbvh.Accel``: ``render`` and ``write_image``.

The renderer follows Cycles 3.4's conventions (see ``shared/notes/cycles-conventions.md``) so that
the same simple scene gives the same brightness as Cycles: light units, camera projection and
sensor fit, Blackman-Harris filter importance sampling, shutter curve, bounce counting.

    image = stbvh.render(accel, camera, materials, lights, settings, progress=None)
    stbvh.write_image("out.exr", image)

``image`` is float32 ``[height, width, 4]`` linear RGBA with rows **top-down** (row 0 is the top of
the picture; Blender's render result is bottom-up, so the add-on flips it).

All dictionaries below are plain dicts of numbers, strings and (numpy-convertible) arrays. Missing
keys take the default shown. Unknown keys raise ``ValueError`` (they are usually typos). Bad values
raise ``ValueError`` naming the argument, key and first bad element.

camera
------
``{``
  ``"type"``: ``"perspective"`` | ``"orthographic"`` (default perspective; ``"name"`` is allowed too),
  ``"transforms"``: float ``[steps, 4, 4]`` (or ``[4, 4]``) camera-to-world matrices, Blender
  convention (``camera.matrix_world``: camera looks down its local -Z, +Y up). Steps are
  equidistant over the shutter [0, 1]; interpolated as translation + quaternion slerp (scale is
  dropped, as Cycles does). Required.
  ``"lens_mm"``: 50.0, ``"sensor_width"``: 36.0, ``"sensor_height"``: 24.0,
  ``"sensor_fit"``: ``"AUTO"`` | ``"HORIZONTAL"`` | ``"VERTICAL"`` (default AUTO),
  ``"shift_x"``: 0.0, ``"shift_y"``: 0.0 (units of the fitted frame side, as Blender),
  ``"clip_start"``: 0.1, ``"clip_end"``: 100.0 (planar depths),
  ``"ortho_scale"``: 6.0,
  ``"width"``, ``"height"``: pixels (required; the final resolution, i.e. after the % scale),
  ``"pixel_aspect_x"``: 1.0, ``"pixel_aspect_y"``: 1.0,
  depth of field (Blender's ``camera.dof``; Cycles' aperture radius = lens / (2 fstop), in metres
  with lens in mm / 1000; orthographic: 1 / (2 fstop)): ``"use_dof"``: False, ``"focus_distance"``:
  10.0 (along the view axis; resolve a focus object to its distance first), ``"aperture_fstop"``: 2.8,
  ``"aperture_blades"``: 0 (round; else >= 3), ``"aperture_rotation"``: 0.0 (radians),
  ``"aperture_ratio"``: 1.0
``}``

materials
---------
``{"base_color": float [M, 3], "emission": float [M, 3]}``; ``emission`` is already colour ×
strength (radiance, two-sided, Cycles' Emission shader). ``base_color`` is a Lambertian albedo
(Cycles' Diffuse BSDF; use it for the Principled base colour too). Per-primitive material indices
come from ``Scene.add_triangles(..., materials=int [count])`` (default 0). A primitive whose index
is >= M gets the default material (albedo 0.8, no emission). ``materials`` may be ``None`` or
``{}``: one default material. ``emission`` may be omitted (zeros).

Closures (``"closures"``: a list with one entry per material; ``base_color`` may then be omitted):
each entry is a list of closure dicts (Blender's shader nodes after Mix / Add Shader are folded
into weights), or ``None`` / ``[]`` for the two-colour form above. Every closure has ``"type"``
and ``"weight"`` (3 floats or one; default 1: the product of the Mix Shader factors above it,
Add Shader adds closures with weight 1), optional ``"name"`` and ``"distribution"``
(informational, except ``"SHARP"`` on glossy, glass and refraction: Cycles 3.x's Sharp, roughness 0 and left
sharp by ``filter_glossy``; ``"MULTI_GGX"`` on glossy; and principled_v2's, below), and the inputs of its node (defaults shown; colours are 3 floats or one):

* ``{"type": "diffuse", "color": 0.8, "roughness": 0}`` (Lambert; Oren-Nayar roughness is ignored)
* ``{"type": "glossy", "color": 0.8, "roughness": 0.5, "masking": "separable"}`` (GGX, single scattering,
  Cycles 3.4's lobe; ``"masking": "height_correlated"``: Cycles 4's GGX Glossy, whose Smith masking is
  height-correlated, 1 / (1 + Λo + Λi); with ``"distribution": "MULTI_GGX"`` Cycles 4's Multiscatter GGX Glossy:
  its lobe, height-correlated masking, and the energy preservation of ``microfacet_ggx_preserve_energy`` for the
  colour as average Fresnel)
* ``{"type": "glass", "color": 1, "roughness": 0, "ior": 1.45}`` (GGX reflection × F(N·I) plus GGX
  refraction × (1 - F), as Cycles 3.4's Glass BSDF), ``{"type": "refraction", ...same keys...}``
* ``{"type": "transparent", "color": 1}``, ``{"type": "emission", "color": 1, "strength": 1}``
* ``{"type": "principled", "base_color": 0.8, "metallic": 0, "specular": 0.5, "specular_tint": 0,
  "roughness": 0.5, "ior": 1.45, "transmission": 0, "transmission_roughness": 0, "emission": 0,
  "emission_strength": 1, "alpha": 1, "sheen": 0, "sheen_tint": 0.5, "clearcoat": 0,
  "clearcoat_roughness": 0.03, "subsurface": 0, "subsurface_color": 0.8}``: Cycles 3.4's Principled
  BSDF v1 (principled diffuse, GGX specular with the principled Fresnel, GGX glass for
  transmission, GGX clearcoat, sheen, emission, Alpha as a mixed-in Transparent BSDF). Approximated:
  Multiscatter GGX (single-scatter GGX is used; it is darker at high roughness, see
  ``tests/native/test_bsdf.cpp``) and subsurface (its colour is blended into the diffuse colour).
* ``{"type": "principled_v2", "base_color": 0.8, "metallic": 0, "roughness": 0.5, "ior": 1.5, "alpha": 1,
  "subsurface_weight": 0, "specular_ior_level": 0.5, "specular_tint": 1, "transmission_weight": 0,
  "coat_weight": 0, "coat_roughness": 0.03, "coat_ior": 1.5, "coat_tint": 1, "sheen_weight": 0,
  "sheen_roughness": 0.5, "sheen_tint": 1, "emission_color": 1, "emission_strength": 0,
  "distribution": "MULTI_GGX" | "GGX"}``: Cycles 4.5's Principled BSDF v2, layered as Cycles does
  (sheen, coat, emission, F82 metal, transmission, generalized-Schlick specular, Lambert diffuse),
  with Multiscatter GGX's energy preservation. Approximated: transmission (single-scatter glass
  split by the Fresnel at the shading normal) and subsurface (Lambert of the base colour).

Image textures (``"textures"``: a list of ``{"path": str, "colorspace": "sRGB" | "Non-Color"
(default sRGB; anything but sRGB reads values as stored), "interpolation": "Linear" | "Closest" |
"Cubic" | "Smart", "extension": "REPEAT" | "EXTEND" | "CLIP" | "MIRROR"}``, read by OpenImageIO's
TextureSystem with a 256 MB tile cache): a closure input ``color`` / ``base_color``, ``roughness``,
``metallic``, ``specular``, ``alpha``, ``transmission`` or ``subsurface_color`` may be
``{"texture": index, "channel": "color" | "alpha"}`` (a scalar input reads the colour's Rec. 709
luminance, as Cycles converts colour to float), and ``"factors": [{"texture": index, "channel",
"invert": bool}]`` multiplies the closure weight by the texture value f (or 1 - f): a Mix Shader
factor. Textures are read at the UV of the ``uvs`` keyword of ``render`` (``{geometry id: float
[P, 3, 2]}`` per triangle corner, Blender's UV convention, v up); geometries without UVs read
(0, 0). sRGB is decoded after filtering. The MIP level follows the pixel footprint (camera ray
differentials at the first hit, an isotropic footprint growing with the path length after it;
``settings["texture_differentials"] = False`` reads the finest level). sRGB images filtered that way read a
linear MIP copy, made once per image content and kept in the on-disk texture cache (``STBVH_TEXTURE_CACHE``:
its folder, or ``off``; ``STBVH_TEXTURE_CACHE_MB``: its size cap; default ``~/.cache/stbvh/textures``, 2048
MiB); ``stats["texture_seconds"]`` is the time spent reading the images and finding or making the copies,
``stats["texture_copies"]`` how (``made``, ``found_on_disk``, ``found_in_process``) and the time per phase.

Texture programs: any of those inputs (and ``emission``, ``emission_strength`` / ``strength``, and
``"normal"``, a world-space shading normal) may instead be ``{"program": [op dicts], "out":
register}``, and a factor ``{"program": ..., "out": ..., "invert": bool}``: the node graph before
the input flattened into ops over 32 colour registers, run per shading point (``closures.py``,
``normalize_program``, lists the ops: constants, corner attributes (the ``attributes`` keyword of
``render``: ``{geometry id: float [P, 3, C]}``; offset -1 = the ``uvs`` map), position, normal,
affine transforms (Mapping), Math, Mix RGB, Invert, Separate / Combine, luminance, image lookups,
Normal Map, Bump). Scalars are splatted; a scalar input takes x.

The emission of closures also lights the scene (emissive triangles are sampled as lights).
Transparent closures are seen through by camera and shadow rays (``transparent_bounces``).

lights
------
A list of dicts (or ``None``). Energies use Blender's units and names:

* ``{"type": "world", "color": [r, g, b], "strength": 1.0, "environment": None}``: background
  radiance colour × strength (seen by camera rays unless ``film_transparent``). At most one.
  ``"environment"``: ``{"path": equirectangular image, "colorspace": "Non-Color" (or "sRGB"),
  "interpolation": "Linear", "rotation": 3x3 (a Mapping node's rotation, applied to world
  directions before the lookup)}``: Cycles' Environment Texture (equirectangular); the radiance is
  colour × strength × texture, importance sampled by luminance (MIS with the BSDFs).
* ``{"type": "sun", "color": [1, 1, 1], "energy": S (W/m², Blender's sun Strength),
  "angle": radians (default 0.00918 = Blender's 0.526°), "matrix" | "direction", "visible_camera": False}``
* ``{"type": "point", "color", "energy": P (W), "radius": shadow_soft_size (default 0.25, Blender's),
  "matrix" | "position", "visible_camera": False}``
* ``{"type": "spot", ... as point ..., "spot_size": radians (default 0.785398), "spot_blend": 0.15,
  "matrix" | "position" + "direction"}``
* ``{"type": "area", "shape": "SQUARE" | "RECTANGLE" | "DISK" | "ELLIPSE" (default SQUARE),
  "size": 0.25, "size_y": 0.25 (RECTANGLE/ELLIPSE; Blender's defaults), "energy": P (W), "spread": radians (default pi),
  "matrix" | "position" + "direction" (+ "axis_x"), "visible_camera": False}``

``"matrix"`` is the light object's 4x4 ``matrix_world``: position = column 3, the light shines
along its local -Z (``direction = -column 2``), and the area light's edges are ``column 0 × size`` and
``column 1 × size_y`` (so object scale enlarges area lights, as in Cycles; it does not change point
lights). Without a matrix: ``"position"`` [3], ``"direction"`` [3] (where the light shines to),
and for area lights an optional ``"axis_x"`` [3] (local X, default any perpendicular). ``"color"``
defaults to white; ``"energy"`` defaults to 10 W (sun: 1 W/m²), as ``bpy.data.lights.new`` makes them
(``"strength"`` is accepted as an alias of ``"energy"``). Every light dict may carry a ``"name"``
(informational). Radiometry: ``"convention"`` (sun, point, spot, area) is ``"cycles-3.4"`` (the default;
Blender 3.x) or ``"cycles-4"`` (Blender 4.0+), the light model of that Cycles:

* point/spot: radiance P/(4π·πr²) on a disk facing the shading point (irradiance P·cosθ/(4π(d²+r²)));
  in ``cycles-4`` with ``"sphere": True`` (Blender's Soft Falloff off) a sphere of radius r and the same
  radiance (irradiance P·cosθ/(4πd²) while it is above the horizon).
* spot: × cos α × smoothstep in ``cycles-3.4`` (3.4 keeps the cosine), × smoothstep in ``cycles-4``,
  where α is measured in the frame of ``"matrix"`` (its inverse maps the direction; a non-uniformly scaled
  spot has an elliptical cone; a singular matrix: the round cone). 3.4 ignores the scale.
* area: one-sided radiance P/(4A) in ``cycles-3.4``, P/(πA) in ``cycles-4`` (the power emitted is P).
* sun: ``cycles-3.4`` samples a disk of tan(angle/2) at unit distance (normal irradiance
  S·(2/R²)(√(1+R²)−1)); ``cycles-4`` a cone of half angle angle/2 and radiance S/(π sin²(angle/2)), whose
  normal irradiance is exactly S.
* ``"normalize": False`` (``cycles-4`` only; Blender 4.2+): the power is not divided by the light's area
  (point/spot 4πr², 4 for r = 0; area A; sun π sin²(angle/2)).

settings
--------
``{``
  ``"samples"``: 16 (per pixel; with adaptive sampling the most a pixel gets), ``"seed"``: 0,
  ``"threads"``: 0 (0 = the accel's default: all),
  ``"adaptive_threshold"``: 0.0 (Cycles' Noise Threshold, 0 to 1; > 0 turns Cycles' adaptive sampling on:
  after ``adaptive_min_samples`` and then every 16 samples each pixel compares its mean with the mean of
  half its samples, ``|I - A| / (1e-4 + sqrt(I))`` summed over RGB against 5 x the threshold, and stops
  when below; the unconverged pixels wake their 8 neighbours. 0 = off: every pixel gets ``samples``.
  Cycles' automatic threshold for 0, max(0.001, 1 / samples), is the caller's to compute),
  ``"adaptive_min_samples"``: 0 (Cycles' Min Samples; 0 = automatic: ceil(16 / threshold^0.3), at least 4),
  ``"adaptive_bright_linear"``: False (True: Cycles 4.x's test, a pixel with R+G+B >= 1 divides its error by
  the intensity instead of its square root),
  ``"time_limit"``: 0.0 (Cycles' Time Limit: seconds of rendering, 0 = none; the render stops between
  tiles, so pixels may differ by one round of samples and the image depends on timing),
  ``"max_bounces"``: 4 (Cycles' meaning: N indirect bounces = at most N + 1 interactions),
  ``"diffuse_bounces"``, ``"glossy_bounces"``, ``"transmission_bounces"``: no limit besides
  max_bounces by default (Cycles' per-class limits, same counting), ``"transparent_bounces"``: 8
  (surfaces a ray may pass through a Transparent closure; not counted as bounces),
  ``"filter"``: ``"blackman_harris"`` | ``"box"`` | ``"gaussian"`` (default blackman_harris),
  ``"filter_width"``: 1.5 (pixels, 0.01 to 64; box is always 1 wide, as Blender forces it),
  ``"shutter_curve"``: ``None`` or float ``[n >= 2]`` weights at equidistant times over [0, 1]
  (linear between them; Blender's CurveMapping sampled), ``None`` = uniform,
  ``"clamp_direct"``: 0.0, ``"clamp_indirect"``: 0.0 (Cycles' sample clamps; 0 = off. Note that
  Cycles' own default for clamp_indirect is 10),
  Cycles' Light Paths regularisation (off here; the add-on passes Cycles' settings, whose defaults are on):
  ``"filter_glossy"``: 0.0 (Cycles' Filter Glossy ``blur_glossy``, 0 to 10, Cycles' default 1; 0 = off:
  after bounces of small pdf p the glossy and refraction lobes get at least alpha ½·√(1 − p/filter_glossy)),
  ``"caustics_reflective"``, ``"caustics_refractive"``: True (False: a surface reached by a diffuse bounce has
  no glossy reflection / refraction lobes, as Cycles' switches),
  ``"light_threshold"``: 0.0 (Cycles' ``light_sampling_threshold``, 0 to 1, default 0.01 there; 0 = off:
  light samples whose unshadowed contribution c is below it are kept with probability max(c)/threshold),
  ``"film_transparent"``: False (True: the world is not seen by camera rays, alpha = coverage),
  ``"tilt_diffuse_normals"``: True (Cycles 3.x: every closure's shading normal is tilted where the view's
  mirror direction would go below the surface; False: Cycles 4.x, diffuse-only points keep it),
  ``"microfacet_bump_shadowing"``: False (diffuse lobes under a Normal Map / Bump are shadowed by Cycles 3.x's
  term, Chiang et al. 2019; True: Cycles 4.5's microfacet-based one, Conty Estevez et al. 2019),
  ``"shadow_terminator_geometry_offset"``: 0.0 (0 to 1; Cycles' object setting of that name, 0.1 by default
  there: shadow rays of triangles with corner normals near the terminator start from the smooth surface),
  ``"aovs"``: False (True: ``render`` returns a dict, see below),
  ``"denoising_features"``: False (True: ``render`` returns a dict with Cycles' Denoising Data, see below),
  ``"rolling_shutter"``: False | True | ``"NONE"`` | ``"TOP"`` (Cycles' rolling shutter: rows are read
  out top to bottom; ``time = (t - ½)·d + (t_rs - ½)(1 - d) + ½`` with ``t_rs = 1 - row_from_bottom / H``),
  ``"rolling_shutter_duration"``: 0.1 (Cycles' ``rolling_shutter_duration`` d in [0, 1]),
  ``"pass_seconds"``: 0.25 (target duration of one progressive pass; progress is called after each),
  ``"memory_limit"``: ``None`` (half of physical memory) | bytes (0 = no limit): a render whose film
  (width x height x 4 floats, 12 with AOVs, 6 more with the denoising features, x 3 copies) plus the
  scene's arrays and the acceleration structure exceed it is refused with MemoryError giving the
  estimate and the limit
``}``

Return value
------------
``render`` returns the combined image float32 ``[H, W, 4]``. With ``settings["aovs"] = True`` it
returns a dict ``{"combined": [H, W, 4], "depth": [H, W] (mean planar camera depth of the
samples that hit, inf where none did), "normal": [H, W, 3] (mean world-space normal of first hits,
facing the camera; 0 for misses), "albedo": [H, W, 3] (mean first-hit albedo), "stats": {...}}``.
With ``settings["denoising_features"] = True`` the dict also has Cycles' Denoising Data, the guides
``stbvh.denoise`` gives OpenImageDenoise: ``"denoising_albedo"``: [H, W, 3] (mean over the samples of
the diffuse-like albedo of the first surface that is not mostly specular, times the specular albedos
in front of it, plus the emission and world seen on the way) and ``"denoising_normal"``: [H, W, 3]
(mean shading normal of that surface in Cycles' camera space: x right, y up, z forward, the camera
in the middle of the shutter; 0 where the path escaped).
``render_full`` always returns that dict (AOV entries only when ``aovs``) with ``"sample_count"``: float32
[H, W] (the samples each pixel got, Cycles' Sample Count pass; each pixel is its own samples' mean);
``stats`` has ``samples`` (samples every pixel has; a pixel that converged counts as done),
``mean_samples`` (mean of sample_count), ``seconds``, ``rays``, ``mrays_per_second``, ``cancelled``,
``threads`` (the concurrency used).

normals (optional keyword of render / render_full)
--------------------------------------------------
Shading normals per triangle corner: ``{geometry id: float [P, 3, 3] or [steps, P, 3, 3]}`` (world
space, per step like the positions, e.g. Blender's ``mesh.loop_triangles[i].split_normals``: smooth
and flat faces alike). Interpolated to the ray time and over the triangle; the BSDF uses them, the
geometric normal still decides which side a direction is on. Geometries without an entry use the
normals given to ``Scene.add_triangles(..., normals=)``, else are flat. Keys are top-level geometry ids;
instances are shaded with their prototype's ``add_triangles`` normals, transformed to world space.

progress
--------
``progress(fraction, image)`` is called after every pass with the GIL held, while the next pass
renders on a native thread (the passes run with the GIL released; only the last pass's call, with
``fraction`` 1, has no pass beside it). A pass brings tiles of 16x16 pixels to the next sample
count and stops between tiles after ``pass_seconds``, so calls come about that often even when one sample of the
whole image takes longer; ``fraction`` is the share of all pixel samples done and ``image`` the
current mean (same layout as the result; tiles may differ by one round of samples). Returning
``False`` (any false value except ``None``) stops the render after the tiles the pass beside the
call has started; the partial image is returned (``stats["cancelled"]``). Exceptions raised by
``progress`` propagate (the pass beside the call is stopped first); Ctrl-C interrupts.
The image for a given seed does not depend on threads, pass sizes or timing (unless a time_limit stops it).
"""

import math

import numpy as np

from . import _native
from .closures import normalize_closures, normalize_textures

__all__ = ["render", "render_full", "write_image", "read_image", "normalize_camera", "normalize_materials",
           "normalize_lights", "normalize_settings", "pack_lights"]

# Blender stores angles as float32: its pi is a little above math.pi.
_PI_F32 = float(np.float32(math.pi)) * (1 + 1e-6)

# Packed light row (must match kLightRow in render_binding.cpp).
_LIGHT_FIELDS = 34
_LIGHT_TYPES = {"point": 0, "spot": 1, "sun": 2, "area_rect": 3, "area_ellipse": 4, "world": 5}

_CAMERA_DEFAULTS = {
    "type": "perspective",
    "lens_mm": 50.0,
    "sensor_width": 36.0,
    "sensor_height": 24.0,
    "sensor_fit": "AUTO",
    "shift_x": 0.0,
    "shift_y": 0.0,
    "clip_start": 0.1,
    "clip_end": 100.0,
    "ortho_scale": 6.0,
    "pixel_aspect_x": 1.0,
    "pixel_aspect_y": 1.0,
    "use_dof": False,
    "focus_distance": 10.0,
    "aperture_fstop": 2.8,
    "aperture_blades": 0,
    "aperture_rotation": 0.0,
    "aperture_ratio": 1.0,
}

_SETTINGS_DEFAULTS = {
    "samples": 16,
    "adaptive_threshold": 0.0,
    "adaptive_min_samples": 0,
    "adaptive_bright_linear": False,
    "time_limit": 0.0,
    "seed": 0,
    "threads": 0,
    "max_bounces": 4,
    "diffuse_bounces": 1 << 20,
    "glossy_bounces": 1 << 20,
    "transmission_bounces": 1 << 20,
    "transparent_bounces": 8,
    "filter": "blackman_harris",
    "filter_width": 1.5,
    "shutter_curve": None,
    "clamp_direct": 0.0,
    "clamp_indirect": 0.0,
    "filter_glossy": 0.0,
    "caustics_reflective": True,
    "caustics_refractive": True,
    "light_threshold": 0.0,
    "film_transparent": False,
    "tilt_diffuse_normals": True,
    "microfacet_bump_shadowing": False,
    "shadow_terminator_geometry_offset": 0.0,
    "aovs": False,
    "denoising_features": False,
    "texture_differentials": True,
    "pass_seconds": 0.25,
    "rolling_shutter": False,
    "rolling_shutter_duration": 0.1,
    "memory_limit": None,
}

_LIGHT_KEYS = {
    "world": {"type", "color", "strength", "name", "environment"},
    "sun": {"type", "color", "energy", "strength", "angle", "matrix", "direction", "visible_camera", "name",
            "convention", "normalize"},
    "point": {"type", "color", "energy", "radius", "matrix", "position", "visible_camera", "name",
              "convention", "normalize", "sphere"},
    "spot": {"type", "color", "energy", "radius", "matrix", "position", "direction", "spot_size",
             "spot_blend", "visible_camera", "name", "convention", "normalize", "sphere"},
    "area": {"type", "color", "energy", "shape", "size", "size_y", "spread", "matrix", "position",
             "direction", "axis_x", "visible_camera", "name", "convention", "normalize"},
}
# The light conventions: Cycles 3.4's (Blender 3.x) and Cycles 4.x's (Blender 4.0+); see the module doc.
LIGHT_CONVENTIONS = ("cycles-3.4", "cycles-4")


def _fail(msg):
    raise ValueError(msg)


def _number(value, name, minimum=None, maximum=None, integer=False, exclusive_min=False):
    if isinstance(value, (bool, np.bool_)) and not integer:
        value = float(value)
    try:
        arr = np.asarray(value)
        if arr.ndim != 0:
            _fail(f"{name} must be a number, got shape {arr.shape}")
        v = int(arr) if integer else float(arr)
        if integer and float(arr) != v:
            _fail(f"{name} must be an integer, got {value!r}")
    except (TypeError, ValueError, OverflowError) as e:  # OverflowError: int(inf)
        if isinstance(e, ValueError) and str(e).startswith(name):
            raise
        _fail(f"{name} must be a number, got {value!r}")
    if not integer and not math.isfinite(v):
        _fail(f"{name} must be finite, got {v}")
    if not integer:  # the renderer computes in float32: check the value it will see
        with np.errstate(over="ignore"):
            v32 = float(np.float32(v))
        if not math.isfinite(v32):
            _fail(f"{name} must be finite as a 32-bit float (|x| < 3.4e38), got {v}")
        v = v32
    if minimum is not None and (v < minimum or (exclusive_min and v == minimum)):
        _fail(f"{name} must be {'>' if exclusive_min else '>='} {minimum}, got {v}")
    if maximum is not None and v > maximum:
        _fail(f"{name} must be <= {maximum}, got {v}")
    return v


def _array(value, name, shape, dtype=np.float32):
    """Convert to a finite float array and check the shape (None in `shape` = any size)."""
    if value is None:
        _fail(f"{name} is required")
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        _fail(f"{name} must be a numeric array")
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "[" + ", ".join("n" if s is None else str(s) for s in shape) + "]"
        _fail(f"{name} must have shape {want}, got {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        _fail(f"{name} must be finite: {name}{list(idx)} = {arr[idx]}")
    return np.ascontiguousarray(arr, dtype=dtype)


def _check_keys(d, allowed, name):
    if not isinstance(d, dict):
        _fail(f"{name} must be a dict, got {type(d).__name__}")
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        _fail(f"{name} has unknown key {unknown[0]!r} (allowed: {', '.join(sorted(allowed))})")


def _bool(value, name):
    if isinstance(value, (bool, np.bool_)) or value in (0, 1):
        return bool(value)
    _fail(f"{name} must be a bool, got {value!r}")


def normalize_camera(camera):
    """Check a camera dict, fill defaults; returns (params dict, transforms float32 [steps, 4, 4])."""
    _check_keys(camera, set(_CAMERA_DEFAULTS) | {"transforms", "width", "height", "name"}, "camera")
    c = dict(_CAMERA_DEFAULTS)
    c.update({k: v for k, v in camera.items() if k not in ("transforms", "name")})
    if c["type"] not in ("perspective", "orthographic"):
        _fail(f"camera['type'] must be 'perspective' or 'orthographic', got {c['type']!r}")
    fit = str(c["sensor_fit"]).upper()
    if fit not in ("AUTO", "HORIZONTAL", "VERTICAL"):
        _fail(f"camera['sensor_fit'] must be AUTO, HORIZONTAL or VERTICAL, got {c['sensor_fit']!r}")
    c["sensor_fit"] = fit
    for k in ("width", "height"):
        if k not in camera:
            _fail(f"camera['{k}'] is required")
        c[k] = _number(camera[k], f"camera['{k}']", 1, 65536, integer=True)
    for k in ("lens_mm", "sensor_width", "sensor_height", "ortho_scale", "pixel_aspect_x", "pixel_aspect_y"):
        c[k] = _number(c[k], f"camera['{k}']", 0.0, exclusive_min=True)
    for k in ("shift_x", "shift_y"):
        c[k] = _number(c[k], f"camera['{k}']")
    c["use_dof"] = _bool(c["use_dof"], "camera['use_dof']")
    c["focus_distance"] = _number(c["focus_distance"], "camera['focus_distance']", 0.0, exclusive_min=True)
    c["aperture_fstop"] = _number(c["aperture_fstop"], "camera['aperture_fstop']", 0.0, exclusive_min=True)
    c["aperture_blades"] = _number(c["aperture_blades"], "camera['aperture_blades']", 0, 64, integer=True)
    if c["aperture_blades"] in (1, 2):
        _fail(f"camera['aperture_blades'] must be 0 (round) or >= 3, got {c['aperture_blades']}")
    c["aperture_rotation"] = _number(c["aperture_rotation"], "camera['aperture_rotation']")
    c["aperture_ratio"] = _number(c["aperture_ratio"], "camera['aperture_ratio']", 0.0, exclusive_min=True)
    fstop = max(c["aperture_fstop"], 1e-5)
    if not c["use_dof"]:
        c["aperture_size"] = 0.0
    elif c["type"] == "orthographic":
        c["aperture_size"] = 1.0 / (2.0 * fstop)
    else:
        c["aperture_size"] = c["lens_mm"] * 1e-3 / (2.0 * fstop)
    c["clip_start"] = _number(c["clip_start"], "camera['clip_start']", 0.0)
    c["clip_end"] = _number(c["clip_end"], "camera['clip_end']", 0.0)
    if not c["clip_end"] > c["clip_start"]:
        _fail(f"camera['clip_end'] must be > clip_start, got {c['clip_end']} <= {c['clip_start']}")
    if "transforms" not in camera:
        _fail("camera['transforms'] is required (camera-to-world [steps, 4, 4])")
    try:
        t = np.asarray(camera["transforms"], dtype=np.float64)
    except (TypeError, ValueError):
        _fail("camera['transforms'] must be a numeric array [steps, 4, 4] or [4, 4]")
    if t.ndim == 2:
        t = t[None]
    t = _array(t, "camera['transforms']", (None, 4, 4))
    if t.shape[0] < 1:
        _fail("camera['transforms'] needs at least one step")
    for s in range(t.shape[0]):
        lin = t[s, :3, :3].astype(np.float64)
        if abs(np.linalg.det(lin)) < 1e-12:
            _fail(f"camera['transforms'][{s}] is singular")
    return c, t


def normalize_materials(materials):
    """Check a materials dict; returns (base_color float32 [M, 3], emission float32 [M, 3],
    closures: None or one list of complete closure dicts per material, textures: list of dicts)."""
    if materials is None or (isinstance(materials, dict) and not materials):
        return np.full((1, 3), 0.8, np.float32), np.zeros((1, 3), np.float32), None, []
    _check_keys(materials, {"base_color", "emission", "names", "closures", "textures"}, "materials")
    if "base_color" not in materials and materials.get("closures") is not None:
        n = len(materials["closures"]) if isinstance(materials["closures"], (list, tuple)) else 0
        materials = dict(materials, base_color=np.full((max(n, 1), 3), 0.8, np.float32))
    if "base_color" not in materials:
        _fail("materials['base_color'] is required ([M, 3])")
    base = _array(materials["base_color"], "materials['base_color']", (None, 3))
    if base.shape[0] < 1:
        _fail("materials['base_color'] needs at least one material")
    if "emission" in materials and materials["emission"] is not None:
        em = _array(materials["emission"], "materials['emission']", (base.shape[0], 3))
    else:
        em = np.zeros_like(base)
    for arr, key in ((base, "base_color"), (em, "emission")):
        neg = np.argwhere(arr < 0)
        if len(neg):
            i, j = neg[0]
            _fail(f"materials['{key}'] must be >= 0: materials['{key}'][{i}][{j}] = {arr[i, j]}")
    textures = normalize_textures(materials.get("textures"))
    return base, em, normalize_closures(materials.get("closures"), base.shape[0], textures), textures


def _vec3(value, name):
    return _array(value, name, (3,), np.float64)


def _unit(value, name):
    v = _vec3(value, name)
    n = np.linalg.norm(v)
    if not n > 0:
        _fail(f"{name} must not be zero")
    return v / n


def normalize_lights(lights):
    """Check a list of light dicts; returns a list of complete dicts (arrays as float64 numpy)."""
    if lights is None:
        return []
    if isinstance(lights, dict):
        _fail("lights must be a list of dicts, got a dict")
    out = []
    worlds = 0
    for i, l in enumerate(lights):
        name = f"lights[{i}]"
        if not isinstance(l, dict):
            _fail(f"{name} must be a dict, got {type(l).__name__}")
        typ = l.get("type")
        if not isinstance(typ, str) or typ not in _LIGHT_KEYS:  # a list is unhashable: TypeError otherwise
            _fail(f"{name}['type'] must be one of {', '.join(sorted(_LIGHT_KEYS))}, got {typ!r}")
        _check_keys(l, _LIGHT_KEYS[typ], name)
        color = _vec3(l.get("color", (1.0, 1.0, 1.0)), f"{name}['color']")
        if (color < 0).any():
            _fail(f"{name}['color'] must be >= 0, got {color.tolist()}")
        d = {"type": typ, "color": color}
        m = None
        if "matrix" in l:
            m = _array(l["matrix"], f"{name}['matrix']", (4, 4), np.float64)
        if typ == "world":
            worlds += 1
            if worlds > 1:
                _fail(f"{name}: at most one world light")
            d["strength"] = _number(l.get("strength", 1.0), f"{name}['strength']", 0.0)
            if l.get("environment") is not None:
                d["environment"] = _environment(l["environment"], f"{name}['environment']")
            out.append(d)
            continue
        if "energy" in l and "strength" in l:
            _fail(f"{name}: give 'energy' or 'strength', not both")
        d["energy"] = _number(l.get("energy", l.get("strength", 10.0 if typ != "sun" else 1.0)),
                              f"{name}['energy']", 0.0)
        d["visible_camera"] = _bool(l.get("visible_camera", False), f"{name}['visible_camera']")
        d["convention"] = l.get("convention", "cycles-3.4")
        if not isinstance(d["convention"], str) or d["convention"] not in LIGHT_CONVENTIONS:
            _fail(f"{name}['convention'] must be one of {', '.join(LIGHT_CONVENTIONS)}, got {d['convention']!r}")
        d["normalize"] = _bool(l.get("normalize", True), f"{name}['normalize']")
        d["sphere"] = _bool(l.get("sphere", False), f"{name}['sphere']")
        if d["convention"] == "cycles-3.4" and (d["sphere"] or not d["normalize"]):
            _fail(f"{name}: 'sphere' and 'normalize': False are Cycles 4.x settings (Blender 4.0+ Soft Falloff "
                  f"off, 4.2+ Normalize off); give 'convention': 'cycles-4' with them")
        # Placement.
        if typ != "sun":
            if m is not None:
                if "position" in l:
                    _fail(f"{name}: give 'matrix' or 'position', not both")
                d["position"] = m[:3, 3].copy()
            elif "position" in l:
                d["position"] = _vec3(l["position"], f"{name}['position']")
            else:
                _fail(f"{name} needs 'matrix' or 'position'")
        if typ in ("sun", "spot", "area"):
            if m is not None:
                if "direction" in l:
                    _fail(f"{name}: give 'matrix' or 'direction', not both")
                z = m[:3, 2]
                if not np.linalg.norm(z) > 0:
                    _fail(f"{name}['matrix'] has a zero Z axis")
                d["direction"] = -z / np.linalg.norm(z)
                if typ == "spot" and d["convention"] == "cycles-4":
                    # Cycles 4.x measures the cone in the light's local frame: a scaled spot is elliptical
                    lin = m[:3, :3]
                    if abs(np.linalg.det(lin)) > 1e-12 * max(1.0, float(np.abs(lin).max())) ** 3:
                        inv = np.linalg.inv(lin)
                        if np.all(np.isfinite(inv)) and np.abs(inv).max() < 1e30:
                            d["spot_inverse"] = inv
            elif "direction" in l:
                d["direction"] = _unit(l["direction"], f"{name}['direction']")
            else:
                d["direction"] = np.array([0.0, 0.0, -1.0])
        if typ == "sun":
            d["angle"] = _number(l.get("angle", math.radians(0.526)), f"{name}['angle']", 0.0, math.pi)
            if d["angle"] >= math.pi:
                _fail(f"{name}['angle'] must be < pi")
        if typ in ("point", "spot"):
            d["radius"] = _number(l.get("radius", 0.25), f"{name}['radius']", 0.0)
        if typ == "spot":
            d["spot_size"] = min(math.pi, _number(l.get("spot_size", math.radians(45.0)), f"{name}['spot_size']",
                                                  0.0, _PI_F32))
            d["spot_blend"] = _number(l.get("spot_blend", 0.15), f"{name}['spot_blend']", 0.0, 1.0)
        if typ == "area":
            shape = str(l.get("shape", "SQUARE")).upper()
            if shape not in ("SQUARE", "RECTANGLE", "DISK", "ELLIPSE"):
                _fail(f"{name}['shape'] must be SQUARE, RECTANGLE, DISK or ELLIPSE, got {l.get('shape')!r}")
            d["shape"] = shape
            sx = _number(l.get("size", 0.25), f"{name}['size']", 0.0)
            sy = _number(l.get("size_y", 0.25), f"{name}['size_y']", 0.0) if shape in ("RECTANGLE", "ELLIPSE") else sx
            d["size"], d["size_y"] = sx, sy
            d["spread"] = min(math.pi, _number(l.get("spread", math.pi), f"{name}['spread']", 0.0, _PI_F32))
            if m is not None:
                if "axis_x" in l:
                    _fail(f"{name}: give 'matrix' or 'axis_x', not both")
                ax, ay = m[:3, 0], m[:3, 1]
            else:
                n = d["direction"]
                if "axis_x" in l:
                    ax = _vec3(l["axis_x"], f"{name}['axis_x']")
                    ax = ax - n * np.dot(ax, n)
                    if not np.linalg.norm(ax) > 1e-12:
                        _fail(f"{name}['axis_x'] must not be parallel to the direction")
                    ax = ax / np.linalg.norm(ax)
                else:
                    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
                    ax = helper - n * np.dot(helper, n)
                    ax = ax / np.linalg.norm(ax)
                # local Z = -direction; local Y = Z x X
                ay = np.cross(-n, ax)
            d["axis_u"] = np.asarray(ax, np.float64) * sx
            d["axis_v"] = np.asarray(ay, np.float64) * sy
        out.append(d)
    return out


def _environment(env, name):
    """Check a world's environment dict: path, colorspace, interpolation, rotation (3x3 applied to
    world directions before the lookup, default identity)."""
    if isinstance(env, str):
        env = {"path": env}
    if not isinstance(env, dict) or not isinstance(env.get("path"), str):
        _fail(f"{name} must be a dict with a 'path' (str)")
    _check_keys(env, {"path", "colorspace", "interpolation", "rotation", "name"}, name)
    t = normalize_textures([{k: v for k, v in env.items() if k in ("path", "colorspace", "interpolation")}])[0]
    R = _array(env.get("rotation", np.eye(3)), f"{name}['rotation']", (3, 3), np.float64)
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-4):
        _fail(f"{name}['rotation'] must be a rotation matrix")
    return {"path": t["path"], "srgb": t["srgb"], "interpolation": t["interpolation"],
            "rotation": [float(x) for x in R.ravel()]}


def pack_lights(lights):
    """Pack normalized light dicts into float32 [K, 22] rows for the native renderer."""
    rows = np.zeros((len(lights), _LIGHT_FIELDS), np.float32)
    for i, d in enumerate(lights):
        r = rows[i]
        typ = d["type"]
        if typ == "area":
            code = _LIGHT_TYPES["area_ellipse" if d["shape"] in ("DISK", "ELLIPSE") else "area_rect"]
        else:
            code = _LIGHT_TYPES[typ]
        r[0] = code
        r[1:4] = d["color"] * (d["strength"] if typ == "world" else d["energy"])
        if "position" in d:
            r[4:7] = d["position"]
        if "direction" in d:
            r[7:10] = d["direction"]
        if typ == "area":
            r[10:13] = d["axis_u"]
            r[13:16] = d["axis_v"]
            r[20] = d["spread"]
        else:
            r[20] = math.pi
        r[16] = d.get("radius", 0.0)
        r[17] = d.get("spot_size", math.pi)
        r[18] = d.get("spot_blend", 0.0)
        r[19] = d.get("angle", 0.0)
        r[21] = 1.0 if d.get("visible_camera", False) else 0.0
        r[22] = 1.0 if d.get("convention", "cycles-3.4") == "cycles-4" else 0.0
        r[23] = 1.0 if d.get("sphere", False) else 0.0
        r[24] = 1.0 if d.get("normalize", True) else 0.0
        if "spot_inverse" in d:
            r[25:34] = d["spot_inverse"].ravel()
    return rows


def normalize_settings(settings):
    """Check a settings dict and fill defaults; returns a complete dict."""
    if settings is None:
        settings = {}
    _check_keys(settings, _SETTINGS_DEFAULTS, "settings")
    s = dict(_SETTINGS_DEFAULTS)
    s.update(settings)
    s["samples"] = _number(s["samples"], "settings['samples']", 1, 1 << 24, integer=True)
    s["seed"] = _number(s["seed"], "settings['seed']", 0, (1 << 32) - 1, integer=True)
    s["adaptive_threshold"] = _number(s["adaptive_threshold"], "settings['adaptive_threshold']", 0.0, 1.0)
    s["adaptive_min_samples"] = _number(s["adaptive_min_samples"], "settings['adaptive_min_samples']", 0, 1 << 24,
                                        integer=True)
    s["time_limit"] = _number(s["time_limit"], "settings['time_limit']", 0.0, 1e9)
    s["threads"] = _number(s["threads"], "settings['threads']", 0, 4096, integer=True)
    s["max_bounces"] = _number(s["max_bounces"], "settings['max_bounces']", 0, 1024, integer=True)
    for k in ("diffuse_bounces", "glossy_bounces", "transmission_bounces", "transparent_bounces"):
        s[k] = _number(s[k], f"settings['{k}']", 0, 1 << 20, integer=True)
    if s["filter"] not in ("blackman_harris", "box", "gaussian"):
        _fail(f"settings['filter'] must be 'blackman_harris', 'box' or 'gaussian', got {s['filter']!r}")
    s["filter_width"] = _number(s["filter_width"], "settings['filter_width']", 0.01, 64.0)  # Blender's range
    for k in ("clamp_direct", "clamp_indirect"):
        s[k] = _number(s[k], f"settings['{k}']", 0.0)
    s["filter_glossy"] = _number(s["filter_glossy"], "settings['filter_glossy']", 0.0, 10.0)  # Blender's range
    s["light_threshold"] = _number(s["light_threshold"], "settings['light_threshold']", 0.0, 1.0)
    s["shadow_terminator_geometry_offset"] = _number(
        s["shadow_terminator_geometry_offset"], "settings['shadow_terminator_geometry_offset']", 0.0, 1.0)
    s["pass_seconds"] = _number(s["pass_seconds"], "settings['pass_seconds']", 0.0, exclusive_min=True)
    for k in ("film_transparent", "tilt_diffuse_normals", "microfacet_bump_shadowing", "aovs",
              "denoising_features", "texture_differentials", "adaptive_bright_linear", "caustics_reflective",
              "caustics_refractive"):
        s[k] = _bool(s[k], f"settings['{k}']")
    rs = s["rolling_shutter"]
    if isinstance(rs, str):
        if rs.upper() not in ("NONE", "TOP"):
            _fail(f"settings['rolling_shutter'] must be NONE or TOP (or a bool), got {rs!r}")
        s["rolling_shutter"] = rs.upper() == "TOP"
    else:
        s["rolling_shutter"] = _bool(rs, "settings['rolling_shutter']")
    s["rolling_shutter_duration"] = _number(s["rolling_shutter_duration"], "settings['rolling_shutter_duration']",
                                            0.0, 1.0)
    if s["memory_limit"] is not None:
        s["memory_limit"] = _number(s["memory_limit"], "settings['memory_limit']", 0, 1 << 62, integer=True)
    if s["shutter_curve"] is not None:
        c = _array(s["shutter_curve"], "settings['shutter_curve']", (None,))
        if c.size < 2:
            _fail(f"settings['shutter_curve'] needs at least 2 weights, got {c.size}")
        neg = np.nonzero(c < 0)[0]
        if neg.size:
            _fail(f"settings['shutter_curve'] must be >= 0: shutter_curve[{neg[0]}] = {c[neg[0]]}")
        if not c.sum() > 0:
            _fail("settings['shutter_curve'] must not be all zero")
        s["shutter_curve"] = c
    return s


def _native_arguments(accel, camera, materials, lights, settings, normals, uvs, attributes):
    """The checked, converted arguments of ``_native.render_native`` and ``_native.render_start`` (keywords)."""
    if not isinstance(accel, _native.Accel):
        _fail(f"accel must be an stbvh.Accel (from Scene.build), got {type(accel).__name__}")
    cam, transforms = normalize_camera(camera)
    base, emission, closures, textures = normalize_materials(materials)
    norm_lights = normalize_lights(lights)
    rows = pack_lights(norm_lights)
    environment = next((d["environment"] for d in norm_lights if d.get("environment") is not None), None)
    s = normalize_settings(settings)
    if uvs is not None and not isinstance(uvs, dict):
        _fail("uvs must be None or a dict {geometry id: float [P, 3, 2]}")
    if attributes is not None and not isinstance(attributes, dict):
        _fail("attributes must be None or a dict {geometry id: float [P, 3, C]}")
    if normals is not None and not isinstance(normals, dict):
        _fail("normals must be None or a dict {geometry id: float [P, 3, 3] or [steps, P, 3, 3]}")
    native_settings = {k: v for k, v in s.items() if k != "shutter_curve"}
    return dict(accel=accel, camera=cam, transforms=transforms, base_color=base, emission=emission, lights=rows,
                settings=native_settings, shutter_curve=s["shutter_curve"], normals=normals, closures=closures,
                textures=textures or None, uvs=uvs, environment=environment, attributes=attributes)


def render_full(accel, camera, materials, lights, settings, progress=None, normals=None, uvs=None, attributes=None):
    """Render and return the dict described in the module docstring (combined, AOVs, stats)."""
    args = _native_arguments(accel, camera, materials, lights, settings, normals, uvs, attributes)
    if progress is not None and not callable(progress):
        _fail("progress must be callable or None")
    return _native.render_native(progress=progress, **args)


#: The keys of render_start's ``denoise`` and their defaults (None: required).
DENOISE_OPTIONS = {"library": None, "start_sample": 1, "prefilter": False, "min_interval": 0.0, "interval_factor": 0.0}


def normalize_denoise(denoise):
    """Check render_start's ``denoise`` (None or a dict, see :func:`render_start`) and fill its defaults."""
    if denoise is None:
        return None
    _check_keys(denoise, DENOISE_OPTIONS, "denoise")
    library = denoise.get("library")
    if not isinstance(library, str) or not library:
        _fail(f"denoise library must be the path of the OpenImageDenoise library, got {library!r}")
    out = dict(DENOISE_OPTIONS, **denoise)
    out["start_sample"] = int(_number(out["start_sample"], "denoise start_sample", minimum=1, integer=True))
    out["prefilter"] = _bool(out["prefilter"], "denoise prefilter")
    out["min_interval"] = _number(out["min_interval"], "denoise min_interval", minimum=0.0)
    out["interval_factor"] = _number(out["interval_factor"], "denoise interval_factor", minimum=0.0)
    return out


def render_start(accel, camera, materials, lights, settings, normals=None, uvs=None, attributes=None, coarse=(),
                 denoise=None):
    """Start a progressive render on a native thread and return its ``RenderSession`` at once.

    The arguments are :func:`render_full`'s (no progress: the caller polls). No Python runs on the render
    thread, so it is safe beside Blender's main thread (Blender's viewport polls it between redraws):
    ``session.latest()`` gives (version, combined float32 [H, W, 4] rows top-down or None, fraction done),
    ``session.features()`` the denoising guides {albedo, normal} when ``settings["denoising_features"]``,
    ``session.done``, ``session.samples``, ``session.error``; ``session.stop()`` stops and joins it (dropping
    the session does too). ``coarse``: (width, height) pairs of one-sample passes rendered first, on the same
    thread (the viewport's start resolution divider); their images come out of ``latest()`` at their size,
    with fraction 0.

    ``denoise``: None, or {"library": path of libOpenImageDenoise (:func:`stbvh.denoise.library_path`),
    "start_sample": 1, "prefilter": False, "min_interval": 0.0, "interval_factor": 0.0}: the session's thread
    denoises the full image with OIDN (stbvh.denoise's filters; the guides are rendered, as with
    ``denoising_features``) once it has ``start_sample`` samples, then again when ``min_interval`` seconds and
    ``interval_factor`` times the last OIDN call have passed, and at the last sample. ``latest()`` then returns
    the newest denoised image (``latest(denoised=False)`` the newest pass), ``session.denoise_seconds`` each
    OIDN call, ``session.denoised_samples`` the samples of the denoised image, and ``session.denoise_error``
    why there is none (the library does not load, OIDN failed; the noisy image goes on)."""
    pairs = [(int(w), int(h)) for w, h in coarse]
    options = normalize_denoise(denoise)
    if options is not None and (settings is None or isinstance(settings, dict)):
        settings = dict(settings or {}, denoising_features=True)
    return _native.render_start(coarse=pairs, denoise=options,
                                **_native_arguments(accel, camera, materials, lights, settings, normals, uvs,
                                                    attributes))


def render(accel, camera, materials, lights, settings, progress=None, normals=None, uvs=None, attributes=None):
    """Path-trace an image: float32 [height, width, 4] linear RGBA, rows top-down.

    With settings["aovs"] = True returns a dict {"combined", "depth", "normal", "albedo", "stats"}.
    See the module docstring for the dict formats (and `normals`).
    """
    out = render_full(accel, camera, materials, lights, settings, progress, normals, uvs, attributes)
    if "depth" in out or "denoising_albedo" in out:
        return out
    return out["combined"]


def write_image(path, image):
    """Write float [H, W], [H, W, 1|3|4] (rows top-down) with OpenImageIO.

    .exr (and .hdr/.tif/.pfm) keep linear float values; .png and other 8-bit formats get
    sRGB-encoded 8-bit colour (un-premultiplied where 0 < alpha < 1) and linear alpha.
    """
    import os

    path = os.fspath(path)
    img = np.asarray(image)
    if img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] not in (1, 2, 3, 4)):
        _fail(f"image must have shape [H, W] or [H, W, 1..4], got {img.shape}")
    if img.shape[0] < 1 or img.shape[1] < 1:
        _fail(f"image must not be empty, got {img.shape}")
    if not np.issubdtype(img.dtype, np.number):
        _fail(f"image must be numeric, got dtype {img.dtype}")
    _native.write_image(path, np.ascontiguousarray(img, dtype=np.float32))


def read_image(path):
    """Read an image with OpenImageIO: float32 [H, W, C], rows top-down, values as stored (EXR linear;
    8-bit files as encoded value / 255). Raises ValueError if it cannot be read."""
    import os

    return _native.read_image(os.fspath(path))

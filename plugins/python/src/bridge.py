"""The Python side of the Xface-rs Python bridge (plugins/python).

The bridge's Rust side calls these functions with the GIL held. It hands the region over as
bytes in native byte order and takes the weights back the same way; everything a deformer sees
and returns is numpy.
"""

import dataclasses
import importlib.util
import os
import re
import site
import sys
import traceback

if not getattr(sys, "argv", None):
    sys.argv = ["xface"]

# An embedded interpreter does not see an activated virtual environment by itself.
_venv = os.environ.get("VIRTUAL_ENV")
if _venv:
    site.addsitedir(
        os.path.join(
            _venv, "lib", f"python{sys.version_info[0]}.{sys.version_info[1]}", "site-packages"
        )
    )

FALLOFFS = ("spherical", "along_x", "along_y", "along_z", "uniform")


class XfaceError(Exception):
    """A rule of the bridge broken: its message is the whole story (no traceback)."""


def _numpy():
    try:
        import numpy
    except ImportError as error:
        raise XfaceError(
            f"Python deformers need numpy, which {sys.executable or 'this Python'} cannot "
            f"import ({error}): pip install numpy"
        ) from None
    return numpy


@dataclasses.dataclass(frozen=True)
class Point:
    """A feature point of the region."""

    name: str  # its MPEG-4 name, e.g. "2.1"
    position: object  # rest position, shape (3,), float64
    vertex: object  # its vertex (a region vertex index), or None
    zone: object  # its zone of influence: region vertex indices, ascending, int64


@dataclasses.dataclass(frozen=True)
class Influence:
    """A control channel: a FAP's influence on a feature point."""

    point: int  # index into region.points
    falloff: str  # one of FALLOFFS: how the point's distance is measured
    weight: float  # the config's weight (already part of the control displacement)
    fap: int  # the FAP number, 3 to 68


@dataclasses.dataclass(frozen=True)
class Region:
    """What a deformer binds to: one region's rest geometry.

    Vertices are the region's own (the union of its points' zones), indexed 0..len(vertices).
    """

    name: str
    vertices: object  # (n, 3) float64: rest positions
    triangles: object  # (t, 3) int64: the triangles among the region's vertices
    points: list  # [Point]
    influences: list  # [Influence]: the control channels, in config order (a weight column each)
    boundary: object  # (b,) int64: vertices with an edge to the skin outside

    def edge_of(self, zone):
        """The vertices of `zone` (region vertex indices) with an edge to a vertex outside it,
        in the region's triangles or to the skin outside the region: where weights fade to 0."""
        np = _numpy()
        inside = np.zeros(len(self.vertices), dtype=bool)
        inside[zone] = True
        corners = inside[self.triangles]
        mixed = self.triangles[corners.any(axis=1) & ~corners.all(axis=1)]
        edge = np.union1d(mixed[inside[mixed]], self.boundary[inside[self.boundary]])
        return edge.astype(np.int64)

    def triangles_of(self, zone):
        """The triangles among the vertices of `zone`, as indices into `zone`."""
        np = _numpy()
        local = np.full(len(self.vertices), -1, dtype=np.int64)
        local[zone] = np.arange(len(zone))
        mapped = local[self.triangles]
        return mapped[(mapped >= 0).all(axis=1)]


_loaded = 0
_modules = {}


def _module(path):
    """The module at `path`, run once (its deformers and its sources come from the same run)."""
    global _loaded
    if path in _modules:
        return _modules[path]
    directory = os.path.dirname(path)
    if directory not in sys.path:
        sys.path.insert(0, directory)
    _loaded += 1
    stem = re.sub(r"\W", "_", os.path.splitext(os.path.basename(path))[0])
    name = f"xface_plugin_{_loaded}_{stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise XfaceError("not a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    if not any(hasattr(module, n) for n in ("DEFORMERS", "Deformer", "SOURCES", "Source")):
        raise XfaceError(
            "defines no deformer and no source: give it a class `Deformer` or `Source`, or "
            "list them in `DEFORMERS` or `SOURCES`"
        )
    _modules[path] = module
    return module


def _listed(module, listing, single):
    """What a module lists in `listing` (e.g. DEFORMERS), else its class `single`, else none."""
    if hasattr(module, listing):
        return list(getattr(module, listing))
    return [getattr(module, single)] if hasattr(module, single) else []


def load(path):
    """The deformers of the module at `path`: (object, name, version, description, params),
    params as (name, default, description)."""
    return describe_all(_listed(_module(path), "DEFORMERS", "Deformer"))


def load_sources(path):
    """The animation sources of the module at `path`, described as `load` describes
    deformers."""
    sources = _listed(_module(path), "SOURCES", "Source")
    return [_describe(s() if isinstance(s, type) else s, "source", "open") for s in sources]


def describe_all(deformers):
    """Deformers (classes are instantiated) as `load` gives them: the module's, or objects a
    program that runs Python hands over directly (the `xface` package's `Registry.add`)."""
    return [_describe(d() if isinstance(d, type) else d) for d in deformers]


_SIGNATURES = {"bind": "bind(self, region, params)", "open": "open(self, input, params)"}


def _describe(deformer, role="deformer", method="bind"):
    kind = type(deformer).__name__
    name = getattr(deformer, "name", None)
    if not isinstance(name, str) or not name:
        raise XfaceError(f"{role} class `{kind}` has no `name` (a string, e.g. \"biharmonic\")")
    if not callable(getattr(deformer, method, None)):
        raise XfaceError(f"{role} `{name}` has no method `{_SIGNATURES[method]}`")
    version = str(getattr(deformer, "version", "0.1.0"))
    description = getattr(deformer, "description", None) or (type(deformer).__doc__ or "")
    description = " ".join(str(description).split())
    params = []
    for param, declared in dict(getattr(deformer, "params", {})).items():
        default, text = declared if isinstance(declared, tuple) else (declared, "")
        try:
            default = float(default)
        except (TypeError, ValueError):
            raise XfaceError(
                f"{role} `{name}`: param `{param}` has the default {default!r}; "
                "params are numbers"
            ) from None
        params.append((str(param), default, str(text)))
    return deformer, name, version, description, params


def region(name, vertices, triangles, boundary, points, influences):
    """The region from the bridge's bytes: points as (name, x, y, z, vertex, zone bytes),
    influences as (point, falloff code, weight, fap)."""
    np = _numpy()

    def indices(data):
        return np.frombuffer(data, dtype=np.uint32).astype(np.int64)

    return Region(
        name=name,
        vertices=np.frombuffer(vertices, dtype=np.float32).astype(np.float64).reshape(-1, 3),
        triangles=indices(triangles).reshape(-1, 3),
        points=[
            Point(p, np.array([x, y, z]), None if v < 0 else v, indices(zone))
            for p, x, y, z, v, zone in points
        ],
        influences=[
            Influence(point, FALLOFFS[falloff] if falloff < len(FALLOFFS) else "spherical",
                      weight, fap)
            for point, falloff, weight, fap in influences
        ],
        boundary=indices(boundary),
    )


def bind(deformer, name, region, params):
    """Binds `deformer` (called `name`): ("linear", rows, columns, values) as bytes, or
    ("apply", the bound object)."""
    np = _numpy()
    result = deformer.bind(region, params)
    shape = (len(region.vertices), len(region.influences))
    expected = (
        f"the weights (a numpy array or scipy sparse matrix of shape {shape}: a row per region "
        "vertex, a column per influence) or an object with a method apply(controls)"
    )
    if hasattr(result, "tocoo") and hasattr(result, "shape"):
        _check_shape(result.shape, shape, name)
        coo = result.tocoo()
        _check_shape(coo.shape, shape, name)
        # Counted before anything is summed or copied: the region has shape[0] × shape[1]
        # cells, and no more entries than that are kept.
        if coo.nnz > shape[0] * shape[1]:
            raise XfaceError(
                f"`{name}`.bind returned {coo.nnz} weight entries for {shape[0]} × {shape[1]} "
                "cells; at most one per cell"
            )
        coo.sum_duplicates()
        rows, columns, values = coo.row, coo.col, _numbers(coo.data, name, "weights")
    elif isinstance(result, np.ndarray):
        _check_shape(result.shape, shape, name)
        values = _numbers(result, name, "weights")
        rows, columns = np.nonzero(values != 0)
        values = values[rows, columns]
    elif result is not None and callable(getattr(result, "apply", None)):
        return ("apply", result)
    else:
        raise XfaceError(f"`{name}`.bind returned {_kind(result)}; expected {expected}")
    with np.errstate(over="ignore", invalid="ignore"):
        return (
            "linear",
            np.ascontiguousarray(rows, dtype=np.uint32).tobytes(),
            np.ascontiguousarray(columns, dtype=np.uint32).tobytes(),
            np.ascontiguousarray(values, dtype=np.float32).tobytes(),
        )


def apply(bound, name, controls, vertex_count):
    """One frame of a deformer that is not linear: controls (m, 3) in, (n, 3) float32 bytes out."""
    np = _numpy()
    controls = np.frombuffer(controls, dtype=np.float32).astype(np.float64).reshape(-1, 3)
    moved = bound.apply(controls)
    if not isinstance(moved, np.ndarray):
        raise XfaceError(
            f"`{name}`.apply returned {_kind(moved)}; expected a numpy array of shape "
            f"({vertex_count}, 3)"
        )
    if moved.shape != (vertex_count, 3):
        raise XfaceError(
            f"`{name}`.apply returned an array of shape {moved.shape}; expected "
            f"({vertex_count}, 3): a displacement per region vertex"
        )
    with np.errstate(over="ignore", invalid="ignore"):
        return np.ascontiguousarray(_numbers(moved, name, "displacements"), dtype=np.float32).tobytes()


def open_source(source, name, input, params):
    """Opens `source` (called `name`) on `input` (a path or None) with `params` (a dict):
    (stream, duration or -1, frame rate or 0, FAP numbers as uint32 bytes, morph target
    names)."""
    np = _numpy()
    stream = source.open(input, params)
    if stream is None or not callable(getattr(stream, "sample", None)):
        raise XfaceError(
            f"`{name}`.open returned {_kind(stream)}; expected an object with a method "
            "sample(t) and the list `faps` of the FAP numbers it sets"
        )
    faps = getattr(stream, "faps", None)
    try:
        faps = [int(f) for f in faps]
    except (TypeError, ValueError):
        raise XfaceError(
            f"`{name}`.open returned a stream whose `faps` is {_kind(faps)}; expected the list "
            "of the FAP numbers (3 to 68) it sets, in the order of sample's values"
        ) from None
    bad = [f for f in faps if not 3 <= f <= 68]
    if bad or len(set(faps)) != len(faps):
        what = f"FAP {bad[0]}; FAPs are 3 to 68" if bad else "a FAP twice"
        raise XfaceError(f"`{name}`.open returned a stream that sets {what}")
    targets = [str(t) for t in getattr(stream, "morph_targets", [])]
    duration = getattr(stream, "duration", None)
    rate = getattr(stream, "frame_rate", None)
    return (
        stream,
        -1.0 if duration is None else float(duration),
        0.0 if rate is None else float(rate),
        np.asarray(faps, dtype=np.uint32).tobytes(),
        targets,
    )


def sample(stream, name, time, fap_count, target_count):
    """One sample of an opened source: (FAP values, weights) as float32 bytes, checked."""
    np = _numpy()
    result = stream.sample(time)
    if target_count:
        if not (isinstance(result, tuple) and len(result) == 2):
            raise XfaceError(
                f"`{name}`.sample returned {_kind(result)}; expected (FAP values, weights): it "
                f"sets {target_count} morph targets"
            )
        values, weights = result
    else:
        values, weights = result, np.zeros(0)
    values = _samples(values, (fap_count,), name, "FAP values", "a value per FAP in `faps`")
    weights = _samples(weights, (target_count,), name, "weights", "a weight per morph target")
    return values.tobytes(), weights.tobytes()


def notices(stream):
    """What the stream's optional `notices()` gives since the last call, a notice a line."""
    method = getattr(stream, "notices", None)
    if not callable(method):
        return ""
    return "\n".join(str(n) for n in method() or [])


def _samples(array, shape, name, what, meaning):
    np = _numpy()
    try:
        array = np.asarray(array, dtype=np.float64)
    except (TypeError, ValueError):
        raise XfaceError(f"`{name}`.sample returned {what} that are not numbers") from None
    if array.shape != shape:
        raise XfaceError(
            f"`{name}`.sample returned {what} of shape {array.shape}; expected {shape}: {meaning}"
        )
    bad = np.flatnonzero(~np.isfinite(array))
    if bad.size:
        raise XfaceError(f"`{name}`.sample returned {what} with {array[bad[0]]} at index {bad[0]}")
    with np.errstate(over="ignore"):
        single = array.astype(np.float32)
    if not np.isfinite(single).all():
        raise XfaceError(f"`{name}`.sample returned {what} too large for 32-bit floats")
    return single


def _check_shape(found, expected, name):
    if tuple(found) != expected:
        raise XfaceError(
            f"`{name}`.bind returned weights of shape {tuple(found)}; expected {expected}: "
            "a row per region vertex, a column per influence"
        )


def _numbers(array, name, what):
    np = _numpy()
    if array.dtype.kind not in "biuf":
        raise XfaceError(f"`{name}` returned {what} of dtype {array.dtype}; expected numbers")
    return array.astype(np.float64, copy=False)


def _kind(value):
    if value is None:
        return "None"
    return f"a {type(value).__module__}.{type(value).__qualname__}".replace("a builtins.", "a ")


def describe_error(error, tb):
    """An exception (and its traceback) as the host shows it: a rule of the bridge as its
    message, anything else with the plugin's part of the traceback."""
    if isinstance(error, XfaceError):
        return str(error)
    bridge = describe_error.__code__.co_filename
    while tb is not None and tb.tb_frame.f_code.co_filename == bridge:
        tb = tb.tb_next
    return "".join(traceback.format_exception(type(error), error, tb)).rstrip()

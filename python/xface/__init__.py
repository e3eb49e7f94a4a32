"""Xface-rs from Python: MPEG-4 facial animation faces, FAP files and deformer comparisons as
numpy arrays.

>>> import xface
>>> face = xface.Face.open()                      # the built-in MakeHuman head
>>> take = xface.read_fap("joy.fap")              # frames x 68, NaN where a frame sets no FAP
>>> vertices = face.deform(take)                  # frames x vertices x 3, float32
>>> table = xface.compare(face, take, deformers=["raised-cosine", "rbf"])
>>> table.metrics["diff_rms"]                     # one value per deformer and frame

A take's column ``i`` is FAP ``i + 1``. FAP 1 (viseme) and FAP 2 (expression) are not numbers:
their columns stay NaN and a take carries them as arrays of their own (see :class:`Take`).
Every error of the host is an :class:`XfaceError` with its message: the file, the line and
column or the element, what was expected and what was found.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import XfaceError, Registry

__all__ = [
    "FAP_COUNT",
    "Comparison",
    "Face",
    "Fit",
    "Phonemes",
    "ArkitTake",
    "Registry",
    "Take",
    "XfaceError",
    "compare",
    "fit",
    "read_arkit",
    "read_fap",
    "read_fdp",
    "read_phonemes",
    "write_fap",
]

__version__: str = _native.VERSION

#: FAPs in a frame (MPEG-4: 2 high-level, 66 low-level).
FAP_COUNT: int = _native.FAP_COUNT

#: The fields of a viseme row (FAP 1): two of the 14 visemes, the weight of the first in 63rds,
#: and the ``viseme_def`` flag.
VISEME_FIELDS: Tuple[str, ...] = ("select1", "select2", "blend", "define")

#: The fields of an expression row (FAP 2): two of the six expressions with intensities in
#: 63rds, and the ``init_face`` and ``expression_def`` flags.
EXPRESSION_FIELDS: Tuple[str, ...] = (
    "select1",
    "intensity1",
    "select2",
    "intensity2",
    "init_face",
    "define",
)

PathLike = Union[str, "os.PathLike[str]"]
Params = Union[str, Mapping[str, Any]]


@dataclass
class Take:
    """An animation as arrays: one row per frame at ``fps`` frames a second.

    ``values``: frames x 68 float64, column ``i`` is FAP ``i + 1`` in its own unit (FAPU/1024,
    or 1e-5 rad), NaN where the frame does not set that FAP (it rests, or, in a file the
    player holds, keeps its last value: see :meth:`held`). ``viseme``: frames x 4 int32
    (:data:`VISEME_FIELDS`), ``expression``: frames x 6 int32 (:data:`EXPRESSION_FIELDS`),
    ``-1`` in a row's first field where the frame has none. ``weights``: morph-target weights
    by target name, one float32 per frame.
    """

    values: np.ndarray
    fps: float = 25.0
    viseme: Optional[np.ndarray] = None
    expression: Optional[np.ndarray] = None
    weights: Dict[str, np.ndarray] = field(default_factory=dict)
    name: str = ""
    notices: List[str] = field(default_factory=list)

    @property
    def frames(self) -> int:
        """The number of frames."""
        return int(np.shape(self.values)[0])

    @property
    def times(self) -> np.ndarray:
        """Each frame's time in seconds."""
        return np.arange(self.frames) / self.fps

    def fap(self, number: int) -> np.ndarray:
        """The values of FAP ``number`` (3 to 68), one per frame (NaN where not set)."""
        if not 3 <= number <= FAP_COUNT:
            raise ValueError(f"FAP {number}: expected a low-level FAP, 3 to {FAP_COUNT}")
        return np.asarray(self.values)[:, number - 1]

    def held(self) -> "Take":
        """The take with each FAP a frame does not set holding its last set value, as the
        player reads a FAP file (``Sampling::Hold``); before its first value a FAP rests."""
        values = np.array(self.values, dtype=np.float64)
        rows = np.arange(values.shape[0])[:, np.newaxis]
        last_set = np.where(np.isnan(values), 0, rows)
        np.maximum.accumulate(last_set, axis=0, out=last_set)
        values = values[last_set, np.arange(values.shape[1])]
        return Take(values, self.fps, self.viseme, self.expression, dict(self.weights), self.name)

    def __getitem__(self, frames: Union[int, slice]) -> "Take":
        """The frames ``frames`` (an index or a slice) as a take."""
        rows = slice(frames, frames + 1) if isinstance(frames, int) else frames
        pick = lambda a: None if a is None else np.asarray(a)[rows]  # noqa: E731
        return Take(
            np.asarray(self.values)[rows],
            self.fps,
            pick(self.viseme),
            pick(self.expression),
            {name: np.asarray(w)[rows] for name, w in self.weights.items()},
            self.name,
        )

    def _arrays(self) -> Dict[str, Any]:
        return _take_arrays(self.values, self.viseme, self.expression, self.weights)


def _take_arrays(
    values: Any,
    viseme: Any = None,
    expression: Any = None,
    weights: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Any]:
    """A take's arrays as the native module reads them (contiguous, of its types)."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    if values.ndim == 1:
        values = values[np.newaxis, :]
    if values.ndim != 2:
        raise XfaceError(f"faps: expected 68 values or frames x 68, found shape {values.shape}")

    def rows(array: Any, dtype: Any) -> Optional[np.ndarray]:
        if array is None:
            return None
        array = np.ascontiguousarray(array, dtype=dtype)
        return array[np.newaxis, :] if array.ndim == 1 else array

    given = dict(weights or {})
    names = list(given)
    table = None
    if names:
        columns = [np.asarray(given[n], dtype=np.float32).reshape(-1) for n in names]
        table = np.ascontiguousarray(np.stack(columns, axis=1))
    return {
        "values": values,
        "viseme": rows(viseme, np.int32),
        "expression": rows(expression, np.int32),
        "weight_names": names,
        "weights": table,
    }


def _take_of(arrays: Mapping[str, Any], fps: float, name: str = "") -> Take:
    names = arrays["weight_names"]
    weights = {n: arrays["weights"][:, k].copy() for k, n in enumerate(names)}
    return Take(
        values=arrays["values"],
        fps=fps,
        viseme=arrays["viseme"],
        expression=arrays["expression"],
        weights=weights,
        name=name,
        notices=list(arrays.get("notices", [])),
    )


def _ron(params: Optional[Params]) -> Optional[str]:
    """Params as the RON text the host reads: a mapping becomes a struct ``(name: value)``."""
    if params is None or isinstance(params, str):
        return params

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float, np.integer, np.floating)):
            return repr(float(v)) if isinstance(v, (float, np.floating)) else str(int(v))
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, Mapping):
            return "(" + ", ".join(f"{k}: {value(x)}" for k, x in v.items()) + ")"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise XfaceError(f"params: {v!r} has no RON form (numbers, bools, strings, lists, dicts)")

    return value(dict(params))


class Face:
    """A face loaded from its config, with a deformer per region.

    Open one with :meth:`Face.open`. Its rest geometry is in :attr:`rest` and
    :attr:`triangles`; :meth:`deform` plays FAP frames on it.
    """

    def __init__(self, native: "_native.Face") -> None:
        self._native = native

    @classmethod
    def open(
        cls,
        config: Optional[PathLike] = None,
        deformer: Optional[str] = None,
        params: Optional[Params] = None,
        preset: Optional[str] = None,
        regions: Optional[Sequence[str]] = None,
        registry: Optional[Registry] = None,
    ) -> "Face":
        """Loads the face of ``config`` (a ``.face.ron``; the built-in MakeHuman head when
        ``None``). ``deformer`` (with ``params``, a dict or RON text) or the config's
        ``preset`` replaces every region's deformer, or only those of ``regions``.
        ``registry`` offers deformers beyond the built-ins (plugins, Python objects)."""
        native = _native.Face.open(
            None if config is None else os.fspath(config),
            deformer,
            _ron(params),
            preset,
            None if regions is None else list(regions),
            registry,
        )
        return cls(native)

    @property
    def name(self) -> str:
        """The config's name for the face."""
        return self._native.name

    @property
    def rest(self) -> np.ndarray:
        """Rest positions of every face vertex (all meshes), vertices x 3 float32."""
        return self._native.rest

    @property
    def meshes(self) -> List[Dict[str, Any]]:
        """The meshes in config order: ``file`` (``None`` for a built-in one) and the
        ``vertices`` of :attr:`rest` it holds, as ``(first, end)``."""
        return self._native.meshes

    @property
    def triangles(self) -> np.ndarray:
        """Triangles as indices into :attr:`rest`, triangles x 3 uint32."""
        return self._native.triangles

    @property
    def feature_points(self) -> Dict[str, int]:
        """Each placed MPEG-4 feature point (``"2.1"``, ...) and its vertex."""
        return self._native.feature_points

    @property
    def regions(self) -> List[Dict[str, Any]]:
        """The regions in config order: ``name``, ``deformer`` and ``vertices`` of each."""
        return self._native.regions

    @property
    def fapu(self) -> Dict[str, float]:
        """The FAPU distances (ES0, IRISD0, ENS0, MNS0, MW0) in mesh units; a FAP's unit is
        its distance / 1024."""
        return self._native.fapu

    @property
    def size(self) -> float:
        """The diagonal of the rest face's bounding box, mesh units."""
        return self._native.size

    @property
    def warnings(self) -> List[str]:
        """What the face ignores, or what looks wrong in its config but does not stop it."""
        return self._native.warnings

    def deform(
        self,
        faps: Union[Take, np.ndarray, Sequence[float]],
        viseme: Any = None,
        expression: Any = None,
        weights: Optional[Mapping[str, Any]] = None,
        out: Optional[np.ndarray] = None,
    ) -> np.ndarray:
        """Where every vertex is for each frame: a 68-vector gives vertices x 3, a frames x 68
        array or a :class:`Take` frames x vertices x 3 (float32, the head's turn applied, as
        ``xface deform -o`` writes an OBJ). NaN is a FAP the frame does not set. The frames
        are deformed by the host's batch kernel with the GIL released, into ``out`` when
        given (a C-contiguous float32 array of the result's shape, reused across calls)."""
        if isinstance(faps, Take):
            return self._native.deform(faps._arrays(), out)
        arrays = _take_arrays(faps, viseme, expression, weights)
        single = np.ndim(faps) == 1
        if single and out is not None:
            if not out.flags["C_CONTIGUOUS"]:
                raise XfaceError("out: expected a C-contiguous array")
            self._native.deform(arrays, out.reshape((1,) + out.shape))
            return out
        moved = self._native.deform(arrays, out)
        return moved[0] if single else moved

    def play(
        self,
        fap: Optional[PathLike] = None,
        pho: Optional[PathLike] = None,
        anim: Optional[PathLike] = None,
        arkit: Optional[PathLike] = None,
        fps: Optional[float] = None,
        duration: Optional[float] = None,
    ) -> Take:
        """The animation of these files as this face plays it (what ``xface render --fap
        ... --pho ...`` plays: FAPs held between a file's frames, phonemes as visemes,
        blendshapes retargeted), sampled at ``fps`` (the input's own rate, else 25)."""
        path = lambda p: None if p is None else os.fspath(p)  # noqa: E731
        arrays = self._native.play(path(fap), path(pho), path(anim), path(arkit), fps, duration)
        return _take_of(arrays, arrays["fps"])

    def fit(
        self,
        target: np.ndarray,
        first: int = 0,
        rigid: bool = True,
        map: str = "standard",
    ) -> Union["Fit", List["Fit"]]:
        """See :func:`fit`."""
        return fit(self, target, first=first, rigid=rigid, map=map)

    def __repr__(self) -> str:
        return f"<xface.Face {self.name!r}: {len(self.rest)} vertices, {len(self.regions)} regions>"


@dataclass
class Fit:
    """FAP values fitted to a target shape: ``faps`` (68, NaN where not fitted), the head's
    ``turn`` (yaw, pitch, roll in radians) and ``translation``, the feature points' RMS
    residual (mesh units), and the FAPs that ended at their range's bound."""

    faps: np.ndarray
    turn: Tuple[float, float, float]
    translation: Tuple[float, float, float]
    rms_residual: float
    at_bounds: List[int]


def fit(
    face: Face,
    target: np.ndarray,
    first: int = 0,
    rigid: bool = True,
    map: str = "standard",
) -> Union[Fit, List[Fit]]:
    """The FAP values whose motion comes closest to ``target``: where face vertices
    ``first...`` are (vertices x 3, or frames x vertices x 3 for one fit per frame), as
    ``xface fit`` makes them. ``map``: ``"standard"`` (the standard's feature-point motion),
    ``"face"`` (this face's deformation at its feature points) or ``"dense"`` (at every
    vertex); ``rigid`` fits and removes the head's motion first."""
    target = np.asarray(target, dtype=np.float32)
    if target.ndim == 3:
        return [_fit_one(face, frame, first, rigid, map) for frame in target]
    return _fit_one(face, target, first, rigid, map)


def _fit_one(face: Face, target: np.ndarray, first: int, rigid: bool, map: str) -> Fit:
    found = face._native.fit(np.ascontiguousarray(target), first, rigid, map)
    return Fit(
        faps=found["faps"],
        turn=tuple(found["turn"]),
        translation=tuple(found["translation"]),
        rms_residual=found["rms_residual"],
        at_bounds=list(found["at_bounds"]),
    )


@dataclass
class Comparison:
    """What :func:`compare` measured: ``metrics``, one array per column of ``xface compare``'s
    ``metrics.csv`` (a row per deformer and frame; ``pandas.DataFrame(metrics)`` is that
    table), and ``summary``, its ``summary.json`` (each metric's mean, max and worst frame
    per deformer)."""

    metrics: Dict[str, Any]
    summary: Dict[str, Any]

    def of(self, deformer: str, metric: str) -> np.ndarray:
        """One deformer's ``metric`` over the frames."""
        rows = np.asarray(self.metrics["deformer"]) == deformer
        if not rows.any():
            known = ", ".join(dict.fromkeys(self.metrics["deformer"]))
            raise KeyError(f"no deformer labelled {deformer!r}; compared: {known}")
        return np.asarray(self.metrics[metric])[rows]


def compare(
    face: Face,
    faps: Union[Take, np.ndarray],
    deformers: Sequence[str],
    params: Optional[Mapping[str, Params]] = None,
    reference: Optional[str] = None,
    regions: Optional[Sequence[str]] = None,
    fps: Optional[float] = None,
) -> Comparison:
    """Plays ``faps`` on ``face`` under each of ``deformers`` (``params``: by deformer name)
    and measures each frame against ``reference`` (the first deformer when ``None``), as
    ``xface compare`` does; only ``regions`` switch deformer when given. ``fps``: the take's
    own, or 25 for an array."""
    take = faps if isinstance(faps, Take) else Take(np.asarray(faps, dtype=np.float64))
    rate = float(fps if fps is not None else take.fps)
    specs = [f"{name}:{_ron(p)}" for name, p in (params or {}).items()]
    metrics, summary = _native.compare(
        face._native,
        take._arrays(),
        rate,
        list(deformers),
        specs,
        reference,
        None if regions is None else list(regions),
    )
    return Comparison(metrics=metrics, summary=json.loads(summary))


def read_fap(path: PathLike) -> Take:
    """A FAP file (Xface's, Greta's, a SEMAINE stream) as a :class:`Take`: each frame as
    written, NaN where its mask sets no FAP."""
    arrays = _native.read_fap(os.fspath(path))
    return _take_of(arrays, arrays["fps"], arrays["name"])


def write_fap(
    path: PathLike,
    faps: Union[Take, np.ndarray],
    fps: Optional[float] = None,
    name: str = "xface-rs",
    force: bool = False,
) -> None:
    """Writes ``faps`` as a FAP file (version 2.1) that Xface and :func:`read_fap` read back.
    An existing file is replaced only with ``force``, and never left half written."""
    take = faps if isinstance(faps, Take) else Take(np.asarray(faps, dtype=np.float64))
    rate = float(fps if fps is not None else take.fps)
    _native.write_fap(os.fspath(path), take._arrays(), rate, name, force)


def read_fdp(path: PathLike) -> Dict[str, Any]:
    """An Xface ``.fdp`` file: ``fapu``, ``translation``, ``rotation``, ``entities`` and
    ``points`` (each feature point's ``name``, control vertex ``index``, submesh ``affects``,
    zone ``indices`` and ``influences`` as ``(weight, FAP number, type)``)."""
    return _native.read_fdp(os.fspath(path))


@dataclass
class Phonemes:
    """Phoneme timings: each phoneme's symbol and its start and end in seconds."""

    symbols: List[str]
    starts: np.ndarray
    ends: np.ndarray
    format: str
    notices: List[str] = field(default_factory=list)


def read_phonemes(path: PathLike, format: Optional[str] = None) -> Phonemes:
    """A phoneme file (Xface ``.pho``, MBROLA, Festival, MaryTTS XML, Furhat, seconds), its
    ``format`` named or told from the contents."""
    found = _native.read_phonemes(os.fspath(path), format)
    return Phonemes(found["symbols"], found["starts"], found["ends"], found["format"], found["notices"])


@dataclass
class ArkitTake:
    """An ARKit blendshape take: the ``columns`` it plays (blendshapes, head and eye angles),
    each row's time in seconds, and ``values`` (rows x columns)."""

    columns: List[str]
    times: np.ndarray
    values: np.ndarray

    def column(self, name: str) -> np.ndarray:
        """The values of one column."""
        return self.values[:, self.columns.index(name)]


def read_arkit(path: PathLike, frame_rate: float = 60.0) -> ArkitTake:
    """An ARKit blendshape CSV (Live Link Face); ``frame_rate`` reads ``HH:MM:SS:FF``
    timecodes."""
    found = _native.read_arkit(os.fspath(path), frame_rate)
    return ArkitTake(list(found["columns"]), found["times"], found["values"])

"""Types of the native module under `xface` (PyO3). Use the `xface` package's wrappers; these
take a take's arrays as a dict (`values`, `viseme`, `expression`, `weight_names`, `weights`)."""

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

FAP_COUNT: int
VERSION: str

class XfaceError(Exception):
    """An error of the Xface-rs host, with its located message."""

TakeArrays = Dict[str, Any]

class Registry:
    """The deformers faces are loaded with: the built-ins, plugin libraries, `.py` modules
    and Python deformer objects."""

    def __init__(self) -> None: ...
    @property
    def deformers(self) -> List[Tuple[str, str, str, str]]:
        """`(name, version, description, origin)` of every deformer."""
    def load(self, path: str) -> List[str]:
        """Registers a plugin's deformers (a Rust or C library, or a `.py` module run in
        this interpreter); returns their names."""
    def add(self, objects: Any) -> List[str]:
        """Registers Python deformer objects (or classes) given directly, checked as a `.py`
        module's `DEFORMERS` are; returns their names."""

class Face:
    @staticmethod
    def open(
        config: Optional[str] = None,
        deformer: Optional[str] = None,
        params: Optional[str] = None,
        preset: Optional[str] = None,
        regions: Optional[Sequence[str]] = None,
        registry: Optional[Registry] = None,
    ) -> "Face": ...
    @property
    def name(self) -> str: ...
    @property
    def rest(self) -> npt.NDArray[np.float32]: ...
    @property
    def meshes(self) -> List[Dict[str, Any]]: ...
    @property
    def triangles(self) -> npt.NDArray[np.uint32]: ...
    @property
    def feature_points(self) -> Dict[str, int]: ...
    @property
    def regions(self) -> List[Dict[str, Any]]: ...
    @property
    def fapu(self) -> Dict[str, float]: ...
    @property
    def size(self) -> float: ...
    @property
    def warnings(self) -> List[str]: ...
    def deform(
        self, take: TakeArrays, out: Optional[npt.NDArray[np.float32]] = None
    ) -> npt.NDArray[np.float32]: ...
    def play(
        self,
        fap: Optional[str] = None,
        pho: Optional[str] = None,
        anim: Optional[str] = None,
        arkit: Optional[str] = None,
        fps: Optional[float] = None,
        duration: Optional[float] = None,
    ) -> Dict[str, Any]: ...
    def fit(
        self,
        target: npt.NDArray[np.float32],
        first: int = 0,
        rigid: bool = True,
        map: str = "standard",
        tikhonov: float = 1e-6,
    ) -> Dict[str, Any]: ...

def read_fap(path: str) -> Dict[str, Any]: ...
def write_fap(path: str, take: TakeArrays, fps: float, name: str = "xface-rs", force: bool = False) -> None: ...
def read_fdp(path: str) -> Dict[str, Any]: ...
def read_phonemes(path: str, format: Optional[str] = None) -> Dict[str, Any]: ...
def read_arkit(path: str, frame_rate: float = 60.0) -> Dict[str, Any]: ...
def compare(
    face: Face,
    take: TakeArrays,
    fps: float,
    deformers: Sequence[str],
    params: Sequence[str] = ...,
    reference: Optional[str] = None,
    regions: Optional[Sequence[str]] = None,
) -> Tuple[Dict[str, Any], str]: ...

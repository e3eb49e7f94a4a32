"""MediaPipe's face mesh as an Xface-rs animation source: a video of a face in, MPEG-4 FAPs out.

Xface-rs carries this module in its binary (`xface track`, `--video`) and loads it through the
Python bridge like any `.py` plugin, with the FAP table written above it from
`xface_core::mpeg4::FAP_TABLE` (`FAP_TABLE`: FAP number -> (feature point, axis, sign, unit)),
so that the FAPs' directions and units are the host's own.

Per frame: OpenCV reads the frame, MediaPipe's face mesh (with irises) gives 478 landmarks, the
landmarks named in FEATURE_POINTS become the MPEG-4 feature points, a similarity fit on the
STABLE landmarks gives the head's pose against the neutral frames, and each FAP is its feature
point's displacement along the FAP's axis in the neutral head frame, over its FAPU measured on
the neutral frames (ISO/IEC 14496-2's definition). A One-Euro filter smooths each FAP.

It needs mediapipe 0.10.14: that wheel carries the face landmark model that
`mediapipe.solutions.face_mesh` runs offline; later releases download their models.
"""

import math
import os
import sys
import tempfile
import warnings

try:  # the bridge's own error: its message is the whole story (no traceback)
    from xface_bridge import XfaceError
except ImportError:  # run outside the bridge (the tests import the module's tables)

    class XfaceError(Exception):
        pass


MEDIAPIPE_VERSION = "0.10.14"

# MPEG-4 feature point -> MediaPipe face-mesh landmark (the canonical face mesh's vertex order,
# mediapipe/modules/face_geometry/data/canonical_face_model.obj). The face's own left is the
# image's right and the canonical mesh's +x. Lips: the inner contour runs 78 .. 13 .. 308 on top
# and 78 .. 14 .. 308 below, the outer 61 .. 0 .. 291 and 61 .. 17 .. 291; the "midpoints"
# 2.6-2.9 and 8.5-8.8 are the contour's middle landmark between the centre and the corner.
FEATURE_POINTS = {
    "2.1": 152,  # chin, bottom
    "2.2": 13,  # inner upper lip, middle
    "2.3": 14,  # inner lower lip, middle
    "2.4": 308,  # inner lip corner, left
    "2.5": 78,  # inner lip corner, right
    "2.6": 311,  # inner upper lip, left middle
    "2.7": 81,  # inner upper lip, right middle
    "2.8": 402,  # inner lower lip, left middle
    "2.9": 178,  # inner lower lip, right middle
    "3.1": 386,  # upper eyelid, left, middle
    "3.2": 159,  # upper eyelid, right
    "3.3": 374,  # lower eyelid, left
    "3.4": 145,  # lower eyelid, right
    "3.7": 263,  # eye, left, outer corner
    "3.8": 33,  # eye, right, outer corner
    "3.11": 362,  # eye, left, inner corner
    "3.12": 133,  # eye, right, inner corner
    "4.1": 336,  # eyebrow, left, inner
    "4.2": 107,  # eyebrow, right, inner
    "4.3": 334,  # eyebrow, left, middle
    "4.4": 105,  # eyebrow, right, middle
    "4.5": 300,  # eyebrow, left, outer
    "4.6": 70,  # eyebrow, right, outer
    "8.1": 0,  # outer upper lip, middle
    "8.2": 17,  # outer lower lip, middle
    "8.3": 291,  # outer lip corner, left
    "8.4": 61,  # outer lip corner, right
    "8.5": 269,  # outer upper lip, left middle
    "8.6": 39,  # outer upper lip, right middle
    "8.7": 405,  # outer lower lip, left middle
    "8.8": 181,  # outer lower lip, right middle
    "9.15": 2,  # nose, bottom middle
}
# The pupils 3.5 (left) and 3.6 (right) are the iris centres 468 and 473 (refine_landmarks),
# each given to the eye whose corners it lies between.
IRIS_CENTRES = (468, 473)

# What MediaPipe cannot see, and so what is never tracked: the tongue (6.x, FAPs 43-47), the
# ears (10.x, FAPs 65-68), the teeth and the back of the head; depth is too noisy on a single
# camera for the thrusts and pushes (FAPs 14, 16, 17, 27, 28) and the cheeks' puff (39, 40).
TRACKED_FAPS = (
    [3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 15]
    + [19, 20, 21, 22]
    + [31, 32, 33, 34, 35, 36, 37, 38]
    + [48, 49, 50]
    + list(range(51, 61))
)
# Every FAP is its point's whole displacement: the lower lip's FAPs are not measured from the
# jaw's, as in Xface, whose open_jaw moves the chin and the lower teeth and leaves the lower lip
# to FAPs 5, 10, 11, 52, 57 and 58 (xface-reference §2).

# Landmarks that move with the skull and not with the face's expression: the nose's bridge and
# tip and the eyes' corners. MediaPipe's mesh moves its forehead with the brows and its outline
# with the jaw; with them in the fit, the closed loop's r fell by up to 0.1.
STABLE = [168, 6, 197, 195, 5, 4, 1, 33, 133, 362, 263]
# The head's scale (its distance from the camera) changes slowly: its per-frame estimate, which
# a moving mouth pulls on, is smoothed with this cutoff (Hz).
SCALE_CUTOFF = 0.5


def turn_of_rotation(m):
    """(pitch, yaw, roll) in radians of a rotation R = Ry(yaw) Rx(pitch) Rz(roll): the inverse
    of xface_core::mpeg4::angles::rotation_of_turn, as its turn_of_rotation does it."""
    pitch = math.asin(max(-1.0, min(1.0, -m[1][2])))
    yaw = math.atan2(m[0][2], m[2][2])
    roll = math.atan2(m[1][0], m[1][1])
    return pitch, yaw, roll


def similarity(source, target):
    """Scale s, rotation R and translation t with s R source + t closest to target (Umeyama);
    the translation is the centroids', so that another scale can be put in its place."""
    import numpy as np

    mu_s, mu_t = source.mean(axis=0), target.mean(axis=0)
    a, b = source - mu_s, target - mu_t
    u, d, vt = np.linalg.svd(b.T @ a / len(source))
    flip = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        flip[2, 2] = -1.0
    rotation = u @ flip @ vt
    scale = np.trace(np.diag(d) @ flip) / (a**2).sum(axis=1).mean()
    return scale, rotation, mu_t - scale * rotation @ mu_s


class OneEuro:
    """The One-Euro filter (Casiez et al., CHI 2012) over a vector of values."""

    def __init__(self, rate, min_cutoff, beta, d_cutoff=1.0):
        self.rate, self.min_cutoff, self.beta, self.d_cutoff = rate, min_cutoff, beta, d_cutoff
        self.value = self.speed = None

    def _alpha(self, cutoff):
        tau = 1.0 / (2.0 * math.pi * cutoff)
        return 1.0 / (1.0 + tau * self.rate)

    def __call__(self, x):
        import numpy as np

        if self.min_cutoff <= 0:
            return x
        if self.value is None:
            self.value, self.speed = x.copy(), np.zeros_like(x)
            return x
        speed = (x - self.value) * self.rate
        a_d = self._alpha(self.d_cutoff)
        self.speed = a_d * speed + (1.0 - a_d) * self.speed
        cutoff = self.min_cutoff + self.beta * np.abs(self.speed)
        tau = 1.0 / (2.0 * math.pi * cutoff)
        a = 1.0 / (1.0 + tau * self.rate)
        self.value = a * x + (1.0 - a) * self.value
        return self.value.copy()


def _quietly(work):
    """Runs `work` with the process's standard error caught: MediaPipe's C++ side logs its
    start-up there (TensorFlow Lite's delegate, absl's warnings). What it caught is told when
    `work` fails unexpectedly."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 2)
        try:
            return work()
        except Exception as error:
            os.dup2(saved, 2)
            caught.seek(0)
            logged = caught.read().decode(errors="replace").strip()
            if logged and not isinstance(error, XfaceError):
                raise XfaceError(f"{error}\nMediaPipe said:\n{logged}") from error
            raise
        finally:
            _flush_c_streams()  # what C and C++ buffered goes to the file caught, not after
            os.dup2(saved, 2)
            os.close(saved)


def _flush_c_streams():
    import ctypes

    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


def _mediapipe():
    # mediapipe 0.10.14 calls a protobuf function that protobuf 4 warns is deprecated.
    warnings.filterwarnings("ignore", message=r"SymbolDatabase\.GetPrototype\(\) is deprecated")
    try:
        import mediapipe
    except ImportError as error:
        raise XfaceError(
            f"the face tracker needs mediapipe {MEDIAPIPE_VERSION}, which "
            f"{sys.executable or 'this Python'} cannot import ({error}): "
            f"pip install mediapipe=={MEDIAPIPE_VERSION} (later releases do not carry the face "
            "model in their wheel and download it, which an offline machine cannot)"
        ) from None
    solutions = getattr(mediapipe, "solutions", None)
    if solutions is None or not hasattr(solutions, "face_mesh"):
        raise XfaceError(
            f"mediapipe {getattr(mediapipe, '__version__', '?')} has no "
            f"solutions.face_mesh: pip install mediapipe=={MEDIAPIPE_VERSION}"
        )
    return mediapipe


class Tracking:
    """A video opened for tracking: frames are tracked in order, as far as a sample needs, and
    their FAPs kept, so samples may go back."""

    def __init__(self, path, params):
        import cv2
        import numpy as np

        self.np = np
        if not path:
            raise XfaceError("no video: give the tracker its input, e.g. (input: \"take.mp4\")")
        if not os.path.isfile(path):
            raise XfaceError(f"{path}: no such video file")
        self.path = path
        mediapipe = _mediapipe()
        self.capture = cv2.VideoCapture(path)
        if not self.capture.isOpened():
            raise XfaceError(f"{path}: OpenCV cannot read it as a video")
        self.frame_rate = float(self.capture.get(cv2.CAP_PROP_FPS))
        count = int(self.capture.get(cv2.CAP_PROP_FRAME_COUNT))
        if not self.frame_rate > 0 or count <= 0:
            raise XfaceError(f"{path}: the video gives no frame rate or no frames")
        self.duration = count / self.frame_rate
        self.mesh = None
        self.scale = None  # the smoothed scale of the head against the neutral one
        self.started = False
        self.params = params
        self.cv2 = cv2
        # Per frame read: (478, 3) in pixels, +y up, +z out; None without a face, and once its
        # FAPs are made (an hour's landmarks would take over a gigabyte; its FAPs, 30 MB).
        self.landmarks = []
        self.ended = False
        self.faps = TRACKED_FAPS
        self.filter = OneEuro(self.frame_rate, params["min_cutoff"], params["beta"])
        self.values = []  # per frame: the filtered FAP values
        self.held = []  # frames without a face, not yet told
        self.missing = 0
        self.pending = []
        version = getattr(mediapipe, "__version__", "?")
        if version != MEDIAPIPE_VERSION:
            self.pending.append(
                f"tracking with mediapipe {version}; Xface-rs is tested with {MEDIAPIPE_VERSION}"
            )
        # The graph starts on threads of its own and logs as it does: one window of quiet from
        # its making to the neutral frames' end covers it.
        _quietly(lambda: self._start(mediapipe))

    def _start(self, mediapipe):
        params = self.params
        self.mesh = mediapipe.solutions.face_mesh.FaceMesh(
            static_image_mode=False,
            max_num_faces=1,
            refine_landmarks=True,
            min_detection_confidence=params["confidence"],
            min_tracking_confidence=params["confidence"],
        )
        self._neutral(params["neutral"], params["neutral_window"])
        self.started = True

    def _read(self):
        """Reads and tracks the next frame; False at the video's end."""
        if self.ended:
            return False
        ok, image = self.capture.read()
        if not ok:
            self.ended = True
            return False
        height, width = image.shape[:2]
        rgb = self.cv2.cvtColor(image, self.cv2.COLOR_BGR2RGB)
        found = self._process(rgb)
        if not found.multi_face_landmarks:
            self.landmarks.append(None)
            return True
        points = found.multi_face_landmarks[0].landmark
        self.landmarks.append(
            self.np.array(
                [(p.x * width, -p.y * height, -p.z * width) for p in points], dtype=self.np.float64
            )
        )
        return True

    def _process(self, rgb):
        if self.started:
            return _quietly(lambda: self.mesh.process(rgb))
        return self.mesh.process(rgb)  # within _start's quiet

    def _neutral(self, start, window):
        first = int(round(start * self.frame_rate))
        last = max(first, int(round((start + window) * self.frame_rate)) - 1)
        while len(self.landmarks) <= last and self._read():
            pass
        faces = [f for f in self.landmarks[first : last + 1] if f is not None]
        if not faces:
            seen = sum(f is not None for f in self.landmarks)
            where = (
                f"between {start:.2f} s and {start + window:.2f} s (the neutral frames)"
                if len(self.landmarks) > last
                else f"from {start:.2f} s on: the video has {len(self.landmarks)} frames"
            )
            raise XfaceError(
                f"{self.path}: no face found {where}; "
                + (
                    "the tracker needs a neutral face there to measure from (--neutral "
                    "SECONDS names another time)"
                    if seen
                    else "MediaPipe finds no face in the frames read"
                )
            )
        neutral = self.np.mean(faces, axis=0)
        self.neutral = neutral
        self.frame = self._head_frame(neutral)
        local = (neutral - neutral[STABLE].mean(axis=0)) @ self.frame
        self.local_neutral = local
        self.units = self._fapu(local)

    def _head_frame(self, points):
        """The neutral head's axes as columns: x to the face's left, y up, z out of the face."""
        np = self.np
        x = points[FEATURE_POINTS["3.7"]] - points[FEATURE_POINTS["3.8"]]
        x /= np.linalg.norm(x)
        up = points[10] - points[FEATURE_POINTS["2.1"]]
        y = up - x * (up @ x)
        y /= np.linalg.norm(y)
        return np.column_stack([x, y, np.cross(x, y)])

    def _pupils(self, points):
        """The left and the right pupil (3.5, 3.6)."""
        np = self.np
        left = (points[FEATURE_POINTS["3.7"]] + points[FEATURE_POINTS["3.11"]]) / 2
        a, b = (points[i] for i in IRIS_CENTRES)
        return (a, b) if np.linalg.norm(a - left) < np.linalg.norm(b - left) else (b, a)

    def _fapu(self, points):
        """The FAPU (a 1024th of each neutral distance) of the neutral head, as in
        xface_core::mpeg4::FapuEstimate: ES, IRISD, ENS, MNS, MW and AU."""
        np = self.np
        fp = {name: points[i] for name, i in FEATURE_POINTS.items()}
        left, right = self._pupils(points)
        distances = {
            "ES": left[0] - right[0],
            "IRISD": ((fp["3.1"][1] - fp["3.3"][1]) + (fp["3.2"][1] - fp["3.4"][1])) / 2,
            "ENS": (left[1] + right[1]) / 2 - fp["9.15"][1],
            "MNS": fp["9.15"][1] - fp["2.2"][1],
            "MW": fp["8.3"][0] - fp["8.4"][0],
        }
        for name, distance in distances.items():
            if not distance > 0:
                raise XfaceError(
                    f"{self.path}: the neutral face gives {name}0 = {distance:.2f} px; is it "
                    "a face seen from the front?"
                )
        units = {name: d / 1024.0 for name, d in distances.items()}
        units["AU"] = 1e-5
        return units

    def _faps_of(self, points):
        """The FAP values of one frame's landmarks."""
        np = self.np
        scale, rotation, _ = similarity(points[STABLE], self.neutral[STABLE])
        scale = self._smoothed_scale(scale)
        centre = points[STABLE].mean(axis=0)
        aligned = scale * (points - centre) @ rotation.T
        local = aligned @ self.frame
        moved = local - self.local_neutral
        head = self.frame.T @ rotation.T @ self.frame  # the head's turn from neutral
        angles = dict(zip((48, 49, 50), turn_of_rotation(head)))
        values = []
        for fap in self.faps:
            point, axis, sign, unit = FAP_TABLE[fap]  # noqa: F821 (written above by the host)
            if fap in angles:
                values.append(angles[fap] / self.units["AU"])
                continue
            displacement = moved[FEATURE_POINTS[point]]
            values.append(sign * displacement[axis] / self.units[unit])
        return np.array(values)

    def _smoothed_scale(self, scale):
        if self.scale is None:
            self.scale = scale
        else:
            tau = 1.0 / (2.0 * math.pi * SCALE_CUTOFF)
            alpha = 1.0 / (1.0 + tau * self.frame_rate)
            self.scale = alpha * scale + (1.0 - alpha) * self.scale
        return self.scale

    def values_at(self, frame):
        """The FAP values of frame `frame` (the last frame's past the end)."""
        while len(self.values) <= frame and self._advance():
            pass
        return self.values[min(frame, len(self.values) - 1)]

    def _advance(self):
        index = len(self.values)
        while len(self.landmarks) <= index:
            if not self._read():
                self._tell_held()
                return False
        points = self.landmarks[index]
        self.landmarks[index] = None  # never read again: its FAPs are kept
        if points is None:
            self.held.append(index)
            self.missing += 1
            previous = self.values[-1] if self.values else self.np.zeros(len(self.faps))
            self.values.append(previous)
        else:
            self._tell_held()
            self.values.append(self.filter(self._faps_of(points)))
        if index >= self.frame_count() - 1:
            self._tell_held()
            self._tell_total()
        return True

    def frame_count(self):
        return int(round(self.duration * self.frame_rate))

    def _tell_held(self):
        if self.held:
            first, last = self.held[0], self.held[-1]
            rate = self.frame_rate
            self.pending.append(
                f"no face in frames {first}-{last} ({first / rate:.2f}-{(last + 1) / rate:.2f} "
                f"s): the last values held for {len(self.held)} frames"
            )
            self.held = []

    def _tell_total(self):
        if self.missing and not getattr(self, "told_total", False):
            self.told_total = True
            self.pending.append(
                f"{self.missing} of {len(self.values)} frames had no face (their values held)"
            )

    def notices(self):
        told, self.pending = self.pending, []
        return told

    def close(self):
        if self.mesh is not None:
            self.mesh.close()
        self.capture.release()


class Stream:
    """An opened take, as the bridge's source contract wants it."""

    def __init__(self, tracking):
        self.tracking = tracking
        self.faps = list(tracking.faps)
        self.frame_rate = tracking.frame_rate
        self.duration = tracking.duration

    def sample(self, t):
        frame = max(0, int(math.floor(t * self.frame_rate + 1e-6)))
        return self.tracking.values_at(frame)

    def notices(self):
        return self.tracking.notices()

    def close(self):
        self.tracking.close()


class MediapipeFace:
    name = "mediapipe-face"
    version = "0.1.0"
    description = "FAPs tracked from a video of a face by MediaPipe's face mesh (input: the video)"
    params = {
        "neutral": (0.0, "when the neutral face is, in seconds from the start"),
        "neutral_window": (0.2, "how long the neutral face is averaged over, in seconds"),
        "min_cutoff": (5.0, "One-Euro filter: the cutoff at rest, in Hz (0: no filter)"),
        "beta": (0.002, "One-Euro filter: how much speed raises the cutoff"),
        "confidence": (0.5, "MediaPipe's least detection and tracking confidence"),
    }

    def open(self, input, params):
        return Stream(Tracking(input, params))


SOURCES = [MediapipeFace]

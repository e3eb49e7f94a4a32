"""Play Xface's joy.fap on the built-in head under raised cosine (Xface's deformer) and
biharmonic weights (libigl, the Python plugin in plugins/examples/python), and plot how far
each puts the feature points from where the FAPs ask, frame by frame.

    pip install ./python matplotlib libigl scipy
    python python/examples/joy_two_deformers.py ../shared/data/xface/faps/joy.fap joy.png
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt  # noqa: E402

import xface  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def main(fap: str, png: str) -> None:
    registry = xface.Registry()
    registry.load(REPO / "plugins" / "examples" / "python" / "biharmonic.py")
    face = xface.Face.open(registry=registry)
    take = xface.read_fap(fap)
    deformers = ["raised-cosine", "biharmonic"]
    found = xface.compare(face, take, deformers)

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for deformer in deformers:
        times = found.of(deformer, "time")
        top.plot(times, found.of(deformer, "fp_error_max"), label=deformer)
        bottom.plot(times, found.of(deformer, "laplacian_rms"), label=deformer)
    top.set_ylabel("feature-point error, max\n(mesh units)")
    bottom.set_ylabel("Laplacian of the\ndisplacement, RMS")
    bottom.set_xlabel(f"time (s) in {Path(fap).name}, {take.frames} frames at {take.fps:g} fps")
    top.set_title(f"{face.name}: raised cosine against biharmonic weights")
    top.legend()
    figure.tight_layout()
    figure.savefig(png, dpi=120)
    for deformer in found.summary["deformers"]:
        error = deformer["metrics"]["fp_error_max"]
        print(f"{deformer['label']:>14}: feature-point error max {error['max']:.4g}, mean {error['mean']:.4g}")
    print(f"wrote {png}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(f"usage: {sys.argv[0]} JOY.fap OUT.png")
    main(sys.argv[1], sys.argv[2])

"""Per-frame cost of `face.deform` from Python, to set beside `xface bench`'s batch line (the
Rust batch kernel on the same face and file): FRAMES frames of the FAP file (repeated to that
length) per call, the output array reused (`out=`) as the Rust bench reuses its buffer, and a
fresh array per call. Prints the median and the spread over the calls.

    python python/benches/deform.py ../shared/data/xface/faps/joy.fap [--face F.face.ron] [--frames 1000] [--calls 30]
"""

import argparse
import statistics
import time

import numpy as np

import xface


def per_frame_us(call, frames: int, calls: int) -> list:
    call()  # warm: caches, the pose, the allocator
    samples = []
    for _ in range(calls):
        start = time.perf_counter()
        call()
        samples.append((time.perf_counter() - start) * 1e6 / frames)
    return sorted(samples)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fap")
    parser.add_argument("--face")
    parser.add_argument("--deformer")
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--calls", type=int, default=30)
    args = parser.parse_args()
    face = xface.Face.open(args.face, deformer=args.deformer)
    take = xface.read_fap(args.fap)
    repeats = -(-args.frames // take.frames)
    values = np.tile(take.values, (repeats, 1))[: args.frames]
    out = np.empty((args.frames, len(face.rest), 3), dtype=np.float32)
    reused = per_frame_us(lambda: face.deform(values, out=out), args.frames, args.calls)
    fresh = per_frame_us(lambda: face.deform(values), args.frames, args.calls)
    print(f"{face.name}: {len(face.rest)} vertices, {args.frames} frames of {args.fap} per call, {args.calls} calls")
    for label, samples in [("into out= (reused)", reused), ("into a new array", fresh)]:
        print(
            f"  face.deform {label:<19} median {statistics.median(samples):8.2f} µs a frame "
            f"(min {samples[0]:.2f}, max {samples[-1]:.2f})"
        )


if __name__ == "__main__":
    main()

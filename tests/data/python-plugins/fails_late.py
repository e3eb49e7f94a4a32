"""A Python deformer that loads and plays at rest, then fails on a later frame: a NaN where
any control passes 0.02 mesh units (hello.fap's smile does, from frame 12)."""

import numpy as np


class LateNan:
    name = "late-nan"

    def bind(self, region, params):
        return LateNanBound(len(region.vertices))


class LateNanBound:
    def __init__(self, count):
        self.count = count

    def apply(self, controls):
        out = np.zeros((self.count, 3))
        if np.abs(np.asarray(controls)).max(initial=0.0) > 0.02:
            out[0, 0] = np.nan
        return out


DEFORMERS = [LateNan]

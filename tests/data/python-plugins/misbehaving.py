"""Python deformers that break the bridge's rules, one each, and one that is not linear."""

import numpy as np


def shape(region):
    return (len(region.vertices), len(region.influences))


def solve(region):
    raise ValueError(f"no handle in region {region.name}")


class Raises:
    name = "raises"

    def bind(self, region, params):
        return solve(region)


class NanWeight:
    name = "nan-weight"

    def bind(self, region, params):
        weights = np.zeros(shape(region))
        weights[1, 0] = np.nan
        return weights


class WrongShape:
    name = "wrong-shape"

    def bind(self, region, params):
        return np.zeros(shape(region)[::-1])


class WrongType:
    name = "wrong-type"

    def bind(self, region, params):
        return "weights"


class Lift:
    """Not linear: the region's points' zones move up by the square of the control's length."""

    name = "lift-py"

    def bind(self, region, params):
        return LiftBound(region)


class LiftBound:
    def __init__(self, region):
        self.zones = [(i.point, region.points[i.point].zone) for i in region.influences]
        self.count = len(region.vertices)

    def apply(self, controls):
        out = np.zeros((self.count, 3))
        for control, (_, zone) in zip(controls, self.zones):
            out[zone, 1] = np.maximum(out[zone, 1], np.dot(control, control))
        return out


class BadApply:
    name = "bad-apply"

    def bind(self, region, params):
        return BadApplyBound()


class BadApplyBound:
    def apply(self, controls):
        return np.zeros((3, 2))


class HugeCoo:
    """Claims the region's shape, then hands over ten million entries (out of range, too)."""

    def __init__(self, shape):
        self.shape = shape
        self.nnz = 10_000_000
        self.row = np.zeros(self.nnz, dtype=np.int64)
        self.col = np.zeros(self.nnz, dtype=np.int64)
        self.data = np.ones(self.nnz)

    def tocoo(self):
        return self

    def sum_duplicates(self):
        raise AssertionError("the bridge summed ten million entries before counting them")


class HugeSparse:
    name = "huge-sparse"

    def bind(self, region, params):
        return HugeCoo(shape(region))


DEFORMERS = [Raises, NanWeight, WrongShape, WrongType, Lift, BadApply, HugeSparse]

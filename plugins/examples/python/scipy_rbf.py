"""A thin-plate spline RBF deformer from scipy, in about 30 lines: for each feature point, over its
zone, 1 at the point and 0 at the zone's other points and along the zone's edge."""

import numpy as np
import scipy.sparse
from scipy.interpolate import RBFInterpolator


class Deformer:
    name = "scipy-rbf"
    description = "thin-plate spline (scipy): 1 at each feature point, 0 on its zone's edge"
    params = {"smoothing": (0.0, "scipy's smoothing: 0 interpolates exactly")}

    def bind(self, region, params):
        weights = scipy.sparse.lil_matrix((len(region.vertices), len(region.influences)))
        for column, influence in enumerate(region.influences):
            point = region.points[influence.point]
            zone = point.zone
            if influence.falloff == "uniform":  # the zone moves as one
                weights[zone, column] = 1.0
                continue
            fixed = [p.vertex for p in region.points if p is not point and p.vertex in zone]
            fixed = np.union1d(fixed, region.edge_of(zone)).astype(int)
            at = np.unique(region.vertices[fixed], axis=0)  # seams repeat positions
            at = at[np.linalg.norm(at - point.position, axis=1) > 0]
            centres = np.vstack([point.position, at])
            values = np.zeros(len(centres))
            values[0] = 1.0
            # A thin plate needs 4 centres off one plane; fewer: a cone (-r) and a constant.
            kernel, degree = ("thin_plate_spline", 1) if len(centres) > 4 else ("linear", 0)
            rbf = RBFInterpolator(centres, values, kernel=kernel, degree=degree,
                                  smoothing=params["smoothing"])
            weights[zone, column] = rbf(region.vertices[zone])[:, None]
        return weights.tocsr()
